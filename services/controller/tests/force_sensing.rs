//! Force sensing over the wire (paper Eq. 13): the right hand presses on a
//! table under the hybrid law, reading the right wrist's force sensor, and
//! the force goal put on `strata/<robot>/primitives/right_hand/goal` is
//! the force the hand delivers; a sensor that gives no reading makes the
//! hand hold and is reported once.

mod common;

use std::time::Duration;

use serde_json::{Value, json};
use strata_model::spatial::Vec3;
use strata_model::{Data, LoadedRobot};
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    BehaviourSpec, CommandMode, CommandMsg, EventMsg, PrimitiveInfo, PrimitiveStateMsg,
    RobotStateMsg, from_json_slice,
};

use common::{controller, get, robot, robot_dir, sim_config, subscribe, within};
use strata_controller::Backend;

/// Seconds of loop time a force goal is given to settle.
const SETTLE: f64 = 1.5;

/// The lowest point of the right hand's capsule where the in-process
/// simulator stands the robot (m, world).
fn hand_bottom() -> Vec3 {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let q = standing_state(&sim_config()).q;
    let mut data = Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut data, &q);
    let c = collision
        .capsules
        .iter()
        .find(|c| c.name == "right_hand")
        .unwrap();
    let x = data.world_from_frame[model.frame_id(&c.link).unwrap().0];
    let (a, b) = (x.act_point(&Vec3(c.a)), x.act_point(&Vec3(c.b)));
    let low = if a.z() < b.z() { a } else { b };
    low - Vec3::new(0.0, 0.0, c.radius)
}

/// The shipped `reach` with its right hand pressing down under the hybrid
/// law (force along world `z`, read from the right wrist's sensor) with
/// the force goal `press` (N, the force the hand applies), and no obstacle
/// constraint; with a table under the hand, top 1 mm above the capsule's
/// lowest point.
fn press(press: f64) -> BehaviourSpec {
    let shipped = std::fs::read(robot_dir().join("behaviours/reach.json")).unwrap();
    let mut v: Value = serde_json::from_slice(&shipped).unwrap();
    let constraints = v["levels"][1]["primitives"].as_array_mut().unwrap();
    constraints.retain(|p| p["name"] != "obstacles");
    let hand = v["levels"][3]["primitives"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|p| p["name"] == "right_hand")
        .unwrap();
    hand["law"] = json!({"hybrid": {"force_axes": [false, false, true, false, false, false]}});
    hand["sensor"] = json!("right_wrist");
    hand["gains"]["max_force"] = json!(60.0);
    hand["gains"]["force_gain"] = json!(0.3);
    hand["goal"] = json!({"force": [0.0, 0.0, -press]});
    let bottom = hand_bottom();
    let half = 0.05;
    v["obstacles"] = json!([{
        "type": "box",
        "center": [bottom.x(), bottom.y(), bottom.z() + 0.001 - half],
        "half_extents": [0.06, 0.06, half],
    }]);
    from_json_slice(&serde_json::to_vec(&v).unwrap()).unwrap()
}

/// The right hand's states, as `(loop time, measured upward force)`.
async fn hand_force(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> (f64, f64) {
    loop {
        let s = within(sub.recv_async()).await.unwrap();
        let msg: PrimitiveStateMsg = from_json_slice(&s.payload().to_bytes()).unwrap();
        if let Some(w) = msg.wrench {
            return (msg.stamp, w[2]);
        }
    }
}

/// The measured force averaged over the last half of `SETTLE` s of loop
/// time from `from` on.
async fn settled_force(
    sub: &zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    from: f64,
) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    loop {
        let (t, f) = hand_force(sub).await;
        if t - from > SETTLE {
            return sum / n as f64;
        }
        if t - from > SETTLE / 2.0 {
            sum += f;
            n += 1;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_force_goal_changed_over_zenoh_is_the_force_the_hand_delivers_on_the_table() {
    let mut config = sim_config();
    config.behaviour = press(5.0);
    let (handle, _a, b) = controller(config).await;
    let hand = Id::new("right_hand").unwrap();
    let states = subscribe(&b, keys::primitive_state(&robot(), &hand)).await;
    let (t0, _) = hand_force(&states).await;
    let first = settled_force(&states, t0).await;
    assert!((first - 5.0).abs() < 1.0, "pressing with 5 N: {first:.2} N");

    let goal = json!({"force": [0.0, 0.0, -15.0]}).to_string();
    within(b.put(keys::goal(&robot(), &hand), goal))
        .await
        .unwrap();
    let (t1, _) = hand_force(&states).await;
    let second = settled_force(&states, t1).await;
    assert!(
        (second - 15.0).abs() < 1.0,
        "pressing with 15 N: {second:.2} N"
    );
    handle.shutdown().await;
}

/// JVRC-1 standing, as a driver without the wrist sensors would send it.
fn standing_state(config: &strata_controller::ControllerConfig) -> RobotStateMsg {
    struct Null;
    impl strata_controller::realtime::Sink for Null {
        fn put(&mut self, _: &str, _: Vec<u8>) {}
    }
    let mut parts = strata_controller::realtime::split(config).unwrap();
    parts.rt.cycle();
    parts.host.drain(&mut Null);
    let mut state = parts.host.robot_state().unwrap();
    state.contact_forces.clear();
    state
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sensor_missing_from_the_robot_state_is_reported_once_and_the_hand_holds() {
    let mut config = sim_config();
    config.behaviour = press(5.0);
    let state = standing_state(&config);
    config.backend = Backend::External;
    let (handle, _a, b) = controller(config).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let commands = subscribe(&b, keys::command(&robot())).await;
    let publisher = b.clone();
    let robot_task = tokio::spawn(async move {
        let mut state = state;
        for _ in 0..600 {
            state.stamp += 0.001;
            let _ = publisher
                .put(keys::state(&robot()), serde_json::to_vec(&state).unwrap())
                .await;
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
    });
    let mut faults = Vec::new();
    let mut torques = 0;
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    while !robot_task.is_finished() && tokio::time::Instant::now() < deadline {
        tokio::select! {
            Ok(s) = events.recv_async() => {
                if let Ok(EventMsg::Sensor { primitive, sensor, reason, .. }) =
                    from_json_slice(&s.payload().to_bytes())
                {
                    faults.push((primitive, sensor, reason));
                }
            }
            Ok(s) = commands.recv_async() => {
                let c: CommandMsg = from_json_slice(&s.payload().to_bytes()).unwrap();
                if c.mode == CommandMode::Torque {
                    torques += 1;
                }
            }
            _ = tokio::time::sleep(Duration::from_millis(50)) => {}
        }
    }
    assert_eq!(faults.len(), 1, "{faults:?}");
    let (primitive, sensor, reason) = &faults[0];
    assert_eq!(
        (primitive.as_str(), sensor.as_str()),
        ("right_hand", "right_wrist")
    );
    assert!(reason.contains("no reading"), "{reason}");
    assert!(torques > 0, "the controller stopped commanding torques");
    // The listing shows the hold: where the hand is, pressing with nothing.
    let body = get(&b, &keys::primitives(&robot()), None).await.unwrap();
    let list: Vec<PrimitiveInfo> = from_json_slice(&body).unwrap();
    let goal = &list.iter().find(|p| p.name == "right_hand").unwrap().goal;
    let force = goal.force.clone().unwrap_or_default();
    assert!(force.iter().all(|f| *f == 0.0), "still pressing: {force:?}");
    assert!(goal.position.is_some(), "the hand holds no position");
    handle.shutdown().await;
}
