//! A bounding capsule fitted to a point set.
//!
//! For each principal axis of the points (eigenvectors of their covariance)
//! the capsule's axis is the line along it through the centre of the
//! smallest circle enclosing the points projected on the plane normal to it
//! (Welzl's algorithm, on a fixed shuffle of the sorted points so that the
//! result never depends on the order the meshes gave); the radius is that
//! circle's; the segment is as short as the rounded caps allow: each end
//! moves in until a point would leave its cap. The axis with the smallest
//! capsule volume wins. Every point is within the capsule.

use strata_model::SplitMix64;
use strata_model::dense::symmetric_eigen;
use strata_model::spatial::Vec3;

/// A fitted capsule and how tight it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Fit {
    /// One end of the segment.
    pub(crate) a: Vec3,
    /// The other end.
    pub(crate) b: Vec3,
    /// Radius.
    pub(crate) radius: f64,
    /// Volume of the points' bounding box along the capsule's axes (m^3).
    pub(crate) box_volume: f64,
}

impl Fit {
    /// The capsule's volume (m^3).
    pub(crate) fn volume(&self) -> f64 {
        capsule_volume((self.b - self.a).norm(), self.radius)
    }
}

/// `pi r^2 h + 4/3 pi r^3`.
pub(crate) fn capsule_volume(length: f64, radius: f64) -> f64 {
    std::f64::consts::PI * radius * radius * (length + 4.0 / 3.0 * radius)
}

/// The smallest of the three principal-axis capsules that contain every
/// point, or `None` without points.
pub(crate) fn fit_capsule(points: &[Vec3]) -> Option<Fit> {
    let mut pts: Vec<Vec3> = points.iter().copied().filter(Vec3::is_finite).collect();
    pts.sort_by(|p, q| {
        (p.0[0].total_cmp(&q.0[0]))
            .then(p.0[1].total_cmp(&q.0[1]))
            .then(p.0[2].total_cmp(&q.0[2]))
    });
    pts.dedup();
    if pts.is_empty() {
        return None;
    }
    // A fixed shuffle: Welzl's expected linear time without depending on
    // the input's order.
    let mut rng = SplitMix64(0x5354_5241_5441);
    for i in (1..pts.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        pts.swap(i, j);
    }
    let n = pts.len() as f64;
    let centroid = pts.iter().fold(Vec3::ZERO, |s, p| s + *p).scale(1.0 / n);
    let mut cov = [0.0; 9];
    for p in &pts {
        let d = *p - centroid;
        for i in 0..3 {
            for j in 0..3 {
                cov[i * 3 + j] += d.0[i] * d.0[j] / n;
            }
        }
    }
    let mut values = [0.0; 3];
    let mut vectors = [0.0; 9];
    symmetric_eigen(3, &mut cov, &mut values, &mut vectors);
    let mut best: Option<Fit> = None;
    // Largest variance first: on a tie of volumes the longest axis wins.
    for k in (0..3).rev() {
        let u = Vec3::new(vectors[k], vectors[3 + k], vectors[6 + k]);
        let Some(fit) = fit_along(&pts, u) else {
            continue;
        };
        if best.is_none_or(|b| fit.volume() < b.volume() * (1.0 - 1e-9)) {
            best = Some(fit);
        }
    }
    best
}

/// The capsule along unit axis `u` (see the module docs).
fn fit_along(pts: &[Vec3], u: Vec3) -> Option<Fit> {
    let norm = u.norm();
    if !(norm.is_finite() && norm > 0.5) {
        return None;
    }
    let u = u.scale(1.0 / norm);
    let (v, w) = basis(&u);
    let planar: Vec<[f64; 2]> = pts.iter().map(|p| [p.dot(&v), p.dot(&w)]).collect();
    let (c, r) = enclosing_circle(&planar);
    // A hair more than the circle, so that rounding never leaves a point out.
    let r = r * (1.0 + 1e-9) + 1e-12;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut ext = [(f64::INFINITY, f64::NEG_INFINITY); 3];
    for (p, q) in pts.iter().zip(&planar) {
        let t = p.dot(&u);
        let d2 = (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2);
        let cap = (r * r - d2).max(0.0).sqrt();
        lo = lo.min(t + cap);
        hi = hi.max(t - cap);
        for (e, x) in ext.iter_mut().zip([t, q[0], q[1]]) {
            e.0 = e.0.min(x);
            e.1 = e.1.max(x);
        }
    }
    let box_volume = ext.iter().map(|(a, b)| b - a).product();
    let axis_point = v.scale(c[0]) + w.scale(c[1]);
    if lo <= hi {
        return Some(Fit {
            a: axis_point + u.scale(lo),
            b: axis_point + u.scale(hi),
            radius: r,
            box_volume,
        });
    }
    // Shorter than its diameter: a sphere on the axis, as large as needed.
    let centre = axis_point + u.scale(0.5 * (lo + hi));
    let radius = pts.iter().map(|p| (*p - centre).norm()).fold(0.0, f64::max);
    Some(Fit {
        a: centre,
        b: centre,
        radius: radius * (1.0 + 1e-9) + 1e-12,
        box_volume,
    })
}

/// Two unit vectors completing `u` to a right-handed orthonormal basis.
pub(crate) fn basis(u: &Vec3) -> (Vec3, Vec3) {
    let helper = if u.0[0].abs() < 0.9 {
        Vec3::new(1.0, 0.0, 0.0)
    } else {
        Vec3::new(0.0, 1.0, 0.0)
    };
    let v = u.cross(&helper);
    let v = v.scale(1.0 / v.norm());
    (v, u.cross(&v))
}

/// The smallest circle containing `pts` (Welzl, iterative): centre and radius.
fn enclosing_circle(pts: &[[f64; 2]]) -> ([f64; 2], f64) {
    let scale = pts
        .iter()
        .flat_map(|p| p.iter().map(|x| x.abs()))
        .fold(1e-3, f64::max);
    let eps = 1e-12 * scale;
    let inside = |c: &([f64; 2], f64), p: &[f64; 2]| dist(&c.0, p) <= c.1 + eps;
    let mut circle = (pts[0], 0.0);
    for i in 1..pts.len() {
        if inside(&circle, &pts[i]) {
            continue;
        }
        circle = (pts[i], 0.0);
        for j in 0..i {
            if inside(&circle, &pts[j]) {
                continue;
            }
            circle = diameter(&pts[i], &pts[j]);
            for k in 0..j {
                if !inside(&circle, &pts[k]) {
                    circle = circumcircle(&pts[i], &pts[j], &pts[k]);
                }
            }
        }
    }
    circle
}

fn dist(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// The circle with diameter `a`-`b`.
fn diameter(a: &[f64; 2], b: &[f64; 2]) -> ([f64; 2], f64) {
    let c = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    (c, dist(&c, a).max(dist(&c, b)))
}

/// The circle through three points; for (nearly) collinear points, the
/// circle on the two farthest apart.
fn circumcircle(a: &[f64; 2], b: &[f64; 2], c: &[f64; 2]) -> ([f64; 2], f64) {
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let (cx, cy) = (c[0] - a[0], c[1] - a[1]);
    let d = 2.0 * (bx * cy - by * cx);
    let span = (bx * bx + by * by).max(cx * cx + cy * cy);
    if d.abs() <= 1e-12 * span {
        let pairs = [diameter(a, b), diameter(a, c), diameter(b, c)];
        return pairs
            .into_iter()
            .fold(pairs[0], |m, p| if p.1 > m.1 { p } else { m });
    }
    let b2 = bx * bx + by * by;
    let c2 = cx * cx + cy * cy;
    let ux = (cy * b2 - by * c2) / d;
    let uy = (bx * c2 - cx * b2) / d;
    let centre = [a[0] + ux, a[1] + uy];
    let r = dist(&centre, a).max(dist(&centre, b)).max(dist(&centre, c));
    (centre, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to the segment `a`-`b`.
    fn point_segment_distance(p: &Vec3, a: &Vec3, b: &Vec3) -> f64 {
        let t = strata_model::geometry::segment_param(a, b, p);
        (*p - strata_model::geometry::lerp(a, b, t)).norm()
    }

    fn contains(fit: &Fit, pts: &[Vec3]) -> bool {
        pts.iter()
            .all(|p| point_segment_distance(p, &fit.a, &fit.b) <= fit.radius + 1e-12)
    }

    #[test]
    fn a_sampled_cylinder_gets_its_own_axis_and_radius() {
        let mut pts = Vec::new();
        for k in 0..64 {
            let a = k as f64 * std::f64::consts::TAU / 64.0;
            for z in [-0.2, 0.0, 0.2] {
                pts.push(Vec3::new(0.05 * a.cos() + 0.01, 0.05 * a.sin(), z));
            }
        }
        let fit = fit_capsule(&pts).unwrap();
        assert!(contains(&fit, &pts));
        assert!((fit.radius - 0.05).abs() < 1e-6, "{fit:?}");
        // The rim points sit on the caps' equators: the segment is the
        // cylinder's length (less what the radius's rounding margin allows).
        assert!(((fit.b - fit.a).norm() - 0.4).abs() < 1e-4, "{fit:?}");
        assert!((fit.a.0[0] - 0.01).abs() < 1e-6);
    }

    #[test]
    fn a_box_is_bounded_and_the_result_does_not_depend_on_the_order() {
        let mut pts: Vec<Vec3> = (0..8)
            .map(|k| {
                let s = |bit: usize| if k & (1 << bit) == 0 { -1.0 } else { 1.0 };
                Vec3::new(0.3 * s(0), 0.05 * s(1), 0.02 * s(2))
            })
            .collect();
        let fit = fit_capsule(&pts).unwrap();
        assert!(contains(&fit, &pts));
        pts.reverse();
        assert_eq!(fit_capsule(&pts).unwrap(), fit);
        // Along x: radius the half diagonal of the 0.1 x 0.04 face.
        assert!((fit.radius - (0.05f64.hypot(0.02))).abs() < 1e-6, "{fit:?}");
    }

    #[test]
    fn a_blob_becomes_a_sphere_and_no_points_give_none() {
        let pts = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.01, 0.0, 0.0),
            Vec3::new(0.0, 0.01, 0.0),
        ];
        let fit = fit_capsule(&pts).unwrap();
        assert!(contains(&fit, &pts));
        assert!(fit_capsule(&[]).is_none());
        let one = fit_capsule(&[Vec3::new(1.0, 2.0, 3.0)]).unwrap();
        assert_eq!(one.a, one.b);
    }
}
