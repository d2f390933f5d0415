//! Kinematics and dynamics match Pinocchio to 1e-9 on the fixtures written by
//! `tools/fixtures/make_fixtures.py` (JVRC-1 floating, xArm 7 and planar3 fixed).

use faer::Mat;
use serde::Deserialize;
use std::collections::HashMap;
use strata_model::*;

#[derive(Deserialize)]
struct Fixture {
    urdf: String,
    floating: bool,
    dof_names: Vec<String>,
    total_mass: f64,
    samples: Vec<Sample>,
}

#[derive(Deserialize)]
struct Sample {
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    mass_matrix: Vec<Vec<f64>>,
    nonlinear_effects: Vec<f64>,
    gravity_torque: Vec<f64>,
    tau: Vec<f64>,
    com: Vec<f64>,
    com_jacobian: Vec<Vec<f64>>,
    com_drift: Vec<f64>,
    frames: HashMap<String, FrameRef>,
}

#[derive(Deserialize)]
struct FrameRef {
    position: Vec<f64>,
    rotation: Vec<Vec<f64>>,
    jacobian: Vec<Vec<f64>>,
    jdot_v: Vec<f64>,
}

const TOL: f64 = 1e-9;

/// |a - b| <= tol * max(1, |b|): relative for large values, absolute near zero.
fn assert_close(what: &str, a: f64, b: f64) {
    assert!(
        (a - b).abs() <= TOL * b.abs().max(1.0),
        "{what}: strata {a} vs pinocchio {b} (diff {:e})",
        a - b
    );
}

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

struct Case {
    fx: Fixture,
    model: Model,
    /// perm[pinocchio dof index] = strata dof index
    perm: Vec<usize>,
}

fn load(name: &str) -> Case {
    let text =
        std::fs::read_to_string(root().join(format!("crates/model/tests/fixtures/{name}.json")))
            .unwrap();
    let fx: Fixture = serde_json::from_str(&text).unwrap();
    let model = ModelBuilder::new()
        .floating(fx.floating)
        .build_from_file(root().join(&fx.urdf))
        .unwrap();
    assert_eq!(model.nv, fx.dof_names.len());
    let perm = fx
        .dof_names
        .iter()
        .map(|n| model.dof_index(n).unwrap_or_else(|| panic!("dof {n}")))
        .collect();
    Case { fx, model, perm }
}

impl Case {
    /// Pinocchio q -> strata q.
    fn q(&self, s: &Sample) -> Vec<f64> {
        let mut q = vec![0.0; self.model.nq];
        let off = if self.fx.floating { 7 } else { 0 };
        q[..off].copy_from_slice(&s.q[..off]);
        let base_v = if self.fx.floating { 6 } else { 0 };
        for (pi, &si) in self.perm.iter().enumerate().skip(base_v) {
            q[si + off - base_v] = s.q[pi + off - base_v];
        }
        q
    }
    fn v(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.model.nv];
        for (pi, &si) in self.perm.iter().enumerate() {
            out[si] = x[pi];
        }
        out
    }
}

fn check_robot(name: &str) {
    let case = load(name);
    let m = &case.model;
    let mut d = Data::new(m);
    assert_close("total mass", m.total_mass(), case.fx.total_mass);
    for (si, s) in case.fx.samples.iter().enumerate() {
        let q = case.q(s);
        let v = case.v(&s.v);
        let a = case.v(&s.a);
        let p = &case.perm;

        crba(m, &mut d, &q);
        let mm = d.mass_matrix();
        for (i, row) in s.mass_matrix.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                assert_close(
                    &format!(
                        "{name}#{si} A[{}][{}]",
                        m.dof_names[p[i]], m.dof_names[p[j]]
                    ),
                    mm[(p[i], p[j])],
                    *x,
                );
            }
        }
        let check_vec = |what: &str, ours: &[f64], theirs: &[f64]| {
            for (i, x) in theirs.iter().enumerate() {
                assert_close(
                    &format!("{name}#{si} {what}[{}]", m.dof_names[p[i]]),
                    ours[p[i]],
                    *x,
                );
            }
        };
        check_vec("tau", rnea(m, &mut d, &q, &v, &a), &s.tau);
        check_vec(
            "nle",
            nonlinear_effects(m, &mut d, &q, &v),
            &s.nonlinear_effects,
        );
        check_vec("g", gravity_torques(m, &mut d, &q), &s.gravity_torque);

        com_jacobian(m, &mut d, &q);
        for k in 0..3 {
            assert_close(&format!("{name}#{si} com[{k}]"), d.com.0[k], s.com[k]);
            for (i, x) in s.com_jacobian[k].iter().enumerate() {
                assert_close(
                    &format!("{name}#{si} Jcom[{k}][{i}]"),
                    d.com_jacobian()[(k, p[i])],
                    *x,
                );
            }
        }
        let drift = com_drift(m, &mut d, &q, &v);
        for k in 0..3 {
            assert_close(
                &format!("{name}#{si} com drift[{k}]"),
                drift.0[k],
                s.com_drift[k],
            );
        }

        compute_joint_jacobians(m, &mut d, &q);
        update_frame_placements(m, &mut d);
        let mut j = Mat::<f64>::zeros(6, m.nv);
        assert_eq!(s.frames.len(), m.frames.len(), "every URDF link is a frame");
        for (fname, fr) in &s.frames {
            let f = m.frame(fname).unwrap();
            let o = d.world_from_frame[f.0];
            for r in 0..3 {
                assert_close(
                    &format!("{name}#{si} {fname} p[{r}]"),
                    o.translation.0[r],
                    fr.position[r],
                );
                for c in 0..3 {
                    assert_close(
                        &format!("{name}#{si} {fname} R[{r}][{c}]"),
                        o.rotation.0[r][c],
                        fr.rotation[r][c],
                    );
                }
            }
            frame_jacobian(m, &d, f, Reference::LocalWorldAligned, j.as_mut());
            for r in 0..6 {
                for (i, x) in fr.jacobian[r].iter().enumerate() {
                    assert_close(
                        &format!("{name}#{si} {fname} J[{r}][{}]", m.dof_names[p[i]]),
                        j[(r, p[i])],
                        *x,
                    );
                }
            }
        }
        let zero = vec![0.0; m.nv];
        forward_acceleration(m, &mut d, &q, &v, &zero);
        for (fname, fr) in &s.frames {
            let f = m.frame(fname).unwrap();
            let jdv =
                frame_classical_acceleration(m, &d, f, Reference::LocalWorldAligned).to_array();
            for r in 0..6 {
                assert_close(
                    &format!("{name}#{si} {fname} Jdot v[{r}]"),
                    jdv[r],
                    fr.jdot_v[r],
                );
            }
        }
    }
}

#[test]
fn jvrc1_floating_base_matches_pinocchio() {
    check_robot("jvrc1");
}

#[test]
fn xarm7_fixed_base_matches_pinocchio() {
    check_robot("xarm7");
}

#[test]
fn planar3_matches_pinocchio() {
    check_robot("planar3");
}
