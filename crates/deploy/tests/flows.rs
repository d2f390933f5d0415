//! The generated policy over a real Zenoh 1.10 router: the matrix's flows
//! (a declared publisher reaching a wildcard subscription, queries and
//! replies, liveliness) pass and the denied ones do not.
//!
//! Here the router listens on loopback TCP and each role's subject is its
//! session's Zenoh id instead of its certificate's common name, so that
//! every flow of the matrix is cheap to run; the rules, policies and the
//! router's enforcement are the ones a TLS deployment gets, and
//! `tests/tls.rs` runs the written files as they are, over TLS.

use std::collections::HashMap;
use std::time::Duration;

use serde_json::{Value, json};
use strata_deploy::{Role, policy, robots};
use strata_testkit::net::{ANY_PORT, config, endpoint, within};
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// How long one probe waits for its sample before sending again.
const PROBE: Duration = Duration::from_millis(100);
/// How long a query that must be answered waits for its replies (it ends
/// sooner, when the router says they are all in).
const ANSWERED: Duration = Duration::from_secs(10);
/// How long a query that must not be answered waits (a denied query is
/// dropped by the router, and ends only when this expires).
const UNANSWERED: Duration = Duration::from_millis(500);

/// A Zenoh id per role (hex).
fn zid(role: Role) -> String {
    format!(
        "{:x}",
        0xa1 + Role::ALL.iter().position(|r| *r == role).unwrap_or(0)
    )
}

/// The policy for jvrc1 and talos, each subject named by its Zenoh id.
fn policy_by_zid() -> Value {
    let ids = robots(&["jvrc1".into(), "talos".into()]).unwrap();
    let mut acl = policy::access_control(&ids);
    for subject in acl["subjects"].as_array_mut().unwrap() {
        let role = Role::ALL
            .into_iter()
            .find(|r| subject["id"] == r.name())
            .unwrap();
        *subject = json!({"id": role.name(), "zids": [zid(role)]});
    }
    acl
}

/// A router enforcing the policy and a client session per role.
struct Net {
    _router: Session,
    clients: HashMap<Role, Session>,
}

impl Net {
    async fn new() -> Net {
        let mut router = config("router", &[ANY_PORT.to_string()], &[]);
        router
            .insert_json5("access_control", &policy_by_zid().to_string())
            .unwrap();
        let router = within(zenoh::open(router)).await.unwrap();
        let at = endpoint(&router).await;
        let mut clients = HashMap::new();
        for role in Role::ALL {
            let mut c = config("client", &[], std::slice::from_ref(&at));
            c.insert_json5("id", &format!("\"{}\"", zid(role))).unwrap();
            clients.insert(role, within(zenoh::open(c)).await.unwrap());
        }
        Net {
            _router: router,
            clients,
        }
    }

    fn of(&self, role: Role) -> &Session {
        &self.clients[&role]
    }

    async fn subscribe(&self, role: Role, key: &str) -> Subscriber<FifoChannelHandler<Sample>> {
        within(self.of(role).declare_subscriber(key.to_string()))
            .await
            .unwrap()
    }

    async fn put(&self, role: Role, key: &str, payload: &str) {
        within(self.of(role).put(key.to_string(), payload.to_string()))
            .await
            .unwrap();
    }

    /// The payloads of the replies to `role`'s query on `key`, waiting
    /// at most `limit`.
    async fn query(&self, role: Role, key: &str, limit: Duration) -> Vec<String> {
        let replies = within(self.of(role).get(key.to_string()).timeout(limit))
            .await
            .unwrap();
        let mut out = Vec::new();
        while let Ok(reply) = within(replies.recv_async()).await {
            if let Ok(sample) = reply.result() {
                out.push(text(sample));
            }
        }
        out
    }
}

fn text(sample: &Sample) -> String {
    sample.payload().try_to_string().unwrap().into_owned()
}

/// Sends with `send` until `sub` receives something (the declarations
/// reach the router and the publisher's session asynchronously); the
/// sample.
async fn probe<F: Future<Output = ()>>(
    sub: &Subscriber<FifoChannelHandler<Sample>>,
    send: impl Fn() -> F,
) -> String {
    within(async {
        loop {
            send().await;
            if let Ok(Ok(sample)) = tokio::time::timeout(PROBE, sub.recv_async()).await {
                return text(&sample);
            }
        }
    })
    .await
}

/// Receives until `marker`; every payload before it.
async fn until(sub: &Subscriber<FifoChannelHandler<Sample>>, marker: &str) -> Vec<String> {
    let mut seen = Vec::new();
    loop {
        let got = text(&within(sub.recv_async()).await.unwrap());
        if got == marker {
            return seen;
        }
        seen.push(got);
    }
}

/// `denied` puts `key` first, then `allowed` a marker: what `sub`
/// receives before the marker must hold nothing of `denied`'s.
async fn denied_put_is_dropped(
    net: &Net,
    sub: &Subscriber<FifoChannelHandler<Sample>>,
    key: &str,
    denied: Role,
    allowed: Role,
) {
    for round in 0..2 {
        net.put(denied, key, denied.name()).await;
        let marker = format!("marker {round}");
        net.put(allowed, key, &marker).await;
        let before = until(sub, &marker).await;
        assert!(
            !before.iter().any(|p| p == denied.name()),
            "{} put {key}: {before:?}",
            denied.name()
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_publisher_reaches_the_supervisor_wildcard_subscription_and_the_observer() {
    let net = Net::new().await;
    let supervisor = net
        .subscribe(Role::Supervisor, "strata/*/primitives/*/state")
        .await;
    let observer = net
        .subscribe(Role::Observer, "strata/jvrc1/primitives/*/state")
        .await;
    let key = "strata/jvrc1/primitives/right_hand/state";
    let publisher = within(net.of(Role::Controller).declare_publisher(key))
        .await
        .unwrap();
    let put = || async { within(publisher.put("state")).await.unwrap() };
    assert_eq!(probe(&supervisor, put).await, "state");
    assert_eq!(probe(&observer, put).await, "state");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn goals_of_the_operator_and_supervisor_reach_the_controller_and_the_observer_s_do_not() {
    let net = Net::new().await;
    let goals = net
        .subscribe(Role::Controller, "strata/jvrc1/primitives/*/goal")
        .await;
    let key = "strata/jvrc1/primitives/right_hand/goal";
    assert_eq!(
        probe(&goals, || net.put(Role::Operator, key, "operator")).await,
        "operator"
    );
    while goals.try_recv().ok().flatten().is_some() {}
    assert_eq!(
        probe(&goals, || net.put(Role::Supervisor, key, "supervisor")).await,
        "supervisor"
    );
    while goals.try_recv().ok().flatten().is_some() {}
    denied_put_is_dropped(&net, &goals, key, Role::Observer, Role::Operator).await;
    denied_put_is_dropped(&net, &goals, key, Role::Driver, Role::Operator).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_driver_s_state_and_the_controller_s_command_reach_the_robot_and_the_controller() {
    let net = Net::new().await;
    let state = net.subscribe(Role::Controller, "strata/jvrc1/state").await;
    let command = net.subscribe(Role::Driver, "strata/jvrc1/command").await;
    let (state_key, command_key) = ("strata/jvrc1/state", "strata/jvrc1/command");
    assert_eq!(
        probe(&state, || net.put(Role::Driver, state_key, "driver")).await,
        "driver"
    );
    while state.try_recv().ok().flatten().is_some() {}
    let from_controller = || net.put(Role::Controller, command_key, "controller");
    assert_eq!(probe(&command, from_controller).await, "controller");
    while command.try_recv().ok().flatten().is_some() {}
    denied_put_is_dropped(&net, &state, state_key, Role::Observer, Role::Driver).await;
    denied_put_is_dropped(&net, &state, state_key, Role::Supervisor, Role::Driver).await;
    denied_put_is_dropped(
        &net,
        &command,
        command_key,
        Role::Operator,
        Role::Controller,
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_supervisor_s_behaviour_query_reaches_the_controller() {
    let net = Net::new().await;
    let controller = net.of(Role::Controller);
    let mut held = Vec::new();
    for key in ["strata/jvrc1/behaviour", "strata/jvrc1/primitives"] {
        let queryable = within(controller.declare_queryable(key)).await.unwrap();
        let answer = async move {
            while let Ok(query) = queryable.recv_async().await {
                let _ = query.reply(query.key_expr().clone(), "answer").await;
            }
        };
        held.push(tokio::spawn(answer));
    }
    let answered = within(async {
        loop {
            if !net
                .query(Role::Supervisor, "strata/jvrc1/behaviour", ANSWERED)
                .await
                .is_empty()
            {
                return true;
            }
        }
    })
    .await;
    assert!(answered);
    for role in [Role::Operator, Role::Observer, Role::Driver] {
        assert_eq!(
            net.query(role, "strata/jvrc1/behaviour", UNANSWERED).await,
            Vec::<String>::new(),
            "{role:?}"
        );
    }
    assert_eq!(
        net.query(Role::Observer, "strata/jvrc1/primitives", ANSWERED)
            .await,
        ["answer"]
    );
    assert_eq!(
        net.query(Role::Operator, "strata/jvrc1/primitives", ANSWERED)
            .await,
        ["answer"]
    );
    for task in held {
        task.abort();
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_supervisor_sees_the_controller_s_alive_token_and_not_an_observer_s() {
    let net = Net::new().await;
    let _forged = within(
        net.of(Role::Observer)
            .liveliness()
            .declare_token("strata/talos/alive"),
    )
    .await
    .unwrap();
    let supervisor = net.of(Role::Supervisor);
    // With its history, as the supervisor declares it: the token may reach
    // the router before the subscription does.
    let alive = within(
        supervisor
            .liveliness()
            .declare_subscriber("strata/*/alive")
            .history(true),
    )
    .await
    .unwrap();
    let _token = within(
        net.of(Role::Controller)
            .liveliness()
            .declare_token("strata/jvrc1/alive"),
    )
    .await
    .unwrap();
    let first = within(alive.recv_async()).await.unwrap();
    assert_eq!(first.key_expr().as_str(), "strata/jvrc1/alive");
    let replies = within(
        supervisor
            .liveliness()
            .get("strata/*/alive")
            .timeout(ANSWERED),
    )
    .await
    .unwrap();
    let mut tokens = Vec::new();
    while let Ok(reply) = within(replies.recv_async()).await {
        if let Ok(sample) = reply.result() {
            tokens.push(sample.key_expr().to_string());
        }
    }
    assert_eq!(tokens, ["strata/jvrc1/alive"]);
}
