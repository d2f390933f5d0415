//! End-to-end: the simulated JVRC-1, its controller and the supervisor,
//! driven like a user through HTTP and Zenoh only. Times are the
//! controller's (simulated) clock, read from the stamps it publishes.
mod common;

use common::*;
use reqwest::Method;
use serde_json::json;
use strata_schemas::{EventMsg, PrimitiveStateMsg};
use strata_testkit::net::RobotKeys;

/// The keys of the robot most tests drive.
fn jvrc1() -> RobotKeys {
    RobotKeys::new("jvrc1")
}

/// The robot stood throughout: the pelvis height (the hip task's one row)
/// is within 5 cm of where it was at the start.
fn assert_hip_kept(start: &PrimitiveStateMsg, later: &PrimitiveStateMsg) {
    let height = |hip: &PrimitiveStateMsg| hip.position[hip.position.len() - 1];
    assert!(
        (height(later) - height(start)).abs() < 0.05,
        "hip height {} -> {}",
        height(start),
        height(later)
    );
}

/// The right hand's state stream of `keys`' robot and its first state with
/// its three rows.
async fn hand_of(
    system: &System,
    keys: &RobotKeys,
) -> (Messages<PrimitiveStateMsg>, PrimitiveStateMsg) {
    let hand = system.states(&keys.primitive_state("right_hand")).await;
    let what = format!("{}'s hand state", keys.robot());
    let first = hand.next_where(&what, |s| s.rows == 3).await;
    (hand, first)
}

/// JVRC-1's hip state stream and its first state with rows (the height
/// [`assert_hip_kept`] compares with).
async fn hip_of(system: &System) -> (Messages<PrimitiveStateMsg>, PrimitiveStateMsg) {
    let hip = system.states(&jvrc1().primitive_state("hip")).await;
    let first = next_hip(&hip).await;
    (hip, first)
}

/// The next hip state with rows.
async fn next_hip(hip: &Messages<PrimitiveStateMsg>) -> PrimitiveStateMsg {
    hip.next_where("the hip state", |s| s.rows > 0).await
}

/// The point of a task state (its first three rows) moved by `by` (world, m).
fn offset(state: &PrimitiveStateMsg, by: [f64; 3]) -> [f64; 3] {
    let p = &state.position;
    [p[0] + by[0], p[1] + by[1], p[2] + by[2]]
}

/// Puts a one-shot goal at `target` on JVRC-1's right hand from the client.
async fn put_hand_goal(system: &System, target: [f64; 3]) {
    system
        .put(&jvrc1().goal("right_hand"), &json!({ "position": target }))
        .await;
}

/// Puts one-shot goals to three targets around the hand in turn; each is
/// reached within 1 cm in at most 2 s of controller time, and the hip stays
/// at its height (upright, not fallen).
#[tokio::test(flavor = "multi_thread")]
async fn reach_composed_over_http_then_teleop_over_zenoh_reaches_three_targets() {
    let robots = repo_robots();
    let system = System::start(&robots, &["jvrc1"]).await;
    let (status, body) = system.activate("jvrc1", "reach").await;
    assert_eq!(status, 200, "{body}");
    let (hand, first) = hand_of(&system, &jvrc1()).await;
    let (hip, hip0) = hip_of(&system).await;
    let offsets = [[0.10, 0.0, 0.05], [0.05, -0.08, 0.12], [0.12, 0.04, -0.02]];
    for (i, o) in offsets.iter().enumerate() {
        let target = offset(&first, *o);
        let sent = hand
            .next_where("a state before the goal", |_| true)
            .await
            .stamp;
        put_hand_goal(&system, target).await;
        let reached = hand
            .next_where("the hand at the target", |s| {
                distance(&s.position, &target) < 0.01 || s.stamp > sent + 3.0
            })
            .await;
        let took = reached.stamp - sent;
        assert!(
            distance(&reached.position, &target) < 0.01 && took <= 2.0,
            "target {i}: error {:.4} m after {took:.3} s",
            distance(&reached.position, &target)
        );
        assert_hip_kept(&hip0, &next_hip(&hip).await);
    }
}

/// A target far out of reach: the hand's flag goes false on Zenoh, the
/// state stream shows it within 50 ms of the event, and the supervisor's
/// `retreat` policy (reach.json) acts: a policy event, then the hand's last
/// feasible goal put back on its goal key.
#[tokio::test(flavor = "multi_thread")]
async fn an_unreachable_target_flips_the_flag_and_the_supervisor_retreats() {
    let robots = repo_robots();
    let system = System::start(&robots, &["jvrc1"]).await;
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    let (hand, first) = hand_of(&system, &jvrc1()).await;
    let events = system.events(&jvrc1().events()).await;
    let policies = system.events(&jvrc1().policy()).await;
    let goals = system.subscribe(&jvrc1().goal("right_hand")).await;
    let feasible_goal = offset(&first, [0.05, 0.0, 0.05]);
    put_hand_goal(&system, feasible_goal).await;
    hand.next_where("the feasible goal reached", |s| {
        distance(&s.position, &feasible_goal) < 0.01
    })
    .await;
    put_hand_goal(&system, offset(&first, [1.5, -0.5, 0.3])).await;
    // The controller's flip (on `events`) and the supervisor's policy event
    // (on `policy`) may come in either order (the supervisor may react to
    // the flag in the state stream before the event reaches this client);
    // other primitives may flip too while the hand strains (the hip does on
    // a loaded machine), and their `notify` policy events are not the hand's.
    let flip = events
        .next_where("the hand's infeasibility event", |e| {
            matches!(e, EventMsg::Feasibility { primitive, feasible: false, .. }
                if primitive == "right_hand")
        })
        .await;
    let policy = policies
        .next_where(
            "the hand's policy event",
            |e| matches!(e, EventMsg::Policy { primitive, .. } if primitive == "right_hand"),
        )
        .await;
    let EventMsg::Feasibility {
        stamp: flipped_at,
        margin,
        ..
    } = flip
    else {
        unreachable!()
    };
    let threshold = strata_control::Options::default().feasibility_threshold;
    assert!(
        margin < threshold,
        "margin {margin} at the flip, threshold {threshold}"
    );
    let shown = hand
        .next_where("the flag in the state stream", |s| {
            !s.feasible || s.stamp > flipped_at + 1.0
        })
        .await;
    assert!(
        !shown.feasible && shown.stamp - flipped_at <= 0.05,
        "state shows it at {} (event {flipped_at})",
        shown.stamp
    );
    let EventMsg::Policy { action, .. } = policy else {
        unreachable!()
    };
    assert_eq!(action, strata_schemas::Policy::Retreat);
    // The retreat is a goal put back on the hand's key: the last feasible one.
    let restored = within("the retreat goal", async {
        loop {
            let g = goals.recv_async().await.unwrap();
            let msg: strata_schemas::GoalMsg =
                strata_schemas::from_json_slice(&g.payload().to_bytes()).unwrap();
            if let Some(p) = msg.position
                && distance(&p, &feasible_goal) < 1e-9
            {
                return p;
            }
        }
    })
    .await;
    assert_eq!(restored, feasible_goal);
}

/// Regression test for issue #7 (the obstacle test stopped receiving states
/// 2.6 s after it stopped reading the hand's): a client stream that the test
/// never reads does not hold up another stream of the same session, however
/// many samples arrive on it. With Zenoh's default subscriber (a FIFO of 256
/// that blocks the session's receive task when full) the read stream stopped
/// after 256 samples; the obstacle test's unread 100 Hz hand stream filled it
/// 2.56 s (simulated) after its last read.
#[tokio::test(flavor = "multi_thread")]
async fn a_stream_the_test_never_reads_does_not_hold_up_the_others() {
    let system = System::start(&repo_robots(), &[]).await;
    let unread = system.subscribe("e2e/unread").await;
    let read = system.subscribe("e2e/read").await;
    let peer = system.session().await;
    let publisher = |key: &'static str| {
        peer.declare_publisher(key)
            .congestion_control(zenoh::qos::CongestionControl::Block)
    };
    let (to_unread, to_read) = (
        within("a publisher", publisher("e2e/unread"))
            .await
            .unwrap(),
        within("a publisher", publisher("e2e/read")).await.unwrap(),
    );
    for p in [&to_unread, &to_read] {
        within("the client's subscription", async {
            let listener = p.matching_listener().await.unwrap();
            if !p.matching_status().await.unwrap().matching() {
                while !listener.recv_async().await.unwrap().matching() {}
            }
        })
        .await;
    }
    let samples = 4 * 256;
    for i in 0..samples {
        within("a put", to_unread.put(i.to_string())).await.unwrap();
        within("a put", to_read.put(i.to_string())).await.unwrap();
        let s = within("the read stream", read.recv_async()).await.unwrap();
        assert_eq!(s.payload().try_to_string().unwrap(), i.to_string());
    }
    // Fewer than it keeps: the unread stream lost none of them either.
    assert!(samples <= KEPT_SAMPLES);
    for i in 0..samples {
        let s = within("the unread stream", unread.recv_async())
            .await
            .unwrap();
        assert_eq!(s.payload().try_to_string().unwrap(), i.to_string());
    }
}

/// A sphere placed on the hand's way: the obstacle constraint activates and
/// keeps the clearance above its safety distance (minus 1 cm) while the hand
/// goes as close to the target as it may.
#[tokio::test(flavor = "multi_thread")]
async fn an_obstacle_on_the_way_keeps_its_clearance() {
    let robots = repo_robots();
    let system = System::start(&robots, &["jvrc1"]).await;
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    let spec = behaviour(&robots, "jvrc1", "reach");
    let safety = serde_json::to_value(&spec).unwrap()["levels"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|l| l["primitives"].as_array().unwrap().clone())
        .find(|p| p["name"] == "obstacles")
        .map(|p| p["gains"]["safety_distance"].as_f64().unwrap())
        .unwrap();
    let (hand, first) = hand_of(&system, &jvrc1()).await;
    let obstacles = system.states(&jvrc1().primitive_state("obstacles")).await;
    let sphere = offset(&first, [0.2, 0.0, 0.0]);
    system
        .put(
            &jvrc1().obstacles(),
            &json!([{ "type": "sphere", "center": sphere, "radius": 0.04 }]),
        )
        .await;
    let target = offset(&first, [0.35, 0.0, 0.0]);
    let start = hand.next_where("a state", |_| true).await.stamp;
    put_hand_goal(&system, target).await;
    let mut min_clearance = f64::INFINITY;
    let mut activated = false;
    loop {
        let s = obstacles
            .next_where("the obstacle constraint state", |_| true)
            .await;
        if let Some(d) = s.distance {
            min_clearance = min_clearance.min(d);
        }
        activated |= s.active;
        if s.stamp > start + 3.0 {
            break;
        }
    }
    assert!(activated, "the obstacle constraint never activated");
    assert!(
        min_clearance >= safety - 0.01,
        "clearance {min_clearance:.4} m below safety {safety} m"
    );
}

/// Malformed, non-finite, wrong-sized and unknown inputs over HTTP and
/// Zenoh are refused with a clear error; the loop keeps running and the
/// robot keeps standing.
#[tokio::test(flavor = "multi_thread")]
async fn bad_input_over_http_and_zenoh_leaves_the_loop_running_and_the_robot_standing() {
    let robots = repo_robots();
    let system = System::start(&robots, &["jvrc1"]).await;
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    let (hip, hip0) = hip_of(&system).await;
    let events = system.events(&jvrc1().events()).await;
    // HTTP: a bad number, a wrong size, an unknown primitive, a bad behaviour.
    let patch = "/v1/robots/jvrc1/primitives/right_hand";
    let bad_behaviour = json!({ "name": "x", "levels": [{ "name": "t", "category": "task", "primitives": [
        { "name": "h", "kind": { "type": "position", "frame": "NO_SUCH_LINK" } }] }] });
    let refusals = [
        (
            Method::PATCH,
            patch,
            json!({ "goal": { "position": [0.3, "x", 1.0] } }),
            &[400, 422][..],
        ),
        (
            Method::PATCH,
            patch,
            json!({ "goal": { "position": [0.3, 1.0] } }),
            &[400, 422],
        ),
        (
            Method::PATCH,
            patch,
            json!({ "gains": { "stiffness": -5.0 } }),
            &[422],
        ),
        (
            Method::PATCH,
            "/v1/robots/jvrc1/primitives/nope",
            json!({ "goal": {} }),
            &[404],
        ),
        (
            Method::PUT,
            "/v1/robots/jvrc1/behaviour",
            bad_behaviour,
            &[422],
        ),
    ];
    for (method, path, request, statuses) in refusals {
        let (s, body) = system.send_json(method, path, &request).await;
        assert!(statuses.contains(&s), "{path} {request}: {s} {body}");
    }
    // Zenoh: malformed, non-finite (1e400), wrong size, unknown field, unknown primitive.
    let goal = jvrc1().goal("right_hand");
    for payload in [
        b"{not json".to_vec(),
        br#"{"position":[1e400,0,1]}"#.to_vec(),
        br#"{"position":[0.3,0.1]}"#.to_vec(),
        br#"{"position":[0.3,0.1,1.0],"speed":3}"#.to_vec(),
    ] {
        system.client.put(goal.as_str(), payload).await.unwrap();
    }
    system
        .client
        .put(jvrc1().goal("no_such"), br#"{"position":[0,0,1]}"#.to_vec())
        .await
        .unwrap();
    let mut rejected = 0;
    while rejected < 5 {
        events
            .next_where("the rejected-input events", |e| {
                matches!(e, EventMsg::RejectedInput { .. })
            })
            .await;
        rejected += 1;
    }
    let later = hip
        .next_where("a later hip state", |s| s.stamp > hip0.stamp + 1.0)
        .await;
    assert_hip_kept(&hip0, &later);
    assert_eq!(system.controller_behaviour("jvrc1").await.name, "reach");
}

/// The supervisor stopped and started again mid-behaviour adopts the
/// controller's active behaviour; the controller never noticed.
#[tokio::test(flavor = "multi_thread")]
async fn a_restarted_supervisor_reattaches_to_the_running_behaviour() {
    let robots = repo_robots();
    let mut system = System::start(&robots, &["jvrc1"]).await;
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    system.stop_supervisor().await;
    assert_eq!(system.controller_behaviour("jvrc1").await.name, "reach");
    system.start_supervisor().await;
    system.wait_alive_in_supervisor("jvrc1").await;
    // It adopts what the controller answers on its behaviour key.
    let body = within("the supervisor to adopt the behaviour", async {
        loop {
            let (s, body) = system.get_json("/v1/robots/jvrc1/behaviour").await;
            if s == 200 {
                return body;
            }
            assert_eq!(s, 404, "{body}");
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
    })
    .await;
    assert_eq!(body["name"], "reach", "{body}");
    let (s, body) = system.get_json("/v1/robots/jvrc1/primitives").await;
    assert_eq!(s, 200);
    assert!(
        body.as_array()
            .unwrap()
            .iter()
            .any(|p| p["info"]["name"] == "right_hand"),
        "{body}"
    );
}

/// A controller restarted (it comes back with `stand`) gets the active
/// behaviour back from the supervisor when its liveliness returns.
#[tokio::test(flavor = "multi_thread")]
async fn a_restarted_controller_gets_its_behaviour_back() {
    let robots = repo_robots();
    let mut system = System::start(&robots, &["jvrc1"]).await;
    assert_eq!(system.activate("jvrc1", "reach").await.0, 200);
    let old = system.controllers[0].take().unwrap();
    within("the controller to stop", old.shutdown()).await;
    let fresh = system.start_controller("jvrc1", "stand").await;
    system.controllers[0] = Some(fresh);
    within("the behaviour re-applied", async {
        loop {
            if system.controller_behaviour("jvrc1").await.name == "reach" {
                return;
            }
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
    })
    .await;
}

/// Two controllers (two robot ids) under one supervisor: both listed alive,
/// a behaviour activated on one leaves the other alone.
#[tokio::test(flavor = "multi_thread")]
async fn one_supervisor_drives_two_controllers() {
    let robots = robots_with(&["jvrc1", "jvrc1_b"]);
    let system = System::start(robots.path(), &["jvrc1", "jvrc1_b"]).await;
    let (s, body) = system.get_json("/v1/robots").await;
    assert_eq!(s, 200);
    let alive: Vec<&str> = body
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["alive"] == true)
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert!(
        alive.contains(&"jvrc1") && alive.contains(&"jvrc1_b"),
        "{body}"
    );
    assert_eq!(system.activate("jvrc1_b", "reach").await.0, 200);
    assert_eq!(system.controller_behaviour("jvrc1_b").await.name, "reach");
    assert_eq!(system.controller_behaviour("jvrc1").await.name, "stand");
    let (hand, first) = hand_of(&system, &RobotKeys::new("jvrc1_b")).await;
    let target = offset(&first, [0.08, 0.0, 0.05]);
    let (s, body) = system
        .send_json(
            Method::PATCH,
            "/v1/robots/jvrc1_b/primitives/right_hand",
            &json!({ "goal": { "position": target } }),
        )
        .await;
    assert!(s == 200 || s == 202, "{s} {body}");
    hand.next_where("jvrc1_b's hand at the target", |s| {
        distance(&s.position, &target) < 0.01
    })
    .await;
}

/// The multi-process set-up on one host: the simulated robot as a
/// robot-protocol node, a controller with the external backend and the
/// supervisor, each on its own Zenoh session, find each other; `reach`
/// activated over HTTP moves the hand to a target in real time.
#[tokio::test(flavor = "multi_thread")]
async fn the_controller_drives_the_simulator_node_over_the_robot_protocol() {
    let robots = repo_robots();
    let system = System::start_external(&robots, "jvrc1").await;
    let (status, body) = system.activate("jvrc1", "reach").await;
    assert_eq!(status, 200, "{body}");
    let (hand, first) = hand_of(&system, &jvrc1()).await;
    let (hip, hip0) = hip_of(&system).await;
    let target = offset(&first, [0.08, 0.0, 0.05]);
    put_hand_goal(&system, target).await;
    let reached = hand
        .next_where("the hand at the target", |s| {
            distance(&s.position, &target) < 0.01 || s.stamp > first.stamp + 5.0
        })
        .await;
    assert!(
        distance(&reached.position, &target) < 0.01,
        "error {:.4} m",
        distance(&reached.position, &target)
    );
    assert_hip_kept(&hip0, &next_hip(&hip).await);
    // The simulator applied the controller's torques and refused none. How
    // many of its real-time steps it had to hold depends on the machine's
    // load (a debug build on two busy cores misses the 20 ms command
    // timeout often), so the reach above is the proof, not a step ratio.
    let stats = system.simulator.as_ref().unwrap().stats();
    assert!(
        stats.commands > 0 && stats.rejected_commands == 0,
        "{stats:?}"
    );
}

/// Issue #17: `GET .../primitives` says which goal is in force. Under
/// `stand` the centre of mass and the posture hold where the robot stood
/// at activation (the behaviour gives them no goal and none was sent):
/// the controller reports those held goals, not the kind's default (a CoM
/// at `[0, 0, 0]`, a posture of zeros); a goal sent over HTTP is then in
/// force. Each primitive carries the feasibility threshold.
#[tokio::test(flavor = "multi_thread")]
async fn the_listing_reports_the_goal_in_force_including_the_goals_held_since_activation() {
    let system = System::start(&repo_robots(), &["jvrc1"]).await;
    // Until the first cycle the held goals are not known yet.
    let list = within("the goals of the first cycle", async {
        loop {
            let (status, list) = system.get_json("/v1/robots/jvrc1/primitives").await;
            assert_eq!(status, 200, "{list}");
            if listed(&list, "com")["goal_in_force"]["position"][2].as_f64() > Some(0.5) {
                return list;
            }
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
    })
    .await;
    let com = listed(&list, "com");
    assert_eq!(
        com["goal_in_force"]["position"],
        com["info"]["goal"]["position"]
    );
    let posture = listed(&list, "posture")["goal_in_force"]["posture"].clone();
    let bent = posture.as_array().unwrap().iter();
    assert!(
        bent.filter(|x| x.as_f64().unwrap().abs() > 0.1).count() > 0,
        "{posture}"
    );
    let threshold = strata_control::Options::default().feasibility_threshold;
    assert_eq!(com["threshold"], json!(threshold));

    let (_, first) = hip_of(&system).await;
    let goal = [0.0, 0.0, first.position[0]];
    let (s, body) = system
        .send_json(
            Method::PATCH,
            "/v1/robots/jvrc1/primitives/hip",
            &json!({ "goal": { "position": goal } }),
        )
        .await;
    assert_eq!(s, 202, "{body}");
    within("the hip's goal in force", async {
        loop {
            let (_, list) = system.get_json("/v1/robots/jvrc1/primitives").await;
            if listed(&list, "hip")["goal_in_force"]["position"] == json!(goal) {
                return;
            }
            tokio::time::sleep(std::time::Duration::from_millis(20)).await;
        }
    })
    .await;
}

/// Issue #17: `GET /v1/robots/{robot}/live` streams what the console draws
/// as Server-Sent Events: `snapshot` events, 10 a second, each with every
/// primitive (as the listing) and the body; an unknown robot is a 404.
#[tokio::test(flavor = "multi_thread")]
async fn the_live_stream_sends_snapshots_of_the_primitives_and_the_body() {
    use futures_util::StreamExt;
    let system = System::start(&repo_robots(), &["jvrc1"]).await;
    let (status, _) = system.get_json("/v1/robots/nobody/live").await;
    assert_eq!(status, 404);
    let web = reqwest::Client::new();
    let response = within(
        "the live stream",
        web.get(system.url("/v1/robots/jvrc1/live")).send(),
    )
    .await
    .unwrap();
    assert_eq!(response.status().as_u16(), 200);
    let mut body = response.bytes_stream();
    let mut text = String::new();
    let snapshots: Vec<serde_json::Value> = within("three snapshots with a body", async {
        let mut found = Vec::new();
        while found.len() < 3 {
            let chunk = body.next().await.unwrap().unwrap();
            text.push_str(&String::from_utf8_lossy(&chunk));
            while let Some(end) = text.find("\n\n") {
                let block: String = text.drain(..end + 2).collect();
                if !block.contains("event: snapshot") {
                    continue;
                }
                let data = block
                    .lines()
                    .filter_map(|l| l.strip_prefix("data: "))
                    .collect::<String>();
                let snapshot: serde_json::Value = serde_json::from_str(&data).unwrap();
                if snapshot["body"].is_object() {
                    found.push(snapshot);
                }
            }
        }
        found
    })
    .await;
    for s in &snapshots {
        let names = primitive_names(&s["primitives"]);
        assert!(
            names.contains(&"com") && names.contains(&"posture"),
            "{names:?}"
        );
        assert!(!s["body"]["links"].as_array().unwrap().is_empty(), "{s}");
        assert!(!s["body"]["capsules"].as_array().unwrap().is_empty(), "{s}");
    }
    let stamp = |s: &serde_json::Value| s["body"]["stamp"].as_f64().unwrap();
    assert!(
        stamp(&snapshots[2]) > stamp(&snapshots[0]),
        "the snapshots move on"
    );
}
