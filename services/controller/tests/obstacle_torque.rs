//! How much obstacles updated without a velocity step the torques
//! (issue 16, item 4: "never a jump in torque"), against a smoothly moving
//! one: the
//! sphere of `moving_obstacle.rs` approaches the right forearm at 0.3 m/s,
//! put at 10 Hz without velocity (the loop estimates one and moves it on
//! between updates), against the same sphere put every cycle with its
//! velocity. The largest change of any joint torque from one cycle to the
//! next is compared; the obstacle constraint engages in both. The loop
//! blends each update in over 0.1 s (`realtime::moving`), so the sparse
//! updates step the torques no more than the smooth ones: both measured
//! 2.97 N m. Snapped to each update, the same run stepped them by 7.2 N m.

mod common;

use common::{robot_dir, sim_config};
use strata_controller::realtime::{self, Parts, Sink};
use strata_model::spatial::Vec3;
use strata_model::{Data, LoadedRobot};

struct Null;
impl Sink for Null {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

/// Notes whether the obstacle constraint became active.
#[derive(Default)]
struct Engaged(bool);
impl Sink for Engaged {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        let text = String::from_utf8_lossy(&payload);
        if key.ends_with("/events")
            && text.contains(r#""type":"activation""#)
            && text.contains(r#""primitive":"obstacles""#)
            && text.contains(r#""active":true"#)
        {
            self.0 = true;
        }
    }
}

const SPEED: f64 = 0.3;
const RADIUS: f64 = 0.06;
/// Cycles (1 kHz) of approach, then of standing still.
const APPROACH: usize = 1000;
const HOLD: usize = 300;

/// The shipped `reach` on the in-process simulator, settled 200 cycles;
/// where the sphere's path ends (near the right forearm, as in
/// `moving_obstacle.rs`).
fn start() -> (Parts, Vec3) {
    let mut config = sim_config();
    config.behaviour =
        strata_behaviours::read_behaviour(&robot_dir().join("behaviours/reach.json")).unwrap();
    let mut parts = realtime::split(&config).unwrap();
    for _ in 0..200 {
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let LoadedRobot { model, .. } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let mut data = Data::new(&model);
    let q = parts.host.robot_state().unwrap().q;
    strata_model::frames_forward_kinematics(&model, &mut data, &q);
    let at = |f: &str| data.world_from_frame[model.frame_id(f).unwrap().0].translation;
    let end = at("R_ELBOW_P_S") + Vec3::new(0.0, -0.1, -0.05);
    (parts, end)
}

/// Runs the approach with an update every `every` cycles (with the
/// velocity when `give_velocity`): the largest per-cycle change of a joint
/// torque (N m), and whether the obstacle constraint engaged.
fn largest_torque_step(every: usize, give_velocity: bool) -> (f64, bool) {
    let (mut parts, end) = start();
    let begin = end - Vec3::new(0.0, SPEED * APPROACH as f64 * 1e-3, 0.0);
    let mut last: Option<Vec<f64>> = None;
    let mut largest: f64 = 0.0;
    let mut engaged = Engaged::default();
    for k in 0..APPROACH + HOLD {
        if k % every == 0 {
            let t = (k.min(APPROACH) as f64) * 1e-3;
            let c = begin + Vec3::new(0.0, SPEED * t, 0.0);
            let mut sphere = serde_json::json!({"type": "sphere", "center": c.0, "radius": RADIUS});
            if give_velocity {
                let v = if k < APPROACH { SPEED } else { 0.0 };
                sphere["velocity"] = serde_json::json!([0.0, v, 0.0]);
            }
            let body = serde_json::to_vec(&serde_json::json!([sphere])).unwrap();
            parts.host.obstacles(&body).unwrap();
        }
        parts.rt.cycle();
        parts.host.drain(&mut engaged);
        let tau = parts.rt.torque().to_vec();
        if let Some(prev) = &last {
            let step = tau
                .iter()
                .zip(prev)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            largest = largest.max(step);
        }
        last = Some(tau);
    }
    (largest, engaged.0)
}

#[test]
fn an_obstacle_updated_at_10_hz_without_velocity_steps_the_torques_no_more_than_a_smooth_one() {
    let (smooth, engaged_smooth) = largest_torque_step(1, true);
    let (sparse, engaged_sparse) = largest_torque_step(100, false);
    println!("largest torque step: smooth {smooth:.3} N m, 10 Hz without velocity {sparse:.3} N m");
    assert!(
        engaged_smooth && engaged_sparse,
        "the obstacle constraint never engaged"
    );
    // Measured: 2.97 N m for both; 7.23 N m at 10 Hz before updates were
    // blended in.
    assert!(
        sparse < 1.1 * smooth,
        "10 Hz updates stepped a torque by {sparse} N m, against {smooth} N m when smooth"
    );
}
