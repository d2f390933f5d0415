//! The supervisor over a real Zenoh network with a fake controller:
//! discovery by liveliness, the policies (halt, retreat, switch, notify)
//! with their event sequences, re-applying the active behaviour when a
//! controller comes back, adopting a running controller's behaviour, and
//! the event stream over HTTP.

mod common;

use std::path::Path;

use axum::body::Body;
use axum::extract::ConnectInfo;
use axum::http::{Request, StatusCode};
use common::*;
use http_body_util::BodyExt;
use serde_json::json;
use strata_schemas::{ControllerStatus, EventMsg, Policy};
use strata_supervisor::{
    ActivationSource, AnyEvent, AppState, RobotEvent, SupervisorEvent, SupervisorHandle,
};
use tokio::sync::broadcast::Receiver;
use tower::ServiceExt;

fn controller(status: ControllerStatus) -> impl Fn(&RobotEvent) -> bool {
    move |e| matches!(&e.event, AnyEvent::Wire(EventMsg::Controller { status: s, .. }) if *s == status)
}

/// The next event of these kinds (others, such as controller up/down, are skipped).
async fn next_of(rx: &mut Receiver<RobotEvent>, kinds: &[&str]) -> AnyEvent {
    let kinds: Vec<String> = kinds.iter().map(|k| k.to_string()).collect();
    next_event(rx, move |e| kinds.iter().any(|k| k == e.event.kind()))
        .await
        .event
}

/// What a test keeps: the robots folder, and the endpoint the supervisor's
/// session listens on.
struct Setup {
    _dir: tempfile::TempDir,
    endpoint: String,
}

/// A supervisor listening on a loopback port of its own and a fake controller running
/// `active` connected to it, found and adopted.
async fn setup(
    active: serde_json::Value,
) -> (
    Setup,
    SupervisorHandle,
    FakeController,
    Receiver<RobotEvent>,
) {
    let Supervised {
        dir,
        endpoint,
        handle,
        fake,
        mut events,
    } = supervised(|c| c, &active, Answer::Accept).await;
    let name = active["name"].as_str().unwrap();
    next_event(&mut events, controller(ControllerStatus::Up)).await;
    next_event(&mut events, activated(name, ActivationSource::Adopted)).await;
    fake.wait_for_listener().await;
    (
        Setup {
            _dir: dir,
            endpoint,
        },
        handle,
        fake,
        events,
    )
}

/// Activates `body` (a name or a composition), which must succeed.
async fn assert_activates(handle: &SupervisorHandle, body: serde_json::Value) {
    let (status, _, answer) = activate(handle.state(), body).await;
    assert_eq!(status, StatusCode::OK, "{answer}");
}

/// A supervisor on a peer connected to `endpoint` with the robots folder
/// `dir`, served, once it adopted the controller's `running` behaviour.
async fn serve_adopting(endpoint: &str, dir: &Path, running: &str) -> SupervisorHandle {
    let state = AppState::new(connected_peer(endpoint).await, config(dir)).unwrap();
    let mut events = state.subscribe();
    let handle = strata_supervisor::serve(state).await.unwrap();
    next_event(&mut events, activated(running, ActivationSource::Adopted)).await;
    handle
}

/// Asserts that `e` is the policy event of `behaviour` on `primitive` with
/// `action` (`want`); returns its detail.
fn assert_policy(e: &AnyEvent, want: (&str, &str, Policy)) -> String {
    let AnyEvent::Wire(EventMsg::Policy {
        behaviour,
        primitive,
        action,
        detail,
        ..
    }) = e
    else {
        panic!("not a policy event: {e:?}")
    };
    assert_eq!((behaviour.as_str(), primitive.as_str(), *action), want);
    detail.clone()
}

/// Reads from `events` (of `kinds`) an infeasibility event, then the policy
/// event it caused ([`assert_policy`] with `want`); returns its detail.
async fn assert_flip_then_policy(
    events: &mut Receiver<RobotEvent>,
    kinds: &[&str],
    want: (&str, &str, Policy),
) -> String {
    let flip = next_of(events, kinds).await;
    assert!(
        matches!(
            flip,
            AnyEvent::Wire(EventMsg::Feasibility {
                feasible: false,
                ..
            })
        ),
        "{flip:?}"
    );
    assert_policy(&next_of(events, kinds).await, want)
}

#[tokio::test(flavor = "multi_thread")]
async fn controllers_are_discovered_by_liveliness_and_their_departure_is_an_event() {
    let (_dir, handle, fake, mut events) = setup(fixture("stand")).await;
    let (_, _, robots) = call(handle.state(), "GET", "/v1/robots", None, None).await;
    assert_eq!(robots[0]["alive"], true);
    assert_eq!(robots[0]["active_behaviour"], "stand");
    fake.stop().await;
    next_event(&mut events, controller(ControllerStatus::Down)).await;
    let (_, _, robots) = call(handle.state(), "GET", "/v1/robots", None, None).await;
    assert_eq!(robots[0]["alive"], false);
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn halt_holds_every_task_at_its_current_position() {
    let (_dir, handle, mut fake, mut events) = setup(fixture("stand")).await;
    assert_activates(&handle, reach_with("halt")).await;
    next_of(&mut events, &["behaviour"]).await;
    fake.state("right_hand", vec![0.31, -0.22, 1.05]).await;
    fake.state("hip", vec![0.79]).await;
    fake.feasibility("right_hand", false).await;

    let kinds = ["feasibility", "policy"];
    let want = ("reach", "right_hand", Policy::Halt);
    let detail = assert_flip_then_policy(&mut events, &kinds, want).await;
    assert!(detail.contains("reaction"), "{detail}");

    let mut held = [fake.next_goal().await, fake.next_goal().await];
    held.sort_by(|a, b| a.0.cmp(&b.0));
    assert_eq!(held[0].0, "hip");
    assert_eq!(held[0].1.position, Some([0.0, 0.0, 0.79]));
    assert_eq!(held[1].0, "right_hand");
    assert_eq!(held[1].1.position, Some([0.31, -0.22, 1.05]));
    assert_eq!(held[1].1.velocity, Some(vec![0.0; 3]));

    let (_, _, robots) = call(handle.state(), "GET", "/v1/robots", None, None).await;
    assert_eq!(robots[0]["policy_reaction"]["count"], 1);
    assert!(robots[0]["policy_reaction"]["last_ms"].as_f64().unwrap() >= 0.0);
    stop_both(fake, handle).await;
}

/// `halt` goes to the controller as one `actions` query; a refusal, or no
/// answer within the action timeout, is said in the `policy` event and is
/// not counted as a reaction.
#[tokio::test(flavor = "multi_thread")]
async fn a_halt_the_controller_refuses_or_leaves_unanswered_is_a_policy_event_saying_so() {
    for (actions, says) in [
        (
            Answer::Refuse,
            "not applied: refused by the controller (unknown_primitive",
        ),
        (
            Answer::Silent,
            "not applied: no answer from the controller within 500 ms",
        ),
    ] {
        let Supervised {
            dir: _dir,
            handle,
            fake,
            mut events,
            ..
        } = supervised_answering(|c| c, &reach_with("halt"), Answer::Accept, actions).await;
        next_event(&mut events, activated("reach", ActivationSource::Adopted)).await;
        fake.wait_for_listener().await;
        fake.state("right_hand", vec![0.31, -0.22, 1.05]).await;
        fake.feasibility("right_hand", false).await;
        let kinds = ["feasibility", "policy"];
        let want = ("reach", "right_hand", Policy::Halt);
        let detail = assert_flip_then_policy(&mut events, &kinds, want).await;
        assert!(detail.contains(says), "{detail}");
        let (_, _, robots) = call(handle.state(), "GET", "/v1/robots", None, None).await;
        assert_eq!(robots[0]["policy_reaction"]["count"], 0);
        stop_both(fake, handle).await;
    }
}

#[tokio::test(flavor = "multi_thread")]
async fn retreat_restores_the_last_goal_under_which_the_primitive_was_feasible() {
    let (_dir, handle, mut fake, mut events) = setup(fixture("stand")).await;
    assert_activates(&handle, json!({"name": "reach"})).await;
    next_of(&mut events, &["behaviour"]).await;
    // A teleoperation client moves the hand, then asks for the unreachable.
    fake.teleop("right_hand", [0.3, -0.2, 1.0]).await;
    fake.teleop("right_hand", [2.0, -0.2, 1.0]).await;
    fake.feasibility("right_hand", false).await;

    let kinds = ["feasibility", "policy"];
    let want = ("reach", "right_hand", Policy::Retreat);
    let detail = assert_flip_then_policy(&mut events, &kinds, want).await;
    assert!(detail.contains("[0.3,-0.2,1.0]"), "{detail}");

    // The fake sees its own two teleop goals, then the supervisor's.
    assert_eq!(fake.next_goal().await.1.position, Some([0.3, -0.2, 1.0]));
    assert_eq!(fake.next_goal().await.1.position, Some([2.0, -0.2, 1.0]));
    let (p, g) = fake.next_goal().await;
    assert_eq!(
        (p.as_str(), g.position),
        ("right_hand", Some([0.3, -0.2, 1.0]))
    );
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn switch_activates_the_fallback_behaviour() {
    let (_dir, handle, mut fake, mut events) = setup(fixture("stand")).await;
    assert_activates(&handle, reach_with("switch")).await;
    assert_eq!(fake.next_received().await.name, "reach");
    next_of(&mut events, &["behaviour"]).await;
    fake.feasibility("right_hand", false).await;

    let kinds = ["feasibility", "policy", "behaviour"];
    let want = ("reach", "right_hand", Policy::Switch);
    let detail = assert_flip_then_policy(&mut events, &kinds, want).await;
    assert!(detail.starts_with("switched to stand"), "{detail}");
    assert_eq!(
        next_of(&mut events, &kinds).await,
        AnyEvent::Supervisor(SupervisorEvent::Behaviour {
            behaviour: "stand".into(),
            source: ActivationSource::Policy
        })
    );
    assert_eq!(fake.next_received().await.name, "stand");
    assert_eq!(fake.active().name, "stand");
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn notify_only_reports_and_flips_of_other_primitives_are_ignored() {
    let (_dir, handle, mut fake, mut events) = setup(fixture("stand")).await;
    // Not in the active behaviour: no policy.
    fake.feasibility("right_hand", false).await;
    fake.feasibility("com", false).await;
    let kinds = ["feasibility", "policy"];
    for primitive in ["right_hand", "com"] {
        match next_of(&mut events, &kinds).await {
            AnyEvent::Wire(EventMsg::Feasibility { primitive: p, .. }) => assert_eq!(p, primitive),
            other => panic!("{other:?}"),
        }
    }
    assert_policy(
        &next_of(&mut events, &kinds).await,
        ("stand", "com", Policy::Notify),
    );
    assert!(fake.goals.try_recv().is_err());
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn the_active_behaviour_is_reapplied_when_the_controller_comes_back() {
    let (set, handle, fake, mut events) = setup(fixture("stand")).await;
    assert_activates(&handle, json!({"name": "reach"})).await;
    fake.stop().await;
    next_event(&mut events, controller(ControllerStatus::Down)).await;
    // The new controller starts with its own default.
    let mut again = FakeController::start(
        Link::Connect(&set.endpoint),
        spec(&fixture("stand")),
        Answer::Accept,
    )
    .await;
    next_event(&mut events, controller(ControllerStatus::Up)).await;
    next_event(&mut events, activated("reach", ActivationSource::Reapplied)).await;
    assert_eq!(again.next_received().await.name, "reach");
    assert_eq!(again.active().name, "reach");
    again.stop().await;
    handle.shutdown().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_restarted_supervisor_adopts_the_running_behaviour_without_sending_one() {
    let dir = robots_dir();
    let mut fake =
        FakeController::start(Link::Listen, spec(&fixture("stand")), Answer::Accept).await;
    let endpoint = fake.endpoint.clone().unwrap();

    let first = serve_adopting(&endpoint, dir.path(), "stand").await;
    assert_activates(&first, json!({"name": "reach"})).await;
    assert_eq!(fake.next_received().await.name, "reach");
    first.shutdown().await;

    let second = serve_adopting(&endpoint, dir.path(), "reach").await;
    let (_, _, active) = call(
        second.state(),
        "GET",
        "/v1/robots/jvrc1/behaviour",
        None,
        None,
    )
    .await;
    assert_eq!(active["name"], "reach");
    assert!(
        fake.received.try_recv().is_err(),
        "the restart sent a behaviour"
    );
    assert_eq!(fake.active().name, "reach");
    second.shutdown().await;
    fake.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn the_event_stream_carries_controller_events_as_sse() {
    let (_dir, handle, fake, _events) = setup(fixture("stand")).await;
    let mut req = Request::get("/v1/events?robot=jvrc1")
        .body(Body::empty())
        .unwrap();
    req.extensions_mut()
        .insert(ConnectInfo(std::net::SocketAddr::from((
            [127, 0, 0, 1],
            40000,
        ))));
    let response = strata_supervisor::router(handle.state().clone())
        .oneshot(req)
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(response.headers()["content-type"], "text/event-stream");
    let mut body = response.into_body();
    fake.event(&EventMsg::Activation {
        primitive: "joint_limits".into(),
        active: true,
        stamp: 3.0,
    })
    .await;
    let rejected = EventMsg::RejectedInput {
        key: strata_testkit::net::RobotKeys::new(ROBOT).goal("hip"),
        code: "non_finite".into(),
        path: "position[0]".into(),
        reason: "value is not finite".into(),
        count: 1,
        stamp: 3.1,
    };
    fake.event(&rejected).await;
    let mut text = String::new();
    tokio::time::timeout(TIMEOUT, async {
        while !text.contains("event: rejected_input") {
            let frame = body.frame().await.unwrap().unwrap();
            if let Some(data) = frame.data_ref() {
                text.push_str(std::str::from_utf8(data).unwrap());
            }
        }
    })
    .await
    .unwrap();
    assert!(
        text.contains(
            "event: activation\ndata: {\"robot\":\"jvrc1\",\"event\":{\"type\":\"activation\""
        ),
        "{text}"
    );
    assert!(text.contains("\"path\":\"position[0]\""), "{text}");
    stop_both(fake, handle).await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_state_whose_feasible_flag_drops_triggers_the_policy_once() {
    let (_set, handle, fake, mut events) = setup(fixture("stand")).await;
    fake.state_with("com", vec![0.0, 0.0], false).await;
    // The controller's event for the same flip, then a marker.
    fake.feasibility("com", false).await;
    let marker = EventMsg::Activation {
        primitive: "joint_limits".into(),
        active: true,
        stamp: 3.0,
    };
    fake.event(&marker).await;
    let kinds = ["feasibility", "policy", "activation"];
    assert_policy(
        &next_of(&mut events, &kinds).await,
        ("stand", "com", Policy::Notify),
    );
    assert!(matches!(
        next_of(&mut events, &kinds).await,
        AnyEvent::Wire(EventMsg::Feasibility { .. })
    ));
    assert_eq!(next_of(&mut events, &kinds).await, AnyEvent::Wire(marker));
    stop_both(fake, handle).await;
}
