//! Drift of the base estimate over 60 s of standing (issue 18): JVRC-1
//! under the simulator's standing controller, hardware-like sensors (the
//! tests' noise and IMU biases), the estimator started on the ground.
//! Prints the errors against ground truth every 10 s and the drift of
//! each coordinate at the end.
//!
//! `cargo run -p strata-estimate --example standing_drift --locked [seconds]`

#[path = "../tests/common/mod.rs"]
mod common;

use common::*;
use strata_estimate::Settings;

fn main() {
    let seconds: f64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(60.0);
    let mut rig = Rig::new(hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let truth = rig.sim.ground_truth();
    let start = errors(data.estimate(), &truth.q, &truth.v);
    let t0 = rig.sim.time();
    let mut all = Stats::default();
    let blocks = (seconds / 10.0).ceil() as usize;
    for b in 0..blocks {
        let mut block = Stats::default();
        let steps = ((seconds - 10.0 * b as f64).min(10.0) * 1000.0).round() as usize;
        run(&mut rig, &est, &mut data, steps, 0.0, |_| 0.0, &mut block);
        all.merge(&block);
        println!(
            "{}",
            block.report(&format!("{:>4.0} s", rig.sim.time() - t0))
        );
    }
    let truth = rig.sim.ground_truth();
    let end = errors(data.estimate(), &truth.q, &truth.v);
    let yaw_drift = yaw(&quat(&data.estimate().base_pose)) - yaw(&quat(&truth.q));
    println!("{}", all.report(&format!("whole {seconds} s")));
    println!(
        "drift over {seconds} s: x {:+.2} mm, y {:+.2} mm, z {:+.2} mm, yaw {:+.4} deg; orientation error at the end {:.3} deg",
        1e3 * (end.position[0] - start.position[0]),
        1e3 * (end.position[1] - start.position[1]),
        1e3 * (end.position[2] - start.position[2]),
        yaw_drift.to_degrees(),
        end.orientation.to_degrees(),
    );
}
