//! Every derivative-like quantity of strata-model equals a central finite
//! difference taken through `integrate` on the configuration manifold
//! (`q± = integrate(q, ±eps e_k)`, so that the free-flyer moves on SE(3) with
//! its twist in the base frame), on JVRC-1 with a floating base (base columns
//! included) and on xArm 7:
//!
//! - frame Jacobians in all three references, for every frame: linear rows are
//!   the derivative of the frame origin, angular rows `log(R₋ᵀ R₊) / 2eps`
//!   (local axes) rotated to the world;
//! - the relations between the references (`Local = Rᵀ LWA`,
//!   `World_lin = LWA_lin - ang × p`);
//! - `Jdot v` (`frame_classical_acceleration` with `a = 0`) and the spatial
//!   acceleration (`frame_acceleration`) against the time derivative of
//!   `J(q(t)) v` along `q(t) = integrate(q, t v)`;
//! - the CoM Jacobian against differences of `center_of_mass`, and `com_drift`
//!   against the time derivative of `J_com v`;
//! - `frame_velocity = J v`, the CoM velocity `= J_com v`;
//! - generalized gravity as the gradient of the potential energy;
//! - `difference` inverts `integrate`;
//!
//! and the same on a hand-written robot with oblique and negative axes, a
//! prismatic and a continuous joint (`common::OBLIQUE_URDF`), fixed and floating.

mod common;

use common::*;
use faer::Mat;
use strata_model::spatial::{Mat3, Se3, Vec3};
use strata_model::*;

/// Step of the central differences.
const EPS: f64 = 1e-6;
/// Relative tolerance of the comparisons (`close`).
const TOL: f64 = 1e-6;

fn placements(model: &Model, data: &mut Data, q: &[f64]) -> Vec<Se3> {
    frames_forward_kinematics(model, data, q);
    data.world_from_frame.clone()
}

/// Central differences of every frame placement along each velocity
/// direction: `out[k][f] = (linear, angular-in-local-axes)` derivative.
fn placement_derivatives(model: &Model, data: &mut Data, q: &[f64]) -> Vec<Vec<(Vec3, Vec3)>> {
    (0..model.nv)
        .map(|k| {
            let dq = scaled(&unit(model.nv, k), EPS);
            let plus = placements(model, data, &integrated(model, q, &dq));
            let minus = placements(model, data, &integrated(model, q, &scaled(&dq, -1.0)));
            plus.iter()
                .zip(&minus)
                .map(|(p, m)| {
                    let lin = (p.translation - m.translation).scale(0.5 / EPS);
                    let ang_local = m.rotation.tr_mul_mat(&p.rotation).log().scale(0.5 / EPS);
                    (lin, ang_local)
                })
                .collect()
        })
        .collect()
}

#[track_caller]
fn assert_column(what: &str, j: &Mat<f64>, k: usize, lin: Vec3, ang: Vec3) {
    for r in 0..3 {
        let (a, b) = (j[(r, k)], lin.0[r]);
        assert!(
            close(a, b, TOL),
            "{what} linear row {r}: J {a} vs finite difference {b} (diff {:e})",
            a - b
        );
        let (a, b) = (j[(3 + r, k)], ang.0[r]);
        assert!(
            close(a, b, TOL),
            "{what} angular row {r}: J {a} vs finite difference {b} (diff {:e})",
            a - b
        );
    }
}

/// `n` random configurations of `model`, numbered, drawn from `SplitMix64(seed)`.
fn random_configurations(
    model: &Model,
    seed: u64,
    n: usize,
) -> impl Iterator<Item = (usize, Vec<f64>)> + '_ {
    let mut rng = SplitMix64(seed);
    (0..n).map(move |s| (s, random_q(model, &mut rng)))
}

/// `n` random states `(q, v)` of `model`, numbered, drawn from
/// `SplitMix64(seed)`: each `v` (entries in `[-1, 1]`) right after its `q`.
fn random_states(
    model: &Model,
    seed: u64,
    n: usize,
) -> impl Iterator<Item = (usize, Vec<f64>, Vec<f64>)> + '_ {
    let mut rng = SplitMix64(seed);
    (0..n).map(move |s| {
        let q = random_q(model, &mut rng);
        let v = random_vec(model.nv, &mut rng, 1.0);
        (s, q, v)
    })
}

/// One `#[test]` per `name => (model, seed, states), …;` line, running
/// `check(&model, seed, states)` on each of its robots in turn.
macro_rules! robot_tests {
    ($check:ident: $($name:ident => $(($model:expr, $seed:expr, $states:expr)),+;)+) => {
        $(
            #[test]
            fn $name() {
                $($check(&$model, $seed, $states);)+
            }
        )+
    };
}

/// All three references of every frame's Jacobian against finite differences.
fn check_frame_jacobians(model: &Model, seed: u64, states: usize) {
    let mut data = Data::new(model);
    for (s, q) in random_configurations(model, seed, states) {
        let d = placement_derivatives(model, &mut data, &q);
        compute_joint_jacobians(model, &mut data, &q);
        update_frame_placements(model, &mut data);
        for (fi, frame) in model.frames.iter().enumerate() {
            let f = FrameId(fi);
            let o = data.world_from_frame[fi];
            let (r, p) = (o.rotation, o.translation);
            let lwa = jacobian(model, &data, f, Reference::LocalWorldAligned);
            let local = jacobian(model, &data, f, Reference::Local);
            let world = jacobian(model, &data, f, Reference::World);
            for (k, dk) in d.iter().enumerate() {
                let (lin, ang_local) = dk[fi];
                let ang = r.mul_vec(&ang_local);
                let name = format!("state {s} frame {} dof {}", frame.name, model.dof_names[k]);
                assert_column(&format!("{name} LocalWorldAligned"), &lwa, k, lin, ang);
                assert_column(
                    &format!("{name} Local"),
                    &local,
                    k,
                    r.tr_mul_vec(&lin),
                    ang_local,
                );
                // The World Jacobian is the twist of the point at the world origin.
                assert_column(
                    &format!("{name} World"),
                    &world,
                    k,
                    lin - ang.cross(&p),
                    ang,
                );
            }
        }
    }
}

#[test]
fn frame_jacobians_match_finite_differences_of_placement_jvrc1_floating() {
    let model = jvrc1();
    assert_eq!((model.nq, model.nv, model.frames.len()), (51, 50, 60));
    check_frame_jacobians(&model, 11, 2);
}

#[test]
fn frame_jacobians_match_finite_differences_of_placement_xarm7() {
    check_frame_jacobians(&xarm7(), 12, 3);
}

/// The references are re-expressions of one another: `Local = diag(Rᵀ, Rᵀ) LWA`
/// and `World = [LWA_lin - LWA_ang × p; LWA_ang]`, to rounding.
fn check_reference_relations(model: &Model, seed: u64) {
    let mut rng = SplitMix64(seed);
    let mut data = Data::new(model);
    let q = random_q(model, &mut rng);
    compute_joint_jacobians(model, &mut data, &q);
    update_frame_placements(model, &mut data);
    for (fi, frame) in model.frames.iter().enumerate() {
        let f = FrameId(fi);
        let o = data.world_from_frame[fi];
        let lwa = jacobian(model, &data, f, Reference::LocalWorldAligned);
        let local = jacobian(model, &data, f, Reference::Local);
        let world = jacobian(model, &data, f, Reference::World);
        for k in 0..model.nv {
            let lin = Vec3::new(lwa[(0, k)], lwa[(1, k)], lwa[(2, k)]);
            let ang = Vec3::new(lwa[(3, k)], lwa[(4, k)], lwa[(5, k)]);
            let (ll, la) = (o.rotation.tr_mul_vec(&lin), o.rotation.tr_mul_vec(&ang));
            let wl = lin - ang.cross(&o.translation);
            for r in 0..3 {
                let what = format!("frame {} dof {} row {r}", frame.name, model.dof_names[k]);
                assert!(close(local[(r, k)], ll.0[r], 1e-12), "{what}: Local linear");
                assert!(
                    close(local[(3 + r, k)], la.0[r], 1e-12),
                    "{what}: Local angular"
                );
                assert!(close(world[(r, k)], wl.0[r], 1e-12), "{what}: World linear");
                assert!(
                    close(world[(3 + r, k)], ang.0[r], 1e-12),
                    "{what}: World angular"
                );
            }
        }
    }
}

#[test]
fn frame_jacobians_match_finite_differences_of_placement_oblique_axes() {
    check_frame_jacobians(&oblique(false), 13, 3);
    check_frame_jacobians(&oblique(true), 14, 3);
}

#[test]
fn local_and_world_jacobians_are_the_world_aligned_jacobian_re_expressed() {
    check_reference_relations(&jvrc1(), 21);
    check_reference_relations(&xarm7(), 22);
    check_reference_relations(&oblique(true), 23);
}

robot_tests! { check_jdot_v:
    jdot_v_matches_time_derivative_of_jacobian_times_velocity_jvrc1_floating => (jvrc1(), 31, 2);
    jdot_v_matches_time_derivative_of_jacobian_times_velocity_xarm7 => (xarm7(), 32, 3);
    jdot_v_matches_time_derivative_of_jacobian_times_velocity_oblique_axes => (oblique(false), 33, 3), (oblique(true), 34, 3);
}

/// `frame_classical_acceleration(a = 0, LWA)` is `d/dt (J_LWA v)` and
/// `frame_acceleration(a = 0, Local | World)` is `d/dt (J v)` in that reference,
/// along `q(t) = integrate(q, t v)` (constant `v`, so `qdd = 0`).
fn check_jdot_v(model: &Model, seed: u64, states: usize) {
    let mut rng = SplitMix64(seed);
    let mut data = Data::new(model);
    let h = EPS;
    let refs = [
        Reference::LocalWorldAligned,
        Reference::Local,
        Reference::World,
    ];
    for s in 0..states {
        let q = random_q(model, &mut rng);
        let v = random_vec(model.nv, &mut rng, 1.0);
        let jv_at = |data: &mut Data, t: f64| -> Vec<Vec<Vec<f64>>> {
            compute_joint_jacobians(model, data, &integrated(model, &q, &scaled(&v, t)));
            (0..model.frames.len())
                .map(|fi| {
                    refs.iter()
                        .map(|&r| mat_vec(jacobian(model, data, FrameId(fi), r).as_ref(), &v))
                        .collect()
                })
                .collect()
        };
        let plus = jv_at(&mut data, h);
        let minus = jv_at(&mut data, -h);
        forward_acceleration(model, &mut data, &q, &v, &vec![0.0; model.nv]);
        for (fi, frame) in model.frames.iter().enumerate() {
            let f = FrameId(fi);
            let fd: Vec<Vec<f64>> = (0..3)
                .map(|r| scaled(&sub(&plus[fi][r], &minus[fi][r]), 0.5 / h))
                .collect();
            let name = format!("state {s} frame {}", frame.name);
            let classical =
                frame_classical_acceleration(model, &data, f, Reference::LocalWorldAligned)
                    .to_array();
            assert_vec_close(
                &format!("{name} Jdot v (LocalWorldAligned, classical)"),
                &classical,
                &fd[0],
                TOL,
            );
            let local = frame_acceleration(model, &data, f, Reference::Local).to_array();
            assert_vec_close(
                &format!("{name} spatial acceleration (Local)"),
                &local,
                &fd[1],
                TOL,
            );
            let world = frame_acceleration(model, &data, f, Reference::World).to_array();
            assert_vec_close(
                &format!("{name} spatial acceleration (World)"),
                &world,
                &fd[2],
                TOL,
            );
            // The classical acceleration in local axes is the world-aligned one rotated.
            let r = world_from_frame_rotation(model, &data, f);
            let cl = frame_classical_acceleration(model, &data, f, Reference::Local);
            let cw = Vec3::new(classical[0], classical[1], classical[2]);
            let aw = Vec3::new(classical[3], classical[4], classical[5]);
            assert_vec_close(
                &format!("{name} classical Local linear"),
                &cl.linear.0,
                &r.tr_mul_vec(&cw).0,
                1e-12,
            );
            assert_vec_close(
                &format!("{name} classical Local angular"),
                &cl.angular.0,
                &r.tr_mul_vec(&aw).0,
                1e-12,
            );
        }
    }
}

/// The rotation of a frame in the world, from the body placements that the
/// last kinematic pass wrote (that pass does not update frame placements).
fn world_from_frame_rotation(model: &Model, data: &Data, f: FrameId) -> Mat3 {
    let frame = &model.frames[f.0];
    match frame.body {
        Some(b) => {
            data.world_from_body[b.0]
                .compose(&frame.body_from_frame)
                .rotation
        }
        None => frame.body_from_frame.rotation,
    }
}

fn check_com_jacobian(model: &Model, seed: u64, states: usize) {
    let mut data = Data::new(model);
    for (s, q) in random_configurations(model, seed, states) {
        com_jacobian(model, &mut data, &q);
        let jcom = data.com_jacobian().to_owned();
        let com0 = data.com;
        assert_vec_close(
            "com from com_jacobian vs center_of_mass",
            &com0.0,
            &center_of_mass(model, &mut data, &q, None).0,
            1e-12,
        );
        for k in 0..model.nv {
            let dq = scaled(&unit(model.nv, k), EPS);
            let p = center_of_mass(model, &mut data, &integrated(model, &q, &dq), None);
            let m = center_of_mass(
                model,
                &mut data,
                &integrated(model, &q, &scaled(&dq, -1.0)),
                None,
            );
            let fd = (p - m).scale(0.5 / EPS);
            let col: Vec<f64> = (0..3).map(|r| jcom[(r, k)]).collect();
            assert_vec_close(
                &format!("state {s} J_com column {}", model.dof_names[k]),
                &col,
                &fd.0,
                TOL,
            );
        }
    }
}

robot_tests! { check_com_jacobian:
    com_jacobian_matches_finite_differences_of_center_of_mass_jvrc1_floating => (jvrc1(), 41, 2);
    com_jacobian_matches_finite_differences_of_center_of_mass_xarm7 => (xarm7(), 42, 3);
    com_jacobian_matches_finite_differences_of_center_of_mass_oblique_axes => (oblique(false), 43, 3), (oblique(true), 44, 3);
}

robot_tests! { check_com_drift:
    com_drift_matches_time_derivative_of_com_jacobian_times_velocity_jvrc1_floating => (jvrc1(), 51, 2);
    com_drift_matches_time_derivative_of_com_jacobian_times_velocity_xarm7 => (xarm7(), 52, 3);
    com_drift_matches_time_derivative_of_com_jacobian_times_velocity_oblique_axes => (oblique(false), 53, 3), (oblique(true), 54, 3);
}

/// `com_drift(q, v) = d/dt (J_com(q(t)) v)`, and the CoM velocity of
/// `center_of_mass(q, Some(v))` is `J_com v`.
fn check_com_drift(model: &Model, seed: u64, states: usize) {
    let mut data = Data::new(model);
    for (s, q, v) in random_states(model, seed, states) {
        let jv_at = |data: &mut Data, t: f64| {
            com_jacobian(model, data, &integrated(model, &q, &scaled(&v, t)));
            mat_vec(data.com_jacobian(), &v)
        };
        let fd = scaled(
            &sub(&jv_at(&mut data, EPS), &jv_at(&mut data, -EPS)),
            0.5 / EPS,
        );
        let drift = com_drift(model, &mut data, &q, &v);
        assert_vec_close(&format!("state {s} com_drift"), &drift.0, &fd, TOL);
        com_jacobian(model, &mut data, &q);
        let jv = mat_vec(data.com_jacobian(), &v);
        center_of_mass(model, &mut data, &q, Some(&v));
        assert_vec_close(
            &format!("state {s} com velocity"),
            &data.com_velocity.0,
            &jv,
            1e-12,
        );
    }
}

fn check_frame_velocity(model: &Model, seed: u64, states: usize) {
    let mut data = Data::new(model);
    for (s, q, v) in random_states(model, seed, states) {
        compute_joint_jacobians(model, &mut data, &q);
        let jv: Vec<Vec<Vec<f64>>> = (0..model.frames.len())
            .map(|fi| {
                [
                    Reference::LocalWorldAligned,
                    Reference::Local,
                    Reference::World,
                ]
                .iter()
                .map(|&r| mat_vec(jacobian(model, &data, FrameId(fi), r).as_ref(), &v))
                .collect()
            })
            .collect();
        forward_velocity(model, &mut data, &q, &v);
        for (fi, frame) in model.frames.iter().enumerate() {
            for (ri, r) in [
                Reference::LocalWorldAligned,
                Reference::Local,
                Reference::World,
            ]
            .into_iter()
            .enumerate()
            {
                let got = frame_velocity(model, &data, FrameId(fi), r).to_array();
                assert_vec_close(
                    &format!("state {s} frame {} {r:?} velocity", frame.name),
                    &got,
                    &jv[fi][ri],
                    1e-12,
                );
            }
        }
    }
}

#[test]
fn frame_velocity_equals_frame_jacobian_times_velocity() {
    check_frame_velocity(&jvrc1(), 61, 2);
    check_frame_velocity(&xarm7(), 62, 3);
    check_frame_velocity(&oblique(true), 63, 3);
}

/// `g(q) = dV/dq` through `integrate`: the generalized gravity is the gradient
/// of `potential_energy` (for the base, the derivative along its local twist).
fn check_gravity_gradient(model: &Model, seed: u64) {
    let mut rng = SplitMix64(seed);
    let mut data = Data::new(model);
    let q = random_q(model, &mut rng);
    let g = gravity_torques(model, &mut data, &q).to_vec();
    let eps = 1e-5;
    let fd: Vec<f64> = (0..model.nv)
        .map(|k| {
            let dq = scaled(&unit(model.nv, k), eps);
            forward_kinematics(model, &mut data, &integrated(model, &q, &dq));
            let p = potential_energy(model, &data);
            forward_kinematics(model, &mut data, &integrated(model, &q, &scaled(&dq, -1.0)));
            let m = potential_energy(model, &data);
            (p - m) / (2.0 * eps)
        })
        .collect();
    assert_vec_close("gravity torques vs dV/dq", &g, &fd, TOL);
}

#[test]
fn gravity_torques_are_the_gradient_of_potential_energy() {
    check_gravity_gradient(&jvrc1(), 71);
    check_gravity_gradient(&xarm7(), 72);
    check_gravity_gradient(&planar3(), 73);
    check_gravity_gradient(&oblique(true), 74);
}

fn check_difference_inverts_integrate(model: &Model, seed: u64) {
    let mut rng = SplitMix64(seed);
    let mut v_out = vec![0.0; model.nv];
    for s in 0..10 {
        let q = random_q(model, &mut rng);
        // Keep the base rotation below pi, where log is the inverse of exp.
        let v = random_vec(model.nv, &mut rng, 1.5);
        difference(model, &q, &integrated(model, &q, &v), &mut v_out);
        assert_vec_close(
            &format!("state {s}: difference(q, integrate(q, v))"),
            &v_out,
            &v,
            1e-10,
        );
        // And the other way round: q0 (+) (q1 (-) q0) is q1 (same placement).
        let q1 = random_q(model, &mut rng);
        difference(model, &q, &q1, &mut v_out);
        let back = integrated(model, &q, &v_out);
        let mut rest = vec![0.0; model.nv];
        difference(model, &q1, &back, &mut rest);
        assert_vec_close(
            &format!("state {s}: q1 (-) (q0 (+) (q1 (-) q0))"),
            &rest,
            &vec![0.0; model.nv],
            1e-10,
        );
    }
}

#[test]
fn difference_inverts_integrate() {
    check_difference_inverts_integrate(&jvrc1(), 81);
    check_difference_inverts_integrate(&xarm7(), 82);
    check_difference_inverts_integrate(&oblique(true), 83);
}

#[test]
fn integrate_moves_the_base_along_its_local_twist() {
    // integrate(q, t v) for a pure base twist is M exp(t v): the base origin
    // moves along the base's own x axis for v = e_x.
    let model = jvrc1();
    let mut rng = SplitMix64(91);
    let q = random_q(&model, &mut rng);
    let mut data = Data::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let m0 = data.world_from_body[0];
    let q1 = integrated(&model, &q, &scaled(&unit(model.nv, 0), 0.3));
    forward_kinematics(&model, &mut data, &q1);
    let m1 = data.world_from_body[0];
    let want = m0.translation + m0.rotation.col(0).scale(0.3);
    assert_vec_close("base origin", &m1.translation.0, &want.0, 1e-12);
    for r in 0..3 {
        assert_vec_close("base rotation", &m1.rotation.0[r], &m0.rotation.0[r], 1e-12);
    }
}
