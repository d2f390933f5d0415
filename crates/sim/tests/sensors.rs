//! What the simulated robot measures: IMU, foot wrenches, noise, delay.

mod common;

use common::*;
use strata_sim::{SensorNoise, SimConfig, Simulator, World};

/// Standing still, the accelerometer reads +g up (specific force) and the
/// gyroscope zero; the foot wrenches carry the weight, with the moments about
/// the sole centres that put the centre of pressure inside the soles.
#[test]
fn standing_imu_reads_gravity_and_feet_carry_the_weight() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    for _ in 0..500 {
        s.cycle();
    }
    let m = s.sim.sensors();
    let (a, w) = (m.imu.linear_acceleration, m.imu.angular_velocity);
    println!(
        "standing IMU: accel {a:.6?} m/s^2, gyro {w:?} rad/s, t = {}",
        m.time
    );
    assert!((a[2] - 9.81).abs() < 1e-3 && a[0].abs() < 1e-3 && a[1].abs() < 1e-3);
    assert!(norm(&w) < 1e-4);
    assert!((m.time - 0.5).abs() < 1e-12);
    let weight = s.model.total_mass() * 9.81;
    assert!((m.total_foot_force()[2] - weight).abs() < 1e-3 * weight);
    let c = s.collision.sole("left_foot").unwrap();
    for f in &m.feet {
        // Centre of pressure relative to the sole centre: (-my, mx) / fz.
        let (cx, cy) = (-f.torque[1] / f.force[2], f.torque[0] / f.force[2]);
        assert!(
            cx.abs() < c.half_extents[0] && cy.abs() < c.half_extents[1],
            "CoP ({cx}, {cy})"
        );
        assert_eq!(f.active_corners, 4);
    }
}

/// Falling freely (no ground, no torques), the accelerometer reads zero.
#[test]
fn free_falling_imu_reads_no_specific_force() {
    let (model, collision) = jvrc1();
    let mut sim = Simulator::new(&model, &collision, World::empty(), SimConfig::default()).unwrap();
    let q = collision.standing_configuration(&model).unwrap();
    sim.set_state(&q, &vec![0.0; model.nv]).unwrap();
    let tau = vec![0.0; sim.n_actuated()];
    for _ in 0..100 {
        sim.step(&tau).unwrap();
    }
    let a = sim.sensors().imu.linear_acceleration;
    println!("free fall IMU accel {a:?}");
    assert!(norm(&a) < 1e-6);
}

/// Joint-position noise has the configured standard deviation and no bias;
/// ground truth stays exact.
#[test]
fn joint_noise_has_the_configured_standard_deviation() {
    let sigma = 2e-3;
    let config = SimConfig {
        noise: SensorNoise {
            joint_position: sigma,
            ..SensorNoise::default()
        },
        seed: 3,
        ..SimConfig::default()
    };
    let mut s = Standing::new(config, World::default());
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..1000 {
        s.cycle();
        let m = s.sim.sensors();
        let t = s.sim.ground_truth();
        for k in 7..m.q.len() {
            let e = m.q[k] - t.q[k];
            sum += e;
            sum2 += e * e;
            n += 1.0;
        }
        assert_eq!(&t.q[..], s.sim.q());
    }
    let (mean, sd) = (sum / n, (sum2 / n - (sum / n).powi(2)).sqrt());
    println!(
        "joint position noise over {n} samples: mean {mean:.2e}, sd {sd:.4e} (configured {sigma:e})"
    );
    assert!(mean.abs() < 3.0 * sigma / n.sqrt() * 2.0);
    assert!((sd - sigma).abs() < 0.01 * sigma);
}

/// With a delay of N steps, `sensors()` is the ground truth of N steps ago.
#[test]
fn delayed_sensors_are_the_ground_truth_of_n_steps_ago() {
    let delay = 5;
    let mut s = Standing::new(
        SimConfig {
            sensor_delay_steps: delay,
            ..SimConfig::default()
        },
        World::default(),
    );
    s.sim
        .push("WAIST_R_S", [30.0, 0.0, 0.0], [0.0; 3], 0.05)
        .unwrap();
    let mut history: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for k in 0..200 {
        s.cycle();
        let t = s.sim.ground_truth();
        history.push((t.time, t.q.clone(), t.imu.linear_acceleration.to_vec()));
        let m = s.sim.sensors();
        if k >= delay {
            let (time, q, acc) = &history[k - delay];
            assert_eq!(m.time, *time);
            assert_eq!(&m.q, q);
            assert_eq!(&m.imu.linear_acceleration[..], &acc[..]);
        } else {
            assert_eq!(
                m.time, 0.0,
                "before N steps the initial measurement is repeated"
            );
        }
    }
}

/// With noise and a delay, `measured_truth()` is the ground truth of the
/// instant `sensors()` were measured: same time, the true state of N steps
/// ago, not the noisy one.
#[test]
fn the_measured_truth_is_the_noiseless_truth_of_the_sensors_instant() {
    let delay = 2;
    let mut s = Standing::new(
        SimConfig {
            sensor_delay_steps: delay,
            ..SimConfig::default()
        }
        .with_hardware_sensors(),
        World::default(),
    );
    let mut history: Vec<(f64, Vec<f64>, Vec<f64>)> = Vec::new();
    for k in 0..50 {
        s.cycle();
        let t = s.sim.ground_truth();
        history.push((t.time, t.q.clone(), t.v.clone()));
        let (measured, noisy) = (s.sim.measured_truth(), s.sim.sensors());
        assert_eq!(measured.time, noisy.time);
        if k >= delay {
            let (time, q, v) = &history[k - delay];
            assert_eq!(measured.time, *time);
            assert_eq!((&measured.q, &measured.v), (q, v));
            assert_ne!(&noisy.q, q, "the sensors are noisy");
        }
    }
}

/// The IMU biases are constant offsets on the noisy readings and leave
/// the noise stream unchanged: the same seed with and without them differs
/// by exactly the bias in every IMU reading, and in nothing else.
#[test]
fn imu_biases_offset_the_readings_and_leave_the_noise_stream_unchanged() {
    let noise = SensorNoise {
        joint_position: 1e-4,
        gyroscope: 1e-3,
        accelerometer: 1e-2,
        ..SensorNoise::default()
    };
    let biased = SensorNoise {
        gyroscope_bias: [0.01, -0.02, 0.03],
        accelerometer_bias: [0.1, 0.2, -0.3],
        ..noise
    };
    let mut runs = [noise, biased].map(|noise| {
        Standing::new(
            SimConfig {
                noise,
                seed: 3,
                ..SimConfig::default()
            },
            World::default(),
        )
    });
    for _ in 0..50 {
        let [a, b] = &mut runs;
        a.cycle();
        b.cycle();
        let (a, b) = (a.sim.sensors(), b.sim.sensors());
        assert_eq!(a.q, b.q);
        for k in 0..3 {
            let dw = b.imu.angular_velocity[k] - a.imu.angular_velocity[k];
            let da = b.imu.linear_acceleration[k] - a.imu.linear_acceleration[k];
            assert!((dw - biased.gyroscope_bias[k]).abs() < 1e-12);
            assert!((da - biased.accelerometer_bias[k]).abs() < 1e-12);
        }
    }
}

/// The foot wrenches in the soles' own axes (`feet_local`) are the world
/// ones rotated by each sole link's orientation, in the truth and in the
/// noisy, late measurements alike (the same noise, drawn once); standing,
/// the soles' normals carry the weight.
#[test]
fn sole_wrenches_in_the_soles_axes_are_the_world_wrenches_rotated_into_them() {
    let config = SimConfig::default().with_hardware_sensors();
    let delay = config.sensor_delay_steps;
    let mut s = Standing::new(config, World::default());
    let mut data = strata_model::Data::new(&s.model);
    let links: Vec<_> = s
        .collision
        .soles
        .iter()
        .map(|sole| s.model.frame_id(&sole.link).unwrap())
        .collect();
    // Sole orientations of the configurations the contacts were found in:
    // the truth's `q` before each step.
    let mut before: Vec<Vec<f64>> = Vec::new();
    for _ in 0..300 {
        before.push(s.sim.q().to_vec());
        s.cycle();
    }
    let check = |m: &strata_sim::Sensors, q: &[f64], data: &mut strata_model::Data| {
        strata_model::frames_forward_kinematics(&s.model, data, q);
        for ((w, local), link) in m.feet.iter().zip(&m.feet_local).zip(&links) {
            let r = data.world_from_frame[link.0].rotation;
            for (world, local) in [(w.force, local.force), (w.torque, local.torque)] {
                let expected = r.tr_mul_vec(&strata_model::spatial::Vec3(world)).0;
                for k in 0..3 {
                    assert!(
                        (local[k] - expected[k]).abs() < 1e-9,
                        "{local:?} against {expected:?}"
                    );
                }
            }
        }
    };
    let n = before.len();
    check(s.sim.ground_truth(), &before[n - 1], &mut data);
    check(s.sim.sensors(), &before[n - 1 - delay], &mut data);
    let weight = s.model.total_mass() * 9.81;
    let normal: f64 = s.sim.sensors().feet_local.iter().map(|f| f.force[2]).sum();
    assert!((normal - weight).abs() < 0.02 * weight, "{normal} N");
}
