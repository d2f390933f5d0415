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
