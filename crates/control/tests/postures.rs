//! The posture level (the residual redundancy, paper Eq. 19-20) does what
//! each posture kind promises, on JVRC-1 with exact foot supports: the
//! effort posture descends `1/2 sum g_j^2` (gravity torques from
//! `strata_model::gravity_torques`), the symmetry posture drives
//! `q_left - sign q_right` to zero while leaving the pair's common motion
//! alone, and a joint posture reaches its goal in the null space of the
//! supports and the CoM without moving the CoM.
mod common;
use common::*;
use strata_control::*;

const DT: f64 = 0.002;

/// The shoulder pitch, shoulder roll and elbow of the left arm, then of the right.
const EFFORT_ARMS: [[&str; 3]; 2] = [
    ["L_SHOULDER_P", "L_SHOULDER_R", "L_ELBOW_P"],
    ["R_SHOULDER_P", "R_SHOULDER_R", "R_ELBOW_P"],
];

/// The joints of the effort posture: both arms of [`EFFORT_ARMS`].
const EFFORT_JOINTS: &[&str] = EFFORT_ARMS.as_flattened();

/// Every actuated joint not in `except`.
fn all_joints_but(except: &[&str]) -> Vec<String> {
    let (model, _) = jvrc1();
    model.dof_names[6..]
        .iter()
        .filter(|n| !except.contains(&n.as_str()))
        .cloned()
        .collect()
}

/// Feet; then `postures`, with a joint posture holding every other joint.
fn posture_spec(postures: Vec<PrimitiveSpec>, held_apart: &[&str]) -> HierarchySpec {
    let mut level_postures = postures;
    level_postures.push(
        PrimitiveSpec::new(
            "hold",
            PrimitiveKind::JointPosture {
                joints: all_joints_but(held_apart),
            },
        )
        .with_gains(gains(50.0, 14.0)),
    );
    HierarchySpec {
        levels: vec![feet(), self::postures(level_postures)],
        options: Options::default(),
    }
}

/// The `effort` posture on [`EFFORT_JOINTS`].
fn effort_posture() -> PrimitiveSpec {
    PrimitiveSpec::new(
        "effort",
        PrimitiveKind::EffortPosture {
            joints: names(EFFORT_JOINTS),
        },
    )
}

/// `1/2 sum g_j^2` over `joints` at `q`.
fn effort(sim: &mut ExactSim, joints: &[&str]) -> f64 {
    let m = sim.c.model().clone();
    let g = strata_model::gravity_torques(&m, &mut sim.d, &sim.q).to_vec();
    joints
        .iter()
        .map(|j| 0.5 * g[m.dof_index(j).unwrap()].powi(2))
        .sum()
}

#[test]
fn the_effort_posture_lowers_the_gravity_torques_of_its_joints() {
    let spec = posture_spec(
        vec![effort_posture().with_gains(Gains {
            max_velocity: 0.5,
            ..gains(2.0, 10.0)
        })],
        EFFORT_JOINTS,
    );
    // Arms forward and bent: the shoulders and elbows hold the forearms.
    let q0 = standing_with(&[
        ("L_SHOULDER_P", -0.4),
        ("R_SHOULDER_P", -0.4),
        ("L_ELBOW_P", -1.0),
        ("R_ELBOW_P", -1.0),
    ]);
    let mut sim = ExactSim::new(&spec, q0, DT);
    let e0 = effort(&mut sim, EFFORT_JOINTS);
    let mut samples = vec![e0];
    for _ in 0..6 {
        sim.run_until(sim.t + 0.5);
        samples.push(effort(&mut sim, EFFORT_JOINTS));
    }
    let end = *samples.last().unwrap();
    println!(
        "1/2 sum g^2 every 0.5 s: {samples:.3?} (N m)^2; reduced to {:.2} % in 3 s",
        100.0 * end / e0
    );
    assert!(e0 > 5.0, "the start posture loads the arms ({e0})");
    assert!(
        samples.windows(2).all(|w| w[1] < w[0]),
        "the effort decreases steadily: {samples:?}"
    );
    assert!(end < 0.05 * e0, "the effort fell from {e0} to {end}");
    // The joints it does not own stay where the joint posture holds them.
    let q_start = standing_with(&[]);
    for j in ["WAIST_P", "NECK_Y", "L_KNEE", "R_WRIST_R"] {
        let k = sim.qi(j);
        assert!(
            (sim.q[k] - q_start[k]).abs() < 1e-3,
            "{j} moved to {}",
            sim.q[k]
        );
    }
}

#[test]
fn the_effort_gradient_matches_finite_differences_of_the_gravity_torques() {
    // The posture's desired joint velocity is -K_p/K_d grad; with a tiny gain
    // it is unsaturated and, through its first cycle at rest, the commanded
    // acceleration is K_d * vdes = -K_p grad. Compare with a central
    // difference of 1/2 sum g^2.
    let kp = 1e-3;
    let kd = 1.0;
    let spec = posture_spec(
        vec![effort_posture().with_gains(gains(kp, kd))],
        EFFORT_JOINTS,
    );
    let q0 = standing_with(&[
        ("L_SHOULDER_P", -0.4),
        ("R_SHOULDER_R", -0.6),
        ("L_ELBOW_P", -1.0),
        ("R_ELBOW_P", -0.7),
    ]);
    let mut sim = ExactSim::new(&spec, q0.clone(), DT);
    let qdd = sim
        .c
        .update(&q0, &vec![0.0; sim.c.model().nv], DT)
        .unwrap()
        .qdd
        .clone();
    let h = 1e-6;
    for j in EFFORT_JOINTS {
        let k = sim.qi(j);
        let mut qp = q0.clone();
        qp[k] += h;
        let mut qm = q0.clone();
        qm[k] -= h;
        sim.q = qp;
        let ep = effort(&mut sim, EFFORT_JOINTS);
        sim.q = qm;
        let em = effort(&mut sim, EFFORT_JOINTS);
        let grad = (ep - em) / (2.0 * h);
        let commanded = qdd[k - 1];
        assert!(
            (commanded + kp * grad).abs() < 1e-6 * grad.abs().max(1.0),
            "{j}: qdd {commanded:e} vs -K_p grad {:e}",
            -kp * grad
        );
    }
}

const PAIRS: [(&str, f64); 4] = [
    ("SHOULDER_P", 1.0),
    ("SHOULDER_R", -1.0),
    ("SHOULDER_Y", -1.0),
    ("ELBOW_P", 1.0),
];

#[test]
fn the_symmetry_posture_drives_mirror_joints_to_mirror_values() {
    let pairs: Vec<MirrorPair> = PAIRS.iter().map(|&(j, s)| mirror(j, s)).collect();
    let arm: Vec<String> = PAIRS
        .iter()
        .flat_map(|(j, _)| [format!("L_{j}"), format!("R_{j}")])
        .collect();
    let arm_refs: Vec<&str> = arm.iter().map(|s| s.as_str()).collect();
    let spec = posture_spec(
        vec![
            PrimitiveSpec::new("symmetry", PrimitiveKind::SymmetryPosture { pairs })
                .with_gains(gains(20.0, 9.0)),
        ],
        &arm_refs,
    );
    let q0 = standing_with(&[
        ("L_SHOULDER_P", 0.3),
        ("R_SHOULDER_P", -0.2),
        ("L_SHOULDER_R", 0.5),
        ("L_SHOULDER_Y", 0.3),
        ("R_ELBOW_P", -1.1),
    ]);
    let mut sim = ExactSim::new(&spec, q0.clone(), DT);
    let mismatch = |q: &[f64], sim: &ExactSim| -> Vec<f64> {
        PAIRS
            .iter()
            .map(|(j, s)| q[sim.qi(&format!("L_{j}"))] - s * q[sim.qi(&format!("R_{j}"))])
            .collect()
    };
    let common = |q: &[f64], sim: &ExactSim| -> Vec<f64> {
        PAIRS
            .iter()
            .map(|(j, s)| q[sim.qi(&format!("L_{j}"))] + s * q[sim.qi(&format!("R_{j}"))])
            .collect()
    };
    let e0 = mismatch(&q0, &sim);
    let c0 = common(&q0, &sim);
    sim.run_until(0.5);
    let e_half = mismatch(&sim.q, &sim);
    sim.run_until(3.0);
    let e_end = mismatch(&sim.q, &sim);
    let c_end = common(&sim.q, &sim);
    println!("q_l - s q_r: start {e0:.3?}, 0.5 s {e_half:.4?}, 3 s {e_end:?}");
    for i in 0..PAIRS.len() {
        assert!(e0[i].abs() > 0.2, "pair {} starts asymmetric", PAIRS[i].0);
        assert!(
            e_half[i].abs() < 0.5 * e0[i].abs(),
            "pair {} converges",
            PAIRS[i].0
        );
        assert!(
            e_end[i].abs() < 1e-4,
            "pair {}: {} rad left",
            PAIRS[i].0,
            e_end[i]
        );
        // The correction is split between the two joints: their common
        // (mirrored) motion is left alone.
        assert!(
            (c_end[i] - c0[i]).abs() < 1e-3,
            "pair {}: common part moved {} -> {}",
            PAIRS[i].0,
            c0[i],
            c_end[i]
        );
    }
    assert!(sim.c.primitive("symmetry").unwrap().state.error < 2e-4);
}

#[test]
fn a_joint_posture_reaches_its_goal_in_the_null_space_of_the_supports_and_the_com() {
    let (model, collision) = jvrc1();
    let q0 = standing(&model, &collision);
    // Mirror-symmetric arm changes, a head turn and wrist rolls: the goal
    // keeps the CoM over the same point, so the posture can reach it without
    // disturbing the CoM task above it.
    let changes = [
        ("L_SHOULDER_R", 0.55),
        ("R_SHOULDER_R", -0.55),
        ("L_SHOULDER_Y", 0.3),
        ("R_SHOULDER_Y", -0.3),
        ("NECK_Y", 0.4),
        ("L_WRIST_R", 0.5),
        ("R_WRIST_R", -0.5),
    ];
    let target = standing_with(&changes);
    let goal: Vec<f64> = (6..model.nv).map(|k| target[k + 1]).collect();
    let spec = HierarchySpec {
        levels: vec![
            feet(),
            balance(gains(100.0, 20.0)),
            postures(vec![posture(capped(1.0, gains(30.0, 11.0))).with_goal(
                Goal {
                    posture: Some(goal),
                    ..Goal::default()
                },
            )]),
        ],
        options: Options::default(),
    };
    let mut sim = ExactSim::new(&spec, q0, DT);
    sim.step();
    let com0 = sim.c.primitive("com").unwrap().state.x;
    let mut com_drift: f64 = 0.0;
    while sim.t < 2.5 {
        sim.step();
        let x = sim.c.primitive("com").unwrap().state.x;
        com_drift = com_drift.max((x[0] - com0[0]).hypot(x[1] - com0[1]));
    }
    let worst = changes
        .iter()
        .map(|(j, _)| (sim.q[sim.qi(j)] - target[sim.qi(j)]).abs())
        .fold(0.0, f64::max);
    let err = sim.c.primitive("posture").unwrap().state.error;
    println!(
        "largest joint error {worst:.2e} rad, posture error {err:.2e}, CoM drift {com_drift:.2e} m"
    );
    assert!(
        worst < 2e-3,
        "the changed joints reach their goals ({worst} rad left)"
    );
    assert!(err < 1e-2, "the whole posture is close to its goal ({err})");
    assert!(
        com_drift < 1e-3,
        "the CoM, above the posture, stays put ({com_drift} m)"
    );
}
