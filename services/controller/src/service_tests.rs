//! Issue 14 item 4, controller side: faults injected into the loop and the
//! host's handlers (test-only hooks), over loopback Zenoh sessions.

use std::path::PathBuf;
use std::time::Duration;

use strata_schemas::keys::{self, Id};
use strata_schemas::{
    CommandMode, CommandMsg, ControllerStatus, EventMsg, PrimitiveInfo, RobotStateMsg,
    TelemetryMsg, from_json_slice,
};
use strata_sim::SimConfig;
use strata_testkit::net::{TIMEOUT, pair, within};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::{Sample, SampleKind};

use super::start_parts;
use crate::FaultDrill;
use crate::realtime::{self, PanicIn, Sink};
use crate::{Backend, Clock, ControllerConfig, ControllerHandle};

fn robot() -> Id {
    Id::new("jvrc1").unwrap()
}

fn config(backend: Backend) -> ControllerConfig {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let spec = std::fs::read(dir.join("tests/fixtures/reach.json")).unwrap();
    let mut c = ControllerConfig::new(
        robot(),
        dir.join("../../robots/jvrc1"),
        from_json_slice(&spec).unwrap(),
    );
    c.backend = backend;
    c
}

fn simulated() -> Backend {
    Backend::InProcess {
        sim: SimConfig::default(),
        clock: Clock::Simulated,
    }
}

async fn subscribe(s: &zenoh::Session, key: String) -> Subscriber<FifoChannelHandler<Sample>> {
    within(s.declare_subscriber(key)).await.unwrap()
}

async fn next<T: serde::de::DeserializeOwned>(
    sub: &Subscriber<FifoChannelHandler<Sample>>,
    mut pred: impl FnMut(&T) -> bool,
) -> T {
    within(async {
        loop {
            let s = sub.recv_async().await.unwrap();
            let v: T = from_json_slice(&s.payload().to_bytes()).unwrap();
            if pred(&v) {
                return v;
            }
        }
    })
    .await
}

/// Starts `parts` on a loopback pair; returns the handle, the client
/// session and its liveliness subscriber on `alive` (the token seen).
async fn started(
    config: ControllerConfig,
    parts: realtime::Parts,
) -> (
    ControllerHandle,
    zenoh::Session,
    Subscriber<FifoChannelHandler<Sample>>,
) {
    let (a, b) = pair().await;
    let alive = within(
        b.liveliness()
            .declare_subscriber(keys::alive(&robot()))
            .history(true),
    )
    .await
    .unwrap();
    let handle = within(start_parts(a, config, parts)).await.unwrap();
    let put = within(alive.recv_async()).await.unwrap();
    assert_eq!(put.kind(), SampleKind::Put);
    (handle, b, alive)
}

async fn withdrawn(alive: &Subscriber<FifoChannelHandler<Sample>>) {
    let s = within(alive.recv_async()).await.unwrap();
    assert_eq!(s.kind(), SampleKind::Delete, "the alive token is withdrawn");
}

fn down(e: &EventMsg) -> bool {
    matches!(
        e,
        EventMsg::Controller {
            status: ControllerStatus::Down,
            ..
        }
    )
}

fn reason(e: EventMsg) -> String {
    match e {
        EventMsg::Controller { reason, .. } => reason.unwrap_or_default(),
        _ => unreachable!(),
    }
}

struct Null;
impl Sink for Null {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

/// JVRC-1 standing at rest, published every millisecond as a fake robot.
fn fake_robot(session: zenoh::Session) {
    let mut parts = realtime::split(&config(simulated())).unwrap();
    parts.rt.cycle();
    parts.host.drain(&mut Null);
    let state: RobotStateMsg = parts.host.robot_state().unwrap();
    tokio::spawn(async move {
        let key = keys::state(&robot());
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        let mut stamp = 0.0;
        loop {
            tick.tick().await;
            stamp += 0.001;
            let mut s = state.clone();
            s.stamp = stamp;
            if session
                .put(&key, serde_json::to_vec(&s).unwrap())
                .await
                .is_err()
            {
                return;
            }
        }
    });
}

/// A cycle that panics: the robot gets a final damping command after its
/// torques, a `controller` down event says why, the `alive` token goes and
/// the handle reports the failure.
#[tokio::test(flavor = "multi_thread")]
async fn a_panicking_loop_ends_with_damping_a_down_event_and_the_alive_token_withdrawn() {
    let mut config = config(Backend::External);
    // Printing the panic (with a backtrace, under RUST_BACKTRACE) takes a
    // while: this test is about the panic, not a stall.
    config.stall_timeout = Duration::from_secs(10);
    config.fault_drill = Some(FaultDrill::Panic(1500));
    let parts = realtime::split(&config).unwrap();
    let (handle, b, alive) = started(config, parts).await;
    let commands = subscribe(&b, keys::command(&robot())).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    fake_robot(b.clone());
    next(&commands, |c: &CommandMsg| c.mode == CommandMode::Torque).await;
    next(&commands, |c: &CommandMsg| c.mode == CommandMode::Damping).await;
    let e: EventMsg = next(&events, down).await;
    assert!(reason(e).contains("panicked: fault drill at cycle 1500"));
    withdrawn(&alive).await;
    let failure = within(handle.failed()).await;
    assert!(failure.contains("panicked"), "{failure}");
    assert_eq!(handle.failure(), Some(failure));
    // The last command is damping, and no torques follow it.
    tokio::time::sleep(Duration::from_millis(200)).await;
    let mut last = None;
    while let Ok(Some(s)) = commands.try_recv() {
        last = Some(from_json_slice::<CommandMsg>(&s.payload().to_bytes()).unwrap());
    }
    if let Some(c) = last {
        assert_eq!(
            c.mode,
            CommandMode::Damping,
            "a torque command after the failure"
        );
    }
    let report = handle.shutdown().await;
    assert!(!report.ramped);
}

/// A cycle that hangs on the real-time clock: after the stall timeout the
/// loop is declared dead (down event, token withdrawn, failure reported).
#[tokio::test(flavor = "multi_thread")]
async fn a_stalled_loop_is_declared_dead_after_the_stall_timeout() {
    let mut config = config(Backend::InProcess {
        sim: SimConfig::default(),
        clock: Clock::RealTime,
    });
    config.stall_timeout = Duration::from_millis(100);
    config.fault_drill = Some(FaultDrill::Stall(1000));
    let parts = realtime::split(&config).unwrap();
    let (handle, b, alive) = started(config, parts).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let e: EventMsg = next(&events, down).await;
    assert!(reason(e).contains("stalled"));
    withdrawn(&alive).await;
    assert!(within(handle.failed()).await.contains("no cycle for 100ms"));
    handle.shutdown().await;
}

/// A shutdown is no failure: `failed` never resolves.
#[tokio::test(flavor = "multi_thread")]
async fn a_shutdown_is_not_reported_as_a_failure() {
    let config = config(simulated());
    let parts = realtime::split(&config).unwrap();
    let (handle, _b, _alive) = started(config, parts).await;
    let failed = handle.failed();
    let report = handle.shutdown().await;
    assert!(report.ramped);
    assert!(
        tokio::time::timeout(Duration::from_millis(100), failed)
            .await
            .is_err()
    );
}

/// A query handler that panics drops that query only: the next one on the
/// same queryable is answered.
#[tokio::test(flavor = "multi_thread")]
async fn a_panicking_query_handler_does_not_kill_its_queryable() {
    let config = config(simulated());
    let parts = realtime::split(&config).unwrap();
    parts.host.panic_in.set(Some(PanicIn::Listing));
    let (handle, b, _alive) = started(config, parts).await;
    let key = keys::primitives(&robot());
    let replies = within(b.get(&key).timeout(TIMEOUT)).await.unwrap();
    assert!(
        within(replies.recv_async()).await.is_err(),
        "the panicking query ends without a reply"
    );
    let replies = within(b.get(&key).timeout(TIMEOUT)).await.unwrap();
    let reply = within(replies.recv_async()).await.unwrap();
    let list: Vec<PrimitiveInfo> =
        from_json_slice(&reply.result().unwrap().payload().to_bytes()).unwrap();
    assert_eq!(list.len(), 5);
    handle.shutdown().await;
}

/// A subscriber callback that panics loses that sample only: the next bad
/// goal on the same key is refused with an event.
#[tokio::test(flavor = "multi_thread")]
async fn a_panicking_subscriber_handler_does_not_kill_its_subscriber() {
    let config = config(simulated());
    let parts = realtime::split(&config).unwrap();
    parts.host.panic_in.set(Some(PanicIn::Goal));
    let (handle, b, _alive) = started(config, parts).await;
    let events = subscribe(&b, keys::events(&robot())).await;
    let goal = keys::goal(&robot(), &Id::new("right_hand").unwrap());
    within(b.put(goal.clone(), r#"{"position":[0.3,-0.3,0.9]}"#))
        .await
        .unwrap();
    within(b.put(goal.clone(), r#"{"position":[0.3,0.1]}"#))
        .await
        .unwrap();
    next(
        &events,
        |e: &EventMsg| matches!(e, EventMsg::RejectedInput { key, .. } if *key == goal),
    )
    .await;
    handle.shutdown().await;
}

/// A drain that panics: the drain thread goes on publishing.
#[tokio::test(flavor = "multi_thread")]
async fn a_panicking_drain_does_not_stop_the_publications() {
    let config = config(simulated());
    let parts = realtime::split(&config).unwrap();
    parts.host.panic_in.set(Some(PanicIn::Drain));
    let (handle, b, _alive) = started(config, parts).await;
    let telemetry = subscribe(&b, keys::telemetry(&robot())).await;
    let first: TelemetryMsg = next(&telemetry, |_: &TelemetryMsg| true).await;
    next(&telemetry, |t: &TelemetryMsg| t.cycles > first.cycles).await;
    assert!(handle.failure().is_none());
    handle.shutdown().await;
}
