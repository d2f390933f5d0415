//! The estimate against the simulator's ground truth, with hardware-like
//! sensors (noise, IMU biases; see `common::hardware_like`): standing, a
//! push on the torso, an arm motion. Targets of issue 18: orientation
//! error < 0.5 deg RMS, height error < 5 mm, velocity error < 2 cm/s RMS.

mod common;

use common::*;
use strata_estimate::Settings;

/// Standing 30 s under the standing controller: the errors stay within
/// the targets, the gyroscope bias is found (including its vertical part,
/// through the soles' heading) and both soles are in contact throughout.
#[test]
fn standing_30_s_meets_the_orientation_height_and_velocity_targets() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut stats = Stats::default();
    run(&mut rig, &est, &mut data, 30_000, 0.0, |_| 0.0, &mut stats);
    println!("{}", stats.report("standing 30 s"));
    let e = data.estimate();
    let bias = rig.sim.config().noise.gyroscope_bias;
    let bias_err = (0..3)
        .map(|k| (e.gyro_bias[k] - bias[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    println!(
        "gyro bias estimated {:?}, true {bias:?}, error {bias_err:.2e} rad/s",
        e.gyro_bias
    );
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
    assert!(bias_err < 1e-3, "bias error {bias_err}");
    assert!(e.contacts[..2].iter().all(|c| *c));
}

/// A push on the torso (10 % of the weight, world `+x`, for 0.1 s) 1 s
/// after the start, then 4 s of recovery: the errors stay within the
/// targets over the whole run and the soles stay in contact. The `push`
/// scenario's 13 % topples this joint-PD standing controller (it has no
/// balance task), so the push is the largest it survives.
#[test]
fn a_push_on_the_torso_keeps_the_errors_within_the_targets() {
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let weight = rig.model.total_mass() * 9.81;
    let at = rig.sim.time() + 1.0;
    rig.sim
        .schedule_push(
            "WAIST_R_S",
            [0.10 * weight, 0.0, 0.0],
            [0.0; 3],
            None,
            at,
            0.1,
        )
        .unwrap();
    let mut stats = Stats::default();
    let mut peak_speed = 0.0f64;
    for _ in 0..5000 {
        run(&mut rig, &est, &mut data, 1, 0.0, |_| 0.0, &mut stats);
        let v = &rig.sim.ground_truth().v;
        peak_speed = peak_speed.max(v[0].hypot(v[1]));
    }
    println!(
        "{} (true base speed up to {:.1} cm/s)",
        stats.report("push"),
        1e2 * peak_speed
    );
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
    assert!(data.estimate().contacts[..2].iter().all(|c| *c));
}

/// Both arms raised forward by 1.2 rad (shoulder pitch) and the elbows bent
/// over 1.5 s, held, then lowered: the centre of mass and the base move,
/// the errors stay within the targets.
#[test]
fn an_arm_motion_keeps_the_errors_within_the_targets() {
    let mut rig = Rig::new(hardware_like());
    let mut q_alt = rig.q0.clone();
    for (joint, delta) in [
        ("R_SHOULDER_P", -1.2),
        ("L_SHOULDER_P", -1.2),
        ("R_ELBOW_P", -0.8),
        ("L_ELBOW_P", -0.8),
    ] {
        q_alt[1 + rig.model.dof_index(joint).unwrap()] += delta;
    }
    rig.alt = Some(
        strata_sim::StandingController::new(
            &rig.model,
            &rig.collision,
            &q_alt,
            strata_sim::StandingGains::default(),
        )
        .unwrap(),
    );
    let (est, mut data) = rig.estimator(Settings::default());
    let t0 = rig.sim.time();
    // Up over [0.5, 2] s, held, down over [3.5, 5] s.
    let smooth = |s: f64| {
        let s = s.clamp(0.0, 1.0);
        s * s * (3.0 - 2.0 * s)
    };
    let blend = move |t: f64| {
        let t = t - t0;
        smooth((t - 0.5) / 1.5) - smooth((t - 3.5) / 1.5)
    };
    let mut stats = Stats::default();
    run(&mut rig, &est, &mut data, 6000, 0.0, blend, &mut stats);
    println!("{}", stats.report("arm motion"));
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
}

/// Sensors 5 ms late (`sensor_delay_steps`): the estimate of a sample is
/// compared with the truth of its own instant, kept for the delay; the
/// targets hold (the estimator needs no knowledge of the delay).
#[test]
fn delayed_sensors_meet_the_targets_at_their_own_instant() {
    let delay = 5;
    let mut rig = Rig::new(strata_sim::SimConfig {
        sensor_delay_steps: delay,
        ..hardware_like()
    });
    let (est, mut data) = rig.estimator(Settings::default());
    let mut history = std::collections::VecDeque::new();
    let mut stats = Stats::default();
    for _ in 0..5000 {
        rig.cycle(0.0);
        let truth = rig.sim.ground_truth();
        history.push_back((truth.time, truth.q.clone(), truth.v.clone()));
        let s = rig.hw.read(rig.sim.sensors(), true);
        est.update(&mut data, &s).unwrap();
        let stamp = data.estimate().stamp;
        while history.front().is_some_and(|(t, _, _)| *t < stamp - 1e-9) {
            history.pop_front();
        }
        // The first samples are from before the history starts.
        if let Some((t, q, v)) = history.front()
            && (t - stamp).abs() < 1e-9
        {
            stats.add(&errors(data.estimate(), q, v));
        }
    }
    println!("{}", stats.report("sensors 5 ms late, 5 s"));
    assert!(stats.samples() > 4900.0);
    assert!(stats.orientation_deg() < 0.5);
    assert!(stats.max_height < 5e-3);
    assert!(stats.velocity() < 0.02);
}
