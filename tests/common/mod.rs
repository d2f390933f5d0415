//! The whole system in one test process, driven only through HTTP and
//! Zenoh like a user: a Zenoh router on a loopback port of its own (read
//! back from its session), one controller per robot (in-process simulated
//! JVRC-1 on a simulated clock, so sim time does not depend on the debug
//! build's speed), the supervisor on a free HTTP port, and client sessions. Every wait has a timeout and
//! readiness comes from liveliness. Client subscriptions keep their newest
//! samples in a ring ([`subscribe`]), so that a stream a test stops reading
//! never holds up the others.
#![allow(dead_code)]

use std::future::IntoFuture;
use std::marker::PhantomData;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::de::DeserializeOwned;
use serde_json::Value;
use strata_controller::{Backend, Clock, ControllerConfig, ControllerHandle};
use strata_schemas::keys::{self, Id};
use strata_schemas::{BehaviourSpec, EventMsg, PrimitiveStateMsg, TelemetryMsg, from_json_slice};
use strata_supervisor::{SupervisorConfig, SupervisorHandle};
use strata_testkit::net::{self, ANY_PORT, SYSTEM_TIMEOUT};
use zenoh::handlers::{RingChannel, RingChannelHandler};
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

/// The bearer token of the test supervisors.
pub const TOKEN: &str = "e2e-token";

/// Samples a client subscription keeps when it is not read: 40 s of a
/// 100 Hz stream.
pub const KEPT_SAMPLES: usize = 4096;

pub type Samples = Subscriber<RingChannelHandler<Sample>>;

/// `future` under the bound of a wait on the whole system, with what was
/// awaited in the panic.
pub async fn within<T>(what: &str, future: impl IntoFuture<Output = T>) -> T {
    net::bounded(SYSTEM_TIMEOUT, what, future).await
}

/// Every peer also listens (on a port of its own), so that the router's
/// gossip lets the peers connect to each other directly.
fn peer_config(connect: &str) -> zenoh::Config {
    net::config("peer", &[ANY_PORT.to_string()], &[connect.to_string()])
}

/// The robots folder of the repository.
pub fn repo_robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("robots")
}

/// A robots folder holding JVRC-1 under each of `ids` (copies of
/// `robots/jvrc1` with the URDF renamed), for several controllers at once.
pub fn robots_with(ids: &[&str]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let src = repo_robots().join("jvrc1");
    for id in ids {
        let dst = dir.path().join(id);
        std::fs::create_dir_all(dst.join("behaviours")).unwrap();
        std::fs::copy(src.join("jvrc1.urdf"), dst.join(format!("{id}.urdf"))).unwrap();
        std::fs::copy(src.join("collision.json"), dst.join("collision.json")).unwrap();
        for entry in std::fs::read_dir(src.join("behaviours")).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "json") {
                std::fs::copy(&p, dst.join("behaviours").join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    dir
}

pub fn behaviour(robots: &Path, robot: &str, name: &str) -> BehaviourSpec {
    let path = robots
        .join(robot)
        .join("behaviours")
        .join(format!("{name}.json"));
    from_json_slice(&std::fs::read(&path).unwrap()).unwrap()
}

/// A running system.
pub struct System {
    pub robots: PathBuf,
    pub simulator: Option<strata_simulator::SimulatorHandle>,
    endpoint: String,
    _router: Option<zenoh::Session>,
    pub controllers: Vec<Option<ControllerHandle>>,
    pub supervisor: Option<SupervisorHandle>,
    pub http: SocketAddr,
    pub client: zenoh::Session,
    pub web: reqwest::Client,
}

impl System {
    /// Starts a router, a controller running `stand` for each id and the
    /// supervisor, and waits until the supervisor sees every controller alive.
    pub async fn start(robots: &Path, ids: &[&str]) -> System {
        let router = within(
            "the router",
            zenoh::open(net::config("router", &[ANY_PORT.to_string()], &[])),
        )
        .await
        .unwrap();
        let endpoint = net::endpoint(&router).await;
        let client = within("a client session", zenoh::open(peer_config(&endpoint)))
            .await
            .unwrap();
        let mut system = System {
            robots: robots.to_path_buf(),
            simulator: None,
            endpoint,
            _router: Some(router),
            controllers: Vec::new(),
            supervisor: None,
            http: SocketAddr::from(([127, 0, 0, 1], 0)),
            client,
            web: reqwest::Client::builder()
                .timeout(SYSTEM_TIMEOUT)
                .build()
                .unwrap(),
        };
        for id in ids {
            let c = system.start_controller(id, "stand").await;
            system.controllers.push(Some(c));
        }
        system.start_supervisor().await;
        for id in ids {
            system.wait_alive_in_supervisor(id).await;
        }
        system
    }

    /// A client of services that run elsewhere (another process): Zenoh
    /// peers connect to `endpoint`, HTTP goes to `http`. Nothing is started.
    pub async fn attach(robots: &Path, endpoint: &str, http: SocketAddr) -> System {
        let client = within("a client session", zenoh::open(peer_config(endpoint)))
            .await
            .unwrap();
        System {
            robots: robots.to_path_buf(),
            simulator: None,
            endpoint: endpoint.to_string(),
            _router: None,
            controllers: Vec::new(),
            supervisor: None,
            http,
            client,
            web: reqwest::Client::builder()
                .timeout(SYSTEM_TIMEOUT)
                .build()
                .unwrap(),
        }
    }

    /// The multi-process set-up, each part on its own session: the
    /// simulated robot as a robot-protocol node (real time), a controller
    /// with the external backend running `stand`, and the supervisor.
    pub async fn start_external(robots: &Path, id: &str) -> System {
        let mut system = System::start(robots, &[]).await;
        let robot = Id::new(id).unwrap();
        let node = strata_simulator::start(
            system.session().await,
            strata_simulator::SimulatorConfig::new(robot.clone(), robots.join(id)),
        )
        .await
        .unwrap();
        system.simulator = Some(node);
        let mut cfg = ControllerConfig::new(robot, robots.join(id), behaviour(robots, id, "stand"));
        cfg.backend = Backend::External;
        let c = system.start_controller_with(cfg).await;
        system.controllers.push(Some(c));
        system.wait_alive_in_supervisor(id).await;
        system
    }

    pub async fn session(&self) -> zenoh::Session {
        within("a session", zenoh::open(peer_config(&self.endpoint)))
            .await
            .unwrap()
    }

    /// A controller for `id` starting with behaviour `name`, on its own session.
    pub async fn start_controller(&self, id: &str, name: &str) -> ControllerHandle {
        let mut cfg = ControllerConfig::new(
            Id::new(id).unwrap(),
            self.robots.join(id),
            behaviour(&self.robots, id, name),
        );
        cfg.backend = Backend::InProcess {
            sim: strata_sim::SimConfig::default(),
            clock: Clock::Simulated,
        };
        self.start_controller_with(cfg).await
    }

    /// Starts a controller on its own session and waits for its liveliness.
    pub async fn start_controller_with(&self, cfg: ControllerConfig) -> ControllerHandle {
        let robot = cfg.robot.clone();
        let session = self.session().await;
        let alive = self
            .client
            .liveliness()
            .declare_subscriber(keys::alive(&robot))
            .history(true)
            .await
            .unwrap();
        let handle = within("the controller", strata_controller::start(session, cfg))
            .await
            .unwrap();
        within("the controller's liveliness", async {
            loop {
                let s = alive.recv_async().await.unwrap();
                if s.kind() == zenoh::sample::SampleKind::Put {
                    return;
                }
            }
        })
        .await;
        handle
    }

    /// (Re)starts the supervisor on its own session, keeping its HTTP port.
    pub async fn start_supervisor(&mut self) {
        let session = self.session().await;
        let cfg = SupervisorConfig {
            robots_dir: self.robots.clone(),
            bind: self.http,
            token: Some(TOKEN.to_string()),
            ..SupervisorConfig::default()
        };
        let sup = within("the supervisor", strata_supervisor::start(session, cfg))
            .await
            .unwrap();
        self.http = sup.local_addr();
        self.supervisor = Some(sup);
    }

    pub async fn stop_supervisor(&mut self) {
        if let Some(s) = self.supervisor.take() {
            within("the supervisor to stop", s.shutdown()).await;
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}{}", self.http, path)
    }

    pub async fn get_json(&self, path: &str) -> (u16, Value) {
        let r = within("GET", self.web.get(self.url(path)).send())
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// A write request with the token; returns status and JSON body.
    pub async fn send_json(
        &self,
        method: reqwest::Method,
        path: &str,
        body: &Value,
    ) -> (u16, Value) {
        let r = within(
            "a write request",
            self.web
                .request(method, self.url(path))
                .bearer_auth(TOKEN)
                .json(body)
                .send(),
        )
        .await
        .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    pub async fn activate(&self, robot: &str, name: &str) -> (u16, Value) {
        self.send_json(
            reqwest::Method::PUT,
            &format!("/v1/robots/{robot}/behaviour"),
            &serde_json::json!({ "name": name }),
        )
        .await
    }

    pub async fn wait_alive_in_supervisor(&self, robot: &str) {
        within("the supervisor to see the controller alive", async {
            loop {
                let (status, body) = self.get_json("/v1/robots").await;
                if status == 200
                    && body
                        .as_array()
                        .is_some_and(|a| a.iter().any(|r| r["id"] == robot && r["alive"] == true))
                {
                    return;
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        })
        .await;
    }

    /// Subscribes the client to `key` (see [`subscribe`]).
    pub async fn subscribe(&self, key: &str) -> Samples {
        subscribe(&self.client, key).await
    }

    /// Subscribes the client to the primitive states on `key`.
    pub async fn states(&self, key: &str) -> Messages<PrimitiveStateMsg> {
        self.messages(key).await
    }

    /// Subscribes the client to the events on `key`.
    pub async fn events(&self, key: &str) -> Messages<EventMsg> {
        self.messages(key).await
    }

    /// Subscribes the client to the controller's telemetry on `key`.
    pub async fn telemetry(&self, key: &str) -> Messages<TelemetryMsg> {
        self.messages(key).await
    }

    /// Subscribes the client to `key`, read as `T` messages.
    async fn messages<T>(&self, key: &str) -> Messages<T> {
        Messages {
            samples: self.subscribe(key).await,
            message: PhantomData,
        }
    }

    /// Puts JSON on `key` from the client.
    pub async fn put(&self, key: &str, body: &Value) {
        self.client
            .put(key, serde_json::to_vec(body).unwrap())
            .await
            .unwrap();
    }

    /// The active behaviour as the controller itself answers it on Zenoh.
    pub async fn controller_behaviour(&self, robot: &str) -> BehaviourSpec {
        let key = keys::behaviour(&Id::new(robot).unwrap());
        within("the behaviour query", async {
            let replies = self.client.get(&key).await.unwrap();
            let reply = replies.recv_async().await.unwrap();
            let sample = reply.result().unwrap();
            from_json_slice::<BehaviourSpec>(&sample.payload().to_bytes()).unwrap()
        })
        .await
    }
}

/// Subscribes `session` to `key`, keeping the newest [`KEPT_SAMPLES`]
/// samples until they are read. Zenoh's default handler is a FIFO of 256
/// whose callback blocks when it is full, and it blocks the session's
/// receive task with it: a stream that a test stops reading (a 100 Hz state
/// read only at the start) would stop every other stream of the session
/// 2.56 s later. A ring drops the oldest sample instead.
pub async fn subscribe(session: &zenoh::Session, key: &str) -> Samples {
    within(
        "a subscription",
        session
            .declare_subscriber(key.to_string())
            .with(RingChannel::new(KEPT_SAMPLES)),
    )
    .await
    .unwrap()
}

/// A client subscription read as messages of type `T` (see [`subscribe`]).
pub struct Messages<T> {
    samples: Samples,
    message: PhantomData<fn() -> T>,
}

impl<T: DeserializeOwned> Messages<T> {
    /// The next message that parses as a `T` for which `pred` holds.
    pub async fn next_where(&self, what: &str, mut pred: impl FnMut(&T) -> bool) -> T {
        within(what, async {
            loop {
                let s = self.samples.recv_async().await.unwrap();
                if let Ok(m) = from_json_slice::<T>(&s.payload().to_bytes())
                    && pred(&m)
                {
                    return m;
                }
            }
        })
        .await
    }

    /// The newest message queued that parses as a `T` (the older ones are
    /// read and dropped), if any.
    pub fn latest(&self) -> Option<T> {
        let mut latest = None;
        while let Ok(Some(s)) = self.samples.try_recv() {
            if let Ok(m) = from_json_slice::<T>(&s.payload().to_bytes()) {
                latest = Some(m);
            }
        }
        latest
    }
}

/// Primitive `p` of a `GET .../primitives` listing.
pub fn listed(list: &Value, p: &str) -> Value {
    list.as_array()
        .unwrap()
        .iter()
        .find(|v| v["info"]["name"] == p)
        .unwrap_or_else(|| panic!("no {p} in {list}"))
        .clone()
}

/// The names of a `GET .../primitives` listing, in its order.
pub fn primitive_names(list: &Value) -> Vec<&str> {
    list.as_array()
        .unwrap()
        .iter()
        .map(|p| p["info"]["name"].as_str().unwrap())
        .collect()
}

pub fn distance(a: &[f64], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}
