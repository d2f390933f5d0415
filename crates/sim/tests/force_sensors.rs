//! Force-torque sensors: a wrist sensor measures the external forces on the
//! hand and nothing else, reduced to its frame's origin, with the wrench
//! noise and the sensor delay.

mod common;

use common::*;
use strata_model::Data;
use strata_model::spatial::Vec3;
use strata_sim::{ForceSensor, SimConfig, World, WrenchNoise};

fn wrist() -> Vec<ForceSensor> {
    vec![ForceSensor {
        name: "right_wrist".into(),
        frame: "rhsensor".into(),
    }]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A push at a point of the hand is read back exactly, its moment about the
/// sensor's origin included; a push on the torso is not felt at the wrist.
#[test]
fn a_wrist_sensor_reads_a_push_on_the_hand_and_not_one_on_the_torso() {
    let mut s = Standing::new(SimConfig::default(), World::empty());
    s.sim.set_force_sensors(&wrist()).unwrap();
    assert_eq!(s.sim.force_sensor_index("right_wrist"), Some(0));
    let force = [3.0, -4.0, 5.0];
    let point = [0.0, 0.01, -0.1];
    s.sim
        .schedule_push(
            "R_WRIST_Y_S",
            force,
            [0.0, 0.2, 0.0],
            Some(point),
            0.0,
            0.05,
        )
        .unwrap();
    s.sim
        .schedule_push("WAIST_R_S", [40.0, 0.0, 0.0], [0.0; 3], None, 0.1, 0.05)
        .unwrap();
    let mut data = Data::new(&s.model);
    let hand = s.model.frame_id("R_WRIST_Y_S").unwrap();
    let mut saw_push = 0;
    for _ in 0..200 {
        let t = s.sim.time();
        // The hand where the push acts: at the start of the step.
        strata_model::frames_forward_kinematics(&s.model, &mut data, s.sim.q());
        let r = data.world_from_frame[hand.0].act_point(&Vec3(point)).0;
        s.cycle();
        let w = s.sim.ground_truth().wrenches[0];
        if t < 0.05 {
            let lever = [r[0] - w.point[0], r[1] - w.point[1], r[2] - w.point[2]];
            let m = cross(lever, force);
            for k in 0..3 {
                assert!((w.force[k] - force[k]).abs() < 1e-12, "{w:?}");
                let expected = m[k] + [0.0, 0.2, 0.0][k];
                assert!((w.torque[k] - expected).abs() < 1e-9, "{w:?}");
            }
            saw_push += 1;
        } else {
            assert_eq!(w.force, [0.0; 3], "at {t}");
            assert_eq!(w.torque, [0.0; 3], "at {t}");
        }
    }
    assert_eq!(saw_push, 50);
}

/// A table rising under the hand: the hand's contact forces are what the
/// wrist reads.
#[test]
fn a_wrist_sensor_reads_the_contact_forces_on_the_hand() {
    use strata_sim::{Obstacle, Shape};
    let table = Obstacle::new(
        "table",
        Shape::Box {
            half_extents: [0.1, 0.1, 0.02],
        },
        [0.2, -0.38, 0.655],
    )
    .moving([0.0, 0.0, 0.05], [0.0; 3]);
    let mut s = Standing::new(SimConfig::default(), World::default().with(table));
    s.sim.set_force_sensors(&wrist()).unwrap();
    let hand = s.sim.model().frame_id("R_WRIST_Y_S").unwrap();
    let hand_body = s.sim.model().frames[hand.0].body.unwrap();
    let mut touched = 0;
    for _ in 0..300 {
        s.cycle();
        let mut on_hand = [0.0; 3];
        for c in s.sim.contacts() {
            if c.body == hand_body {
                for k in 0..3 {
                    on_hand[k] += c.force[k];
                }
            }
        }
        let w = s.sim.ground_truth().wrenches[0];
        for k in 0..3 {
            assert!(
                (w.force[k] - on_hand[k]).abs() < 1e-9,
                "{w:?} vs {on_hand:?}"
            );
        }
        if on_hand[2] > 0.1 {
            touched += 1;
        }
    }
    assert!(
        touched > 100,
        "the hand rests on the table ({touched} steps)"
    );
}

/// The measured wrench carries the configured noise and the sensor delay;
/// the ground truth stays exact.
#[test]
fn wrist_readings_are_noisy_and_late_as_configured() {
    let (delay, sigma) = (3, 0.5);
    let config = SimConfig {
        sensor_delay_steps: delay,
        wrench_noise: WrenchNoise {
            force: sigma,
            torque: 0.0,
        },
        seed: 7,
        ..SimConfig::default()
    };
    let mut s = Standing::new(config, World::empty());
    s.sim.set_force_sensors(&wrist()).unwrap();
    s.sim
        .schedule_push("R_WRIST_Y_S", [0.0, 0.0, -10.0], [0.0; 3], None, 0.0, 1.0)
        .unwrap();
    let mut truth = Vec::new();
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    for k in 0..1000 {
        s.cycle();
        let t = s.sim.ground_truth();
        assert_eq!(t.wrenches[0].force, [0.0, 0.0, -10.0]);
        truth.push((t.time, t.wrenches[0].force));
        let m = s.sim.sensors();
        if k >= delay {
            let (time, f) = truth[k - delay];
            assert_eq!(m.time, time);
            for j in 0..3 {
                let e = m.wrenches[0].force[j] - f[j];
                sum += e;
                sum2 += e * e;
                n += 1.0;
            }
            assert_eq!(m.wrenches[0].torque, [0.0; 3]);
        }
    }
    let mean = sum / n;
    let std = (sum2 / n - mean * mean).sqrt();
    assert!(mean.abs() < 0.05, "bias {mean}");
    assert!((std - sigma).abs() < 0.05 * sigma, "std {std}");
}

#[test]
fn a_sensor_on_an_unknown_frame_is_an_error_naming_it() {
    let mut s = Standing::new(SimConfig::default(), World::empty());
    let e = s
        .sim
        .set_force_sensors(&[ForceSensor {
            name: "wrist".into(),
            frame: "no_such_frame".into(),
        }])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no_such_frame") && e.contains("wrist"), "{e}");
}
