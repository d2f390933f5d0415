//! The supervisor with the real controller (`strata-controller`) on the
//! in-process simulated JVRC-1 (simulated clock) and the shipped
//! behaviours: activate `reach`, move the hand, send an unreachable goal
//! and see each policy act (halt, retreat, switch). The policies' event
//! sequences are also asserted against a fake controller in `tests/zenoh.rs`.

mod common;

use axum::http::StatusCode;
use common::*;
use serde_json::{Value, json};
use strata_controller::{Backend, Clock, ControllerConfig, ControllerHandle};
use strata_schemas::keys::Id;
use strata_schemas::{EventMsg, Policy, PrimitiveStateMsg};
use strata_sim::SimConfig;
use strata_supervisor::{ActivationSource, AnyEvent, AppState, RobotEvent, SupervisorHandle};
use strata_testkit::net::{RobotKeys, SYSTEM_TIMEOUT};
use tokio::sync::broadcast::Receiver;

/// A robots folder with JVRC-1 and its shipped behaviours.
fn shipped() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let src = repo().join("robots/jvrc1");
    let dst = dir.path().join(ROBOT);
    std::fs::create_dir_all(dst.join("behaviours")).unwrap();
    for f in ["jvrc1.urdf", "collision.json"] {
        std::fs::copy(src.join(f), dst.join(f)).unwrap();
    }
    for e in std::fs::read_dir(src.join("behaviours")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join("behaviours").join(e.file_name())).unwrap();
    }
    dir
}

fn shipped_behaviour(name: &str) -> Value {
    let path = repo().join(format!("robots/jvrc1/behaviours/{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

struct Rig {
    _dir: tempfile::TempDir,
    supervisor: SupervisorHandle,
    controller: ControllerHandle,
    events: Receiver<RobotEvent>,
    states: zenoh::pubsub::Subscriber<zenoh::handlers::RingChannelHandler<zenoh::sample::Sample>>,
}

async fn rig() -> Rig {
    rig_on(Sessions::Two).await
}

/// Whether the controller has a session of its own or shares the
/// supervisor's (as in `strata up`).
#[derive(PartialEq)]
enum Sessions {
    Two,
    Shared,
}

async fn rig_on(sessions: Sessions) -> Rig {
    let dir = shipped();
    let (session, endpoint) = listening_peer().await;
    let state = AppState::new(session.clone(), config(dir.path())).unwrap();
    let mut events = state.subscribe();
    let supervisor = strata_supervisor::serve(state).await.unwrap();
    let session = match sessions {
        Sessions::Two => connected_peer(&endpoint).await,
        Sessions::Shared => session,
    };
    // A ring, not a bounded queue: a full queue on the controller's session
    // would hold up its publications (local delivery waits for room).
    let states = session
        .declare_subscriber(RobotKeys::new(ROBOT).primitive_state("right_hand"))
        .with(zenoh::handlers::RingChannel::new(256))
        .await
        .unwrap();
    let mut config = ControllerConfig::new(
        Id::new(ROBOT).unwrap(),
        repo().join("robots/jvrc1"),
        spec(&shipped_behaviour("stand")),
    );
    config.backend = Backend::InProcess {
        sim: SimConfig::default(),
        clock: Clock::Simulated,
    };
    let controller = tokio::time::timeout(TIMEOUT, strata_controller::start(session, config))
        .await
        .unwrap()
        .unwrap();
    next_event(&mut events, activated("stand", ActivationSource::Adopted)).await;
    Rig {
        _dir: dir,
        supervisor,
        controller,
        events,
        states,
    }
}

impl Rig {
    async fn put(&self, uri: &str, method: &str, body: Value) -> (StatusCode, Value) {
        let (s, _, v) = send(self.supervisor.state(), method, uri, body).await;
        (s, v)
    }

    /// The hand's position from its next state publication with rows.
    async fn hand(&self) -> [f64; 3] {
        tokio::time::timeout(TIMEOUT, async {
            loop {
                let s = self.states.recv_async().await.unwrap();
                let msg: PrimitiveStateMsg =
                    serde_json::from_slice(&s.payload().to_bytes()).unwrap();
                if msg.rows == 3 {
                    return [msg.position[0], msg.position[1], msg.position[2]];
                }
            }
        })
        .await
        .unwrap()
    }

    async fn goal(&self, p: [f64; 3]) {
        let (s, v) = self
            .put(
                "/v1/robots/jvrc1/primitives/right_hand",
                "PATCH",
                json!({"goal": {"position": p}}),
            )
            .await;
        assert_eq!(s, StatusCode::ACCEPTED, "{v}");
    }

    /// Activates `reach` (with `edit` applied), moves the hand a little, then
    /// sends it 2 m ahead; returns the policy event on the hand and the
    /// reachable goal.
    async fn unreachable(&mut self, behaviour: Value) -> ((String, Policy, String), [f64; 3]) {
        let (s, v) = self
            .put("/v1/robots/jvrc1/behaviour", "PUT", behaviour)
            .await;
        assert_eq!(s, StatusCode::OK, "{v}");
        let h = self.hand().await;
        let reachable = [h[0] + 0.05, h[1], h[2] + 0.05];
        self.goal(reachable).await;
        self.goal([h[0] + 2.0, h[1], h[2] + 0.3]).await;
        let policy = tokio::time::timeout(SYSTEM_TIMEOUT, async {
            loop {
                let e = self.events.recv().await.unwrap();
                match e.event {
                    AnyEvent::Wire(EventMsg::Policy {
                        behaviour,
                        primitive,
                        action,
                        detail,
                        ..
                    }) if primitive == "right_hand" => {
                        return (behaviour, action, detail);
                    }
                    _ => {}
                }
            }
        })
        .await
        .expect("a policy event for the hand");
        (policy, reachable)
    }

    async fn stop(self) {
        self.controller.shutdown().await;
        self.supervisor.shutdown().await;
    }
}

fn reach_with(policy: &str) -> Value {
    let mut r = shipped_behaviour("reach");
    for level in r["levels"].as_array_mut().unwrap() {
        for p in level["primitives"].as_array_mut().unwrap() {
            if p["name"] == "right_hand" {
                p["policy"] = json!(policy);
                if policy == "switch" {
                    p["fallback"] = json!("stand");
                }
            }
        }
    }
    r
}

#[tokio::test(flavor = "multi_thread")]
async fn an_unreachable_hand_goal_makes_reach_retreat_to_the_reachable_one() {
    let mut rig = rig().await;
    let ((behaviour, action, detail), reachable) = rig.unreachable(json!({"name": "reach"})).await;
    assert_eq!((behaviour.as_str(), action), ("reach", Policy::Retreat));
    let shown = serde_json::to_string(&json!({"position": reachable})).unwrap();
    assert!(detail.contains(&shown), "{detail} vs {shown}");
    let (_, _, robots) = call(rig.supervisor.state(), "GET", "/v1/robots", None, None).await;
    assert!(robots[0]["policy_reaction"]["count"].as_u64().unwrap() >= 1);
    rig.stop().await;
}

/// With the controller on its session, the supervisor streams the
/// controller's events and reacts to them, and streams each event once
/// (its own `policy` events are not streamed again as they come back).
#[tokio::test(flavor = "multi_thread")]
async fn on_the_controllers_session_the_supervisor_streams_each_event_once() {
    let mut rig = rig_on(Sessions::Shared).await;
    let (s, v) = rig
        .put(
            "/v1/robots/jvrc1/behaviour",
            "PUT",
            json!({"name": "reach"}),
        )
        .await;
    assert_eq!(s, StatusCode::OK, "{v}");
    let h = rig.hand().await;
    rig.goal([h[0] + 2.0, h[1], h[2] + 0.3]).await;
    let mut seen = Vec::new();
    let kind = |seen: &[String], kind: &str| {
        let tag = format!("\"type\":\"{kind}\"");
        seen.iter().filter(|e| e.contains(&tag)).count()
    };
    let _ = tokio::time::timeout(SYSTEM_TIMEOUT, async {
        while kind(&seen, "feasibility") == 0 || kind(&seen, "policy") == 0 {
            if let AnyEvent::Wire(e) = rig.events.recv().await.unwrap().event {
                seen.push(serde_json::to_string(&e).unwrap());
            }
        }
    })
    .await;
    assert!(
        kind(&seen, "feasibility") >= 1,
        "the controller's events are streamed: {seen:?}"
    );
    assert!(
        kind(&seen, "policy") >= 1,
        "the supervisor reacts: {seen:?}"
    );
    let _ = tokio::time::timeout(std::time::Duration::from_millis(500), async {
        loop {
            if let AnyEvent::Wire(e) = rig.events.recv().await.unwrap().event {
                seen.push(serde_json::to_string(&e).unwrap());
            }
        }
    })
    .await;
    let mut distinct = seen.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(
        distinct.len(),
        seen.len(),
        "an event streamed twice: {seen:?}"
    );
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn an_unreachable_hand_goal_under_halt_holds_the_hand() {
    let mut rig = rig().await;
    let ((behaviour, action, detail), _) = rig.unreachable(reach_with("halt")).await;
    assert_eq!((behaviour.as_str(), action), ("reach", Policy::Halt));
    assert!(detail.contains("right_hand held at"), "{detail}");
    assert!(!detail.contains("not applied"), "{detail}");
    rig.stop().await;
}

#[tokio::test(flavor = "multi_thread")]
async fn an_unreachable_hand_goal_under_switch_activates_stand() {
    let mut rig = rig().await;
    let ((_, action, _), _) = rig.unreachable(reach_with("switch")).await;
    assert_eq!(action, Policy::Switch);
    next_event(
        &mut rig.events,
        activated("stand", ActivationSource::Policy),
    )
    .await;
    assert_eq!(rig.controller.behaviour().name, "stand");
    rig.stop().await;
}

#[test]
fn the_shipped_behaviours_all_load() {
    let dir = shipped();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .unwrap();
    let names = rt.block_on(async {
        let state = lonely_state(dir.path()).await;
        let (_, _, robots) = call(&state, "GET", "/v1/robots", None, None).await;
        robots[0]["behaviours"].clone()
    });
    for name in ["drill", "reach", "reach_beyond_wall", "stand"] {
        assert!(
            names.as_array().unwrap().contains(&json!(name)),
            "{name} not in {names}"
        );
    }
}
