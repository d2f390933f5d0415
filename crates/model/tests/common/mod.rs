//! Helpers shared by strata-model's integration tests: the robots of
//! `robots/`, random states from [`SplitMix64`], and small dense linear
//! algebra written here (so that a check never trusts the code it checks).
//!
//! Not a test binary: each test file includes it with `mod common;`.
// Each test file uses part of what is here (and of what it re-exports).
#![allow(dead_code, unused_imports, unused_macros)]

use faer::{Mat, MatRef};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::*;

pub use strata_testkit::robots::{repo_root, urdf as robot_path};
pub use strata_testkit::{planar3, xarm7};

/// Asserts that `$e` matches the pattern `$p` (with its guard), printing
/// `$e` when it does not; a trailing format string names the case.
macro_rules! assert_matches {
    ($e:expr, $p:pat $(if $g:expr)?) => {
        assert!(matches!($e, $p $(if $g)?), "{:?}", $e)
    };
    ($e:expr, $p:pat $(if $g:expr)?, $($case:tt)+) => {
        assert!(matches!($e, $p $(if $g)?), "{}: {:?}", format_args!($($case)+), $e)
    };
}
pub(crate) use assert_matches;

/// The text of `robots/<name>/<name>.urdf`.
pub fn robot_text(name: &str) -> String {
    std::fs::read_to_string(robot_path(name)).unwrap()
}

/// JVRC-1 with a free-flyer root (nq 51, nv 50).
pub fn jvrc1() -> Model {
    strata_testkit::jvrc1().0
}

/// A random configuration of `model` drawn from `rng`.
pub fn random_q(model: &Model, rng: &mut SplitMix64) -> Vec<f64> {
    random_configuration(model, &mut || rng.uniform())
}

/// `n` numbers uniform in `[-scale, scale)`.
pub fn random_vec(n: usize, rng: &mut SplitMix64, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.range(-scale, scale)).collect()
}

/// `e_k` of length `n`.
pub fn unit(n: usize, k: usize) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[k] = 1.0;
    e
}

/// `|a - b| <= tol * max(1, |b|)`: relative for large values, absolute near zero.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// Asserts [`close`] entry by entry, naming the first entry that differs.
#[track_caller]
pub fn assert_vec_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths differ");
    for (i, (a, b)) in got.iter().zip(want).enumerate() {
        assert!(
            close(*a, *b, tol),
            "{what}[{i}]: got {a}, want {b} (diff {:e}, tol {tol:e})",
            a - b
        );
    }
}

/// Asserts [`close`] entry by entry on two matrices of the same shape.
#[track_caller]
pub fn assert_mat_close(what: &str, got: MatRef<'_, f64>, want: MatRef<'_, f64>, tol: f64) {
    assert_eq!(
        (got.nrows(), got.ncols()),
        (want.nrows(), want.ncols()),
        "{what}: shapes differ"
    );
    for c in 0..want.ncols() {
        for r in 0..want.nrows() {
            let (a, b) = (got[(r, c)], want[(r, c)]);
            assert!(
                close(a, b, tol),
                "{what}[{r}][{c}]: got {a}, want {b} (diff {:e}, tol {tol:e})",
                a - b
            );
        }
    }
}

/// `M x` for a dense matrix.
pub fn mat_vec(m: MatRef<'_, f64>, x: &[f64]) -> Vec<f64> {
    assert_eq!(m.ncols(), x.len());
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)] * x[c]).sum())
        .collect()
}

/// `A B` for dense matrices (naive triple loop).
pub fn mat_mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    assert_eq!(a.ncols(), b.nrows());
    Mat::from_fn(a.nrows(), b.ncols(), |r, c| {
        (0..a.ncols()).map(|k| a[(r, k)] * b[(k, c)]).sum()
    })
}

/// `x . y`.
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// `x - y`.
pub fn sub(x: &[f64], y: &[f64]) -> Vec<f64> {
    x.iter().zip(y).map(|(a, b)| a - b).collect()
}

/// `s x`.
pub fn scaled(x: &[f64], s: f64) -> Vec<f64> {
    x.iter().map(|a| a * s).collect()
}

/// The 6 x nv Jacobian of frame `f` in `reference`; requires
/// [`compute_joint_jacobians`] at the current `q`.
pub fn jacobian(model: &Model, data: &Data, f: FrameId, reference: Reference) -> Mat<f64> {
    let mut j = Mat::<f64>::zeros(6, model.nv);
    frame_jacobian(model, data, f, reference, j.as_mut());
    j
}

/// `q (+) v`, allocating.
pub fn integrated(model: &Model, q: &[f64], v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; model.nq];
    integrate(model, q, v, &mut out);
    out
}

/// `R^T v` for a rotation matrix.
pub fn rot_t(r: &Mat3, v: &Vec3) -> Vec3 {
    r.tr_mul_vec(v)
}

/// A hand-written robot that the robots of `robots/` do not cover: axes that
/// are not coordinate axes (and a negative one), a prismatic and a continuous
/// joint, rotated joint and inertial origins, full inertia tensors, a branch
/// (two moving children of one link), a massive link welded by a fixed joint
/// with a rotated origin, and a massless tip frame. Its base link has mass
/// (welded to the world when fixed). The text is `common/oblique.urdf`.
pub const OBLIQUE_URDF: &str = include_str!("oblique.urdf");

/// [`OBLIQUE_URDF`] with a fixed (`floating = false`) or free-flyer base.
pub fn oblique(floating: bool) -> Model {
    ModelBuilder::new()
        .floating(floating)
        .build_from_str(OBLIQUE_URDF)
        .unwrap()
}
