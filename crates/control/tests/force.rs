//! The measured-wrench pipeline (`strata_control::force`): the low-pass
//! follows the analytic first-order response, stale, missing or
//! out-of-order readings are faults, and a task whose sensor fails holds
//! its position, reports the fault once, and gets its law back on rearm.
mod common;
use common::*;
use strata_control::*;

const DT: f64 = 0.001;

fn reading(stamp: f64, fz: f64) -> WrenchReading {
    WrenchReading {
        stamp,
        wrench: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
        point: [0.0; 3],
    }
}

/// A unit step from zero (after a first reading of zero) follows
/// `1 - exp(-2 pi f_c t)` at every sample, whatever the sample spacing.
#[test]
fn the_filter_follows_the_analytic_first_order_step_response() {
    let settings = WrenchFilterSettings {
        cutoff: 10.0,
        max_age: 0.05,
    };
    let mut f = WrenchFilter::new(settings).unwrap();
    f.update(0.0, Some(&reading(0.0, 0.0))).unwrap();
    let mut t = 0.0;
    let mut k = 0;
    while t < 0.3 {
        // Irregular spacing: 1, 2 or 3 ms.
        t += 0.001 * (1 + k % 3) as f64;
        k += 1;
        let y = f.update(t, Some(&reading(t, 1.0))).unwrap()[2];
        let expected = 1.0 - (-std::f64::consts::TAU * 10.0 * t).exp();
        assert!((y - expected).abs() < 1e-12, "t {t}: {y} vs {expected}");
    }
    let group_delay = 1.0 / (std::f64::consts::TAU * 10.0);
    assert!((f.delay() - group_delay).abs() < 1e-12);
}

/// The same stamp twice leaves the filter; a reading older than
/// `max_age` is stale; no reading is missing; a stamp going back is out
/// of order; the filter keeps its value through every fault.
#[test]
fn old_missing_and_out_of_order_readings_are_faults() {
    let settings = WrenchFilterSettings {
        cutoff: 30.0,
        max_age: 0.02,
    };
    let mut f = WrenchFilter::new(settings).unwrap();
    f.update(1.0, Some(&reading(1.0, 5.0))).unwrap();
    let same = f.update(1.01, Some(&reading(1.0, 9.0))).unwrap();
    assert_eq!(same[2], 5.0, "the same stamp is not a new sample");
    assert!((f.delay() - (0.01 + 1.0 / (std::f64::consts::TAU * 30.0))).abs() < 1e-12);
    assert!(matches!(
        f.update(1.03, Some(&reading(1.0, 9.0))),
        Err(SensorFault::Stale { .. })
    ));
    assert_eq!(f.update(1.03, None), Err(SensorFault::Missing));
    assert!(matches!(
        f.update(1.005, Some(&reading(0.999, 9.0))),
        Err(SensorFault::OutOfOrder { .. })
    ));
    assert_eq!(
        f.update(1.03, Some(&reading(1.03, f64::NAN))),
        Err(SensorFault::NonFinite)
    );
    assert_eq!(f.value()[2], 5.0);
    assert!(
        WrenchFilter::new(WrenchFilterSettings {
            cutoff: 0.0,
            max_age: 0.02
        })
        .is_err()
    );
}

fn start() -> Vec<f64> {
    standing_with(&[("L_ELBOW_P", -1.0), ("R_ELBOW_P", -1.0)])
}

/// A hybrid hand task pressing down (force along z) with a sensor that
/// stops: the fault is reported on the one cycle it is seen, the task
/// switches to PD with its goal frozen where the hand was, the hand stays
/// there, and rearming restores the hybrid law.
#[test]
fn a_stale_sensor_makes_a_hybrid_task_hold_its_position_and_report_once() {
    let hybrid = Law::Hybrid {
        force_axes: [false, false, true, false, false, false],
    };
    let task = position("hand", "r_wrist")
        .with_law(hybrid)
        .with_gains(Gains {
            force_gain: 0.2,
            ..gains(100.0, 20.0)
        })
        .with_goal(Goal {
            force: Some([0.0, 0.0, -2.0, 0.0, 0.0, 0.0]),
            ..Goal::default()
        });
    let spec = HierarchySpec {
        options: Options {
            saturate_torques: false,
            ..Options::default()
        },
        ..standing_hierarchy(vec![task])
    };
    let mut sim = ExactSim::new(&spec, start(), DT);
    let mut binding = ForceBinding::new(
        &sim.c,
        "hand",
        "right_wrist",
        WrenchFilterSettings::default(),
    )
    .unwrap();
    assert_eq!(binding.sensor(), "right_wrist");
    let mut faults = Vec::new();
    let mut held_at = None;
    while sim.t < 0.4 {
        // The sensor's last sample is at 0.1 s.
        let stamp = sim.t.min(0.1);
        let r = reading(stamp, 1.5);
        if let Some(fault) = binding.apply(&mut sim.c, sim.t, Some(&r)).unwrap() {
            faults.push((sim.t, fault));
            held_at = Some(sim.c.primitive("hand").unwrap().goal_position());
        }
        sim.step();
    }
    assert_eq!(faults.len(), 1, "{faults:?}");
    let (t_fault, fault) = faults[0];
    assert!(matches!(fault, SensorFault::Stale { .. }), "{fault:?}");
    assert!(
        t_fault > 0.12 && t_fault < 0.122,
        "stale after 20 ms: {t_fault}"
    );
    let hand = sim.c.primitive("hand").unwrap();
    assert_eq!(hand.law, Law::Pd);
    assert_eq!(hand.goal_force(), [0.0; 6]);
    assert_eq!(hand.measured_force(), [0.0; 6]);
    let held = held_at.unwrap();
    let drift = ((hand.state.x[0] - held[0]).powi(2)
        + (hand.state.x[1] - held[1]).powi(2)
        + (hand.state.x[2] - held[2]).powi(2))
    .sqrt();
    assert!(drift < 2e-3, "the hand held within {drift:.2e} m");
    assert_eq!(binding.fault(), Some(fault));
    binding.rearm(&mut sim.c).unwrap();
    assert_eq!(sim.c.primitive("hand").unwrap().law, hybrid);
    assert_eq!(binding.fault(), None);
}

/// A measured force reaches the impedance task as `measured_force`, its
/// moment moved from the sensor's point to the task's point.
#[test]
fn the_reading_reaches_the_task_with_its_moment_at_the_task_point() {
    let task = position("hand", "r_wrist")
        .with_law(Law::Impedance)
        .with_gains(Gains {
            inertia: [2.0; 6],
            ..gains(300.0, 50.0)
        });
    let mut sim = ExactSim::new(&standing_hierarchy(vec![task]), start(), DT);
    sim.step();
    let mut binding =
        ForceBinding::new(&sim.c, "hand", "wrist", WrenchFilterSettings::default()).unwrap();
    let p = sim.c.primitive("hand").unwrap().state.x;
    let r = WrenchReading {
        stamp: sim.t,
        wrench: [0.0, 0.0, 10.0, 0.0, 0.0, 0.0],
        point: [p[0] + 0.1, p[1], p[2]],
    };
    assert_eq!(binding.apply(&mut sim.c, sim.t, Some(&r)).unwrap(), None);
    let f = sim.c.primitive("hand").unwrap().measured_force();
    assert_eq!(f[2], 10.0);
    // (p_sensor - p_task) x f = (0.1, 0, 0) x (0, 0, 10) = (0, -1, 0).
    assert!(
        f[3].abs() < 1e-12 && (f[4] + 1.0).abs() < 1e-9 && f[5].abs() < 1e-12,
        "{f:?}"
    );
}

/// The hybrid law's measured force is the force the task applies, in the
/// sense of its goal force: the opposite of the environment's reading. The
/// law that counts is the task's when the reading is taken (here switched
/// to hybrid at contact, after the binding was made under PD).
#[test]
fn a_hybrid_task_takes_the_opposite_of_the_reading_as_the_force_it_applies() {
    let task = position("hand", "r_wrist").with_gains(gains(100.0, 20.0));
    let mut sim = ExactSim::new(&standing_hierarchy(vec![task]), start(), DT);
    sim.step();
    let mut binding =
        ForceBinding::new(&sim.c, "hand", "wrist", WrenchFilterSettings::default()).unwrap();
    let hybrid = Law::Hybrid {
        force_axes: [true, false, false, false, false, false],
    };
    sim.c.set_law("hand", hybrid).unwrap();
    let p = sim.c.primitive("hand").unwrap().state.x;
    // The wall pushes back on the hand along -x.
    let r = WrenchReading {
        stamp: sim.t,
        wrench: [-20.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        point: [p[0], p[1], p[2]],
    };
    binding.apply(&mut sim.c, sim.t, Some(&r)).unwrap();
    assert_eq!(sim.c.primitive("hand").unwrap().measured_force()[0], 20.0);
}
