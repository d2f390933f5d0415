//! The environment: a ground plane and rigid obstacles that move with a
//! prescribed (kinematic) twist. Obstacles are not pushed back by the robot.

use serde::{Deserialize, Serialize};
use strata_model::spatial::{Mat3, Vec3};

/// Shape of an obstacle, in its own frame (the world description's form);
/// [`Shape::placed`] turns it into strata-model's world [`strata_model::Shape`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A box centred at the origin with these half extents (m).
    Box {
        /// Half extents along the obstacle's x, y, z axes (m).
        half_extents: [f64; 3],
    },
    /// A sphere centred at the origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A capsule around the segment from `-half_length` to `+half_length` on the z axis.
    Capsule {
        /// Half length of the segment (m).
        half_length: f64,
        /// Radius (m).
        radius: f64,
    },
}

impl Shape {
    /// The shape at the pose `(rotation, center)` of its frame in the world,
    /// and the radius of a ball about `center` that holds it (the broad phase).
    pub(crate) fn placed(&self, rotation: Mat3, center: Vec3) -> (strata_model::Shape, f64) {
        match *self {
            Shape::Box { half_extents } => (
                strata_model::Shape::Box {
                    center,
                    rotation,
                    half_extents: Vec3(half_extents),
                },
                Vec3(half_extents).norm(),
            ),
            Shape::Sphere { radius } => (strata_model::Shape::Sphere { center, radius }, radius),
            Shape::Capsule {
                half_length,
                radius,
            } => {
                let ax = rotation.col(2).scale(half_length);
                (
                    strata_model::Shape::Capsule {
                        a: center + ax,
                        b: center - ax,
                        radius,
                    },
                    half_length + radius,
                )
            }
        }
    }
}

/// A rigid obstacle. Its pose moves with its twist at every step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// A name for reports.
    pub name: String,
    /// The shape.
    pub shape: Shape,
    /// Position of the obstacle frame's origin in the world (m).
    pub position: [f64; 3],
    /// Orientation, unit quaternion `x y z w` (world from obstacle).
    pub orientation: [f64; 4],
    /// Linear velocity of the origin, world frame (m/s).
    #[serde(default)]
    pub linear_velocity: [f64; 3],
    /// Angular velocity, world frame (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Coulomb friction coefficient against the robot; `None` uses the simulator's.
    #[serde(default)]
    pub friction: Option<f64>,
}

impl Obstacle {
    /// A static obstacle at `position` with identity orientation.
    pub fn new(name: impl Into<String>, shape: Shape, position: [f64; 3]) -> Self {
        Obstacle {
            name: name.into(),
            shape,
            position,
            orientation: [0.0, 0.0, 0.0, 1.0],
            linear_velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            friction: None,
        }
    }
    /// A static obstacle occupying the world shape `shape` (a controller's
    /// obstacle): its frame at the shape's centre, a capsule along the frame's
    /// z axis (turned from the world's z by the shortest rotation), a box
    /// along its own axes.
    pub fn from_shape(name: impl Into<String>, shape: &strata_model::Shape) -> Self {
        match *shape {
            strata_model::Shape::Sphere { center, radius } => {
                Obstacle::new(name, Shape::Sphere { radius }, center.0)
            }
            strata_model::Shape::Capsule { a, b, radius } => {
                let axis = b - a;
                let len = axis.norm();
                let z = Vec3::new(0.0, 0.0, 1.0);
                let rot = z.cross(&axis);
                let angle = if len > 1e-12 {
                    (z.dot(&axis) / len).clamp(-1.0, 1.0).acos()
                } else {
                    0.0
                };
                let rv = if rot.norm() > 1e-12 {
                    rot.scale(angle / rot.norm())
                } else if angle > 1.0 {
                    Vec3::new(std::f64::consts::PI, 0.0, 0.0)
                } else {
                    Vec3::ZERO
                };
                let mid = (a + b).scale(0.5);
                Obstacle::new(
                    name,
                    Shape::Capsule {
                        half_length: 0.5 * len,
                        radius,
                    },
                    mid.0,
                )
                .rotated(rv.0)
            }
            strata_model::Shape::Box {
                center,
                rotation,
                half_extents,
            } => {
                let mut o = Obstacle::new(
                    name,
                    Shape::Box {
                        half_extents: half_extents.0,
                    },
                    center.0,
                );
                o.orientation = rotation.to_quaternion();
                o
            }
        }
    }
    /// Sets the orientation from a rotation vector (axis times angle, rad).
    pub fn rotated(mut self, rotation_vector: [f64; 3]) -> Self {
        self.orientation = Mat3::exp(&Vec3(rotation_vector)).to_quaternion();
        self
    }
    /// Sets the twist (world frame).
    pub fn moving(mut self, linear_velocity: [f64; 3], angular_velocity: [f64; 3]) -> Self {
        self.linear_velocity = linear_velocity;
        self.angular_velocity = angular_velocity;
        self
    }
    pub(crate) fn is_valid(&self) -> Result<(), &'static str> {
        let fin = |x: &[f64]| x.iter().all(|v| v.is_finite());
        if !fin(&self.position)
            || !fin(&self.orientation)
            || !fin(&self.linear_velocity)
            || !fin(&self.angular_velocity)
        {
            return Err("non-finite pose or twist");
        }
        let n: f64 = self.orientation.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            return Err("orientation is not a unit quaternion");
        }
        if self.friction.is_some_and(|m| !(m.is_finite() && m >= 0.0)) {
            return Err("friction must be finite and non-negative");
        }
        let ok = match self.shape {
            Shape::Box { half_extents } => half_extents.iter().all(|h| h.is_finite() && *h > 0.0),
            Shape::Sphere { radius } => radius.is_finite() && radius > 0.0,
            Shape::Capsule {
                half_length,
                radius,
            } => {
                half_length.is_finite() && half_length >= 0.0 && radius.is_finite() && radius > 0.0
            }
        };
        if !ok {
            return Err("shape dimensions must be finite and positive");
        }
        Ok(())
    }
}

/// The environment of the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Height of the horizontal ground plane `z = ground` (m); `None`: no ground.
    pub ground: Option<f64>,
    /// Obstacles, checked in this order.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
}

impl Default for World {
    /// Flat ground at `z = 0`, no obstacles.
    fn default() -> Self {
        World {
            ground: Some(0.0),
            obstacles: Vec::new(),
        }
    }
}

impl World {
    /// No ground and no obstacles (free fall or floating in space).
    pub fn empty() -> Self {
        World {
            ground: None,
            obstacles: Vec::new(),
        }
    }
    /// Adds an obstacle.
    pub fn with(mut self, obstacle: Obstacle) -> Self {
        self.obstacles.push(obstacle);
        self
    }
}
