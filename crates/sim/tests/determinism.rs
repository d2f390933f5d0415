//! Same seed and commands: bit-identical trajectories, with everything that
//! draws random numbers or keeps history switched on.

mod common;

use common::*;
use strata_sim::{LinkScale, ModelMismatch, SensorNoise, SimConfig};

fn busy_config(seed: u64) -> SimConfig {
    SimConfig {
        seed,
        noise: SensorNoise {
            joint_position: 1e-4,
            joint_velocity: 1e-3,
            base_position: 1e-4,
            base_orientation: 1e-4,
            base_linear_velocity: 1e-3,
            base_angular_velocity: 1e-3,
            gyroscope: 1e-3,
            accelerometer: 1e-2,
            gyroscope_bias: [1e-3, -2e-3, 5e-4],
            accelerometer_bias: [0.01, 0.0, -0.02],
        },
        sensor_delay_steps: 2,
        joint_friction: Some(0.05),
        mismatch: Some(ModelMismatch {
            random_mass_spread: 0.05,
            random_com_offset: 0.002,
            link_mass_scales: vec![LinkScale {
                link: "WAIST_R_S".into(),
                scale: 1.02,
            }],
            ..ModelMismatch::default()
        }),
        ..SimConfig::default()
    }
}

/// Records q, v and every sensor value of 600 control cycles (noisy, delayed
/// sensors feeding the controller; a push; obstacles moving) as bits.
fn record(seed: u64) -> Vec<u64> {
    let mut s = Standing::new(busy_config(seed), busy_world());
    s.sim
        .push("WAIST_R_S", [30.0, 10.0, 0.0], [0.0, 0.0, 2.0], 0.2)
        .unwrap();
    let mut out = Vec::new();
    for _ in 0..600 {
        s.cycle();
        let m = s.sim.sensors();
        out.extend(s.sim.q().iter().chain(s.sim.v()).map(|x| x.to_bits()));
        out.extend(
            m.q.iter()
                .chain(&m.v)
                .chain(&m.imu.linear_acceleration)
                .chain(&m.imu.angular_velocity)
                .map(|x| x.to_bits()),
        );
        for f in &m.feet {
            out.extend(f.force.iter().chain(&f.torque).map(|x| x.to_bits()));
        }
        for c in s.sim.contacts() {
            out.extend(c.force.iter().chain(&c.point).map(|x| x.to_bits()));
        }
    }
    out
}

#[test]
fn same_seed_and_commands_give_bit_identical_trajectories() {
    let a = record(7);
    let b = record(7);
    assert_eq!(a.len(), b.len());
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert_eq!(first, None, "trajectories differ at value {first:?}");
}

#[test]
fn another_seed_gives_other_noise_and_another_plant() {
    assert_ne!(record(7), record(8));
}
