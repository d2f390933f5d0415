//! A foot's sole: the rectangle of its geometry's footprint.
//!
//! In the foot frame, the sole's normal is the world's up direction at the
//! neutral configuration, its edges the world's x (forward) and y (left).
//! The footprint is the foot's points within [`FOOTPRINT_TOLERANCE`] of the
//! lowest one along the normal (a flat sole face, or the bottoms of contact
//! spheres); the rectangle spans their extent, at the lowest point's height.

use strata_model::Sole;
use strata_model::spatial::{Mat3, Vec3};

/// Points within this height (m) of the lowest are on the sole face.
pub(crate) const FOOTPRINT_TOLERANCE: f64 = 1e-3;
/// A footprint narrower than this (m) in either direction is not a sole
/// face (a rounded foot): the whole foot's extent is used instead.
pub(crate) const MIN_SOLE_WIDTH: f64 = 0.02;
/// Sole numbers are written with this many decimals (0.1 mm) when the
/// sole's axes are the foot frame's.
pub(crate) const SOLE_DECIMALS: usize = 4;

/// A fitted sole and how it was found.
pub(crate) struct SoleFit {
    /// The sole, in the foot frame.
    pub(crate) sole: Sole,
    /// Points on the sole face.
    pub(crate) footprint: usize,
    /// Whether the footprint was too narrow and the foot's full extent was used.
    pub(crate) widened: bool,
}

/// `x` rounded to `decimals` decimals: the double nearest the decimal
/// number, so that it is written as that number (`0.1374`, never
/// `0.13740000000000002`), and never `-0.0`.
pub(crate) fn round_dec(x: f64, decimals: usize) -> f64 {
    let r: f64 = format!("{x:.decimals$}").parse().unwrap_or(x);
    if r == 0.0 { 0.0 } else { r }
}

/// The sole of a foot whose points (foot frame) are `points`, with
/// `frame_rotation` the world rotation of the foot frame at the neutral
/// configuration. `None` without points.
pub(crate) fn fit_sole(
    name: &str,
    link: &str,
    points: &[Vec3],
    frame_rotation: &Mat3,
) -> Option<SoleFit> {
    // World x, y, z in the foot frame, snapped to the frame's axes when they
    // are (so that the written numbers can be rounded and stay a rectangle).
    let rt = frame_rotation.transpose();
    let mut axes = [rt.col(0), rt.col(1), rt.col(2)];
    let snapped = axes.iter().all(|a| {
        a.0.iter()
            .all(|x| x.abs() < 1e-9 || (x.abs() - 1.0).abs() < 1e-9)
    });
    if snapped {
        for a in &mut axes {
            for x in &mut a.0 {
                *x = x.round();
                if *x == 0.0 {
                    *x = 0.0;
                }
            }
        }
    }
    let [u, w, n] = axes;
    let low = points
        .iter()
        .map(|p| p.dot(&n))
        .fold(f64::INFINITY, f64::min);
    if !low.is_finite() {
        return None;
    }
    let extent = |pts: &[&Vec3]| {
        let mut e = [(f64::INFINITY, f64::NEG_INFINITY); 2];
        for p in pts {
            for (k, axis) in [u, w].iter().enumerate() {
                let x = p.dot(axis);
                e[k] = (e[k].0.min(x), e[k].1.max(x));
            }
        }
        e
    };
    let face: Vec<&Vec3> = points
        .iter()
        .filter(|p| p.dot(&n) <= low + FOOTPRINT_TOLERANCE)
        .collect();
    let mut e = extent(&face);
    let widened = e.iter().any(|(a, b)| b - a < MIN_SOLE_WIDTH);
    if widened {
        let all: Vec<&Vec3> = points.iter().collect();
        e = extent(&all);
    }
    let round = |x: f64| {
        if snapped {
            round_dec(x, SOLE_DECIMALS)
        } else {
            x
        }
    };
    let step = 0.1f64.powi(SOLE_DECIMALS as i32);
    let (cu, cw) = (
        round((e[0].0 + e[0].1) / 2.0),
        round((e[1].0 + e[1].1) / 2.0),
    );
    let (hu, hw) = (
        round((e[0].1 - e[0].0) / 2.0).max(step),
        round((e[1].1 - e[1].0) / 2.0).max(step),
    );
    let h = round(low);
    let centre = u.scale(cu) + w.scale(cw) + n.scale(h);
    let clean = |v: Vec3| v.0.map(round);
    let corner = |su: f64, sw: f64| clean(centre + u.scale(su * hu) + w.scale(sw * hw));
    Some(SoleFit {
        sole: Sole {
            name: name.to_string(),
            link: link.to_string(),
            center: clean(centre),
            half_extents: [hu, hw],
            normal: clean(n),
            corners: [
                corner(1.0, 1.0),
                corner(-1.0, 1.0),
                corner(-1.0, -1.0),
                corner(1.0, -1.0),
            ],
        },
        footprint: face.len(),
        widened,
    })
}
