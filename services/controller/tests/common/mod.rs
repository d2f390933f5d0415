//! Shared by the tests: the test behaviour, a controller on the in-process
//! simulator with the simulated clock, seen from a second Zenoh peer on
//! loopback (`strata_testkit::net`).
#![allow(dead_code)]

use std::path::PathBuf;

use strata_controller::{Backend, Clock, ControllerConfig, ControllerHandle};
use strata_schemas::keys::{self, Id};
use strata_schemas::{BehaviourSpec, EventMsg, from_json_slice};
use strata_sim::SimConfig;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

pub use strata_testkit::net::{TIMEOUT, pair, within};

pub fn robot() -> Id {
    Id::new("jvrc1").unwrap()
}

pub fn robot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")
}

pub fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read(path).unwrap()
}

pub fn reach() -> BehaviourSpec {
    from_json_slice(&fixture("reach.json")).unwrap()
}

/// The in-process simulator, free-running on the simulated clock.
pub fn sim_config() -> ControllerConfig {
    let mut c = ControllerConfig::new(robot(), robot_dir(), reach());
    c.backend = Backend::InProcess {
        sim: SimConfig::default(),
        clock: Clock::Simulated,
    };
    c
}

/// Waits for the controller's liveliness token as seen from `client`.
pub async fn wait_alive(client: &Session) {
    let sub = within(
        client
            .liveliness()
            .declare_subscriber(keys::alive(&robot()))
            .history(true),
    )
    .await
    .unwrap();
    within(sub.recv_async()).await.unwrap();
}

/// A controller (in-process sim, simulated clock) seen alive from session
/// `b`, whose publications on `key` `b` subscribed to before it started,
/// so that none is missed.
pub async fn watched(
    config: ControllerConfig,
    key: String,
) -> (
    ControllerHandle,
    Session,
    Subscriber<FifoChannelHandler<Sample>>,
) {
    let (a, b) = pair().await;
    let sub = subscribe(&b, key).await;
    let handle = within(strata_controller::start(a, config)).await.unwrap();
    wait_alive(&b).await;
    (handle, b, sub)
}

/// A controller on session `a` (in-process sim, simulated clock), seen alive from `b`.
pub async fn controller(config: ControllerConfig) -> (ControllerHandle, Session, Session) {
    let (a, b) = pair().await;
    let handle = within(strata_controller::start(a.clone(), config))
        .await
        .unwrap();
    wait_alive(&b).await;
    (handle, a, b)
}

pub async fn subscribe(client: &Session, key: String) -> Subscriber<FifoChannelHandler<Sample>> {
    within(client.declare_subscriber(key)).await.unwrap()
}

/// The next sample of `sub` parsed as `T` whose `pred` holds.
pub async fn next_where<T: serde::de::DeserializeOwned>(
    sub: &Subscriber<FifoChannelHandler<Sample>>,
    mut pred: impl FnMut(&T) -> bool,
) -> T {
    within(async {
        loop {
            let sample = sub.recv_async().await.unwrap();
            let bytes = sample.payload().to_bytes();
            let value: T = from_json_slice(&bytes).unwrap();
            if pred(&value) {
                return value;
            }
        }
    })
    .await
}

/// The next rejected-input event on `events` for `key`; returns (code, path).
pub async fn rejection(
    events: &Subscriber<FifoChannelHandler<Sample>>,
    key: &str,
) -> (String, String) {
    let e: EventMsg = next_where(
        events,
        |e: &EventMsg| matches!(e, EventMsg::RejectedInput { key: k, .. } if k == key),
    )
    .await;
    match e {
        EventMsg::RejectedInput { code, path, .. } => (code, path),
        _ => unreachable!(),
    }
}

/// A get on `key` with an optional payload: Ok(reply bytes) or Err(error bytes).
pub async fn get(
    client: &Session,
    key: &str,
    payload: Option<Vec<u8>>,
) -> Result<Vec<u8>, Vec<u8>> {
    let mut builder = client.get(key).timeout(TIMEOUT);
    if let Some(p) = payload {
        builder = builder.payload(p);
    }
    let replies = within(builder).await.unwrap();
    let reply = within(replies.recv_async()).await.expect("no reply");
    match reply.result() {
        Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
        Err(err) => Err(err.payload().to_bytes().into_owned()),
    }
}
