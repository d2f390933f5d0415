//! Narrow-phase distance queries between the robot's geometry (points and
//! capsules) and the world's shapes. Every query returns the signed distance
//! (negative when penetrating), the unit normal pointing from the other
//! shape towards the robot, and the point on the robot's surface where the
//! contact force acts. Fixed iteration counts keep them deterministic.

use strata_model::Shape;
use strata_model::geometry::{
    box_sdf, lerp, segment_box_param, segment_param, segment_segment, unit_or,
};
use strata_model::spatial::Vec3;

/// Result of a distance query.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hit {
    /// Signed distance between the surfaces (m).
    pub distance: f64,
    /// Unit normal from the other shape towards the robot (world).
    pub normal: Vec3,
    /// Contact point on the robot's surface (world).
    pub point: Vec3,
}

/// A sphere of the robot (centre `c`, radius `r`, `r = 0` for a point) against a world shape.
pub(crate) fn sphere_vs(c: &Vec3, r: f64, shape: &Shape) -> Hit {
    // Distance from the centre to the shape's surface, and the normal.
    let (d, n) = match *shape {
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => box_sdf(&rotation, &center, &half_extents, c),
        Shape::Sphere { center, radius } => {
            let (n, d) = unit_or(*c - center, Vec3::new(0.0, 0.0, 1.0));
            (d - radius, n)
        }
        Shape::Capsule { a, b, radius } => {
            let s = lerp(&a, &b, segment_param(&a, &b, c));
            let (n, d) = unit_or(*c - s, Vec3::new(0.0, 0.0, 1.0));
            (d - radius, n)
        }
    };
    Hit {
        distance: d - r,
        normal: n,
        point: *c - n.scale(r),
    }
}

/// Up to three contacts between a robot capsule and a world shape: for a box,
/// the deepest point and both ends; for a sphere or capsule, the closest
/// points. `out` receives `(sub_index, hit)`; returns how many were written.
pub(crate) fn capsule_vs(
    a: &Vec3,
    b: &Vec3,
    r: f64,
    shape: &Shape,
    out: &mut [(u8, Hit); 3],
) -> usize {
    match *shape {
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => {
            let t = segment_box_param(a, b, &rotation, &center, &half_extents);
            out[0] = (0, sphere_vs(&lerp(a, b, t), r, shape));
            let mut n = 1;
            // The ends, so that a capsule lying on a face rests on two points.
            for (sub, te) in [(1u8, 0.0), (2u8, 1.0)] {
                if (te - t).abs() > 0.1 && (*a - *b).norm() > 1e-9 {
                    out[n] = (sub, sphere_vs(&lerp(a, b, te), r, shape));
                    n += 1;
                }
            }
            n
        }
        Shape::Sphere { center, .. } => {
            out[0] = (
                0,
                sphere_vs(&lerp(a, b, segment_param(a, b, &center)), r, shape),
            );
            1
        }
        Shape::Capsule { a: a2, b: b2, .. } => {
            let (s, _) = segment_segment(a, b, &a2, &b2);
            out[0] = (0, sphere_vs(&lerp(a, b, s), r, shape));
            1
        }
    }
}

/// Robot capsule against robot capsule: the closest points; the normal points
/// from the second capsule towards the first, the point is on the first.
pub(crate) fn capsule_capsule(a1: &Vec3, b1: &Vec3, r1: f64, a2: &Vec3, b2: &Vec3, r2: f64) -> Hit {
    let (s, t) = segment_segment(a1, b1, a2, b2);
    let c1 = lerp(a1, b1, s);
    let c2 = lerp(a2, b2, t);
    let (n, d) = unit_or(c1 - c2, Vec3::new(0.0, 0.0, 1.0));
    Hit {
        distance: d - r1 - r2,
        normal: n,
        point: c1 - n.scale(r1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_model::spatial::Mat3;

    #[test]
    fn box_distance_and_normal() {
        let rot = Mat3::IDENTITY;
        let c = Vec3::ZERO;
        let h = Vec3::new(1.0, 2.0, 3.0);
        let (d, n) = box_sdf(&rot, &c, &h, &Vec3::new(0.5, 0.0, 3.5));
        assert!((d - 0.5).abs() < 1e-12 && (n.z() - 1.0).abs() < 1e-12);
        let (d, n) = box_sdf(&rot, &c, &h, &Vec3::new(0.9, 0.0, 0.0));
        assert!((d + 0.1).abs() < 1e-12 && (n.x() - 1.0).abs() < 1e-12);
        let (d, _) = box_sdf(&rot, &c, &h, &Vec3::new(2.0, 3.0, 0.0));
        assert!((d - 2f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn segments_closest_points() {
        let (s, t) = segment_segment(
            &Vec3::new(-1.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::new(0.5, -1.0, 1.0),
            &Vec3::new(0.5, 1.0, 1.0),
        );
        assert!((s - 0.75).abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        let h = capsule_capsule(
            &Vec3::new(-1.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            0.1,
            &Vec3::new(0.5, -1.0, 1.0),
            &Vec3::new(0.5, 1.0, 1.0),
            0.2,
        );
        assert!((h.distance - 0.7).abs() < 1e-12 && (h.normal.z() + 1.0).abs() < 1e-12);
    }

    #[test]
    fn capsule_into_box_finds_the_deepest_point() {
        let shape = Shape::Box {
            center: Vec3::ZERO,
            rotation: Mat3::IDENTITY,
            half_extents: Vec3::new(1.0, 1.0, 1.0),
        };
        // A tilted capsule poking into the top face at x = 0.3.
        let a = Vec3::new(0.3, 0.0, 0.95);
        let b = Vec3::new(-0.7, 0.0, 2.0);
        let mut out = [(
            0u8,
            Hit {
                distance: 0.0,
                normal: Vec3::ZERO,
                point: Vec3::ZERO,
            },
        ); 3];
        let n = capsule_vs(&a, &b, 0.1, &shape, &mut out);
        assert!(n >= 1);
        assert!(
            (out[0].1.distance + 0.15).abs() < 1e-9,
            "{}",
            out[0].1.distance
        );
        assert!((out[0].1.normal.z() - 1.0).abs() < 1e-12);
    }
}
