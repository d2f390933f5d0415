//! The controller's torques are the operational-space law: on the planar
//! 3-link arm they match the closed form `Gamma = J^T Lambda (F* - Jdot v) + b + g`
//! (the task force of Eq. 10 with `mu` and `p`, plus the gravity and Coriolis
//! compensation of the residual null space), and on JVRC-1 with exact
//! supports the commanded accelerations are realised: feasible tasks
//! accelerate as commanded (Eq. 10 decoupling), supports do not accelerate,
//! and lower levels (posture, tasks) do not disturb higher ones.
mod common;
use common::*;
use faer::linalg::solvers::DenseSolveCore;
use strata_control::*;
use strata_model::*;

fn planar_spec() -> HierarchySpec {
    HierarchySpec {
        levels: vec![tasks(vec![
            PrimitiveSpec::new(
                "tool",
                PrimitiveKind::Position {
                    frame: "tool".into(),
                    offset: [0.0; 3],
                    axes: [true, false, true],
                },
            )
            .with_gains(gains(30.0, 8.0))
            .with_goal(goal_at([1.2, 0.0, 0.9])),
        ])],
        options: Options {
            saturate_torques: false,
            ..Options::default()
        },
    }
}

#[test]
fn planar_arm_torques_match_the_closed_form_operational_space_law() {
    let model = planar3();
    let mut c = Controller::new(model.clone(), None, &planar_spec()).unwrap();
    let mut rng = SplitMix64(3);
    let mut d = Data::new(&model);
    let mut checked = 0;
    for _ in 0..40 {
        let q: Vec<f64> = (0..3).map(|_| rng.range(-1.5, 1.5)).collect();
        let v: Vec<f64> = (0..3).map(|_| rng.range(-1.0, 1.0)).collect();
        let tau = c.update(&q, &v, 0.001).unwrap().torque.clone();
        let tool = &c.primitive("tool").unwrap().state;
        // The closed form is the law of a feasible task: near-singular
        // configurations (margin below the discard threshold) are damped.
        if tool.margin < c.options().discard_threshold {
            continue;
        }
        checked += 1;
        let fstar = tool.fstar;
        // Closed form, from the model's kinematics and dynamics.
        crba(&model, &mut d, &q);
        update_frame_placements(&model, &mut d);
        let f = model.frame("tool").unwrap();
        let mut j6 = faer::Mat::<f64>::zeros(6, 3);
        frame_jacobian(&model, &d, f, Reference::LocalWorldAligned, j6.as_mut());
        let a = d.mass_matrix().to_owned();
        let nle = nonlinear_effects(&model, &mut d, &q, &v).to_vec();
        forward_acceleration(&model, &mut d, &q, &v, &[0.0; 3]);
        let jdv = frame_classical_acceleration(&model, &d, f, Reference::LocalWorldAligned);
        let rows = [0usize, 2];
        let j = faer::Mat::<f64>::from_fn(2, 3, |r, c| j6[(rows[r], c)]);
        let ainv = a.llt(faer::Side::Lower).unwrap().inverse();
        let lambda = (&j * &ainv * j.transpose())
            .llt(faer::Side::Lower)
            .unwrap()
            .inverse();
        let rhs = faer::Mat::<f64>::from_fn(2, 1, |r, _| fstar[r] - jdv.linear.0[rows[r]]);
        let gamma = j.transpose() * (&lambda * &rhs);
        for k in 0..3 {
            let expect = gamma[(k, 0)] + nle[k];
            assert!(
                (tau[k] - expect).abs() < 1e-9 * expect.abs().max(1.0),
                "joint {k}: {} vs {expect}",
                tau[k]
            );
        }
    }
    assert!(checked >= 20, "{checked} feasible configurations of 40");
}

/// A hierarchy whose every constraint row is inactive at the standing
/// posture (arm joints only), so priorities are exact from the first cycle.
fn exact_spec(hand_goal: [f64; 3], posture_goal: Option<Vec<f64>>) -> HierarchySpec {
    let mut spec = reference::hierarchy();
    spec.levels[1].primitives[0].kind = joint_limits(arm('R')).kind;
    spec.levels[3].primitives[0].kind = position("right_hand", "r_wrist").kind;
    spec.levels[3].primitives[0].goal = goal_at(hand_goal);
    spec.levels[4].primitives[0].goal.posture = posture_goal;
    spec.options.saturate_torques = false;
    spec
}

struct Readout {
    qdd: Vec<f64>,
    torque: Vec<f64>,
}

fn run(spec: &HierarchySpec, q: &[f64], v: &[f64]) -> (Controller, Readout) {
    let (model, collision) = jvrc1();
    let mut c = Controller::new(model, Some(&collision), spec).unwrap();
    let out = c.update(q, v, 0.001).unwrap();
    let r = Readout {
        qdd: out.qdd.clone(),
        torque: out.torque.clone(),
    };
    (c, r)
}

/// Task-space acceleration `J qdd + Jdot v` of every row of the primitives
/// named, computed from the model (independently of the controller).
fn task_accelerations(
    c: &Controller,
    q: &[f64],
    v: &[f64],
    qdd: &[f64],
    names: &[&str],
) -> Vec<Vec<f64>> {
    let m = c.model();
    let mut d = Data::new(m);
    compute_joint_jacobians(m, &mut d, q);
    update_frame_placements(m, &mut d);
    com_jacobian_from_kinematics(m, &mut d);
    forward_acceleration(m, &mut d, q, v, &vec![0.0; m.nv]);
    com_drift_from_kinematics(m, &mut d);
    let mut out = Vec::new();
    for name in names {
        let p = c.primitive(name).unwrap();
        let mut acc = Vec::new();
        match &p.kind {
            PrimitiveKind::Position { frame, .. }
            | PrimitiveKind::Orientation { frame, .. }
            | PrimitiveKind::Pose { frame, .. } => {
                let f = m.frame(frame).unwrap();
                let mut j = faer::Mat::<f64>::zeros(6, m.nv);
                frame_jacobian(m, &d, f, Reference::LocalWorldAligned, j.as_mut());
                let jdv =
                    frame_classical_acceleration(m, &d, f, Reference::LocalWorldAligned).to_array();
                let rows: Vec<usize> = match &p.kind {
                    PrimitiveKind::Position { axes, .. } => (0..3).filter(|&i| axes[i]).collect(),
                    PrimitiveKind::Orientation { axes, .. } => {
                        (0..3).filter(|&i| axes[i]).map(|i| i + 3).collect()
                    }
                    PrimitiveKind::Pose { axes, .. } => (0..6).filter(|&i| axes[i]).collect(),
                    _ => unreachable!(),
                };
                for r in rows {
                    acc.push((0..m.nv).map(|k| j[(r, k)] * qdd[k]).sum::<f64>() + jdv[r]);
                }
            }
            PrimitiveKind::CenterOfMass { axes } => {
                for r in (0..3).filter(|&i| axes[i]) {
                    acc.push(
                        (0..m.nv)
                            .map(|k| d.com_jacobian()[(r, k)] * qdd[k])
                            .sum::<f64>()
                            + d.com_drift.0[r],
                    );
                }
            }
            _ => panic!("not a task"),
        }
        out.push(acc);
    }
    out
}

fn perturbed_standing(seed: u64) -> (Vec<f64>, Vec<f64>) {
    let (model, collision) = jvrc1();
    let mut q = standing(&model, &collision);
    let mut rng = SplitMix64(seed);
    for k in 7..model.nq {
        q[k] += rng.range(-0.05, 0.05);
    }
    let v: Vec<f64> = (0..model.nv).map(|_| rng.range(-0.2, 0.2)).collect();
    (q, v)
}

#[test]
fn feasible_tasks_accelerate_as_commanded_and_supports_do_not_accelerate() {
    let (model, collision) = jvrc1();
    let supports = SupportSet::feet(&model, &collision);
    for seed in 0..4 {
        let (q, v) = perturbed_standing(seed);
        let (c, r) = run(&exact_spec([0.35, -0.3, 1.0], None), &q, &v);
        let mut d = Data::new(&model);
        let (qdd, _) = constrained_qdd(&model, &mut d, &q, &v, &r.torque, &supports);
        let e = max_abs(
            &qdd.iter()
                .zip(&r.qdd)
                .map(|(a, b)| a - b)
                .collect::<Vec<_>>(),
        );
        assert!(
            e < 1e-8,
            "plant qdd differs from the commanded one by {e:e}"
        );
        // Supports: J_s qdd + Jdot_s v = 0.
        compute_joint_jacobians(&model, &mut d, &q);
        update_frame_placements(&model, &mut d);
        forward_acceleration(&model, &mut d, &q, &v, &vec![0.0; model.nv]);
        let (js, drift) = supports.jacobian(&model, &d);
        for row in 0..supports.rows() {
            let a: f64 = (0..model.nv)
                .map(|k| js[row * model.nv + k] * qdd[k])
                .sum::<f64>()
                + drift[row];
            assert!(a.abs() < 1e-8, "support row {row} accelerates: {a:e}");
        }
        // Tasks: xdd = F* in every row of every feasible task.
        let names = ["com", "right_hand", "head"];
        let acc = task_accelerations(&c, &q, &v, &qdd, &names);
        for (name, a) in names.iter().zip(&acc) {
            let p = c.primitive(name).unwrap();
            assert!(
                p.state.feasible && p.state.discarded == 0,
                "{name} should be feasible here"
            );
            for (i, x) in a.iter().enumerate() {
                let err = (x - p.state.fstar[i]).abs();
                assert!(
                    err < 1e-8 * p.state.fstar[i].abs().max(1.0),
                    "{name} row {i}: {x} vs F* {}",
                    p.state.fstar[i]
                );
            }
        }
    }
}

#[test]
fn lower_levels_never_change_the_acceleration_of_higher_ones() {
    let (model, collision) = jvrc1();
    let supports = SupportSet::feet(&model, &collision);
    let standing_posture = {
        let q = standing(&model, &collision);
        (6..model.nv).map(|k| q[k + 1]).collect::<Vec<f64>>()
    };
    for seed in 10..13 {
        let (q, v) = perturbed_standing(seed);
        // Same everything, different posture goal (the lowest level) ...
        let (c1, r1) = run(&exact_spec([0.35, -0.3, 1.0], None), &q, &v);
        let limits = model.dof_limits();
        let bent: Vec<f64> = standing_posture
            .iter()
            .enumerate()
            .map(|(i, x)| (x + 0.02).clamp(limits[i + 6].lower, limits[i + 6].upper))
            .collect();
        let (_, r2) = run(&exact_spec([0.35, -0.3, 1.0], Some(bent)), &q, &v);
        // ... and a different hand goal (the task level).
        let (_, r3) = run(&exact_spec([0.2, -0.4, 1.1], None), &q, &v);
        let mut d = Data::new(&model);
        let (a1, _) = constrained_qdd(&model, &mut d, &q, &v, &r1.torque, &supports);
        let (a2, _) = constrained_qdd(&model, &mut d, &q, &v, &r2.torque, &supports);
        let (a3, _) = constrained_qdd(&model, &mut d, &q, &v, &r3.torque, &supports);
        assert!(
            max_abs(
                &r1.torque
                    .iter()
                    .zip(&r2.torque)
                    .map(|(a, b)| a - b)
                    .collect::<Vec<_>>()
            ) > 1e-3
        );
        let higher_than_posture = ["com", "right_hand", "head"];
        let t1 = task_accelerations(&c1, &q, &v, &a1, &higher_than_posture);
        let t2 = task_accelerations(&c1, &q, &v, &a2, &higher_than_posture);
        for (k, name) in higher_than_posture.iter().enumerate() {
            for (x, y) in t1[k].iter().zip(&t2[k]) {
                assert!((x - y).abs() < 1e-8, "posture changed {name}: {x} vs {y}");
            }
        }
        let higher_than_tasks = ["com"];
        let t3 = task_accelerations(&c1, &q, &v, &a3, &higher_than_tasks);
        for (x, y) in t1[0].iter().zip(&t3[0]) {
            assert!(
                (x - y).abs() < 1e-8,
                "hand task changed the CoM: {x} vs {y}"
            );
        }
    }
}
