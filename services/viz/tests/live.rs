//! The live view over a real Zenoh session, fed by a fake controller (puts
//! and queryables on the same session), recording to an `.rrd` file.

use std::path::{Path, PathBuf};

use strata_model::{LoadedRobot, PackagePath};
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    BaseEstimateMsg, BaseTruthMsg, CategoryMsg, EffectiveMassMsg, EventMsg, GainsMsg, GoalMsg,
    KindMsg, LawMsg, PrimitiveInfo, PrimitiveStateMsg, RobotStateMsg, ShapeMsg, TelemetryMsg,
};
use strata_testkit::net::{TIMEOUT, bounded, listening_peer, within};
use strata_viz::{Sink, VizStats, start};

fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")
}

/// A peer on loopback that listens on a port of its own.
async fn session() -> zenoh::Session {
    listening_peer().await.0
}

/// The live view of `robot` on `session`, started (within the limit) with `sink`.
async fn view(session: &zenoh::Session, robot: &Id, sink: Sink) -> strata_viz::VizHandle {
    within(start(
        session.clone(),
        robot.clone(),
        &robot_dir(),
        &PackagePath::new(),
        sink,
    ))
    .await
    .unwrap()
}

/// The JSON bytes of a wire payload.
macro_rules! json {
    ($x:expr) => {
        serde_json::to_vec(&$x).unwrap()
    };
}

fn hand_state(stamp: f64) -> PrimitiveStateMsg {
    PrimitiveStateMsg {
        name: "right_hand".into(),
        kind: "position".into(),
        stamp,
        rows: 3,
        position: vec![0.3, -0.2, 0.9],
        velocity: vec![0.0; 3],
        force: vec![0.0; 3],
        distance: None,
        wrench: None,
        active: true,
        activation: 1.0,
        feasible: true,
        margin: 0.4,
        discarded: 0,
        error: 0.05,
    }
}

fn foot_state(stamp: f64) -> PrimitiveStateMsg {
    PrimitiveStateMsg {
        name: "left_foot".into(),
        kind: "foot".into(),
        stamp,
        rows: 6,
        position: vec![0.0, 0.1, 0.0],
        velocity: vec![0.0; 6],
        force: Vec::new(),
        distance: None,
        wrench: Some([0.0, 0.0, 300.0, 0.0, 0.0, 0.0]),
        active: true,
        activation: 1.0,
        feasible: true,
        margin: 0.8,
        discarded: 0,
        error: 0.0,
    }
}

fn listing() -> Vec<PrimitiveInfo> {
    let hand = PrimitiveInfo {
        name: "right_hand".into(),
        kind: KindMsg::Position {
            frame: "R_WRIST_Y_S".into(),
            offset: [0.0; 3],
            axes: [true; 3],
        },
        level: 3,
        level_name: "tasks".into(),
        category: CategoryMsg::Task,
        law: LawMsg::Pd,
        enabled: true,
        gains: GainsMsg::default(),
        goal: GoalMsg {
            position: Some([0.35, -0.2, 0.95]),
            ..GoalMsg::default()
        },
        readable: vec!["position".into()],
        writable: vec!["goal.position".into()],
    };
    // A disabled task (as `left_hand` in `reach`): its effective mass has no
    // rows, which is nothing to draw and nothing to refuse.
    let disabled = PrimitiveInfo {
        name: "left_hand".into(),
        enabled: false,
        ..hand.clone()
    };
    vec![hand, disabled]
}

fn no_rows(stamp: f64) -> EffectiveMassMsg {
    EffectiveMassMsg {
        primitive: "left_hand".into(),
        stamp,
        rows: Vec::new(),
        lambda: Vec::new(),
        prioritized_lambda: Vec::new(),
    }
}

fn effective_mass(stamp: f64) -> EffectiveMassMsg {
    EffectiveMassMsg {
        primitive: "right_hand".into(),
        stamp,
        rows: vec!["x".into(), "y".into(), "z".into()],
        lambda: vec![
            vec![2.0, 0.1, 0.0],
            vec![0.1, 3.0, 0.0],
            vec![0.0, 0.0, 4.0],
        ],
        prioritized_lambda: vec![
            vec![4.0, 0.2, 0.0],
            vec![0.2, 6.0, 0.0],
            vec![0.0, 0.0, 8.0],
        ],
    }
}

/// Answers `key` with `body` until the session closes.
async fn serve(
    session: &zenoh::Session,
    key: String,
    body: Vec<u8>,
) -> tokio::task::JoinHandle<()> {
    let q = session.declare_queryable(key).await.unwrap();
    tokio::spawn(async move {
        while let Ok(query) = q.recv_async().await {
            let _ = query.reply(query.key_expr().clone(), body.clone()).await;
        }
    })
}

async fn wait_for(view: &strata_viz::VizHandle, what: impl Fn(&VizStats) -> bool) -> VizStats {
    let mut rx = view.watch();
    let stats = bounded(TIMEOUT, "the view to log", rx.wait_for(|s| what(s)))
        .await
        .unwrap();
    *stats
}

#[tokio::test(flavor = "multi_thread")]
async fn a_fake_controller_stream_is_logged_to_a_non_empty_rrd_file() {
    let robot = Id::new("jvrc1").unwrap();
    let hand = Id::new("right_hand").unwrap();
    let session = session().await;
    let listing_q = serve(&session, keys::primitives(&robot), json!(listing())).await;
    let mass_q = serve(
        &session,
        keys::effective_mass(&robot, &hand),
        json!(effective_mass(1.0)),
    )
    .await;
    let disabled_q = serve(
        &session,
        keys::effective_mass(&robot, &Id::new("left_hand").unwrap()),
        json!(no_rows(1.0)),
    )
    .await;

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.rrd");
    let view = view(&session, &robot, Sink::Save(path.clone())).await;

    let model = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap().model;
    let put = |key: String, body: Vec<u8>| {
        let session = session.clone();
        async move { within(session.put(key, body)).await.unwrap() }
    };
    for i in 0..3 {
        let stamp = 1.0 + 0.1 * f64::from(i);
        let state = RobotStateMsg {
            stamp,
            q: model.neutral(),
            v: vec![0.0; model.nv],
            contact_forces: Vec::new(),
            dof_names: None,
            imu: None,
        };
        put(keys::state(&robot), json!(state)).await;
        put(
            keys::primitive_state(&robot, &hand),
            json!(hand_state(stamp)),
        )
        .await;
        let foot = Id::new("left_foot").unwrap();
        put(
            keys::primitive_state(&robot, &foot),
            json!(foot_state(stamp)),
        )
        .await;
    }
    let goal = GoalMsg {
        position: Some([0.4, -0.2, 1.0]),
        ..GoalMsg::default()
    };
    put(keys::goal(&robot, &hand), json!(goal)).await;
    let obstacles = vec![ShapeMsg::Sphere {
        center: [0.5, 0.0, 1.0],
        radius: 0.1,
        velocity: None,
        angular_velocity: None,
    }];
    put(keys::obstacles(&robot), json!(obstacles)).await;
    let event = EventMsg::Feasibility {
        primitive: "right_hand".into(),
        feasible: false,
        margin: 0.01,
        stamp: 1.2,
    };
    put(keys::events(&robot), json!(event)).await;
    let telemetry = TelemetryMsg {
        stamp: 1.2,
        rate: 1000.0,
        cycles: 1200,
        compute_median_ns: 40_000,
        compute_p99_ns: 60_000,
        compute_max_ns: 90_000,
        jitter_p99_ns: 10_000,
        deadline_misses: 0,
        dropped_inputs: 0,
        dropped_outputs: 0,
        goal_latency_median_ns: 300_000,
        goal_latency_p99_ns: 500_000,
        goals_applied: 0,
        inputs_applied: 0,
        inputs_coalesced: 0,
        inputs_rejected: 0,
        max_torque_fraction: 0.0,
        non_finite_torques: 0,
        commanding: true,
        estimate: Some(BaseEstimateMsg {
            stamp: 1.199,
            base_pose: [0.0, 0.0, 0.81, 0.0, 0.0, 0.0, 1.0],
            position_std: 0.002,
            contacts: [true, true, false, false],
            truth: Some(BaseTruthMsg {
                stamp: 1.199,
                base_pose: [0.0, 0.0, 0.8, 0.0, 0.0, 0.0, 1.0],
                base_twist: [0.0; 6],
            }),
            ..BaseEstimateMsg::default()
        }),
    };
    put(keys::telemetry(&robot), json!(telemetry)).await;

    let seen = wait_for(&view, |s| {
        s.robot_poses >= 1
            && s.primitive_states >= 6
            && s.events >= 1
            && s.effective_masses >= 1
            && s.base_truths >= 1
    })
    .await;
    assert_eq!(seen.dropped, 0);
    assert_eq!(seen.refused, 0);

    let stats = within(view.shutdown()).await.unwrap();
    assert!(stats.received >= seen.received);
    listing_q.abort();
    mass_q.abort();
    disabled_q.abort();
    let len = std::fs::metadata(&path).unwrap().len();
    assert!(len > 0, "{} is empty", path.display());
    within(session.close()).await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn malformed_payloads_are_refused_and_counted_without_stopping_the_view() {
    let robot = Id::new("jvrc1").unwrap();
    let session = session().await;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.rrd");
    let view = view(&session, &robot, Sink::Save(path.clone())).await;
    let bad = [
        (
            keys::state(&robot),
            br#"{"stamp":1,"q":[0,0],"v":[]}"#.to_vec(),
        ),
        (keys::telemetry(&robot), b"not json".to_vec()),
        (keys::obstacles(&robot), br#"[{"type":"cube"}]"#.to_vec()),
        (keys::events(&robot), br#"{"type":"feasibility"}"#.to_vec()),
    ];
    for (key, body) in bad {
        within(session.put(key, body)).await.unwrap();
    }
    let seen = wait_for(&view, |s| s.refused >= 4).await;
    assert_eq!(seen.robot_poses, 0);
    assert_eq!(seen.events, 0);
    // Still logging: a good event after the bad ones.
    let event = EventMsg::Activation {
        primitive: "obstacles".into(),
        active: true,
        stamp: 2.0,
    };
    within(session.put(keys::events(&robot), json!(event)))
        .await
        .unwrap();
    wait_for(&view, |s| s.events == 1).await;
    within(view.shutdown()).await.unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 0);
    within(session.close()).await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn connecting_to_an_absent_viewer_starts_and_shuts_down_in_bounded_time() {
    let port = strata_testkit::net::free_port();
    let robot = Id::new("jvrc1").unwrap();
    let session = session().await;
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let view = view(&session, &robot, Sink::Connect(Some(url))).await;
    // Nothing listens: the flush may fail, but shutdown returns.
    let _ = within(view.shutdown()).await;
    within(session.close()).await.unwrap();
}

#[tokio::test(flavor = "multi_thread")]
async fn a_viewer_url_that_is_not_a_proxy_endpoint_is_refused() {
    let session = session().await;
    let robot = Id::new("jvrc1").unwrap();
    let sink = Sink::Connect(Some("not a url".into()));
    let err = within(start(
        session.clone(),
        robot,
        &robot_dir(),
        &PackagePath::new(),
        sink,
    ))
    .await;
    assert!(matches!(err, Err(strata_viz::VizError::Recording(_))));
    within(session.close()).await.unwrap();
}
