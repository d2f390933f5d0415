//! The simulator node over a real Zenoh session on loopback: it publishes
//! states, applies valid torque commands, refuses bad ones and holds the
//! robot up on its own when no controller commands it.

use std::path::PathBuf;
use std::time::Duration;

use strata_behaviours::ModelCheck;
use strata_schemas::keys::{self, Id};
use strata_schemas::{CommandMode, CommandMsg, RobotStateMsg};
use strata_simulator::{SimulatorConfig, start};
use strata_testkit::net::{TIMEOUT, bounded, pair, within};
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

fn robot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")
}

fn jvrc1() -> Id {
    Id::new("jvrc1").unwrap()
}

fn config(real_time: bool) -> SimulatorConfig {
    let mut c = SimulatorConfig::new(jvrc1(), robot_dir());
    c.real_time = real_time;
    c
}

/// Two loopback peers: one for the node and a client subscribed to JVRC-1's
/// states.
async fn node_and_client() -> (Session, Session, Subscriber<FifoChannelHandler<Sample>>) {
    let (node, client) = pair().await;
    let states = client
        .declare_subscriber(keys::state(&jvrc1()))
        .await
        .unwrap();
    (node, client, states)
}

/// Receives states until `pred` holds for one (or the timeout expires).
async fn wait_state(
    states: &FifoChannelHandler<Sample>,
    mut pred: impl FnMut(&RobotStateMsg) -> bool,
) -> RobotStateMsg {
    bounded(TIMEOUT, "a matching state", async {
        loop {
            let sample = states.recv_async().await.unwrap();
            let msg: RobotStateMsg =
                strata_schemas::from_json_slice(&sample.payload().to_bytes()).unwrap();
            if pred(&msg) {
                return msg;
            }
        }
    })
    .await
}

#[tokio::test(flavor = "multi_thread")]
async fn publishes_states_that_follow_the_model_conventions_and_holds_the_robot_up() {
    let (node, _client, states) = node_and_client().await;
    let sim = start(node, config(false)).await.unwrap();
    let first = wait_state(&states, |_| true).await;
    let model = strata_model::LoadedRobot::load(&robot_dir(), jvrc1().as_str())
        .unwrap()
        .model;
    first.validate(&model).unwrap();
    let names: Vec<&str> = first
        .contact_forces
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["left_foot", "right_foot", "right_wrist", "left_wrist"],
        "one wrench per sole, then per force sensor"
    );
    let z0 = first.q[2];
    // No controller: the simulator's own safe hold keeps it standing.
    let later = wait_state(&states, |s| s.stamp > 1.0).await;
    assert!(
        (later.q[2] - z0).abs() < 0.02,
        "base height {} -> {}",
        z0,
        later.q[2]
    );
    let support: f64 = later.contact_forces[..2].iter().map(|c| c.wrench[2]).sum();
    assert!(
        support > 0.9 * model.total_mass() * 9.81,
        "feet carry {support} N"
    );
    let stats = sim.shutdown().unwrap();
    assert!(stats.held_steps >= 1000, "{stats:?}");
    assert_eq!(stats.commands, 0);
}

#[tokio::test(flavor = "multi_thread")]
async fn applies_valid_torque_commands_and_refuses_bad_ones() {
    let (node, client, states) = node_and_client().await;
    let commands = client
        .declare_publisher(keys::command(&jvrc1()))
        .await
        .unwrap();
    let sim = start(node, config(true)).await.unwrap();
    let state = wait_state(&states, |_| true).await;
    let na = state.v.len() - 6;
    within(async {
        while !commands.matching_status().await.unwrap().matching() {
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await;
    let bad = [
        "{not json".to_string(),
        r#"{"stamp":0,"mode":"torque","tau":[1,2]}"#.to_string(),
        r#"{"stamp":0,"mode":"torque","tau":[],"extra":1}"#.to_string(),
        r#"{"stamp":0,"mode":"warp"}"#.to_string(),
    ];
    for b in &bad {
        commands.put(b.as_bytes()).await.unwrap();
    }
    let zero = CommandMsg {
        stamp: state.stamp,
        mode: CommandMode::Torque,
        tau: vec![0.0; na],
        dof_names: None,
    };
    commands
        .put(serde_json::to_vec(&zero).unwrap())
        .await
        .unwrap();
    bounded(TIMEOUT, "the commands to be counted", async {
        loop {
            let s = sim.stats();
            if s.commands >= 1 && s.rejected_commands >= bad.len() as u64 {
                return;
            }
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    })
    .await;
    let stats = sim.shutdown().unwrap();
    assert_eq!(stats.rejected_commands, bad.len() as u64);
    assert_eq!(stats.commands, 1);
}

#[tokio::test(flavor = "multi_thread")]
async fn a_hardware_like_node_publishes_the_joints_the_imu_and_sensor_axes_wrenches_not_the_base() {
    let (node, _client, states) = node_and_client().await;
    let mut c = config(false);
    c.hardware_like = true;
    c.sim = c.sim.with_hardware_sensors();
    let sim = start(node, c).await.unwrap();
    let model = strata_model::LoadedRobot::load(&robot_dir(), jvrc1().as_str())
        .unwrap()
        .model;
    let later = wait_state(&states, |s| s.stamp > 0.5).await;
    use strata_behaviours::StateShape;
    assert!(later.is_hardware_shaped(&model), "{} values", later.q.len());
    later.validate(&model).unwrap();
    assert_eq!(later.v.len(), model.nv - 6);
    let imu = later.imu.expect("the IMU");
    assert!((imu.linear_acceleration[2] - 9.81).abs() < 0.5, "{imu:?}");
    let names: Vec<&str> = later
        .contact_forces
        .iter()
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(
        names,
        ["left_foot", "right_foot", "right_wrist", "left_wrist"]
    );
    assert!(
        later
            .contact_forces
            .iter()
            .all(|c| c.axes == strata_schemas::WrenchAxes::Sensor)
    );
    // Standing: the soles carry the weight along their own z.
    let support: f64 = later.contact_forces[..2].iter().map(|c| c.wrench[2]).sum();
    let weight = model.total_mass() * 9.81;
    assert!(
        (support - weight).abs() < 0.1 * weight,
        "{support} N of {weight} N"
    );
    sim.shutdown().unwrap();
}
