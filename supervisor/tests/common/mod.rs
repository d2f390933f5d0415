//! Shared test fixtures: a robots folder with JVRC-1 and the fixture
//! behaviours, loopback Zenoh peers, a fake controller, and HTTP helpers.
#![allow(dead_code)]

use std::net::SocketAddr;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::body::Body;
use axum::extract::ConnectInfo;
use axum::http::{Request, StatusCode};
use http_body_util::BodyExt;
use serde_json::Value;
use strata_behaviours::{BehaviourSpecExt, primitive_info};
use strata_control::Controller;
use strata_model::LoadedRobot;
use strata_schemas::keys::PrimitiveTopic;
use strata_schemas::{ActionMsg, BehaviourSpec, ErrorMsg, EventMsg, GoalMsg, PrimitiveInfo};
use strata_supervisor::{
    ActivationSource, AnyEvent, AppState, RobotEvent, SupervisorConfig, SupervisorEvent,
    SupervisorHandle,
};
use strata_testkit::net::{RobotKeys, task_state};
use tokio::sync::broadcast::Receiver;
use tokio::sync::mpsc;
use tower::ServiceExt;
use zenoh::Session;
use zenoh::pubsub::Publisher;

pub use strata_testkit::net::{TIMEOUT, connected_peer, listening_peer, lonely_peer};

pub const ROBOT: &str = "jvrc1";

pub fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

pub fn fixture(name: &str) -> Value {
    let path = format!(
        "{}/tests/fixtures/jvrc1/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `reach` with `policy` for its right hand.
pub fn reach_with(policy: &str) -> Value {
    let mut r = fixture("reach");
    r["policy"] = Value::from(policy);
    r
}

/// A robots folder: `jvrc1/` with the model and the fixture behaviours.
pub fn robots_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let jvrc = dir.path().join(ROBOT);
    std::fs::create_dir_all(jvrc.join("behaviours")).unwrap();
    for f in ["jvrc1.urdf", "collision.json"] {
        std::fs::copy(repo().join("robots/jvrc1").join(f), jvrc.join(f)).unwrap();
    }
    for b in ["stand", "reach"] {
        std::fs::write(
            jvrc.join("behaviours").join(format!("{b}.json")),
            fixture(b).to_string(),
        )
        .unwrap();
    }
    dir
}

pub fn config(dir: &Path) -> SupervisorConfig {
    SupervisorConfig {
        robots_dir: dir.to_path_buf(),
        bind: SocketAddr::from(([127, 0, 0, 1], 0)),
        token: Some("secret".into()),
        query_timeout: Duration::from_millis(500),
        ..SupervisorConfig::default()
    }
}

/// A session that sees no controller.
pub async fn lonely_state(dir: &Path) -> AppState {
    AppState::new(lonely_peer().await, config(dir)).unwrap()
}

/// Sends a request through the router from a loopback peer.
pub async fn call(
    state: &AppState,
    method: &str,
    uri: &str,
    token: Option<&str>,
    body: Option<String>,
) -> (StatusCode, String, Value) {
    call_from(
        state,
        method,
        uri,
        token,
        body,
        SocketAddr::from(([127, 0, 0, 1], 40000)),
    )
    .await
}

/// Sends `body` as JSON with the token through the router from a loopback
/// peer (the write routes).
pub async fn send(
    state: &AppState,
    method: &str,
    uri: &str,
    body: impl ToString,
) -> (StatusCode, String, Value) {
    call(state, method, uri, Some("secret"), Some(body.to_string())).await
}

/// `PUT /v1/robots/jvrc1/behaviour` with `body` (a name or a composition),
/// with the token.
pub async fn activate(state: &AppState, body: impl ToString) -> (StatusCode, String, Value) {
    send(state, "PUT", "/v1/robots/jvrc1/behaviour", body).await
}

/// Sends a request through the router from `peer`.
pub async fn call_from(
    state: &AppState,
    method: &str,
    uri: &str,
    token: Option<&str>,
    body: Option<String>,
    peer: SocketAddr,
) -> (StatusCode, String, Value) {
    let mut req = Request::builder().method(method).uri(uri);
    if let Some(t) = token {
        req = req.header("authorization", format!("Bearer {t}"));
    }
    if body.is_some() {
        req = req.header("content-type", "application/json");
    }
    let mut req = req.body(body.map_or_else(Body::empty, Body::from)).unwrap();
    req.extensions_mut().insert(ConnectInfo(peer));
    let response = tokio::time::timeout(
        TIMEOUT,
        strata_supervisor::router(state.clone()).oneshot(req),
    )
    .await
    .unwrap()
    .unwrap();
    let status = response.status();
    let content_type = response
        .headers()
        .get("content-type")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    let bytes = tokio::time::timeout(TIMEOUT, response.into_body().collect())
        .await
        .unwrap()
        .unwrap()
        .to_bytes();
    let json = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    (status, content_type, json)
}

/// Waits for the next event that `pick` accepts.
pub async fn next_event(
    rx: &mut Receiver<RobotEvent>,
    pick: impl Fn(&RobotEvent) -> bool,
) -> RobotEvent {
    tokio::time::timeout(TIMEOUT, async {
        loop {
            let e = rx.recv().await.unwrap();
            if pick(&e) {
                return e;
            }
        }
    })
    .await
    .expect("event within the timeout")
}

/// Whether an event is the supervisor's activation of behaviour `name` from
/// `source`.
pub fn activated(name: &str, source: ActivationSource) -> impl Fn(&RobotEvent) -> bool {
    move |e| {
        e.event
            == AnyEvent::Supervisor(SupervisorEvent::Behaviour {
                behaviour: name.into(),
                source,
            })
    }
}

/// A started supervisor and a fake controller connected to it, from
/// [`supervised`].
pub struct Supervised {
    /// The robots folder (see [`robots_dir`]).
    pub dir: tempfile::TempDir,
    /// Where the supervisor's session listens.
    pub endpoint: String,
    pub handle: SupervisorHandle,
    pub fake: FakeController,
    /// Subscribed before the fake controller started: its discovery is in it.
    pub events: Receiver<RobotEvent>,
}

/// A supervisor with [`config`] as `configure` changes it, on a peer
/// listening on a loopback port of its own, and a fake controller running
/// `active` connected to it and answering as `answer` says.
pub async fn supervised(
    configure: impl FnOnce(SupervisorConfig) -> SupervisorConfig,
    active: &Value,
    answer: Answer,
) -> Supervised {
    supervised_answering(configure, active, answer, answer).await
}

/// [`supervised`] with a fake controller that answers behaviour queries as
/// `answer` says and the policies' `actions` queries as `actions` says.
pub async fn supervised_answering(
    configure: impl FnOnce(SupervisorConfig) -> SupervisorConfig,
    active: &Value,
    answer: Answer,
    actions: Answer,
) -> Supervised {
    let dir = robots_dir();
    let (session, endpoint) = listening_peer().await;
    let handle = strata_supervisor::start(session, configure(config(dir.path())))
        .await
        .unwrap();
    let events = handle.state().subscribe();
    let link = Link::Connect(&endpoint);
    let fake = FakeController::start_answering(link, spec(active), answer, actions).await;
    Supervised {
        dir,
        endpoint,
        handle,
        fake,
        events,
    }
}

/// Stops the fake controller, then the supervisor.
pub async fn stop_both(fake: FakeController, handle: SupervisorHandle) {
    fake.stop().await;
    handle.shutdown().await;
}

/// How a fake controller joins the network.
#[derive(Clone, Debug)]
pub enum Link<'a> {
    /// Connects to a peer listening on this endpoint.
    Connect(&'a str),
    /// Listens on a loopback port of its own ([`FakeController::endpoint`]).
    Listen,
}

/// How the fake controller answers behaviour (or `actions`) queries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    /// Accepts every spec.
    Accept,
    /// Refuses every spec with an `ErrorMsg`.
    Refuse,
    /// Never answers.
    Silent,
}

/// A controller that keeps the contract without controlling anything.
pub struct FakeController {
    pub session: Session,
    pub robot: String,
    /// Where it listens, when it was started with [`Link::Listen`].
    pub endpoint: Option<String>,
    keys: RobotKeys,
    /// The specs it received for activation.
    pub received: mpsc::UnboundedReceiver<BehaviourSpec>,
    /// The goals put on its primitives or sent in an `actions` query it
    /// accepted, by primitive.
    pub goals: mpsc::UnboundedReceiver<(String, GoalMsg)>,
    events: Publisher<'static>,
    active: Arc<Mutex<BehaviourSpec>>,
    _token: zenoh::liveliness::LivelinessToken,
    _queryables: Vec<zenoh::query::Queryable<()>>,
    _goals: zenoh::pubsub::Subscriber<()>,
}

fn infos(spec: &BehaviourSpec) -> Vec<PrimitiveInfo> {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&repo().join("robots/jvrc1"), "jvrc1").unwrap();
    let c = Controller::new(Arc::new(model), Some(&collision), &spec.to_spec().unwrap()).unwrap();
    let levels: Vec<_> = c.levels().collect();
    c.primitives()
        .iter()
        .map(|p| {
            let (name, category) = levels[p.level];
            primitive_info(p, name, category)
        })
        .collect()
}

impl FakeController {
    /// Joins the network through `link`, runs `active` and answers every
    /// query as `answer` says.
    pub async fn start(link: Link<'_>, active: BehaviourSpec, answer: Answer) -> FakeController {
        FakeController::start_answering(link, active, answer, answer).await
    }

    /// Joins the network through `link`, runs `active`, answers behaviour
    /// and primitive queries as `answer` says and `actions` queries as
    /// `actions` says.
    pub async fn start_answering(
        link: Link<'_>,
        active: BehaviourSpec,
        answer: Answer,
        actions: Answer,
    ) -> FakeController {
        let (session, endpoint) = match link {
            Link::Connect(endpoint) => (connected_peer(endpoint).await, None),
            Link::Listen => {
                let (session, endpoint) = listening_peer().await;
                (session, Some(endpoint))
            }
        };
        let robot = ROBOT.to_string();
        let keys = RobotKeys::new(&robot);
        let active = Arc::new(Mutex::new(active));
        let (tx, received) = mpsc::unbounded_channel();
        let (gtx, goals) = mpsc::unbounded_channel();

        let a = active.clone();
        let behaviour = session
            .declare_queryable(keys.behaviour())
            .callback(move |q| {
                if answer == Answer::Silent {
                    if let Some(p) = q.payload() {
                        tx.send(serde_json::from_slice(&p.to_bytes()).unwrap())
                            .unwrap();
                    }
                    // Never replied nor finished: the asker times out.
                    std::mem::forget(q);
                    return;
                }
                let key = q.key_expr().clone();
                let reply = match q.payload() {
                    None => Ok(serde_json::to_vec(&*a.lock().unwrap()).unwrap()),
                    Some(p) => {
                        let spec: BehaviourSpec = serde_json::from_slice(&p.to_bytes()).unwrap();
                        tx.send(spec.clone()).unwrap();
                        if answer == Answer::Refuse {
                            let e = ErrorMsg {
                                code: "unknown_frame".into(),
                                message: "no frame named 'x'".into(),
                                path: "levels[0].primitives[0].kind.frame".into(),
                            };
                            Err(serde_json::to_vec(&e).unwrap())
                        } else {
                            *a.lock().unwrap() = spec.clone();
                            Ok(serde_json::to_vec(&spec).unwrap())
                        }
                    }
                };
                tokio::spawn(async move {
                    match reply {
                        Ok(b) => q.reply(key, b).await.unwrap(),
                        Err(b) => q.reply_err(b).await.unwrap(),
                    }
                });
            })
            .await
            .unwrap();
        let a = active.clone();
        let primitives = session
            .declare_queryable(keys.primitives())
            .callback(move |q| {
                if answer == Answer::Silent {
                    std::mem::forget(q);
                    return;
                }
                let body = serde_json::to_vec(&infos(&a.lock().unwrap())).unwrap();
                tokio::spawn(async move {
                    q.reply(q.key_expr().clone(), body).await.unwrap();
                });
            })
            .await
            .unwrap();
        let action_goals = gtx.clone();
        let action_queryable = session
            .declare_queryable(strata_schemas::keys::actions(keys.robot()))
            .callback(move |q| {
                if actions == Answer::Silent {
                    std::mem::forget(q);
                    return;
                }
                let bytes = q.payload().unwrap().to_bytes().into_owned();
                let msg: ActionMsg = serde_json::from_slice(&bytes).unwrap();
                let reply = if actions == Answer::Refuse {
                    let e = ErrorMsg {
                        code: "unknown_primitive".into(),
                        message: "no primitive named 'x'".into(),
                        path: "goals[0].primitive".into(),
                    };
                    Err(serde_json::to_vec(&e).unwrap())
                } else {
                    for g in msg.goals {
                        let _ = action_goals.send((g.primitive, g.goal));
                    }
                    Ok(bytes)
                };
                tokio::spawn(async move {
                    match reply {
                        Ok(b) => q.reply(q.key_expr().clone(), b).await.unwrap(),
                        Err(b) => q.reply_err(b).await.unwrap(),
                    }
                });
            })
            .await
            .unwrap();
        let goal_keys = keys.clone();
        let goal_sub = session
            .declare_subscriber(keys.every_primitive(PrimitiveTopic::Goal))
            .callback(move |s| {
                let primitive = goal_keys.primitive_of(s.key_expr().as_str()).unwrap();
                let goal: GoalMsg = serde_json::from_slice(&s.payload().to_bytes()).unwrap();
                let _ = gtx.send((primitive, goal));
            })
            .await
            .unwrap();
        let events = session.declare_publisher(keys.events()).await.unwrap();
        let token = session
            .liveliness()
            .declare_token(keys.alive())
            .await
            .unwrap();
        FakeController {
            session,
            robot,
            endpoint,
            keys,
            received,
            goals,
            events,
            active,
            _token: token,
            _queryables: vec![behaviour, primitives, action_queryable],
            _goals: goal_sub,
        }
    }

    /// Waits until the supervisor's event subscription reaches this session.
    pub async fn wait_for_listener(&self) {
        tokio::time::timeout(TIMEOUT, async {
            let listener = self.events.matching_listener().await.unwrap();
            if self.events.matching_status().await.unwrap().matching() {
                return;
            }
            while let Ok(s) = listener.recv_async().await {
                if s.matching() {
                    return;
                }
            }
        })
        .await
        .unwrap();
    }

    pub async fn event(&self, e: &EventMsg) {
        self.events
            .put(serde_json::to_vec(e).unwrap())
            .await
            .unwrap();
    }

    pub async fn feasibility(&self, primitive: &str, feasible: bool) {
        let e = EventMsg::Feasibility {
            primitive: primitive.into(),
            feasible,
            margin: if feasible { 0.5 } else { 0.01 },
            stamp: 2.0,
        };
        self.event(&e).await;
    }

    /// Publishes a feasible state of a point task at `position` (its row values).
    pub async fn state(&self, primitive: &str, position: Vec<f64>) {
        self.state_with(primitive, position, true).await;
    }

    /// Publishes a state of a point task at `position` with the `feasible` flag.
    pub async fn state_with(&self, primitive: &str, position: Vec<f64>, feasible: bool) {
        let s = task_state(primitive, position, feasible);
        self.session
            .put(
                self.keys.primitive_state(primitive),
                serde_json::to_vec(&s).unwrap(),
            )
            .await
            .unwrap();
    }

    /// Puts a goal as a teleoperation client would.
    pub async fn teleop(&self, primitive: &str, position: [f64; 3]) {
        let g = GoalMsg {
            position: Some(position),
            ..GoalMsg::default()
        };
        self.session
            .put(self.keys.goal(primitive), serde_json::to_vec(&g).unwrap())
            .await
            .unwrap();
    }

    pub fn active(&self) -> BehaviourSpec {
        self.active.lock().unwrap().clone()
    }

    pub async fn next_goal(&mut self) -> (String, GoalMsg) {
        tokio::time::timeout(TIMEOUT, self.goals.recv())
            .await
            .unwrap()
            .unwrap()
    }

    pub async fn next_received(&mut self) -> BehaviourSpec {
        tokio::time::timeout(TIMEOUT, self.received.recv())
            .await
            .unwrap()
            .unwrap()
    }

    pub async fn stop(self) {
        let FakeController {
            session,
            _token,
            _queryables,
            _goals,
            events,
            ..
        } = self;
        drop((_token, _queryables, _goals, events));
        tokio::time::timeout(TIMEOUT, session.close())
            .await
            .unwrap()
            .unwrap();
    }
}

pub fn spec(v: &Value) -> BehaviourSpec {
    serde_json::from_value(v.clone()).unwrap()
}
