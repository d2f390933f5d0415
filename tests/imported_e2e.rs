//! End-to-end on robots that are not JVRC-1 (issue 12): a humanoid
//! imported from its published URDF (Unitree G1) and the shipped imported
//! arm (xArm 7, fixed base), each run by the controller and the supervisor
//! that `strata up` starts: `reach` activated over HTTP, a hand goal put
//! over Zenoh, the hand there within 1 cm, the humanoid still standing.
//! Times are the controller's simulated clock.
//!
//! G1 comes from the pinned PyPI package example-robot-data 6.0.0
//! (`strata_testkit::published`, fetched once per machine); its test is
//! skipped, saying why, only when the package index cannot be reached.
mod common;

use common::*;
use strata_import::{ImportOptions, import};
use strata_schemas::PrimitiveStateMsg;
use strata_testkit::net::RobotKeys;
use strata_testkit::published;

/// How far the hand is moved (world, m): a few centimetres forward and up,
/// about a tenth of either robot's arm.
const STEP: [f64; 3] = [0.03, 0.0, 0.02];

/// Activates `reach` on `robot` and moves its hand primitive `hand` by
/// [`STEP`]; returns the first and the reached state of the hand. The hand
/// must be there within 1 cm in 3 s.
async fn step_hand(
    system: &System,
    robot: &str,
    hand: &str,
) -> (PrimitiveStateMsg, PrimitiveStateMsg) {
    let keys = RobotKeys::new(robot);
    let (status, body) = system.activate(robot, "reach").await;
    assert_eq!(status, 200, "{body}");
    let states = system.states(&keys.primitive_state(hand)).await;
    let first = states.next_where("the hand's state", |s| s.rows == 3).await;
    assert!(first.feasible, "the hand is feasible at rest: {first:?}");
    let p = &first.position;
    let target = [p[0] + STEP[0], p[1] + STEP[1], p[2] + STEP[2]];
    system
        .put(&keys.goal(hand), &serde_json::json!({ "position": target }))
        .await;
    let sent = first.stamp;
    let reached = states
        .next_where("the hand at its goal", |s| {
            distance(&s.position, &target) < 0.01 || s.stamp > sent + 3.0
        })
        .await;
    assert!(
        distance(&reached.position, &target) < 0.01,
        "{robot}: hand {:.4} m from its goal after {:.2} s",
        distance(&reached.position, &target),
        reached.stamp - sent
    );
    (first, reached)
}

#[tokio::test(flavor = "multi_thread")]
async fn an_imported_g1_stands_and_reaches_under_the_supervisor() {
    let Some(data) = published::example_robot_data(&["g1_description"]) else {
        return;
    };
    let robots = tempfile::tempdir().unwrap();
    import(&ImportOptions {
        urdf: data.join("g1_description/urdf/g1_29dof_rev_1_0.urdf"),
        id: Some("g1".into()),
        out: robots.path().to_path_buf(),
        ..ImportOptions::default()
    })
    .unwrap();
    let system = System::start(robots.path(), &["g1"]).await;
    let hip = system
        .states(&RobotKeys::new("g1").primitive_state("hip"))
        .await;
    let height = |s: &PrimitiveStateMsg| s.position[s.position.len() - 1];
    let hip0 = hip.next_where("the hip state", |s| s.rows > 0).await;
    step_hand(&system, "g1", "right_hand").await;
    let later = hip.next_where("the hip state", |s| s.rows > 0).await;
    assert!(
        (height(&later) - height(&hip0)).abs() < 0.05,
        "hip height {} -> {}",
        height(&hip0),
        height(&later)
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn the_shipped_xarm7_runs_with_a_fixed_base_and_reaches() {
    let system = System::start(&repo_robots(), &["xarm7"]).await;
    step_hand(&system, "xarm7", "hand").await;
}
