//! Narrow-phase distance queries between the robot's geometry (points and
//! capsules) and the world's shapes. Every query returns the signed distance
//! (negative when penetrating), the unit normal pointing from the other
//! shape towards the robot, and the point on the robot's surface where the
//! contact force acts. Fixed iteration counts keep them deterministic.

use strata_model::spatial::{Mat3, Vec3};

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

/// A world shape placed in the world.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Placed {
    Box { rotation: Mat3, center: Vec3, half: Vec3 },
    Sphere { center: Vec3, radius: f64 },
    Capsule { a: Vec3, b: Vec3, radius: f64 },
}

/// Closest point on segment `a`-`b` to `p`, as the parameter `t` in `[0, 1]`.
#[inline]
fn segment_param(a: &Vec3, b: &Vec3, p: &Vec3) -> f64 {
    let ab = *b - *a;
    let l2 = ab.dot(&ab);
    if l2 <= 1e-24 { 0.0 } else { ((*p - *a).dot(&ab) / l2).clamp(0.0, 1.0) }
}

#[inline]
fn lerp(a: &Vec3, b: &Vec3, t: f64) -> Vec3 {
    *a + (*b - *a).scale(t)
}

/// A unit vector along `d`, or `fallback` when `d` is (nearly) zero.
#[inline]
fn unit_or(d: Vec3, fallback: Vec3) -> (Vec3, f64) {
    let n = d.norm();
    if n > 1e-12 { (d.scale(1.0 / n), n) } else { (fallback, 0.0) }
}

/// Signed distance from `p` to a box, and the outward normal at the closest
/// surface point (both in the world).
#[inline]
fn box_sdf(rotation: &Mat3, center: &Vec3, half: &Vec3, p: &Vec3) -> (f64, Vec3) {
    let local = rotation.tr_mul_vec(&(*p - *center));
    let mut d = [0.0; 3];
    for i in 0..3 {
        d[i] = local.0[i].abs() - half.0[i];
    }
    let outside = Vec3::new(d[0].max(0.0), d[1].max(0.0), d[2].max(0.0));
    let out_norm = outside.norm();
    if out_norm > 0.0 {
        let mut g = outside.scale(1.0 / out_norm);
        for i in 0..3 {
            if local.0[i] < 0.0 {
                g.0[i] = -g.0[i];
            }
        }
        (out_norm, rotation.mul_vec(&g))
    } else {
        // Inside: the nearest face.
        let mut i = 0;
        for k in 1..3 {
            if d[k] > d[i] {
                i = k;
            }
        }
        let mut g = Vec3::ZERO;
        g.0[i] = if local.0[i] < 0.0 { -1.0 } else { 1.0 };
        (d[i], rotation.mul_vec(&g))
    }
}

/// A sphere of the robot (centre `c`, radius `r`, `r = 0` for a point) against a world shape.
pub(crate) fn sphere_vs(c: &Vec3, r: f64, shape: &Placed) -> Hit {
    match *shape {
        Placed::Box { rotation, center, half } => {
            let (d, n) = box_sdf(&rotation, &center, &half, c);
            Hit { distance: d - r, normal: n, point: *c - n.scale(r) }
        }
        Placed::Sphere { center, radius } => {
            let (n, d) = unit_or(*c - center, Vec3::new(0.0, 0.0, 1.0));
            Hit { distance: d - radius - r, normal: n, point: *c - n.scale(r) }
        }
        Placed::Capsule { a, b, radius } => {
            let s = lerp(&a, &b, segment_param(&a, &b, c));
            let (n, d) = unit_or(*c - s, Vec3::new(0.0, 0.0, 1.0));
            Hit { distance: d - radius - r, normal: n, point: *c - n.scale(r) }
        }
    }
}

/// Closest points between segments `p1`-`q1` and `p2`-`q2`: parameters `(s, t)`
/// (Ericson, Real-Time Collision Detection, §5.1.9).
pub(crate) fn segment_segment(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> (f64, f64) {
    let d1 = *q1 - *p1;
    let d2 = *q2 - *p2;
    let r = *p1 - *p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    const EPS: f64 = 1e-18;
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(&r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(&d2);
    let denom = a * e - b * b;
    let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.5 };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Parameter of the point of segment `a`-`b` deepest in (or nearest to) a
/// box: golden-section search on the box's signed distance, which is convex
/// along a line.
pub(crate) fn segment_box_param(a: &Vec3, b: &Vec3, rotation: &Mat3, center: &Vec3, half: &Vec3) -> f64 {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let f = |t: f64| box_sdf(rotation, center, half, &lerp(a, b, t)).0;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..32 {
        if f1 <= f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - INV_PHI * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + INV_PHI * (hi - lo);
            f2 = f(x2);
        }
    }
    let t = 0.5 * (lo + hi);
    // The ends are candidates too (the search brackets an interior minimum).
    let (fa, fb, ft) = (f(0.0), f(1.0), f(t));
    if fa <= ft && fa <= fb {
        0.0
    } else if fb <= ft {
        1.0
    } else {
        t
    }
}

/// Up to three contacts between a robot capsule and a world shape: for a box,
/// the deepest point and both ends; for a sphere or capsule, the closest
/// points. `out` receives `(sub_index, hit)`; returns how many were written.
pub(crate) fn capsule_vs(a: &Vec3, b: &Vec3, r: f64, shape: &Placed, out: &mut [(u8, Hit); 3]) -> usize {
    match *shape {
        Placed::Box { rotation, center, half } => {
            let t = segment_box_param(a, b, &rotation, &center, &half);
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
        Placed::Sphere { center, .. } => {
            out[0] = (0, sphere_vs(&lerp(a, b, segment_param(a, b, &center)), r, shape));
            1
        }
        Placed::Capsule { a: a2, b: b2, .. } => {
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
    Hit { distance: d - r1 - r2, normal: n, point: c1 - n.scale(r1) }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let shape = Placed::Box { rotation: Mat3::IDENTITY, center: Vec3::ZERO, half: Vec3::new(1.0, 1.0, 1.0) };
        // A tilted capsule poking into the top face at x = 0.3.
        let a = Vec3::new(0.3, 0.0, 0.95);
        let b = Vec3::new(-0.7, 0.0, 2.0);
        let mut out = [(0u8, Hit { distance: 0.0, normal: Vec3::ZERO, point: Vec3::ZERO }); 3];
        let n = capsule_vs(&a, &b, 0.1, &shape, &mut out);
        assert!(n >= 1);
        assert!((out[0].1.distance + 0.15).abs() < 1e-9, "{}", out[0].1.distance);
        assert!((out[0].1.normal.z() - 1.0).abs() < 1e-12);
    }
}
