//! Helpers shared by strata-model's integration tests: the robots of
//! `robots/`, random states from [`SplitMix64`], and small dense linear
//! algebra written here (so that a check never trusts the code it checks).
//!
//! Not a test binary: each test file includes it with `mod common;`.
// Each test file uses part of what is here (and of what it re-exports).
#![allow(dead_code, unused_imports)]

use faer::{Mat, MatRef};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::*;

pub use strata_testkit::robots::{repo_root, urdf as robot_path};
pub use strata_testkit::{planar3, xarm7};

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
/// (welded to the world when fixed).
pub const OBLIQUE_URDF: &str = r#"<?xml version="1.0"?>
<robot name="oblique">
  <!-- The base carries mass: a massless free-flyer root with one moving
       child joint would make A singular (the base could follow j1). -->
  <link name="base">
    <inertial><origin xyz="0 0 -0.05"/><mass value="2.0"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.05"/></inertial>
  </link>
  <link name="l1">
    <inertial><origin xyz="0.05 0.02 0.1" rpy="0.3 -0.2 0.5"/><mass value="1.2"/>
      <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0.1 0 -0.05" rpy="0 0.7 0"/><mass value="0.9"/>
      <inertia ixx="0.012" ixy="-0.001" ixz="0.0005" iyy="0.018" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="l2_cover">
    <inertial><origin xyz="0.02 0.03 0.01" rpy="0.2 0.1 -0.4"/><mass value="0.3"/>
      <inertia ixx="0.002" ixy="0.0001" ixz="0" iyy="0.003" iyz="-0.0002" izz="0.0025"/></inertial>
  </link>
  <link name="l3">
    <inertial><origin xyz="0 0.04 0.08" rpy="0 0 0"/><mass value="0.7"/>
      <inertia ixx="0.006" ixy="0" ixz="0.0003" iyy="0.005" iyz="0" izz="0.004"/></inertial>
  </link>
  <link name="l4">
    <inertial><origin xyz="0.06 -0.01 0" rpy="-0.5 0.3 0.9"/><mass value="0.5"/>
      <inertia ixx="0.003" ixy="0.0002" ixz="0.0001" iyy="0.004" iyz="0.0003" izz="0.0035"/></inertial>
  </link>
  <link name="l5">
    <inertial><origin xyz="0.03 0.03 0.03" rpy="0 0 0"/><mass value="0.4"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0.3 -0.5 0.8"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.2 0 0.3" rpy="0 0.4 0"/><axis xyz="0 0 -1"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <joint name="cover" type="fixed">
    <parent link="l2"/><child link="l2_cover"/>
    <origin xyz="0.05 0.05 0" rpy="0.5 0 0.2"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.15 0 0" rpy="0 0 0.6"/><axis xyz="1 1 0"/>
    <limit lower="-0.2" upper="0.3" effort="100" velocity="1"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0 0.1 0.05" rpy="-0.3 0 1.0"/><axis xyz="0 -1 0"/>
  </joint>
  <joint name="j5" type="revolute">
    <parent link="l2"/><child link="l5"/>
    <origin xyz="0 -0.2 0.1" rpy="0.2 0.2 0.2"/><axis xyz="-1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="20" velocity="3"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="l5"/><child link="tip"/>
    <origin xyz="0.1 0 0" rpy="0 0 0.3"/>
  </joint>
</robot>
"#;

/// [`OBLIQUE_URDF`] with a fixed (`floating = false`) or free-flyer base.
pub fn oblique(floating: bool) -> Model {
    ModelBuilder::new()
        .floating(floating)
        .build_from_str(OBLIQUE_URDF)
        .unwrap()
}
