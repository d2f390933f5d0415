//! Distance primitives shared by the simulator's contacts and the
//! controller's distance constraints: closest points on segments, segment to
//! segment, and signed distances to oriented boxes. Deterministic (fixed
//! iteration counts) and allocation-free.

use crate::spatial::{Mat3, Vec3};

/// Closest point on segment `a`-`b` to `p`, as the parameter `t` in `[0, 1]`.
#[inline]
pub fn segment_param(a: &Vec3, b: &Vec3, p: &Vec3) -> f64 {
    let ab = *b - *a;
    let l2 = ab.dot(&ab);
    if l2 <= 1e-24 {
        0.0
    } else {
        ((*p - *a).dot(&ab) / l2).clamp(0.0, 1.0)
    }
}

/// The point `a + t (b - a)`.
#[inline]
pub fn lerp(a: &Vec3, b: &Vec3, t: f64) -> Vec3 {
    *a + (*b - *a).scale(t)
}

/// A unit vector along `d`, or `fallback` when `d` is (nearly) zero.
#[inline]
pub fn unit_or(d: Vec3, fallback: Vec3) -> (Vec3, f64) {
    let n = d.norm();
    if n > 1e-12 {
        (d.scale(1.0 / n), n)
    } else {
        (fallback, 0.0)
    }
}

/// Signed distance from `p` to a box, and the outward normal at the closest
/// surface point (both in the world).
#[inline]
pub fn box_sdf(rotation: &Mat3, center: &Vec3, half: &Vec3, p: &Vec3) -> (f64, Vec3) {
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

/// Closest points between segments `p1`-`q1` and `p2`-`q2`: parameters `(s, t)`
/// (Ericson, Real-Time Collision Detection, §5.1.9).
pub fn segment_segment(p1: &Vec3, q1: &Vec3, p2: &Vec3, q2: &Vec3) -> (f64, f64) {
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
    let mut s = if denom > EPS * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.5
    };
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
pub fn segment_box_param(a: &Vec3, b: &Vec3, rotation: &Mat3, center: &Vec3, half: &Vec3) -> f64 {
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
