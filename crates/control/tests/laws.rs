//! The task control laws (DESIGN §4) on JVRC-1 with exact foot supports:
//! PD with velocity saturation (paper Fig. 2) commands the capped speed
//! toward a far target and the hand never goes faster; the impedance law
//! (Eq. 11) gives the hand the apparent mass-damper-spring `M, D, K` of its
//! gains, and yields `f / K` to a measured interaction force; the hybrid
//! law (Eq. 13) commands the goal force in its force rows while the motion
//! rows track position; `max_force` caps the commanded task force.
// Per-axis and per-cycle loops index several arrays in step.
#![allow(clippy::needless_range_loop)]
mod common;
use common::*;
use strata_control::*;
use strata_model::spatial::Vec3;

const DT: f64 = 0.001;

/// Elbows bent so the hands are well inside their workspace.
fn start() -> Vec<f64> {
    standing_with(&[("L_ELBOW_P", -1.0), ("R_ELBOW_P", -1.0)])
}

/// The right wrist's position at `start()`.
fn wrist0() -> Vec3 {
    let (model, _) = jvrc1();
    let mut d = strata_model::Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut d, &start());
    d.world_from_frame[model.frame("r_wrist").unwrap().0].translation
}

/// Feet, CoM, `tasks`, a whole-body posture.
fn spec(tasks: Vec<PrimitiveSpec>) -> HierarchySpec {
    HierarchySpec {
        options: Options {
            saturate_torques: false,
            ..Options::default()
        },
        ..standing_hierarchy(tasks)
    }
}

fn hand_task(law: Law, g: Gains, goal: Goal) -> PrimitiveSpec {
    position("hand", "r_wrist")
        .with_law(law)
        .with_gains(g)
        .with_goal(goal)
}

fn norm3(x: &[f64]) -> f64 {
    (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt()
}

#[test]
fn pd_toward_a_far_target_commands_the_capped_speed_and_the_hand_never_exceeds_it() {
    let vmax = 0.1;
    let wmax = 0.3;
    let (kp, kd) = (100.0, 20.0);
    let w0 = wrist0();
    let goal = w0 + Vec3::new(0.2, 0.0, 0.1);
    let yaw = 0.6f64;
    let head_goal = [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()];
    let s = spec(vec![
        hand_task(
            Law::Pd,
            Gains {
                max_velocity: vmax,
                ..gains(kp, kd)
            },
            goal_at(goal.0),
        ),
        orientation("head", "NECK_P_S")
            .with_gains(Gains {
                max_angular_velocity: wmax,
                ..gains(kp, kd)
            })
            .with_goal(Goal {
                orientation: Some(head_goal),
                ..Goal::default()
            }),
    ]);
    let mut sim = ExactSim::new(&s, start(), DT);
    let (mut top_speed, mut top_rate): (f64, f64) = (0.0, 0.0);
    let mut law_checked = 0;
    while sim.t < 4.0 {
        sim.step();
        let h = &sim.c.primitive("hand").unwrap().state;
        let e = [goal.x() - h.x[0], goal.y() - h.x[1], goal.z() - h.x[2]];
        let en = norm3(&e);
        if kp / kd * en > vmax {
            // Saturated: F* = K_d (v_max e / |e| - xdot), row by row.
            for i in 0..3 {
                let expect = kd * (vmax * e[i] / en - h.xdot[i]);
                assert!(
                    (h.fstar[i] - expect).abs() < 1e-9,
                    "row {i}: F* {} vs {expect}",
                    h.fstar[i]
                );
            }
            law_checked += 1;
        }
        top_speed = top_speed.max(norm3(&h.xdot));
        top_rate = top_rate.max(norm3(&sim.c.primitive("head").unwrap().state.xdot));
    }
    let h = &sim.c.primitive("hand").unwrap().state;
    let head = &sim.c.primitive("head").unwrap().state;
    println!(
        "hand: top speed {top_speed:.4} m/s (cap {vmax}), error after 4 s {:.2e} m, saturated for {law_checked} cycles; \
         head: top rate {top_rate:.4} rad/s (cap {wmax}), error {:.2e} rad",
        h.error, head.error
    );
    assert!(
        law_checked > 1000,
        "the law was saturated for most of the reach ({law_checked} cycles)"
    );
    assert!(
        top_speed > 0.95 * vmax && top_speed < 1.02 * vmax,
        "hand top speed {top_speed}"
    );
    assert!(
        top_rate > 0.95 * wmax && top_rate < 1.02 * wmax,
        "head top rate {top_rate}"
    );
    assert!(
        h.error < 2e-3 && head.error < 2e-3,
        "both reach their goals"
    );
}

/// Impedance gains per axis: stiffness K, inertia M, damping ratio 0.9.
fn impedance_gains() -> Gains {
    let k = [300.0, 600.0, 900.0];
    let m = 2.0;
    let mut g = Gains {
        inertia: [m; 6],
        max_velocity: f64::INFINITY,
        ..Gains::default()
    };
    for i in 0..3 {
        g.stiffness[i] = k[i];
        g.damping[i] = 2.0 * 0.9 * (k[i] * m).sqrt();
    }
    g
}

#[test]
fn the_impedance_law_commands_eq_11_from_the_measured_state() {
    let g = impedance_gains();
    let w0 = wrist0();
    let goal = w0 + Vec3::new(0.03, -0.02, 0.01);
    let f_int = [4.0, -2.0, 3.0, 0.0, 0.0, 0.0];
    let v_goal = [0.05, 0.0, -0.02, 0.0, 0.0, 0.0];
    let a_goal = [0.0, 0.3, 0.0, 0.0, 0.0, 0.0];
    let s = spec(vec![hand_task(
        Law::Impedance,
        g,
        Goal {
            position: Some(goal.0),
            velocity: Some(v_goal),
            acceleration: Some(a_goal),
            measured_force: Some(f_int),
            ..Goal::default()
        },
    )]);
    let mut sim = ExactSim::new(&s, start(), DT);
    for _ in 0..50 {
        sim.step();
        let h = &sim.c.primitive("hand").unwrap().state;
        for i in 0..3 {
            let e = goal.0[i] - h.x[i];
            let expect = a_goal[i]
                + (g.damping[i] * (v_goal[i] - h.xdot[i]) + g.stiffness[i] * e + f_int[i])
                    / g.inertia[i];
            assert!(
                (h.fstar[i] - expect).abs() < 1e-9 * expect.abs().max(1.0),
                "row {i}: F* {} vs {expect}",
                h.fstar[i]
            );
        }
    }
}

#[test]
fn without_interaction_the_impedance_hand_moves_as_its_mass_damper_spring() {
    // A 2 cm step of the goal per axis; each axis must follow
    // M x'' + D x' + K (x - x_d) = 0, integrated alongside.
    let g = impedance_gains();
    let w0 = wrist0();
    let step = [0.02, -0.02, 0.02];
    let goal = w0 + Vec3(step);
    let s = spec(vec![hand_task(Law::Impedance, g, goal_at(goal.0))]);
    let mut sim = ExactSim::new(&s, start(), DT);
    // Model state: deviation from the goal and its rate, semi-implicit Euler
    // like the plant.
    let mut x: [f64; 3] = [-step[0], -step[1], -step[2]];
    let mut v = [0.0; 3];
    let mut worst: f64 = 0.0;
    while sim.t < 1.0 {
        sim.step();
        for i in 0..3 {
            let a = -(g.damping[i] * v[i] + g.stiffness[i] * x[i]) / g.inertia[i];
            v[i] += DT * a;
            x[i] += DT * v[i];
        }
        // The plant's hand after the step (the controller's readout is the
        // state before it).
        let model = sim.c.model().clone();
        strata_model::frames_forward_kinematics(&model, &mut sim.d, &sim.q);
        let p = sim.d.world_from_frame[model.frame("r_wrist").unwrap().0].translation;
        for i in 0..3 {
            worst = worst.max((p.0[i] - goal.0[i] - x[i]).abs());
        }
    }
    println!(
        "largest deviation from the mass-damper-spring model over 1 s: {worst:.2e} m (step 2 cm)"
    );
    assert!(
        worst < 2e-4,
        "the hand follows M x'' + D x' + K x = 0 to {worst} m"
    );
}

/// A wrist force sensor reads the force the environment applies to the
/// robot, `f`. With that measurement the impedance law (Eq. 11, as
/// documented: `F* = M^-1 (D (v_d - xdot) + K e + f_int)`) settles at
/// `x - x_d = f / K`. The torques also add `+J^T f_int` "to compensate the
/// interaction force" (`compute_torques`), but the environment already
/// applies `J^T f` to the robot: the compensation must subtract it. As it
/// stands the plant feels the force twice and the hand settles at
/// 1.8-2.3 f / K ([0.0432, -0.0181, 0.0228] m for f / K = [0.02, -0.01,
/// 0.01] m); with the sign flipped it settles at f / K to 1e-5.
#[test]
fn a_measured_interaction_force_deflects_the_impedance_hand_by_f_over_k() {
    let g = impedance_gains();
    let f = Vec3::new(6.0, -6.0, 9.0);
    let s = spec(vec![hand_task(Law::Impedance, g, Goal::default())]);
    let mut sim = ExactSim::new(&s, start(), DT);
    sim.step();
    let x_d = sim.c.primitive("hand").unwrap().goal_position();
    let wrist = sim.c.model().frame("r_wrist").unwrap();
    sim.forces = vec![(wrist, Vec3::ZERO, f)];
    sim.c
        .set_goal(
            "hand",
            &Goal {
                measured_force: Some([f.x(), f.y(), f.z(), 0.0, 0.0, 0.0]),
                ..Goal::default()
            },
        )
        .unwrap();
    sim.run_until(2.5);
    let h = &sim.c.primitive("hand").unwrap().state;
    let deflection: Vec<f64> = (0..3).map(|i| h.x[i] - x_d[i]).collect();
    let expect: Vec<f64> = (0..3).map(|i| f.0[i] / g.stiffness[i]).collect();
    println!(
        "deflection {deflection:.5?} m, f/K {expect:.5?} m, hand speed {:.1e} m/s",
        norm3(&h.xdot)
    );
    assert!(norm3(&h.xdot) < 1e-4, "at steady state");
    for i in 0..3 {
        assert!(
            (deflection[i] - expect[i]).abs() < 0.02 * expect[i].abs(),
            "axis {i}: {} vs f/K = {}",
            deflection[i],
            expect[i]
        );
    }
}

/// A stiff, damped table under the hand: the environment's force on the
/// wrist when it is below `z_table`.
fn table_force(sim: &ExactSim, z_table: f64) -> Vec3 {
    let h = &sim.c.primitive("hand").unwrap().state;
    let pen = z_table - h.x[2];
    if pen > 0.0 {
        Vec3::new(0.0, 0.0, (2e4 * pen - 200.0 * h.xdot[2]).max(0.0))
    } else {
        Vec3::ZERO
    }
}

#[test]
fn hybrid_motion_rows_track_position_and_force_rows_carry_no_motion_law() {
    // Omega_m = x, y; Omega_f = z with a zero goal force: the z row must not
    // carry the PD law (its F* has no position or velocity feedback).
    let w0 = wrist0();
    let goal = w0 + Vec3::new(0.04, -0.03, 0.05);
    let s = spec(vec![hand_task(
        Law::Hybrid {
            force_axes: [false, false, true, false, false, false],
        },
        gains(100.0, 20.0),
        goal_at(goal.0),
    )]);
    let mut sim = ExactSim::new(&s, start(), DT);
    while sim.t < 1.5 {
        sim.step();
        let h = &sim.c.primitive("hand").unwrap().state;
        assert_eq!(h.fstar[2], 0.0, "force row F* at t = {}", sim.t);
    }
    let h = &sim.c.primitive("hand").unwrap().state;
    let xy_err = (h.x[0] - goal.x()).hypot(h.x[1] - goal.y());
    println!(
        "hybrid: xy error {xy_err:.2e} m after 1.5 s; z moved {:.2e} m (its 5 cm goal ignored)",
        h.x[2] - w0.z()
    );
    assert!(
        xy_err < 1e-3,
        "the motion rows track the goal ({xy_err} m off)"
    );
    // With a zero goal force the z row commands no force at all: the hand is
    // free along z (it moves with the inertial coupling of the xy motion, not
    // toward its z goal under a spring).
    assert_eq!(
        h.force[2], 0.0,
        "the force row commands the (zero) goal force"
    );
}

/// Eq. 13: the force rows command the goal force (`Omega_f`), the others
/// the PD law (`Omega_m`), and the commanded force follows a goal change at
/// once.
#[test]
fn hybrid_force_rows_command_the_goal_force_while_motion_rows_track_position() {
    let w0 = wrist0();
    let z_table = w0.z() - 0.005;
    let goal_xy = w0 + Vec3::new(0.04, -0.03, 0.0);
    let s = spec(vec![hand_task(
        Law::Hybrid {
            force_axes: [false, false, true, false, false, false],
        },
        gains(100.0, 20.0),
        Goal {
            position: Some(goal_xy.0),
            force: Some([0.0, 0.0, -10.0, 0.0, 0.0, 0.0]),
            ..Goal::default()
        },
    )]);
    let mut sim = ExactSim::new(&s, start(), DT);
    let wrist = sim.c.model().frame("r_wrist").unwrap();
    let mut worst_force: f64 = 0.0;
    while sim.t < 1.5 {
        let f = table_force(&sim, z_table);
        sim.forces = vec![(wrist, Vec3::ZERO, f)];
        sim.step();
        let fz = sim.c.primitive("hand").unwrap().state.force[2];
        if sim.t > 0.01 && sim.t < 1.0 {
            worst_force = worst_force.max((fz + 10.0).abs());
        }
        if (sim.t - 1.0).abs() < 0.5 * DT {
            // The goal force changes: the commanded force follows at once.
            sim.c
                .set_goal(
                    "hand",
                    &Goal {
                        force: Some([0.0, 0.0, -20.0, 0.0, 0.0, 0.0]),
                        ..Goal::default()
                    },
                )
                .unwrap();
        }
        if sim.t > 1.0 + 1.5 * DT {
            assert!((fz + 20.0).abs() < 1e-6, "force row after the change: {fz}");
        }
    }
    let h = &sim.c.primitive("hand").unwrap().state;
    let xy_err = (h.x[0] - goal_xy.x()).hypot(h.x[1] - goal_xy.y());
    println!(
        "force row: worst |force + 10| {worst_force:.2e} N; xy error {xy_err:.2e} m; table force {:.2} N",
        table_force(&sim, z_table).z()
    );
    assert!(
        worst_force < 1e-6,
        "the force row commands the goal force ({worst_force} N off)"
    );
    assert!(
        xy_err < 2e-3,
        "the motion rows track the goal ({xy_err} m off)"
    );
}

#[test]
fn max_force_caps_the_commanded_task_force() {
    let cap = 5.0;
    let w0 = wrist0();
    let goal = w0 + Vec3::new(0.15, 0.0, 0.1);
    let g = Gains {
        max_velocity: f64::INFINITY,
        ..gains(400.0, 40.0)
    };
    let capped = spec(vec![hand_task(
        Law::Pd,
        Gains {
            max_force: cap,
            ..g
        },
        goal_at(goal.0),
    )]);
    let free = spec(vec![hand_task(Law::Pd, g, goal_at(goal.0))]);
    let mut probe = ExactSim::new(&free, start(), DT);
    probe.step();
    let uncapped = norm3(&probe.c.primitive("hand").unwrap().state.force);
    let mut sim = ExactSim::new(&capped, start(), DT);
    let mut at_cap = 0;
    let mut worst: f64 = 0.0;
    let e0 = (goal - w0).norm();
    while sim.t < 1.0 {
        sim.step();
        let f = norm3(&sim.c.primitive("hand").unwrap().state.force);
        worst = worst.max(f);
        if (f - cap).abs() < 1e-9 {
            at_cap += 1;
        }
    }
    let err = sim.c.primitive("hand").unwrap().state.error;
    println!(
        "uncapped first-cycle force {uncapped:.1} N; capped: largest {worst:.6} N, {at_cap} cycles at the cap, error {e0:.3} -> {err:.3} m"
    );
    assert!(
        uncapped > 10.0 * cap,
        "the law asks for much more than the cap ({uncapped} N)"
    );
    assert!(worst <= cap * (1.0 + 1e-12), "|force| reached {worst} N");
    assert!(at_cap > 100, "the cap was in force ({at_cap} cycles)");
    assert!(err < 0.5 * e0, "the hand still moves toward its goal");
}
