//! Issue 14: bad input, floods and the slew limit. The host and the loop
//! driven cycle by cycle on the in-process simulator (simulated clock), and
//! the Zenoh API over loopback sessions.
mod common;

use std::time::Instant;

use common::*;
use strata_controller::realtime::{
    self, CycleStatus, Host, MAX_REJECTION_REASONS, Parts, REJECTION_INTERVAL, Sink,
};
use strata_controller::{MAX_BEHAVIOUR_PAYLOAD, MAX_GOAL_PAYLOAD};
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    ActionGoal, ActionMsg, BehaviourSpec, ErrorMsg, EventMsg, GoalMsg, PrimitiveInfo,
    PrimitiveStateMsg, code, from_json_slice,
};
use zenoh::qos::CongestionControl;

/// Keeps every publication.
#[derive(Default)]
struct Recorder(Vec<(String, Vec<u8>)>);

impl Sink for Recorder {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        self.0.push((key.to_string(), payload));
    }
}

impl Recorder {
    fn events(&self) -> Vec<EventMsg> {
        let events = keys::events(&robot());
        self.0
            .iter()
            .filter(|(k, _)| *k == events)
            .map(|(_, p)| from_json_slice(p).unwrap())
            .collect()
    }
    fn last_state(&self, primitive: &str) -> PrimitiveStateMsg {
        let key = keys::primitive_state(&robot(), &Id::new(primitive).unwrap());
        let (_, p) = self.0.iter().rev().find(|(k, _)| *k == key).unwrap();
        from_json_slice(p).unwrap()
    }
}

fn cycles(parts: &mut Parts, n: usize, sink: &mut Recorder) {
    for _ in 0..n {
        assert_eq!(parts.rt.cycle(), CycleStatus::Running);
        parts.host.drain(sink);
    }
}

fn hand_goal(x: f64) -> Vec<u8> {
    format!(r#"{{"position":[{x},-0.368,0.85]}}"#).into_bytes()
}

fn new_behaviour(host: &Host, name: &str) -> realtime::Prepared {
    let mut spec = reach();
    spec.name = name.into();
    host.preparer()
        .prepare(&serde_json::to_vec(&spec).unwrap())
        .unwrap()
}

fn action(goals: &[(&str, GoalMsg)]) -> Vec<u8> {
    let msg = ActionMsg {
        policy: "halt".into(),
        goals: goals
            .iter()
            .map(|(p, g)| ActionGoal {
                primitive: p.to_string(),
                goal: g.clone(),
            })
            .collect(),
    };
    serde_json::to_vec(&msg).unwrap()
}

fn position(p: [f64; 3]) -> GoalMsg {
    GoalMsg {
        position: Some(p),
        ..GoalMsg::default()
    }
}

/// Issue 14 item 3: 10 000 goals on one primitive between two cycles never
/// fail, fill nothing, and leave a behaviour install and an action room.
#[test]
fn a_goal_flood_on_one_primitive_blocks_neither_a_behaviour_install_nor_an_action() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    cycles(&mut parts, 5, &mut sink);
    let now = Instant::now();
    for i in 0..10_000 {
        let x = 0.2 + 1e-5 * f64::from(i);
        parts.host.goal("right_hand", &hand_goal(x), now).unwrap();
    }
    parts
        .host
        .action(&action(&[("com", position([0.0, 0.0, 0.8]))]))
        .unwrap();
    let prepared = new_behaviour(&parts.host, "reach_again");
    parts.host.install(prepared).unwrap();
    cycles(&mut parts, 3, &mut sink);
    let stats = parts.rt.stats();
    assert_eq!(stats.inputs_coalesced, 9_999);
    assert_eq!(stats.dropped_inputs, 0);
    assert_eq!(parts.host.behaviour().name, "reach_again");
}

/// Issue 14 item 3: a flood's replaced goals are counted as coalesced and
/// the loop runs with the last one.
#[test]
fn a_flood_s_replaced_goals_are_coalesced_and_the_last_value_wins() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    cycles(&mut parts, 5, &mut sink);
    let before = parts.rt.stats();
    let now = Instant::now();
    let last = [0.31, -0.2, 0.9];
    for i in 0..500 {
        let x = 0.1 + 1e-4 * f64::from(i);
        parts.host.goal("right_hand", &hand_goal(x), now).unwrap();
    }
    let g = serde_json::json!({ "position": last }).to_string();
    parts.host.goal("right_hand", g.as_bytes(), now).unwrap();
    // A state is published every 10th cycle (100 Hz at 1 kHz).
    cycles(&mut parts, 10, &mut sink);
    let stats = parts.rt.stats();
    assert_eq!(stats.inputs_coalesced - before.inputs_coalesced, 500);
    assert_eq!(stats.goals_applied - before.goals_applied, 1);
    let s = sink.last_state("right_hand");
    let d: f64 = (0..3)
        .map(|k| (last[k] - s.position[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        (s.error - d).abs() < 1e-6,
        "error {} for a distance of {d} to the last goal",
        s.error
    );
}

/// A goal that only sets a velocity, replacing one that set a position
/// before the loop took it, keeps that position.
#[test]
fn a_coalesced_goal_keeps_the_fields_of_the_one_it_replaced() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    cycles(&mut parts, 5, &mut sink);
    let now = Instant::now();
    let target = [0.3, -0.25, 0.95];
    let g = serde_json::json!({ "position": target }).to_string();
    parts.host.goal("right_hand", g.as_bytes(), now).unwrap();
    parts
        .host
        .goal("right_hand", br#"{"velocity":[0,0,0]}"#, now)
        .unwrap();
    cycles(&mut parts, 10, &mut sink);
    let s = sink.last_state("right_hand");
    let d: f64 = (0..3)
        .map(|k| (target[k] - s.position[k]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(
        (s.error - d).abs() < 1e-6,
        "the position of the replaced goal was lost"
    );
}

/// Issue 14 item 3: 3000 malformed goals over 0.3 s of loop time give a
/// bounded number of events whose counts add up to every refusal.
#[test]
fn rejection_events_are_bounded_under_a_flood_of_malformed_payloads() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    let now = Instant::now();
    let n_cycles = 300;
    for _ in 0..n_cycles {
        for _ in 0..10 {
            let e = parts
                .host
                .goal("right_hand", b"{\"position\":[0.3,", now)
                .unwrap_err();
            parts
                .host
                .reject("strata/jvrc1/primitives/right_hand/goal", &e);
        }
        assert_eq!(parts.rt.cycle(), CycleStatus::Running);
        parts.host.drain(&mut sink);
    }
    parts.host.flush_rejections();
    parts.host.drain(&mut sink);
    let counts: Vec<u64> = sink
        .events()
        .into_iter()
        .filter_map(|e| match e {
            EventMsg::RejectedInput { count, code, .. } => {
                assert_eq!(code, code::INVALID_JSON);
                Some(count)
            }
            _ => None,
        })
        .collect();
    let intervals = (n_cycles as f64 / 1000.0 / REJECTION_INTERVAL).ceil() as usize + 1;
    assert!(
        counts.len() <= 2 * intervals,
        "{} events for one reason over {intervals} intervals",
        counts.len()
    );
    assert_eq!(counts.iter().sum::<u64>(), 3000);
    assert_eq!(parts.rt.stats().inputs_rejected, 3000);
}

/// Refusals on more keys than an interval tells apart are counted in one
/// more event, never one event each.
#[test]
fn refusals_on_many_keys_give_at_most_one_event_per_reason_kept_and_one_for_the_rest() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    let now = Instant::now();
    for i in 0..1000 {
        let key = format!("strata/jvrc1/primitives/nobody_{i}/goal");
        let e = parts
            .host
            .goal(&format!("nobody_{i}"), &hand_goal(0.3), now)
            .unwrap_err();
        parts.host.reject(&key, &e);
    }
    parts.host.flush_rejections();
    parts.host.drain(&mut sink);
    let events = sink.events();
    assert_eq!(events.len(), MAX_REJECTION_REASONS + 1);
    let total: u64 = events
        .iter()
        .map(|e| match e {
            EventMsg::RejectedInput { count, .. } => *count,
            _ => 0,
        })
        .sum();
    assert_eq!(total, 1000);
}

/// Issue 14 item 1: 10 MB that are not even JSON are refused as too large,
/// by their size alone.
#[test]
fn an_oversize_payload_is_refused_before_it_is_parsed() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let huge = vec![b'['; 10_000_000];
    let now = Instant::now();
    for e in [
        parts.host.goal("right_hand", &huge, now).unwrap_err(),
        parts.host.gains("right_hand", &huge).unwrap_err(),
        parts.host.obstacles(&huge).unwrap_err(),
        parts.host.action(&huge).unwrap_err(),
    ] {
        assert_eq!(e.code, code::TOO_LARGE, "{e}");
    }
    let e = parts.host.robot_state_in(&huge).unwrap_err();
    assert_eq!(e.code, code::TOO_LARGE);
    let e = parts.host.preparer().prepare(&huge).err().unwrap();
    assert_eq!(e.code, code::TOO_LARGE);
    assert!(
        e.message.contains(&MAX_BEHAVIOUR_PAYLOAD.to_string()),
        "{e}"
    );
    // At the limit the size is no reason: the JSON is.
    let at_limit = vec![b' '; MAX_GOAL_PAYLOAD];
    let e = parts.host.goal("right_hand", &at_limit, now).unwrap_err();
    assert_eq!(e.code, code::INVALID_JSON);
}

/// An action whose second goal is refused applies none of them, and the
/// listing keeps the first primitive's goal.
#[test]
fn an_action_is_applied_all_or_nothing() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let mut sink = Recorder::default();
    cycles(&mut parts, 5, &mut sink);
    let listed = |host: &Host| -> PrimitiveInfo {
        host.primitives()
            .into_iter()
            .find(|p| p.name == "right_hand")
            .unwrap()
    };
    let before = listed(&parts.host).goal;
    let bad = concat!(
        r#"{"policy":"halt","goals":[{"primitive":"right_hand","goal":{"position":[0.3,-0.2,0.9]}},"#,
        r#"{"primitive":"com","goal":{"position":[0,0,1e400]}}]}"#
    );
    let e = parts.host.action(bad.as_bytes()).unwrap_err();
    assert_eq!(
        (e.code, e.path.as_str()),
        (code::NON_FINITE, "goals[1].goal.position[2]")
    );
    let e = parts
        .host
        .action(&action(&[
            ("right_hand", position([0.3, -0.2, 0.9])),
            (
                "com",
                GoalMsg {
                    orientation: Some([0.0, 0.0, 0.0, 1.0]),
                    ..GoalMsg::default()
                },
            ),
        ]))
        .unwrap_err();
    assert_eq!(
        (e.code, e.path.as_str()),
        (code::NOT_APPLICABLE, "goals[1].goal.orientation")
    );
    let e = parts
        .host
        .action(&action(&[("left_hand", position([0.3, 0.2, 0.9]))]))
        .unwrap_err();
    assert_eq!(
        (e.code, e.path.as_str()),
        (code::UNKNOWN_PRIMITIVE, "goals[0].primitive")
    );
    assert_eq!(listed(&parts.host).goal, before);
    cycles(&mut parts, 3, &mut sink);
    assert_eq!(parts.rt.stats().inputs_applied, 0);
    let ok = parts
        .host
        .action(&action(&[("right_hand", position([0.3, -0.2, 0.9]))]))
        .unwrap();
    assert_eq!(ok.policy, "halt");
    cycles(&mut parts, 1, &mut sink);
    assert_eq!(parts.rt.stats().inputs_applied, 1);
}

/// The largest per-cycle change of any commanded torque over 300 cycles
/// from start, with a hand step after 50.
fn largest_torque_step(max_torque_rate: Option<f64>) -> f64 {
    let mut config = sim_config();
    config.max_torque_rate = max_torque_rate;
    let mut parts = realtime::split(&config).unwrap();
    let mut sink = Recorder::default();
    cycles(&mut parts, 1, &mut sink);
    let mut previous = parts.rt.torque().to_vec();
    let mut largest: f64 = 0.0;
    for i in 0..300 {
        if i == 50 {
            parts
                .host
                .goal("right_hand", &hand_goal(0.45), Instant::now())
                .unwrap();
        }
        cycles(&mut parts, 1, &mut sink);
        let tau = parts.rt.torque();
        for (t, p) in tau.iter().zip(&previous) {
            largest = largest.max((t - p).abs());
        }
        previous.copy_from_slice(tau);
    }
    largest
}

/// Issue 14 item 2: with a slew limit of 200 N m/s at 1 kHz no commanded
/// torque moves more than 0.2 N m a cycle; without it the same step moves
/// more.
#[test]
fn the_slew_limit_bounds_every_commanded_torque_step() {
    let limited = largest_torque_step(Some(200.0));
    assert!(
        limited <= 0.2 + 1e-9,
        "a step of {limited} N m in one cycle"
    );
    let free = largest_torque_step(None);
    assert!(
        free > 0.2,
        "the unlimited step ({free} N m) does not test the limit"
    );
}

/// Issue 14 items 1 and 3 over Zenoh: a 10 MB goal is refused as too large;
/// 2000 goals flooding one primitive leave a behaviour install and an
/// action answered; an action's reply is the accepted message.
#[tokio::test(flavor = "multi_thread")]
async fn over_zenoh_oversize_is_refused_and_a_flood_leaves_installs_and_actions_answered() {
    let (handle, _a, b) = controller(sim_config()).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let goal = keys::goal(&robot(), &Id::new("right_hand").unwrap());
    // Blocking, not Zenoh's default of dropping under congestion: a 10 MB
    // sample is fragmented, and on a loaded machine its fragments can find
    // the queue full; dropped, it would never reach the controller to be
    // refused (this test then timed out, a few runs in twenty under load).
    within(
        b.put(goal.clone(), vec![b' '; 10_000_000])
            .congestion_control(CongestionControl::Block),
    )
    .await
    .unwrap();
    assert_eq!(rejection(&events, &goal).await.0, code::TOO_LARGE);
    // Not read from here on: a FIFO left unread holds up the session.
    drop(events);
    let behaviour = keys::behaviour(&robot());
    let err = get(&b, &behaviour, Some(vec![b'{'; 2 * MAX_BEHAVIOUR_PAYLOAD]))
        .await
        .unwrap_err();
    assert_eq!(
        from_json_slice::<ErrorMsg>(&err).unwrap().code,
        code::TOO_LARGE
    );

    for i in 0..2000 {
        let x = 0.2 + 1e-5 * f64::from(i);
        within(b.put(goal.clone(), hand_goal(x))).await.unwrap();
    }
    let mut next = reach();
    next.name = "reach_after_flood".into();
    let body = serde_json::to_vec(&next).unwrap();
    let accepted: BehaviourSpec =
        from_json_slice(&get(&b, &behaviour, Some(body)).await.unwrap()).unwrap();
    assert_eq!(accepted.name, "reach_after_flood");
    let body = action(&[("right_hand", position([0.3, -0.25, 0.9]))]);
    let reply: ActionMsg = from_json_slice(
        &get(&b, &keys::actions(&robot()), Some(body.clone()))
            .await
            .unwrap(),
    )
    .unwrap();
    assert_eq!(serde_json::to_vec(&reply).unwrap(), body);
    let err = get(&b, &keys::actions(&robot()), Some(b"{}".to_vec()))
        .await
        .unwrap_err();
    assert_eq!(
        from_json_slice::<ErrorMsg>(&err).unwrap().code,
        code::MISSING_FIELD
    );
    let report = handle.shutdown().await;
    assert_eq!(report.stats.dropped_inputs, 0);
}

/// The discrete stability bounds are those of the loop's own period: gains
/// stable at 1 kHz (`Kp dt^2 + 2 Kd dt` = 0.49) are refused at 100 Hz (4.9),
/// at start and in a behaviour sent later, with the bound in the message.
#[test]
fn gains_are_checked_against_the_loop_rate_not_the_default_one() {
    let mut stiff = reach();
    let hand = stiff
        .levels
        .iter_mut()
        .flat_map(|l| &mut l.primitives)
        .find(|p| p.name == "right_hand")
        .unwrap();
    let gains = &mut hand.gains;
    gains.stiffness = Some(strata_schemas::PerAxis::Uniform(2500.0));
    gains.damping = Some(strata_schemas::PerAxis::Uniform(120.0));
    let mut config = sim_config();
    config.behaviour = stiff.clone();
    let at_1_khz = realtime::split(&config).unwrap();
    drop(at_1_khz);
    config.rate = 100.0;
    config.publish_rate = 50.0;
    config.telemetry_rate = 10.0;
    let Err(refused) = realtime::split(&config) else {
        panic!("stiffness 2500 with damping 120 is unstable at 100 Hz")
    };
    assert!(refused.to_string().contains("100 Hz"), "{refused}");
    config.behaviour = reach();
    let parts = realtime::split(&config).unwrap();
    let e = parts
        .host
        .preparer()
        .prepare(&serde_json::to_vec(&stiff).unwrap())
        .err()
        .unwrap();
    assert_eq!(e.code, code::OUT_OF_RANGE, "{e}");
    assert!(e.path.contains("gains"), "{e}");
}

/// An obstacle's velocity and angular velocity are checked as the
/// constraint will use them: finite and within the robot's velocity caps;
/// a moving sphere and a turning bar within them are taken.
#[test]
fn an_obstacle_velocity_is_checked_before_it_reaches_the_loop() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    let sphere = |v: &str| {
        format!(r#"[{{"type":"sphere","center":[0.5,-0.3,1.0],"radius":0.1,"velocity":{v}}}]"#)
    };
    parts
        .host
        .obstacles(sphere("[0, 0.3, 0]").as_bytes())
        .unwrap();
    let e = parts
        .host
        .obstacles(sphere("[0, 300, 0]").as_bytes())
        .unwrap_err();
    assert_eq!(e.code, code::OUT_OF_RANGE, "{e}");
    assert!(e.message.contains("velocity"), "{e}");
    let e = parts
        .host
        .obstacles(sphere("[0, 1]").as_bytes())
        .unwrap_err();
    assert_eq!(e.code, code::WRONG_LENGTH, "{e}");
    assert_eq!(e.path, "[0].velocity", "{e}");
    // So is an angular velocity, against the angular velocity cap.
    let turning = |w: &str| {
        format!(
            r#"[{{"type":"box","center":[0.5,-0.6,1.0],"half_extents":[0.3,0.01,0.02],"angular_velocity":{w}}}]"#
        )
    };
    parts
        .host
        .obstacles(turning("[0, 0, 1.5]").as_bytes())
        .unwrap();
    let e = parts
        .host
        .obstacles(turning("[0, 0, 300]").as_bytes())
        .unwrap_err();
    assert_eq!(e.code, code::OUT_OF_RANGE, "{e}");
    assert!(e.message.contains("angular velocity"), "{e}");
    let e = parts
        .host
        .obstacles(turning("[0, 1]").as_bytes())
        .unwrap_err();
    assert_eq!(e.code, code::WRONG_LENGTH, "{e}");
    assert_eq!(e.path, "[0].angular_velocity", "{e}");
}
