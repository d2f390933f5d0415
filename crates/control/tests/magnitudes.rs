//! Safe magnitudes (issue 14, item 2): gains whose discrete closed loop is
//! unstable at the loop period, undamped stiffness, and goals or forces
//! beyond the robot's caps are refused with the bound in the message;
//! stable gains and goals within the caps are accepted, every task has a
//! finite force cap, and a property test checks that accepted gains give a
//! decaying scalar loop (both the simulator's semi-implicit Euler and the
//! zero-order hold of a continuous plant), with the documented margin.
mod common;
use std::sync::{Arc, OnceLock};

use common::*;
use proptest::prelude::*;
use strata_control::bounds::{GAIN_MARGIN, GRAVITY};
use strata_control::*;
use strata_model::{Model, RobotCollision};

fn robot() -> &'static (Arc<Model>, RobotCollision) {
    static ROBOT: OnceLock<(Arc<Model>, RobotCollision)> = OnceLock::new();
    ROBOT.get_or_init(jvrc1)
}

fn reference_controller() -> Controller {
    let (model, collision) = robot();
    Controller::new(model.clone(), Some(collision), &reference::hierarchy()).unwrap()
}

/// The reason of an `OutOfRange` refusal of `field`.
fn out_of_range(result: Result<(), ControlError>, field: &str) -> String {
    match result {
        Err(ControlError::OutOfRange {
            field: f, reason, ..
        }) if f == field => reason,
        other => panic!("expected {field} out of range, got {other:?}"),
    }
}

#[test]
fn gains_of_1e300_are_refused_with_their_bound() {
    let mut c = reference_controller();
    let reason = out_of_range(c.set_gains("right_hand", &pd(1e300, 20.0)), "stiffness");
    assert!(
        reason.contains("Kp dt^2 + 2 Kd dt must stay below 2")
            && reason.contains("1000 Hz")
            && reason.contains("largest stiffness with this damping: 1960000"),
        "{reason}"
    );
    let reason = out_of_range(c.set_gains("right_hand", &pd(100.0, 1e300)), "damping");
    assert!(
        reason.contains("Kd dt must stay below 1") && reason.contains("largest damping: 1000"),
        "{reason}"
    );
    // Nothing was written.
    assert_eq!(
        c.primitive("right_hand").unwrap().gains.stiffness,
        [100.0; 6]
    );
}

#[test]
fn a_stiffness_unstable_at_1_khz_is_refused_with_the_largest_stable_one() {
    let mut c = reference_controller();
    let reason = out_of_range(c.set_gains("com", &pd(1e6 * 3.0, 20.0)), "stiffness");
    assert!(
        reason.starts_with("stiffness 3000000 is unstable at 1000 Hz"),
        "{reason}"
    );
    // Near the bound, critically damped at 400 rad/s (Kp dt^2 + 2 Kd dt
    // = 1.76): accepted.
    c.set_gains("com", &pd(1.6e5, 800.0)).unwrap();
}

#[test]
fn stiffness_without_damping_is_refused_as_undamped() {
    let mut c = reference_controller();
    let reason = out_of_range(c.set_gains("right_hand", &pd(100.0, 0.0)), "damping");
    assert!(
        reason.contains("undamped")
            && reason.contains("smallest damping with this stiffness: 0.05"),
        "{reason}"
    );
    // Feed-forward only (no stiffness, no damping) and pure damping are fine.
    c.set_gains("right_hand", &pd(0.0, 0.0)).unwrap();
    c.set_gains("right_hand", &pd(0.0, 20.0)).unwrap();
}

#[test]
fn an_impedance_is_checked_over_its_inertia() {
    let (model, collision) = robot();
    let mut spec = reference::hierarchy();
    let hand = &mut spec.levels[3].primitives[0];
    hand.law = Law::Impedance;
    hand.gains = Gains {
        stiffness: [100.0; 6],
        damping: [20.0; 6],
        inertia: [1e-4; 6],
        ..Gains::default()
    };
    let e = Controller::new(model.clone(), Some(collision), &spec).unwrap_err();
    let ControlError::OutOfRange { field, reason, .. } = &e else {
        panic!("{e:?}")
    };
    assert_eq!(*field, "damping", "{e}");
    assert!(reason.contains("over the inertia 0.0001"), "{reason}");
    spec.levels[3].primitives[0].gains.inertia = [1.0; 6];
    Controller::new(model.clone(), Some(collision), &spec).unwrap();
}

#[test]
fn a_force_gain_unstable_in_a_stiff_contact_is_refused() {
    let mut c = reference_controller();
    let g = |force_gain| Gains {
        force_gain,
        ..pd(100.0, 20.0)
    };
    let reason = out_of_range(c.set_gains("right_hand", &g(0.5)), "force_gain");
    assert!(reason.contains("below 0.5"), "{reason}");
    c.set_gains("right_hand", &g(0.4)).unwrap();
}

#[test]
fn every_task_has_a_finite_force_cap_by_default() {
    let c = reference_controller();
    let (model, _) = robot();
    let cap = c.bounds().force;
    assert!((cap - 10.0 * model.total_mass() * GRAVITY).abs() < 1e-9 * cap);
    for p in c.primitives() {
        assert_eq!(p.gains.max_force, cap, "{}", p.name);
    }
    // An infinite max_force written later is the cap too; beyond it is refused.
    let mut c = c;
    c.set_gains(
        "right_hand",
        &Gains {
            max_force: f64::INFINITY,
            ..pd(100.0, 20.0)
        },
    )
    .unwrap();
    assert_eq!(c.primitive("right_hand").unwrap().gains.max_force, cap);
    let reason = out_of_range(
        c.set_gains(
            "right_hand",
            &Gains {
                max_force: 1e300,
                ..pd(100.0, 20.0)
            },
        ),
        "max_force",
    );
    assert!(reason.contains("force cap"), "{reason}");
}

#[test]
fn feed_forwards_velocities_and_forces_of_1e300_are_refused() {
    let mut c = reference_controller();
    let huge = Some([1e300, 0.0, 0.0, 0.0, 0.0, 0.0]);
    for (field, goal) in [
        (
            "velocity",
            Goal {
                velocity: huge,
                ..Goal::default()
            },
        ),
        (
            "acceleration",
            Goal {
                acceleration: huge,
                ..Goal::default()
            },
        ),
        (
            "force",
            Goal {
                force: huge,
                ..Goal::default()
            },
        ),
        (
            "measured_force",
            Goal {
                measured_force: huge,
                ..Goal::default()
            },
        ),
    ] {
        let reason = out_of_range(c.set_goal("right_hand", &goal), field);
        assert!(
            reason.contains("beyond the robot's cap"),
            "{field}: {reason}"
        );
    }
    // The angular rows have caps of their own (rad/s^2 here).
    let b = *c.bounds();
    let angular = Goal {
        acceleration: Some([0.0, 0.0, 0.0, 0.0, 0.0, 1.01 * b.angular_acceleration]),
        ..Goal::default()
    };
    let reason = out_of_range(c.set_goal("right_hand", &angular), "acceleration");
    assert!(
        reason.contains("angular") && reason.contains("rad/s^2"),
        "{reason}"
    );
    // Within the caps: accepted.
    c.set_goal(
        "right_hand",
        &Goal {
            velocity: Some([0.5, 0.0, 0.0, 0.0, 0.0, 1.0]),
            acceleration: Some([2.0 * GRAVITY, 0.0, 0.0, 0.0, 0.0, 10.0]),
            force: Some([0.5 * b.force, 0.0, 0.0, 0.0, 0.0, 0.5 * b.moment]),
            measured_force: Some([10.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            ..Goal::default()
        },
    )
    .unwrap();
}

/// Fuzz finding (goal, seed 1; issue 14 item 6): a centre-of-mass goal at
/// -1e308 m was finite and accepted, and the next cycle's `Kp e`
/// overflowed. Position goals farther than the workspace bound from the
/// world origin are refused naming the bound; goals within it give finite
/// torques.
#[test]
fn a_position_goal_beyond_the_workspace_is_refused_naming_the_bound() {
    let mut c = reference_controller();
    let b = *c.bounds();
    assert_eq!(b.workspace, bounds::WORKSPACE);
    for (name, p) in [
        ("com", [-1e308, 0.0, 0.0]),
        ("com", [1e308, 1e308, 1e308]),
        ("right_hand", [0.0, 0.0, 1.01 * b.workspace]),
    ] {
        let goal = Goal {
            position: Some(p),
            ..Goal::default()
        };
        let reason = out_of_range(c.set_goal(name, &goal), "position");
        assert!(
            reason.contains("workspace bound of 1000 m"),
            "{name}: {reason}"
        );
    }
    // At the bound: accepted, and the cycle's torques are finite.
    let (model, collision) = robot();
    let q = standing(model, collision);
    let v = vec![0.0; model.nv];
    c.set_goal(
        "com",
        &Goal {
            position: Some([-0.999 * b.workspace, 0.0, 0.0]),
            ..Goal::default()
        },
    )
    .unwrap();
    for _ in 0..3 {
        let out = c.update(&q, &v, 1e-3).unwrap();
        assert!(out.torque.iter().all(|t| t.is_finite()), "{:?}", out.torque);
    }
}

#[test]
fn set_period_rechecks_the_gains_and_changes_nothing_on_a_refusal() {
    let mut c = reference_controller();
    assert_eq!(c.period(), DEFAULT_PERIOD);
    // Critically damped at 100 rad/s: stable at 1 kHz, not at 100 Hz.
    c.set_gains("right_hand", &pd(1e4, 200.0)).unwrap();
    let e = c.set_period(0.01).unwrap_err();
    assert!(
        e.to_string().contains("right_hand") && e.to_string().contains("100 Hz"),
        "{e}"
    );
    assert_eq!(c.period(), DEFAULT_PERIOD);
    c.set_gains("right_hand", &pd(100.0, 20.0)).unwrap();
    c.set_period(0.01).unwrap();
    assert_eq!(c.period(), 0.01);
    // The new period is what later writes are checked against.
    let reason = out_of_range(c.set_gains("right_hand", &pd(1e4, 200.0)), "damping");
    assert!(reason.contains("100 Hz"), "{reason}");
    for bad in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(c.set_period(bad).is_err(), "{bad}");
    }
}

/// The scalar closed loop `a = -kp e - kd ė` from `e = 1`, `ė = 0`, for
/// `steps` periods of `dt`: semi-implicit Euler (`zoh` false) or the exact
/// zero-order hold. Returns the largest and the last `|e|`.
fn simulate(kp: f64, kd: f64, dt: f64, zoh: bool, steps: usize) -> (f64, f64) {
    let (mut e, mut v) = (1.0f64, 0.0f64);
    let mut largest = 1.0f64;
    for _ in 0..steps {
        let a = -kp * e - kd * v;
        if zoh {
            e += dt * v + 0.5 * dt * dt * a;
            v += dt * a;
        } else {
            v += dt * a;
            e += dt * v;
        }
        largest = largest.max(e.abs());
    }
    (largest, e.abs())
}

/// The spectral radius of the scalar loop's 2x2 transition matrix.
fn spectral_radius(kp: f64, kd: f64, dt: f64, zoh: bool) -> f64 {
    let (t, d) = if zoh {
        (
            2.0 - kp * dt * dt / 2.0 - kd * dt,
            1.0 - kd * dt + kp * dt * dt / 2.0,
        )
    } else {
        (2.0 - kp * dt * dt - kd * dt, 1.0 - kd * dt)
    };
    let disc = t * t - 4.0 * d;
    if disc >= 0.0 {
        let s = disc.sqrt();
        ((t + s) / 2.0).abs().max(((t - s) / 2.0).abs())
    } else {
        d.sqrt()
    }
}

#[test]
fn the_simulated_loop_of_refused_gains_does_not_decay() {
    // What the bounds refuse is unstable without the margin too.
    let dt = DEFAULT_PERIOD;
    assert!(simulate(5e6, 20.0, dt, false, 1000).0 > 1.0);
    assert!(simulate(100.0, 0.0, dt, true, 1000).0 > 1.0);
    assert!(simulate(100.0, 2.5e3, dt, false, 1000).0 > 1.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn accepted_gains_give_a_decaying_discrete_loop(
        log_kp in 0.0f64..7.0,
        log_kd in -3.0f64..4.0,
        log_dt in -4.0f64..-2.0,
    ) {
        let (kp, kd, dt) = (10f64.powf(log_kp), 10f64.powf(log_kd), 10f64.powf(log_dt));
        let mut c = reference_controller();
        c.set_gains("right_hand", &pd(0.0, 0.0)).unwrap();
        c.set_gains("com", &pd(0.0, 0.0)).unwrap();
        c.set_gains("head", &pd(0.0, 0.0)).unwrap();
        c.set_gains("posture", &pd(0.0, 0.0)).unwrap();
        c.set_gains("joint_limits", &zone(0.05, 0.2, pd(0.0, 0.0))).unwrap();
        c.set_gains("obstacles", &zone(0.05, 0.15, pd(0.0, 0.0))).unwrap();
        prop_assume!(c.set_period(dt).is_ok());
        prop_assume!(c.set_gains("right_hand", &pd(kp, kd)).is_ok());
        for zoh in [false, true] {
            // Stable with the margin: the gains doubled still decay.
            let rho = spectral_radius(GAIN_MARGIN * kp, GAIN_MARGIN * kd, dt, zoh);
            prop_assert!(rho < 1.0, "rho {} (zoh {})", rho, zoh);
            let (largest, last) = simulate(kp, kd, dt, zoh, 1000);
            prop_assert!(last < 1.0 && largest.is_finite() && largest < 10.0,
                "largest {} last {} (zoh {})", largest, last, zoh);
        }
    }
}

/// Fuzz finding (obstacles, seed 14; issue 14 item 6): an obstacle box 2 km
/// across enclosing the robot was accepted. Obstacles beyond the size or
/// workspace bounds (or moving faster than the velocity cap) are refused;
/// one within them that encloses the robot's bodies still gives finite
/// torques (every body point inside, at distances down to minus its
/// radius).
#[test]
fn an_obstacle_enclosing_the_robot_gives_finite_torques_and_oversized_ones_are_refused() {
    use strata_model::spatial::{Mat3, Vec3};
    let mut c = reference_controller();
    let slab = Shape::Box {
        center: Vec3::new(0.0, -0.3, 0.9),
        rotation: Mat3::IDENTITY,
        half_extents: Vec3::new(0.03, 1000.0, 1000.0),
    };
    let huge = Shape::Sphere {
        center: Vec3::new(0.6, -0.74, 0.75),
        radius: 1e300,
    };
    for s in [slab, huge] {
        let reason = out_of_range(c.set_obstacles(&[s], &[]), "shape");
        assert!(reason.contains("obstacle size bound of 100 m"), "{reason}");
    }
    let fast = Shape::Sphere {
        center: Vec3::new(0.6, -0.74, 0.75),
        radius: 0.1,
    };
    let reason = out_of_range(
        c.set_obstacles(&[fast], &[Vec3::new(1e300, 0.0, 0.0)]),
        "velocity",
    );
    assert!(reason.contains("velocity cap"), "{reason}");

    let (model, collision) = robot();
    let q = standing(model, collision);
    let v = vec![0.0; model.nv];
    let enclosing = [
        Shape::Sphere {
            center: Vec3::new(0.0, 0.0, 0.8),
            radius: bounds::MAX_OBSTACLE_SIZE,
        },
        Shape::Box {
            center: Vec3::new(0.0, -0.3, 0.9),
            rotation: Mat3::IDENTITY,
            half_extents: Vec3::new(0.03, 100.0, 100.0),
        },
    ];
    for s in enclosing {
        c.set_obstacles(&[s], &[]).unwrap();
        for _ in 0..3 {
            let out = c.update(&q, &v, 1e-3).unwrap();
            assert!(
                out.torque.iter().all(|t| t.is_finite()),
                "{s:?}: {:?}",
                out.torque
            );
        }
    }
}
