//! Closest points between the robot's capsules and world shapes
//! (spheres, capsules, oriented boxes), for the distance constraints of
//! Eq. 14 and Eq. 17; how an obstacle moves as a rigid body
//! ([`reference_point`], [`moved`], [`obstacle_normal_velocity`]).

use strata_model::geometry;
use strata_model::spatial::{Mat3, Vec3};

/// A world obstacle: strata-model's world shape, re-exported so that
/// `strata_control::Shape` names it.
pub use strata_model::Shape;

/// Closest points between segments `p0`-`p1` and `q0`-`q1`.
pub fn segment_segment(p0: &Vec3, p1: &Vec3, q0: &Vec3, q1: &Vec3) -> (Vec3, Vec3) {
    let (s, t) = geometry::segment_segment(p0, p1, q0, q1);
    (geometry::lerp(p0, p1, s), geometry::lerp(q0, q1, t))
}

/// Result of a distance query between a robot capsule and another shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    /// Signed distance between the surfaces (negative when penetrating), m.
    pub distance: f64,
    /// Closest point on the robot capsule's surface (world).
    pub point_robot: Vec3,
    /// Closest point on the other shape's surface (world).
    pub point_other: Vec3,
    /// Unit normal pointing from the other shape towards the robot.
    pub normal: Vec3,
}

fn proximity_from_axes(
    on_robot_axis: Vec3,
    r_robot: f64,
    on_other_core: Vec3,
    r_other: f64,
) -> Proximity {
    let d = on_robot_axis - on_other_core;
    let len = d.norm();
    let normal = if len > 1e-12 {
        d.scale(1.0 / len)
    } else {
        Vec3::new(0.0, 0.0, 1.0)
    };
    Proximity {
        distance: len - r_robot - r_other,
        point_robot: on_robot_axis - normal.scale(r_robot),
        point_other: on_other_core + normal.scale(r_other),
        normal,
    }
}

/// Distance between a capsule (segment `a`-`b`, radius `r`) and a shape.
pub fn capsule_shape(a: &Vec3, b: &Vec3, r: f64, shape: &Shape) -> Proximity {
    match shape {
        Shape::Sphere { center, radius } => {
            let p = geometry::lerp(a, b, geometry::segment_param(a, b, center));
            proximity_from_axes(p, r, *center, *radius)
        }
        Shape::Capsule {
            a: qa,
            b: qb,
            radius,
        } => {
            let (p, q) = segment_segment(a, b, qa, qb);
            proximity_from_axes(p, r, q, *radius)
        }
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => {
            let t = geometry::segment_box_param(a, b, rotation, center, half_extents);
            let p = geometry::lerp(a, b, t);
            let (d, n) = geometry::box_sdf(rotation, center, half_extents, &p);
            Proximity {
                distance: d - r,
                point_robot: p - n.scale(r),
                point_other: p - n.scale(d),
                normal: n,
            }
        }
    }
}

/// A shape's reference point, about which its angular velocity turns it:
/// a sphere's or box's centre, a capsule's midpoint.
pub fn reference_point(shape: &Shape) -> Vec3 {
    match *shape {
        Shape::Sphere { center, .. } | Shape::Box { center, .. } => center,
        Shape::Capsule { a, b, .. } => (a + b).scale(0.5),
    }
}

/// `shape` turned by the rotation vector `turn` (axis times angle, rad,
/// world axes) about its [`reference_point`], then translated by `d`: where
/// an obstacle moving at `(v, w)` is after `t` with `d = v t` and
/// `turn = w t`. A sphere only translates; with `turn` zero every shape
/// only translates, each point by exactly `d`.
pub fn moved(shape: &Shape, d: Vec3, turn: Vec3) -> Shape {
    let turning = turn != Vec3::ZERO;
    match *shape {
        Shape::Sphere { center, radius } => Shape::Sphere {
            center: center + d,
            radius,
        },
        Shape::Capsule { a, b, radius } if turning => {
            let (c, r) = (reference_point(shape), Mat3::exp(&turn));
            Shape::Capsule {
                a: c + d + r.mul_vec(&(a - c)),
                b: c + d + r.mul_vec(&(b - c)),
                radius,
            }
        }
        Shape::Capsule { a, b, radius } => Shape::Capsule {
            a: a + d,
            b: b + d,
            radius,
        },
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => Shape::Box {
            center: center + d,
            rotation: if turning {
                Mat3::exp(&turn).mul_mat(&rotation)
            } else {
                rotation
            },
            half_extents,
        },
    }
}

/// The velocity along `proximity.normal` of the obstacle's material point
/// at its closest point, for an obstacle `shape` whose reference point
/// moves at `linear` (m/s, world) while it turns at `angular` (rad/s,
/// world axes) about it: `n . (v + w x (p - c))`. The distance's rate is
/// the robot point's normal velocity less this. Any point on the normal
/// line through the closest points gives the same value (`n . (w x n)` is
/// zero), so a sphere's rotation never changes it; with `angular` zero it
/// is exactly `n . v`.
pub fn obstacle_normal_velocity(
    proximity: &Proximity,
    shape: &Shape,
    linear: &Vec3,
    angular: &Vec3,
) -> f64 {
    let n = &proximity.normal;
    if *angular == Vec3::ZERO {
        return n.dot(linear);
    }
    let r = proximity.point_other - reference_point(shape);
    n.dot(&(*linear + angular.cross(&r)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_model::spatial::Mat3;

    #[test]
    fn capsule_to_sphere_distance_is_exact() {
        let p = capsule_shape(
            &Vec3::new(0.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            0.1,
            &Shape::Sphere {
                center: Vec3::new(0.5, 1.0, 0.0),
                radius: 0.2,
            },
        );
        assert!((p.distance - 0.7).abs() < 1e-12);
        assert!((p.normal - Vec3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn capsule_to_box_distance_finds_the_nearest_face() {
        let p = capsule_shape(
            &Vec3::new(-1.0, 0.0, 1.0),
            &Vec3::new(1.0, 0.0, 0.5),
            0.05,
            &Shape::Box {
                center: Vec3::ZERO,
                rotation: Mat3::IDENTITY,
                half_extents: Vec3::new(0.2, 0.2, 0.2),
            },
        );
        // Closest approach beyond the box's +x edge: minimise
        // (x - 0.2)^2 + (0.55 - 0.25 x)^2 -> x = 0.675 / 2.125.
        let x = 0.675 / 2.125;
        let expect = ((x - 0.2f64).powi(2) + (0.55 - 0.25 * x).powi(2)).sqrt() - 0.05;
        assert!((p.distance - expect).abs() < 1e-6, "{p:?} vs {expect}");
        assert!(p.normal.z() > 0.9);
    }

    /// The obstacle fuzz finding of seed 2 (issue 14 item 6) was first
    /// suspected here: a capsule inside or on a thin box. Its gradient is
    /// well defined there: the normal of the face of least penetration, a
    /// unit vector, and a finite signed distance.
    #[test]
    fn a_capsule_inside_or_on_a_thin_box_has_the_normal_of_its_nearest_face() {
        let wall = Shape::Box {
            center: Vec3::new(0.45, -0.3, 0.9),
            rotation: Mat3::IDENTITY,
            half_extents: Vec3::new(0.0118, 0.2, 0.17),
        };
        for (a, b, normal, distance) in [
            // On the wall's mid-plane, across it: out through -x or +x
            // (a tie, broken to +x), 0.0118 m deep, then the radius.
            (
                Vec3::new(0.45, -0.35, 0.9),
                Vec3::new(0.45, -0.25, 0.9),
                Vec3::new(1.0, 0.0, 0.0),
                -0.0118 - 0.04,
            ),
            // Off the mid-plane: the nearer +x face.
            (
                Vec3::new(0.455, -0.35, 0.9),
                Vec3::new(0.455, -0.25, 0.9),
                Vec3::new(1.0, 0.0, 0.0),
                -0.0068 - 0.04,
            ),
            // The axis on the +x face.
            (
                Vec3::new(0.4618, -0.35, 0.9),
                Vec3::new(0.4618, -0.25, 0.9),
                Vec3::new(1.0, 0.0, 0.0),
                -0.04,
            ),
        ] {
            let p = capsule_shape(&a, &b, 0.04, &wall);
            assert!((p.normal.norm() - 1.0).abs() < 1e-12, "{p:?}");
            assert!((p.normal - normal).norm() < 1e-12, "{p:?}");
            assert!((p.distance - distance).abs() < 1e-9, "{p:?} vs {distance}");
            assert!(
                p.point_robot
                    .0
                    .iter()
                    .chain(&p.point_other.0)
                    .all(|x| x.is_finite())
            );
        }
    }

    #[test]
    fn parallel_segments_have_a_closest_pair() {
        let (p, q) = segment_segment(
            &Vec3::new(0.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::new(0.0, 1.0, 0.0),
            &Vec3::new(1.0, 1.0, 0.0),
        );
        assert!(((p - q).norm() - 1.0).abs() < 1e-12);
    }
}
