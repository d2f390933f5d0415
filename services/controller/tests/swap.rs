//! A behaviour swap on the running loop blends the torques (README: "so
//! torques do not step"): on the in-process simulator with the simulated
//! clock, the largest per-cycle torque change across the swap is a small
//! fraction of the same swap done at once.
mod common;

use std::time::Duration;

use common::*;
use strata_controller::realtime::{self, CycleStatus, Sink};
use strata_schemas::keys::{self, Id};
use strata_schemas::{PrimitiveStateMsg, from_json_slice};

/// Cycles run before the swap, for the robot to settle.
const SETTLE: usize = 300;
/// Cycles measured from the swap on (longer than the 0.2 s blend).
const WINDOW: usize = 300;

/// Keeps the last published position of one primitive.
struct LastPosition {
    key: String,
    position: Vec<f64>,
}

impl Sink for LastPosition {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        if key == self.key {
            let s: PrimitiveStateMsg = from_json_slice(&payload).unwrap();
            self.position = s.position;
        }
    }
}

/// The largest change of any actuated joint's torque from one cycle to the
/// next (N m) over the swap from `reach` holding the hand to `reach` with a
/// hand goal 3.6 cm away, the controller blending swaps over `blend_time`.
fn largest_step_across_a_swap(blend_time: Duration) -> f64 {
    let mut config = sim_config();
    config.blend_time = blend_time;
    let mut parts = realtime::split(&config).unwrap();
    let hand = Id::new("right_hand").unwrap();
    let mut sink = LastPosition {
        key: keys::primitive_state(&robot(), &hand),
        position: Vec::new(),
    };
    for _ in 0..SETTLE {
        assert_eq!(parts.rt.cycle(), CycleStatus::Running);
        parts.host.drain(&mut sink);
    }
    let p = &sink.position;
    let mut spec = reach();
    spec.name = "reach_step".into();
    let primitive = spec
        .levels
        .iter_mut()
        .flat_map(|l| &mut l.primitives)
        .find(|m| m.name == hand.as_str())
        .unwrap();
    primitive.goal.position = Some([p[0] + 0.03, p[1], p[2] + 0.02]);
    let body = serde_json::to_vec(&spec).unwrap();
    let prepared = parts.host.preparer().prepare(&body).unwrap();
    parts.host.install(prepared).unwrap();
    let mut previous = parts.rt.torque().to_vec();
    let mut largest: f64 = 0.0;
    for _ in 0..WINDOW {
        assert_eq!(parts.rt.cycle(), CycleStatus::Running);
        parts.host.drain(&mut sink);
        let tau = parts.rt.torque();
        for (t, p) in tau.iter().zip(&previous) {
            largest = largest.max((t - p).abs());
        }
        previous.copy_from_slice(tau);
    }
    assert!(parts.rt.stats().commanding, "the loop still commands");
    largest
}

#[test]
fn a_behaviour_swap_on_the_running_loop_blends_the_torque_step_away() {
    let instant = largest_step_across_a_swap(Duration::ZERO);
    let blended = largest_step_across_a_swap(sim_config().blend_time);
    println!(
        "largest per-cycle torque step across the swap: instant {instant:.3} N m, blended over 0.2 s {blended:.3} N m"
    );
    assert!(instant > 1.0, "the instant swap steps ({instant} N m)");
    assert!(
        blended < 0.05 * instant,
        "blended {blended} N m vs instant {instant} N m"
    );
}
