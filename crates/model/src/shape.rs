//! [`Shape`], a convex shape placed in the world: the obstacles that the
//! controller's distance constraints keep the robot's capsules away from
//! (paper Eq. 14 and Eq. 17) and the simulator's obstacles once placed at
//! their current pose. The distance queries on it are in [`crate::geometry`].

use crate::spatial::{Mat3, Vec3};

/// A sphere, capsule or oriented box, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A sphere.
    Sphere {
        /// Centre (world, m).
        center: Vec3,
        /// Radius (m).
        radius: f64,
    },
    /// A capsule: the set of points within `radius` of the segment `a`-`b`.
    Capsule {
        /// Segment start (world).
        a: Vec3,
        /// Segment end (world).
        b: Vec3,
        /// Radius (m).
        radius: f64,
    },
    /// An oriented box (a wall is a thin box).
    Box {
        /// Centre (world).
        center: Vec3,
        /// Rotation of the box axes in the world.
        rotation: Mat3,
        /// Half extents along the box axes (m).
        half_extents: Vec3,
    },
}

impl Shape {
    /// True when every number is finite and sizes are non-negative.
    pub fn is_valid(&self) -> bool {
        match self {
            Shape::Sphere { center, radius } => {
                center.is_finite() && radius.is_finite() && *radius >= 0.0
            }
            Shape::Capsule { a, b, radius } => {
                a.is_finite() && b.is_finite() && radius.is_finite() && *radius >= 0.0
            }
            Shape::Box {
                center,
                rotation,
                half_extents,
            } => {
                center.is_finite()
                    && rotation.0.iter().flatten().all(|x| x.is_finite())
                    && half_extents.is_finite()
                    && half_extents.0.iter().all(|x| *x >= 0.0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_with_a_negative_size_or_a_non_finite_number_are_invalid() {
        let sphere = |radius| Shape::Sphere {
            center: Vec3::ZERO,
            radius,
        };
        assert!(sphere(0.1).is_valid());
        assert!(!sphere(-0.1).is_valid());
        assert!(!sphere(f64::NAN).is_valid());
        let wall = |half_extents| Shape::Box {
            center: Vec3::ZERO,
            rotation: Mat3::IDENTITY,
            half_extents,
        };
        assert!(wall(Vec3::new(0.01, 1.0, 1.0)).is_valid());
        assert!(!wall(Vec3::new(-0.01, 1.0, 1.0)).is_valid());
        let capsule = Shape::Capsule {
            a: Vec3::new(f64::INFINITY, 0.0, 0.0),
            b: Vec3::ZERO,
            radius: 0.1,
        };
        assert!(!capsule.is_valid());
    }
}
