//! The role matrix enforced by a real `strata router` process over mutual
//! TLS, with the certificates and role files of `strata deploy init`
//! (issue 13, item 5): one client session per role, each opened from its
//! `<role>.json5` as any node of the deployment opens it, and every flow
//! of the matrix tried between every pair of roles, on every key of a robot
//! of the deployment (`jvrc1`) and of one outside it (`g1`):
//!
//! - put and subscribe: every role puts on every key, every role
//!   subscribes to every key; a put reaches a subscription if and only if
//!   the putter may `put` and the subscriber may `sub` the key;
//! - query and answer: every role answers every key and queries every key;
//!   a query gets a role's reply if and only if the querier may `query`
//!   and the answerer may `answer`;
//! - liveliness: each role in turn declares a token on every key, and the
//!   others ask who is alive there; a token is seen if and only if its
//!   holder may `token` and the asker may `watch`.
//!
//! Clients without a certificate, or with one of another authority, cannot
//! connect at all. And with the robot's processes (`strata simulator` as
//! the driver, `strata controller` on it, `strata supervisor`): what an
//! observer, an operator or a supervisor's session may not do leaves the
//! robot as it was, and what the operator and the supervisor may do works.

mod common;
mod deployed;

use std::collections::{BTreeSet, HashMap};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::distance;
use deployed::{
    Running, TOKEN, controller, deploy, hand, role, router, simulator, supervisor, until_supervised,
};
use strata_deploy::Role;
use strata_deploy::matrix::{Access, Scope, Topic, accesses, every_topic};
use strata_schemas::TelemetryMsg;
use strata_schemas::keys::{Id, Key};
use strata_testkit::net::{free_port, within};
use zenoh::Session;
use zenoh::sample::Locality;

/// How long a query waits for its replies (a denied query is dropped by
/// the router and ends only when this expires).
const QUERY: Duration = Duration::from_secs(1);
/// How long denied puts are given to arrive before the check.
const SETTLE: Duration = Duration::from_millis(500);

/// A key of every topic: of `jvrc1` (in the deployment) and of `g1` (not
/// in it), the primitive `right_hand`; with its topic and whether its
/// robot is deployed.
fn keys() -> Vec<(String, Topic, bool)> {
    let mut out = Vec::new();
    for (robot, deployed) in [("jvrc1", true), ("g1", false)] {
        let robot = Id::new(robot).unwrap();
        for topic in every_topic() {
            let key = match topic {
                Topic::Robot(topic) => Key::Robot {
                    robot: robot.clone(),
                    topic,
                },
                Topic::Primitive(topic) => Key::Primitive {
                    robot: robot.clone(),
                    primitive: Id::new("right_hand").unwrap(),
                    topic,
                },
            };
            out.push((key.to_string(), topic, deployed));
        }
    }
    out
}

/// Whether the matrix lets `role` do `access` on `topic` of a robot
/// (deployed or not).
fn may(role: Role, access: Access, topic: Topic, deployed: bool) -> bool {
    accesses(role, topic)
        .into_iter()
        .any(|(a, scope)| a == access && (deployed || scope == Scope::EveryRobot))
}

/// The deployment's router, running, and a client session per role.
struct Deployment {
    _dir: tempfile::TempDir,
    _router: Running,
    sessions: Vec<(Role, Session)>,
}

impl Deployment {
    async fn start() -> Deployment {
        let dir = tempfile::tempdir().unwrap();
        let out = deploy(dir.path());
        let router = router(&out, dir.path()).await;
        let mut sessions = Vec::new();
        for r in Role::ALL {
            sessions.push((r, deployed::open(&out, r.name()).await));
        }
        Deployment {
            _dir: dir,
            _router: router,
            sessions,
        }
    }
}

/// What arrived where: `(receiving role, key, sending role)`.
type Seen = Arc<Mutex<BTreeSet<(Role, String, Role)>>>;

fn role_named(name: &str) -> Option<Role> {
    Role::ALL.into_iter().find(|r| r.name() == name)
}

fn sender(payload: &zenoh::bytes::ZBytes) -> Option<Role> {
    role_named(&payload.try_to_string().ok()?)
}

/// Every `(receiver, key, sender)` that the matrix lets through for a
/// flow in which the sender needs `send` and the receiver `receive`.
fn expected(send: Access, receive: Access) -> BTreeSet<(Role, String, Role)> {
    let mut out = BTreeSet::new();
    for (key, topic, deployed) in keys() {
        for from in Role::ALL {
            for to in Role::ALL {
                if from != to
                    && may(from, send, topic, deployed)
                    && may(to, receive, topic, deployed)
                {
                    out.insert((to, key.clone(), from));
                }
            }
        }
    }
    out
}

/// Repeats `round` until `seen` holds all of `want` (declarations reach
/// the router and the other sessions asynchronously), then twice more and
/// a settling pause, so that a flow the router wrongly let through would
/// have arrived too.
async fn until_all<F: Future<Output = ()>>(
    seen: &Seen,
    want: &BTreeSet<(Role, String, Role)>,
    round: impl Fn() -> F,
) {
    within(async {
        while !want.is_subset(&seen.lock().unwrap()) {
            round().await;
        }
    })
    .await;
    round().await;
    round().await;
    tokio::time::sleep(SETTLE).await;
}

/// Prints the flows of `got` and `want` that differ.
fn differences(
    got: &BTreeSet<(Role, String, Role)>,
    want: &BTreeSet<(Role, String, Role)>,
) -> String {
    let extra: Vec<_> = got.difference(want).collect();
    let missing: Vec<_> = want.difference(got).collect();
    format!(
        "let through, denied by the matrix: {extra:?}\nmissing, allowed by the matrix: {missing:?}"
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_put_reaches_exactly_the_subscribers_the_matrix_allows() {
    let net = Deployment::start().await;
    let seen = Seen::default();
    let mut held = Vec::new();
    for (to, session) in &net.sessions {
        for (key, _, _) in keys() {
            let (seen, to, k) = (seen.clone(), *to, key.clone());
            let subscriber = session
                .declare_subscriber(key)
                .allowed_origin(Locality::Remote)
                .callback(move |s| {
                    if let Some(from) = sender(s.payload()) {
                        seen.lock().unwrap().insert((to, k.clone(), from));
                    }
                });
            held.push(within(subscriber).await.unwrap());
        }
    }
    let want = expected(Access::Put, Access::Subscribe);
    let round = || async {
        for (from, session) in &net.sessions {
            for (key, _, _) in keys() {
                within(session.put(key, from.name())).await.unwrap();
            }
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    until_all(&seen, &want, round).await;
    let got = seen.lock().unwrap().clone();
    assert_eq!(got, want, "{}", differences(&got, &want));
    for flow in [
        (Role::Controller, "strata/jvrc1/state", Role::Driver),
        (Role::Driver, "strata/jvrc1/command", Role::Controller),
        (
            Role::Controller,
            "strata/jvrc1/primitives/right_hand/goal",
            Role::Operator,
        ),
        (Role::Observer, "strata/jvrc1/policy", Role::Supervisor),
    ] {
        assert!(
            got.contains(&(flow.0, flow.1.to_string(), flow.2)),
            "{flow:?}"
        );
    }
    eprintln!(
        "{} of {} put/subscribe flows allowed",
        want.len(),
        5 * 4 * keys().len()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_query_gets_exactly_the_replies_the_matrix_allows() {
    let net = Deployment::start().await;
    let mut answering = Vec::new();
    for (from, session) in &net.sessions {
        for (key, _, _) in keys() {
            let queryable = session
                .declare_queryable(key)
                .allowed_origin(Locality::Remote);
            let queryable = within(queryable).await.unwrap();
            let name = from.name();
            answering.push(tokio::spawn(async move {
                while let Ok(query) = queryable.recv_async().await {
                    let _ = query.reply(query.key_expr().clone(), name).await;
                }
            }));
        }
    }
    let seen = Seen::default();
    let want = expected(Access::Answer, Access::Query);
    let round = || async {
        let mut asked = Vec::new();
        for (to, session) in &net.sessions {
            for (key, _, _) in keys() {
                let get = session
                    .get(key.clone())
                    .allowed_destination(Locality::Remote)
                    .timeout(QUERY);
                let (seen, to) = (seen.clone(), *to);
                let replies = within(get).await.unwrap();
                asked.push(async move {
                    while let Ok(reply) = replies.recv_async().await {
                        if let Some(from) = reply.result().ok().and_then(|s| sender(s.payload())) {
                            seen.lock().unwrap().insert((to, key.clone(), from));
                        }
                    }
                });
            }
        }
        futures_util::future::join_all(asked).await;
    };
    until_all(&seen, &want, round).await;
    let got = seen.lock().unwrap().clone();
    assert_eq!(got, want, "{}", differences(&got, &want));
    for task in answering {
        task.abort();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_liveliness_token_is_seen_by_exactly_the_watchers_the_matrix_allows() {
    let net = Deployment::start().await;
    let seen = Seen::default();
    let want = expected(Access::Token, Access::Watch);
    let by_role: HashMap<Role, &Session> = net.sessions.iter().map(|(r, s)| (*r, s)).collect();
    for holder in Role::ALL {
        let mut tokens = Vec::new();
        for (key, _, _) in keys() {
            tokens.push(
                within(by_role[&holder].liveliness().declare_token(key))
                    .await
                    .unwrap(),
            );
        }
        let holders_flows: BTreeSet<_> = want.iter().filter(|f| f.2 == holder).cloned().collect();
        let round = || async {
            let mut asked = Vec::new();
            for (to, session) in net.sessions.iter().filter(|(r, _)| *r != holder) {
                for (key, _, _) in keys() {
                    let get = session.liveliness().get(key.clone()).timeout(QUERY);
                    let (seen, to) = (seen.clone(), *to);
                    let replies = within(get).await.unwrap();
                    asked.push(async move {
                        while let Ok(reply) = replies.recv_async().await {
                            if reply.result().is_ok() {
                                seen.lock().unwrap().insert((to, key.clone(), holder));
                            }
                        }
                    });
                }
            }
            futures_util::future::join_all(asked).await;
        };
        until_all(&seen, &holders_flows, round).await;
        drop(tokens);
        // The tokens' withdrawal reaches the others before the next holder's.
        tokio::time::sleep(SETTLE).await;
    }
    let got = seen.lock().unwrap().clone();
    assert_eq!(got, want, "{}", differences(&got, &want));
}

/// A session of `config`, or its error, without retrying.
async fn connect(config: zenoh::Config) -> zenoh::Result<Session> {
    within(zenoh::open(config)).await
}

fn config_of(out: &Path, name: &str) -> zenoh::Config {
    zenoh::Config::from_file(role(out, name)).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clients_without_a_certificate_or_of_another_authority_cannot_connect_to_the_router() {
    for link in ["quic", "tls"] {
        let dir = tempfile::tempdir().unwrap();
        let (out, endpoint) = deployed::deploy_over(dir.path(), link);
        let _router = router(&out, dir.path()).await;
        let mut anonymous = config_of(&out, "observer");
        for key in ["connect_private_key", "connect_certificate"] {
            anonymous
                .insert_json5(&format!("transport/link/tls/{key}"), "null")
                .unwrap();
        }
        anonymous
            .insert_json5("transport/link/tls/enable_mtls", "false")
            .unwrap();
        assert!(connect(anonymous).await.is_err(), "{link}: no certificate");
        let other = tempfile::tempdir().unwrap();
        let other_out = other.path().join("deploy");
        deployed::deploy_with(&other_out, &["--router", &endpoint]);
        let foreign = connect(config_of(&other_out, "supervisor")).await;
        assert!(foreign.is_err(), "{link}: another authority");
        assert!(
            connect(config_of(&out, "supervisor")).await.is_ok(),
            "{link}"
        );
    }
}

/// The next message on `sub`, as JSON.
async fn next_json(sub: &deployed::Latest) -> serde_json::Value {
    let s = within(sub.recv_async()).await.unwrap();
    serde_json::from_slice(&s.payload().to_bytes()).unwrap()
}

/// The latest telemetry on `sub`, once the ones queued are read.
async fn latest_telemetry(sub: &deployed::Latest) -> TelemetryMsg {
    while sub.try_recv().ok().flatten().is_some() {}
    serde_json::from_value(next_json(sub).await).unwrap()
}

/// What the observer, the operator and a session with the supervisor's
/// certificate may not do, tried for a second: a far hand goal (observer),
/// gains, an obstacle on the hand (`held`), the robot's state one metre up,
/// a damping command, and `stand` by a behaviour query (never answered).
async fn spoof(observer: &Session, operator: &Session, supervisor_role: &Session, held: [f64; 3]) {
    let far = serde_json::json!({ "position": [held[0] + 0.5, held[1], held[2] + 0.3] });
    let gains = serde_json::json!({ "kp": 900.0 });
    let obstacle = serde_json::json!([{ "type": "sphere", "center": held, "radius": 0.1 }]);
    // One of the robot's states and one of the controller's commands, as
    // spoofs start from.
    let once =
        |key: &'static str| async move { next_json(&deployed::latest(observer, key).await).await };
    let mut state = once("strata/jvrc1/state").await;
    state["q"][2] = serde_json::json!(state["q"][2].as_f64().unwrap() + 1.0);
    let mut command = once("strata/jvrc1/command").await;
    command["mode"] = serde_json::json!("damping");
    command["tau"] = serde_json::json!([]);
    let stand = std::fs::read(format!(
        "{}/jvrc1/behaviours/stand.json",
        deployed::robots()
    ))
    .unwrap();
    let puts = [
        (
            observer,
            "strata/jvrc1/primitives/right_hand/goal",
            far.to_string(),
        ),
        (
            observer,
            "strata/jvrc1/primitives/right_hand/gains",
            gains.to_string(),
        ),
        (
            operator,
            "strata/jvrc1/primitives/right_hand/gains",
            gains.to_string(),
        ),
        (observer, "strata/jvrc1/obstacles", obstacle.to_string()),
        (operator, "strata/jvrc1/obstacles", obstacle.to_string()),
        (observer, "strata/jvrc1/state", state.to_string()),
        (operator, "strata/jvrc1/state", state.to_string()),
        (supervisor_role, "strata/jvrc1/state", state.to_string()),
        (observer, "strata/jvrc1/command", command.to_string()),
        (operator, "strata/jvrc1/command", command.to_string()),
        (supervisor_role, "strata/jvrc1/command", command.to_string()),
    ];
    for _ in 0..50 {
        for (session, key, payload) in &puts {
            within(session.put(*key, payload.clone())).await.unwrap();
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for session in [observer, operator] {
        let replies = within(
            session
                .get("strata/jvrc1/behaviour")
                .payload(stand.clone())
                .timeout(QUERY),
        )
        .await
        .unwrap();
        assert!(
            within(replies.recv_async()).await.is_err(),
            "a behaviour query was answered"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_real_processes_only_the_roles_that_may_move_the_robot_move_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = deploy(d);
    let _router = router(&out, d).await;
    let _driver = simulator(&["--zenoh-config", &role(&out, "driver")], d);
    let controller_config = role(&out, "controller");
    let _controller = controller(
        &[
            "--backend",
            "external",
            "--zenoh-config",
            &controller_config,
        ],
        d,
    );
    let http = format!("127.0.0.1:{}", free_port());
    let _supervisor = supervisor(&http, &["--zenoh-config", &role(&out, "supervisor")], d);
    let web = reqwest::Client::new();
    until_supervised(&web, &http, |alive, active| alive && active == "reach").await;

    let observer = deployed::open(&out, "observer").await;
    let operator = deployed::open(&out, "operator").await;
    // A session with the supervisor's certificate, beside the real one.
    let supervisor_role = deployed::open(&out, "supervisor").await;
    let telemetry = deployed::latest(&observer, "strata/jvrc1/telemetry").await;
    let states = deployed::latest(&observer, "strata/jvrc1/primitives/right_hand/state").await;
    tokio::time::sleep(Duration::from_secs(1)).await;
    while states.try_recv().ok().flatten().is_some() {}
    let held = hand(&states).await;
    let before = latest_telemetry(&telemetry).await;

    spoof(&observer, &operator, &supervisor_role, held).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    while states.try_recv().ok().flatten().is_some() {}
    let after = hand(&states).await;
    let now = latest_telemetry(&telemetry).await;
    assert!(
        distance(&after, &held) < 0.002,
        "the hand moved {:.4} m",
        distance(&after, &held)
    );
    assert_eq!(
        now.goals_applied, before.goals_applied,
        "a goal was applied"
    );
    assert_eq!(
        now.inputs_rejected, before.inputs_rejected,
        "an input reached the controller"
    );
    assert!(now.commanding && now.non_finite_torques == 0);
    assert_eq!(
        deployed::supervised(&web, &http).await,
        (true, "reach".to_string())
    );

    // What they may: the operator's goal moves the hand; the supervisor
    // (over its HTTP API) switches the behaviour.
    let goal = [held[0] + 0.03, held[1], held[2] + 0.03];
    let near = serde_json::json!({ "position": goal }).to_string();
    let deadline = tokio::time::Instant::now() + strata_testkit::net::TIMEOUT;
    loop {
        within(operator.put("strata/jvrc1/primitives/right_hand/goal", near.clone()))
            .await
            .unwrap();
        let at = hand(&states).await;
        if distance(&at, &goal) < 0.005 {
            break;
        }
        let telemetry = latest_telemetry(&telemetry).await;
        assert!(
            tokio::time::Instant::now() < deadline,
            "the hand is {:.4} m from the operator's goal, {:.4} m from where it was held; {telemetry:?}",
            distance(&at, &goal),
            distance(&at, &held),
        );
    }
    let switched = web
        .put(format!("http://{http}/v1/robots/jvrc1/behaviour"))
        .bearer_auth(TOKEN)
        .json(&serde_json::json!({ "name": "stand" }))
        .send()
        .await
        .unwrap();
    assert!(switched.status().is_success(), "{}", switched.status());
    until_supervised(&web, &http, |alive, active| alive && active == "stand").await;
    let replies = within(
        supervisor_role
            .get("strata/jvrc1/behaviour")
            .timeout(Duration::from_secs(10)),
    )
    .await
    .unwrap();
    let reply = within(replies.recv_async()).await.unwrap();
    let active: serde_json::Value =
        serde_json::from_slice(&reply.result().unwrap().payload().to_bytes()).unwrap();
    assert_eq!(active["name"], "stand");
}
