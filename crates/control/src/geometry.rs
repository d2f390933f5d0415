//! Closest points between the robot's capsules and world shapes
//! (spheres, capsules, oriented boxes), for the distance constraints of
//! Eq. 14 and Eq. 17.

use strata_model::spatial::{Mat3, Vec3};

/// A world obstacle.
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
            Shape::Sphere { center, radius } => center.is_finite() && radius.is_finite() && *radius >= 0.0,
            Shape::Capsule { a, b, radius } => {
                a.is_finite() && b.is_finite() && radius.is_finite() && *radius >= 0.0
            }
            Shape::Box { center, rotation, half_extents } => {
                center.is_finite()
                    && rotation.0.iter().flatten().all(|x| x.is_finite())
                    && half_extents.is_finite()
                    && half_extents.0.iter().all(|x| *x >= 0.0)
            }
        }
    }
}

/// Closest point parameters between segments `p0 + s d1` and `q0 + t d2`,
/// `s, t` in `[0, 1]` (Ericson, Real-Time Collision Detection §5.1.9).
pub fn segment_segment(p0: &Vec3, p1: &Vec3, q0: &Vec3, q1: &Vec3) -> (Vec3, Vec3) {
    let d1 = *p1 - *p0;
    let d2 = *q1 - *q0;
    let r = *p0 - *q0;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-14;
    let (s, t);
    if a <= eps && e <= eps {
        return (*p0, *q0);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut ss = if denom > eps { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut tt = (b * ss + f) / e;
            if tt < 0.0 {
                tt = 0.0;
                ss = (-c / a).clamp(0.0, 1.0);
            } else if tt > 1.0 {
                tt = 1.0;
                ss = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = ss;
            t = tt;
        }
    }
    (*p0 + d1.scale(s), *q0 + d2.scale(t))
}

fn closest_on_segment(a: &Vec3, b: &Vec3, p: &Vec3) -> Vec3 {
    let d = *b - *a;
    let dd = d.dot(&d);
    if dd <= 1e-14 {
        return *a;
    }
    let t = ((*p - *a).dot(&d) / dd).clamp(0.0, 1.0);
    *a + d.scale(t)
}

/// Closest point on an oriented box (surface or inside) to `p`.
fn closest_on_box(center: &Vec3, rotation: &Mat3, half: &Vec3, p: &Vec3) -> Vec3 {
    let local = rotation.tr_mul_vec(&(*p - *center));
    let c = Vec3::new(
        local.x().clamp(-half.x(), half.x()),
        local.y().clamp(-half.y(), half.y()),
        local.z().clamp(-half.z(), half.z()),
    );
    *center + rotation.mul_vec(&c)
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

fn proximity_from_axes(on_robot_axis: Vec3, r_robot: f64, on_other_core: Vec3, r_other: f64) -> Proximity {
    let d = on_robot_axis - on_other_core;
    let len = d.norm();
    let normal = if len > 1e-12 { d.scale(1.0 / len) } else { Vec3::new(0.0, 0.0, 1.0) };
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
            let p = closest_on_segment(a, b, center);
            proximity_from_axes(p, r, *center, *radius)
        }
        Shape::Capsule { a: qa, b: qb, radius } => {
            let (p, q) = segment_segment(a, b, qa, qb);
            proximity_from_axes(p, r, q, *radius)
        }
        Shape::Box { center, rotation, half_extents } => {
            // Minimise over the segment: a few steps of golden-section search
            // on the convex distance function, then the exact box point.
            let f = |t: f64| {
                let p = *a + (*b - *a).scale(t);
                (p - closest_on_box(center, rotation, half_extents, &p)).norm()
            };
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            let g = 0.618_033_988_749_895;
            let mut x1 = hi - g * (hi - lo);
            let mut x2 = lo + g * (hi - lo);
            let (mut f1, mut f2) = (f(x1), f(x2));
            for _ in 0..40 {
                if f1 < f2 {
                    hi = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = hi - g * (hi - lo);
                    f1 = f(x1);
                } else {
                    lo = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = lo + g * (hi - lo);
                    f2 = f(x2);
                }
            }
            let t = 0.5 * (lo + hi);
            let p = *a + (*b - *a).scale(t);
            let q = closest_on_box(center, rotation, half_extents, &p);
            let d = p - q;
            let len = d.norm();
            if len > 1e-9 {
                let n = d.scale(1.0 / len);
                Proximity { distance: len - r, point_robot: p - n.scale(r), point_other: q, normal: n }
            } else {
                // Segment inside the box: push out along the box face nearest to p.
                let local = rotation.tr_mul_vec(&(p - *center));
                let mut axis = 0;
                let mut best = f64::INFINITY;
                for i in 0..3 {
                    let gap = half_extents.0[i] - local.0[i].abs();
                    if gap < best {
                        best = gap;
                        axis = i;
                    }
                }
                let mut nl = Vec3::ZERO;
                nl.0[axis] = if local.0[axis] >= 0.0 { 1.0 } else { -1.0 };
                let n = rotation.mul_vec(&nl);
                Proximity { distance: -best - r, point_robot: p - n.scale(r), point_other: p + n.scale(best), normal: n }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capsule_to_sphere_distance_is_exact() {
        let p = capsule_shape(
            &Vec3::new(0.0, 0.0, 0.0),
            &Vec3::new(1.0, 0.0, 0.0),
            0.1,
            &Shape::Sphere { center: Vec3::new(0.5, 1.0, 0.0), radius: 0.2 },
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
            &Shape::Box { center: Vec3::ZERO, rotation: Mat3::IDENTITY, half_extents: Vec3::new(0.2, 0.2, 0.2) },
        );
        // Closest approach beyond the box's +x edge: minimise
        // (x - 0.2)^2 + (0.55 - 0.25 x)^2 -> x = 0.675 / 2.125.
        let x = 0.675 / 2.125;
        let expect = ((x - 0.2f64).powi(2) + (0.55 - 0.25 * x).powi(2)).sqrt() - 0.05;
        assert!((p.distance - expect).abs() < 1e-6, "{p:?} vs {expect}");
        assert!(p.normal.z() > 0.9);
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
