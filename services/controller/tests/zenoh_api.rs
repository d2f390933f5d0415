//! The Zenoh API of DESIGN.md §5 over real sessions on loopback, against the
//! in-process simulator on the simulated clock.
mod common;

use common::*;
use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{
    BehaviourSpec, BodyMsg, EffectiveMassMsg, ErrorMsg, EventMsg, JacobianMsg, PrimitiveInfo,
    PrimitiveStateMsg, TelemetryMsg, Watchdog, code, from_json_slice,
};

fn hand() -> Id {
    Id::new("right_hand").unwrap()
}

#[tokio::test(flavor = "multi_thread")]
async fn the_primitives_listing_names_every_primitive_with_its_kind_and_level() {
    let (handle, _a, b) = controller(sim_config()).await;
    let body = get(&b, &keys::primitives(&robot()), None).await.unwrap();
    let list: Vec<PrimitiveInfo> = from_json_slice(&body).unwrap();
    let names: Vec<&str> = list.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        ["left_foot", "right_foot", "com", "right_hand", "posture"]
    );
    let hand = &list[3];
    assert_eq!((hand.level, hand.level_name.as_str()), (2, "tasks"));
    assert!(hand.writable.iter().any(|w| w == "goal.position"));
    assert!(hand.readable.iter().any(|r| r == "jacobian"));
    handle.shutdown().await;
}

/// Issue 17: a task given no goal holds where the robot was at the first
/// cycle, and the listing says so, not the kind's default (the CoM at
/// `[0, 0, 0]`, a posture of zeros).
#[tokio::test(flavor = "multi_thread")]
async fn the_listing_shows_the_goals_held_from_the_first_cycle_not_the_defaults() {
    let (handle, b, states) = watched(
        sim_config(),
        keys::every_primitive(&robot(), PrimitiveTopic::State),
    )
    .await;
    let com: PrimitiveStateMsg = next_where(&states, |s: &PrimitiveStateMsg| s.name == "com").await;
    let hand: PrimitiveStateMsg =
        next_where(&states, |s: &PrimitiveStateMsg| s.name == "right_hand").await;
    drop(states);
    let body = get(&b, &keys::primitives(&robot()), None).await.unwrap();
    let list: Vec<PrimitiveInfo> = from_json_slice(&body).unwrap();
    let goal = |name: &str| list.iter().find(|p| p.name == name).unwrap().goal.clone();
    for (name, state) in [("com", &com), ("right_hand", &hand)] {
        let held = goal(name).position.unwrap();
        assert!(
            held[2] > 0.5,
            "{name}: goal {held:?} is not above the ground"
        );
        // The rows are the controlled axes: x and y of the CoM, all of the hand.
        let off = (state.position.iter().enumerate())
            .map(|(k, x)| (held[k] - x).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            off < 0.01,
            "{name}: goal {held:?} is {off} m from {:?}",
            state.position
        );
    }
    let posture = goal("posture").posture.unwrap();
    assert!(
        posture.iter().any(|x| x.abs() > 0.1),
        "the posture goal is the zero default: {posture:?}"
    );
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_second_controller_for_a_robot_that_is_alive_is_refused_and_the_first_runs_on() {
    let (first, _a, b) = controller(sim_config()).await;
    let second = within(strata_controller::start(b.clone(), sim_config())).await;
    match second {
        Err(e @ strata_controller::ControllerError::RobotAlive { .. }) => {
            assert!(
                e.to_string().contains("already has a running controller"),
                "{e}"
            );
        }
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("a second controller for jvrc1 started"),
    }
    assert!(get(&b, &keys::primitives(&robot()), None).await.is_ok());
    assert!(first.failure().is_none());
    first.shutdown().await;
    // Once the first is gone, the id is free again.
    let again = within(strata_controller::start(b, sim_config()))
        .await
        .unwrap();
    again.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn state_publications_carry_name_kind_position_activity_feasibility_margin_and_stamp() {
    let (handle, _b, states) = watched(
        sim_config(),
        keys::every_primitive(&robot(), PrimitiveTopic::State),
    )
    .await;
    let s: PrimitiveStateMsg =
        next_where(&states, |s: &PrimitiveStateMsg| s.name == "right_hand").await;
    assert_eq!(s.kind, "position");
    assert_eq!(s.position.len(), 3);
    assert!(s.active && s.feasible);
    assert!(s.margin > 0.0 && s.margin <= 1.0 + 1e-9);
    let later: PrimitiveStateMsg = next_where(&states, |t: &PrimitiveStateMsg| {
        t.name == "right_hand" && t.stamp > s.stamp
    })
    .await;
    assert!(later.stamp > s.stamp);
    let raw = serde_json::to_value(&later).unwrap();
    for field in [
        "name", "kind", "position", "active", "feasible", "margin", "stamp",
    ] {
        assert!(raw.get(field).is_some(), "{field} missing");
    }
    handle.shutdown().await;
}

/// Starts a controller with `config`, puts a hand goal 3.6 cm from the
/// standing hand once 0.2 s have passed, and returns the controller, the
/// first state that shows the new goal's error and the first that either
/// reached it (5 mm) or is 1.5 s later.
async fn hand_step(
    config: strata_controller::ControllerConfig,
) -> (
    strata_controller::ControllerHandle,
    PrimitiveStateMsg,
    PrimitiveStateMsg,
) {
    let (a, b) = pair().await;
    let states = subscribe(&b, keys::primitive_state(&robot(), &hand())).await;
    let handle = within(strata_controller::start(a.clone(), config))
        .await
        .unwrap();
    wait_alive(&b).await;
    let before: PrimitiveStateMsg =
        next_where(&states, |s: &PrimitiveStateMsg| s.stamp > 0.2).await;
    let p = &before.position;
    // A step of 3.6 cm: larger steps (10 cm) make JVRC-1 fall in strata-sim
    // with these gains (the coupling is being tuned in crates/scenario).
    let target = [p[0] + 0.03, p[1], p[2] + 0.02];
    let goal = serde_json::json!({ "position": target }).to_string();
    within(b.put(keys::goal(&robot(), &hand()), goal))
        .await
        .unwrap();
    let first: PrimitiveStateMsg =
        next_where(&states, |s: &PrimitiveStateMsg| s.error > 0.02).await;
    let reached: PrimitiveStateMsg = next_where(&states, |s: &PrimitiveStateMsg| {
        s.stamp > first.stamp + 1.5 || s.error < 0.005
    })
    .await;
    (handle, first, reached)
}

#[tokio::test(flavor = "multi_thread")]
async fn a_hand_goal_put_over_zenoh_moves_the_hand_and_the_robot_stays_up() {
    let (handle, first, reached) = hand_step(sim_config()).await;
    assert!(
        reached.error < 0.5 * first.error,
        "error {} -> {}",
        first.error,
        reached.error
    );
    let q = handle.robot_state().unwrap().q;
    assert!(q[2] > 0.6, "pelvis height {} m: the robot fell", q[2]);
    handle.shutdown().await;
}

/// The issue asks for rates up to at least 5 kHz: at 5 kHz the simulator
/// steps 0.2 ms per cycle, the hand reaches a goal put over Zenoh and the
/// robot stands, and the loop reports the rate and as many cycles as its
/// clock says.
#[tokio::test(flavor = "multi_thread")]
async fn at_5_khz_a_hand_goal_is_reached_and_the_robot_stays_up() {
    let mut config = sim_config();
    config.rate = 5000.0;
    let (handle, first, reached) = hand_step(config).await;
    assert!(
        reached.error < 0.005,
        "error {} -> {} at 5 kHz",
        first.error,
        reached.error
    );
    let state = handle.robot_state().unwrap();
    assert!(
        state.q[2] > 0.6,
        "pelvis height {} m: the robot fell",
        state.q[2]
    );
    let report = handle.shutdown().await;
    assert_eq!(report.stats.rate, 5000.0);
    // The simulator's own clock: 0.2 ms per cycle, not 1 ms.
    let simulated = (state.stamp * 5000.0).round() as u64;
    assert!(
        simulated <= report.stats.cycles && report.stats.cycles - simulated < 5000,
        "simulator at {} s after {} cycles",
        state.stamp,
        report.stats.cycles
    );
}

#[tokio::test(flavor = "multi_thread")]
async fn behaviour_get_replies_the_active_spec_and_a_valid_set_swaps_it_in() {
    let (handle, _a, b) = controller(sim_config()).await;
    let key = keys::behaviour(&robot());
    let active: BehaviourSpec = from_json_slice(&get(&b, &key, None).await.unwrap()).unwrap();
    assert_eq!(active, reach());
    let mut next = reach();
    next.name = "reach_high".into();
    next.levels.remove(1);
    let body = serde_json::to_vec(&next).unwrap();
    let accepted: BehaviourSpec =
        from_json_slice(&get(&b, &key, Some(body)).await.unwrap()).unwrap();
    assert_eq!(accepted, next);
    let now: BehaviourSpec = from_json_slice(&get(&b, &key, None).await.unwrap()).unwrap();
    assert_eq!(now.name, "reach_high");
    let list: Vec<PrimitiveInfo> =
        from_json_slice(&get(&b, &keys::primitives(&robot()), None).await.unwrap()).unwrap();
    assert!(list.iter().all(|p| p.name != "com"));
    // A goal for a primitive the new behaviour lacks is refused.
    let events = subscribe(&b, keys::events(&robot())).await;
    let com_goal = keys::goal(&robot(), &Id::new("com").unwrap());
    within(b.put(com_goal.clone(), r#"{"position":[0,0,0.8]}"#))
        .await
        .unwrap();
    assert_eq!(
        rejection(&events, &com_goal).await.0,
        code::UNKNOWN_PRIMITIVE
    );
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn an_invalid_behaviour_is_refused_with_an_error_reply_carrying_the_path() {
    let (handle, _a, b) = controller(sim_config()).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let key = keys::behaviour(&robot());
    let mut bad = serde_json::to_value(reach()).unwrap();
    bad["levels"][2]["primitives"][0]["kind"]["frame"] = "no_such_link".into();
    let err = get(&b, &key, Some(serde_json::to_vec(&bad).unwrap()))
        .await
        .unwrap_err();
    let err: ErrorMsg = from_json_slice(&err).unwrap();
    assert_eq!(err.code, code::UNKNOWN_FRAME);
    assert_eq!(err.path, "levels[2].primitives[0].kind.frame");
    assert_eq!(rejection(&events, &key).await.0, code::UNKNOWN_FRAME);
    let err = get(&b, &key, Some(b"{\"name\":".to_vec()))
        .await
        .unwrap_err();
    assert_eq!(
        from_json_slice::<ErrorMsg>(&err).unwrap().code,
        code::INVALID_JSON
    );
    let active: BehaviourSpec = from_json_slice(&get(&b, &key, None).await.unwrap()).unwrap();
    assert_eq!(active, reach());
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn every_bad_input_is_refused_with_an_event_and_never_reaches_the_loop() {
    let (handle, _a, b) = controller(sim_config()).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let goal = keys::goal(&robot(), &hand());
    let gains = keys::gains(&robot(), &hand());
    let obstacles = keys::obstacles(&robot());
    let unknown = keys::goal(&robot(), &Id::new("left_hand").unwrap());
    let cases: [(&str, &str, &str, &str); 11] = [
        (&goal, "{\"position\":[0.3,", code::INVALID_JSON, "position"),
        (
            &goal,
            r#"{"position":[0.3,1e400,1.0]}"#,
            code::NON_FINITE,
            "position[1]",
        ),
        (
            &goal,
            r#"{"position":[0.3,0.1]}"#,
            code::WRONG_LENGTH,
            "position",
        ),
        (
            &goal,
            r#"{"velocity":[0,0,0,0]}"#,
            code::WRONG_LENGTH,
            "velocity",
        ),
        (
            &goal,
            r#"{"orientation":[0,0,0,1]}"#,
            code::NOT_APPLICABLE,
            "orientation",
        ),
        (
            &goal,
            r#"{"positon":[0.3,0.1,1.0]}"#,
            code::UNKNOWN_FIELD,
            "positon",
        ),
        (
            &unknown,
            r#"{"position":[0.3,0.1,1.0]}"#,
            code::UNKNOWN_PRIMITIVE,
            "",
        ),
        (
            &gains,
            r#"{"stiffness":-1}"#,
            code::OUT_OF_RANGE,
            "stiffness",
        ),
        (
            &gains,
            r#"{"damping":[1,2]}"#,
            code::WRONG_LENGTH,
            "damping",
        ),
        (
            &obstacles,
            r#"[{"type":"sphere","center":[0,0,1],"radius":-0.1}]"#,
            code::OUT_OF_RANGE,
            "[0].radius",
        ),
        (
            &obstacles,
            r#"[{"type":"cone"}]"#,
            code::UNKNOWN_VARIANT,
            "[0].type",
        ),
    ];
    for (key, payload, expected, path) in cases {
        within(b.put(key.to_string(), payload)).await.unwrap();
        let (got, got_path) = rejection(&events, key).await;
        assert_eq!(
            (got.as_str(), got_path.as_str()),
            (expected, path),
            "{payload} on {key}"
        );
    }
    // Queries refuse bad input with an error reply and an event.
    for topic in [PrimitiveTopic::Jacobian, PrimitiveTopic::EffectiveMass] {
        let key = keys::every_primitive(&robot(), topic).replace('*', "left_hand");
        let err: ErrorMsg = from_json_slice(&get(&b, &key, None).await.unwrap_err()).unwrap();
        assert_eq!(err.code, code::UNKNOWN_PRIMITIVE);
        assert_eq!(rejection(&events, &key).await.0, code::UNKNOWN_PRIMITIVE);
    }
    // Nothing reached the hierarchy: the hand keeps its gains.
    let list: Vec<PrimitiveInfo> =
        from_json_slice(&get(&b, &keys::primitives(&robot()), None).await.unwrap()).unwrap();
    let hand = list.iter().find(|p| p.name == "right_hand").unwrap();
    assert_eq!(
        serde_json::to_value(&hand.gains).unwrap()["stiffness"],
        100.0
    );
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_silent_continuous_goal_stream_trips_the_watchdog_and_the_hand_holds() {
    let (handle, _a, b) = controller(sim_config()).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let states = subscribe(&b, keys::primitive_state(&robot(), &hand())).await;
    let s: PrimitiveStateMsg = next_where(&states, |_: &PrimitiveStateMsg| true).await;
    let goal = keys::goal(&robot(), &hand());
    for i in 0..5 {
        let target = [
            s.position[0] + 0.3 + 0.01 * f64::from(i),
            s.position[1],
            s.position[2] + 0.2,
        ];
        let g = serde_json::json!({ "position": target, "continuous": true }).to_string();
        within(b.put(goal.clone(), g)).await.unwrap();
    }
    let tripped: EventMsg = next_where(&events, |e: &EventMsg| {
        matches!(e, EventMsg::Watchdog { .. })
    })
    .await;
    let EventMsg::Watchdog {
        tripped,
        primitive,
        silence,
        stamp,
    } = tripped
    else {
        unreachable!()
    };
    assert_eq!(tripped, Watchdog::GoalStream);
    assert_eq!(primitive.as_deref(), Some("right_hand"));
    assert!(silence > 0.1);
    // Holding: the goal is where the hand was, so the error stays small.
    let held: PrimitiveStateMsg =
        next_where(&states, |t: &PrimitiveStateMsg| t.stamp > stamp + 0.2).await;
    assert!(held.error < 0.05, "error {} while holding", held.error);
    // The listing shows the held goal, not the stream's last target.
    drop(states);
    let body = get(&b, &keys::primitives(&robot()), None).await.unwrap();
    let list: Vec<PrimitiveInfo> = from_json_slice(&body).unwrap();
    let listed = list.iter().find(|p| p.name == "right_hand").unwrap();
    let listed = listed.goal.position.unwrap();
    let off = (0..3)
        .map(|k| (listed[k] - held.position[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        off < 0.05,
        "listed goal {listed:?}, hand at {:?}",
        held.position
    );
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn telemetry_reports_cycles_and_compute_times_and_shutdown_reports_them() {
    let (handle, _a, b) = controller(sim_config()).await;
    let telemetry = subscribe(&b, keys::telemetry(&robot())).await;
    let t: TelemetryMsg = next_where(&telemetry, |t: &TelemetryMsg| t.cycles > 100).await;
    assert_eq!(t.rate, 1000.0);
    assert!(t.compute_median_ns > 0 && t.compute_p99_ns >= t.compute_median_ns);
    assert!(t.commanding);
    let report = handle.shutdown().await;
    assert!(report.ramped);
    assert!(report.stats.cycles >= t.cycles);
    assert!(report.to_string().contains("cycles at 1000 Hz"));
}

#[tokio::test(flavor = "multi_thread")]
async fn obstacles_replace_the_world_of_the_controller() {
    let (handle, _a, b) = controller(sim_config()).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let key = keys::obstacles(&robot());
    within(b.put(
        key.clone(),
        r#"[{"type":"sphere","center":[0.5,-0.3,1.0],"radius":0.1}]"#,
    ))
    .await
    .unwrap();
    // A bad one after the good one: only the bad one is refused.
    within(b.put(key.clone(), r#"[1]"#)).await.unwrap();
    let (code_, _) = rejection(&events, &key).await;
    assert_eq!(code_, code::INVALID_TYPE);
    handle.shutdown().await;
}

/// The `body` query places the links and capsules where the robot is (the
/// right hand's capsule around the hand task's point, the base above the
/// ground) and lists the obstacles put on `obstacles`.
#[tokio::test(flavor = "multi_thread")]
async fn the_body_query_places_links_and_capsules_at_the_robot_and_lists_the_obstacles() {
    let (handle, b, states) = watched(sim_config(), keys::primitive_state(&robot(), &hand())).await;
    let sphere =
        r#"[{"type":"sphere","center":[0.5,-0.3,1.0],"radius":0.1,"velocity":[0.0,0.1,0.0]}]"#;
    within(b.put(keys::obstacles(&robot()), sphere))
        .await
        .unwrap();
    let s: PrimitiveStateMsg = next_where(&states, |s: &PrimitiveStateMsg| s.rows == 3).await;
    drop(states);
    let body: BodyMsg = within(async {
        loop {
            let body: BodyMsg =
                from_json_slice(&get(&b, &keys::body(&robot()), None).await.unwrap()).unwrap();
            if !body.obstacles.is_empty() {
                return body;
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
    })
    .await;
    let model = strata_model::robot::load_model(&robot_dir().join("jvrc1.urdf")).unwrap();
    assert_eq!(body.links.len(), model.bodies.len());
    assert_eq!(body.links[0].parent, None);
    let root = &body.links[0];
    assert!(
        root.position[2] > 0.6,
        "the base above the ground: {root:?}"
    );
    let hand = body
        .capsules
        .iter()
        .find(|c| c.name == "right_hand")
        .unwrap();
    let mid: Vec<f64> = (0..3).map(|k| (hand.a[k] + hand.b[k]) / 2.0).collect();
    let off = (0..3)
        .map(|k| (mid[k] - s.position[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        off < 0.15,
        "the hand's capsule is {off} m from the hand task's point"
    );
    assert_eq!(
        serde_json::to_value(&body.obstacles).unwrap(),
        serde_json::from_str::<serde_json::Value>(sphere).unwrap()
    );
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn jacobian_and_effective_mass_queries_have_the_shapes_of_the_primitive() {
    let (handle, b, states) = watched(sim_config(), keys::primitive_state(&robot(), &hand())).await;
    next_where(&states, |s: &PrimitiveStateMsg| s.rows == 3).await;
    let key = keys::jacobian(&robot(), &hand());
    let j: JacobianMsg = from_json_slice(&get(&b, &key, None).await.unwrap()).unwrap();
    j.validate().unwrap();
    assert_eq!(j.rows, ["x", "y", "z"]);
    assert_eq!(j.dof_names.len(), 50);
    assert_eq!(j.dof_names[0], "base_x");
    let key = keys::effective_mass(&robot(), &hand());
    let m: EffectiveMassMsg = from_json_slice(&get(&b, &key, None).await.unwrap()).unwrap();
    m.validate().unwrap();
    assert_eq!(m.rows, ["x", "y", "z"]);
    assert!(m.lambda[0][0] > 0.0);
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn goal_latency_counts_from_the_puts_zenoh_timestamp() {
    let (handle, _a, b) = controller(sim_config()).await;
    // A put stamped 200 ms ago: its latency is at least that, far beyond
    // anything the loop itself could add in a debug build.
    let sent = std::time::SystemTime::now() - std::time::Duration::from_millis(200);
    let since_epoch = sent.duration_since(std::time::UNIX_EPOCH).unwrap();
    let stamp = zenoh::time::Timestamp::new(since_epoch.into(), b.zid().into());
    let goal = serde_json::json!({ "position": [0.2, -0.3, 0.8] }).to_string();
    within(b.put(keys::goal(&robot(), &hand()), goal).timestamp(stamp))
        .await
        .unwrap();
    let telemetry = subscribe(&b, keys::telemetry(&robot())).await;
    let t: TelemetryMsg =
        next_where(&telemetry, |t: &TelemetryMsg| t.goal_latency_p99_ns > 0).await;
    assert!(
        t.goal_latency_p99_ns >= 5_000_000,
        "latency {} ns for a put stamped 200 ms ago",
        t.goal_latency_p99_ns
    );
    handle.shutdown().await;
}
