//! The Zenoh face of a controller (DESIGN.md §5): subscribers and
//! queryables feed the host, a drain thread publishes what the loop sends
//! out, and the control thread runs the loop.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{BehaviourSpec, ControllerStatus, ErrorMsg, RobotStateMsg, WireError, code};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;

use crate::config::{Backend, ControllerConfig};
use crate::error::ControllerError;
use crate::realtime::{self, Host, Parts, ReadKind, Scheduling, Sink};
use crate::stats::{LoopReport, LoopStats};

/// How often the drain thread empties the loop's output rings.
const DRAIN_PERIOD: Duration = Duration::from_micros(250);
/// How long a read-out query waits for the loop.
const READ_TIMEOUT: Duration = Duration::from_secs(2);

type SharedHost = Arc<Mutex<Host>>;

fn lock(host: &SharedHost) -> MutexGuard<'_, Host> {
    host.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// What one drain produced, published once the host is unlocked.
#[derive(Default)]
struct Collected(Vec<(String, Vec<u8>)>);

impl Sink for Collected {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        self.0.push((key.to_string(), payload));
    }
}

/// Publishes on Zenoh, one declared publisher per key.
struct ZenohSink {
    session: zenoh::Session,
    publishers: HashMap<String, Publisher<'static>>,
}

impl Sink for ZenohSink {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        if !self.publishers.contains_key(key) {
            match self.session.declare_publisher(key.to_string()).wait() {
                Ok(p) => {
                    self.publishers.insert(key.to_string(), p);
                }
                Err(e) => {
                    tracing::warn!("cannot declare a publisher on {key}: {e}");
                    return;
                }
            }
        }
        if let Some(p) = self.publishers.get(key)
            && let Err(e) = p.put(payload).wait()
        {
            tracing::warn!("publication on {key} failed: {e}");
        }
    }
}

/// When `sample` was put: its Zenoh timestamp when the publisher set one
/// (a clock on the same host, or one kept in sync), else now (its arrival).
/// Goal latency counts from here, so it includes the network hop when
/// the client timestamps its puts.
fn sent_at(sample: &Sample) -> Instant {
    let now = Instant::now();
    sample
        .timestamp()
        .and_then(|ts| {
            SystemTime::now()
                .duration_since(ts.get_time().to_system_time())
                .ok()
        })
        .filter(|age| *age < MAX_TIMESTAMP_AGE)
        .and_then(|age| now.checked_sub(age))
        .unwrap_or(now)
}

/// A sample timestamp older than this is taken for a clock offset, not a
/// latency, and ignored.
const MAX_TIMESTAMP_AGE: Duration = Duration::from_secs(1);

/// A running controller. Dropping it stops the loop too (with the ramp),
/// without waiting; [`ControllerHandle::shutdown`] waits and reports.
pub struct ControllerHandle {
    robot: Id,
    host: SharedHost,
    session: zenoh::Session,
    shutdown: Arc<AtomicBool>,
    stop_drain: Arc<AtomicBool>,
    loop_thread: Option<JoinHandle<LoopStats>>,
    drain_thread: Option<JoinHandle<()>>,
    scheduling: Scheduling,
    token: Option<LivelinessToken>,
    subscribers: Vec<Subscriber<()>>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl ControllerHandle {
    /// The robot id.
    pub fn robot(&self) -> &Id {
        &self.robot
    }

    /// How the loop thread is scheduled.
    pub fn scheduling(&self) -> &Scheduling {
        &self.scheduling
    }

    /// The loop's latest statistics (updated with the telemetry, ~10 Hz).
    pub fn stats(&self) -> LoopStats {
        lock(&self.host).stats()
    }

    /// The robot state of the latest publication cycle.
    pub fn robot_state(&self) -> Option<RobotStateMsg> {
        lock(&self.host).robot_state()
    }

    /// The active behaviour.
    pub fn behaviour(&self) -> BehaviourSpec {
        lock(&self.host).behaviour().clone()
    }

    /// Ramps the torques to the damping hold, stops the loop, publishes the
    /// `controller` down event, withdraws the liveliness token and every
    /// declaration, and reports.
    pub async fn shutdown(mut self) -> LoopReport {
        self.shutdown.store(true, Ordering::Release);
        let loop_thread = self.loop_thread.take();
        let ended = tokio::task::spawn_blocking(move || loop_thread.map(|t| t.join()))
            .await
            .ok()
            .flatten();
        self.stop_drain.store(true, Ordering::Release);
        let drain_thread = self.drain_thread.take();
        let _ = tokio::task::spawn_blocking(move || drain_thread.map(|t| t.join())).await;
        let (stats, ramped) = match ended {
            Some(Ok(stats)) => (stats, true),
            _ => (lock(&self.host).stats(), false),
        };
        let (key, payload) =
            lock(&self.host).status_event(ControllerStatus::Down, Some("shut down".into()));
        let _ = self.session.put(key, payload).await;
        for t in self.tasks.drain(..) {
            t.abort();
        }
        self.subscribers.clear();
        if let Some(token) = self.token.take() {
            let _ = token.undeclare().await;
        }
        LoopReport { stats, ramped }
    }
}

impl Drop for ControllerHandle {
    fn drop(&mut self) {
        self.shutdown.store(true, Ordering::Release);
        self.stop_drain.store(true, Ordering::Release);
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// Starts a controller on `session`: loads the robot, builds the initial
/// behaviour, starts the control thread and declares the Zenoh API of
/// DESIGN.md §5 (the liveliness token last, so that it means ready).
pub async fn start(
    session: zenoh::Session,
    config: ControllerConfig,
) -> Result<ControllerHandle, ControllerError> {
    let Parts { host, rt, shutdown } = realtime::split(&config)?;
    let robot = config.robot.clone();
    let host: SharedHost = Arc::new(Mutex::new(host));
    let zerr = |e: zenoh::Error| ControllerError::Zenoh(e.to_string());

    let (scheduled_tx, scheduled_rx) = std::sync::mpsc::sync_channel(1);
    let priority = config.realtime_priority;
    let loop_thread = std::thread::Builder::new()
        .name(format!("strata-rt-{robot}"))
        .spawn(move || {
            let _ = scheduled_tx.send(Scheduling::apply(priority));
            rt.run()
        })?;
    // The thread's first act; it cannot block longer than a system call.
    let scheduling = scheduled_rx.recv().unwrap_or(Scheduling::Normal);
    if let Scheduling::Refused { .. } = &scheduling {
        tracing::warn!("control loop of {robot}: {scheduling}");
    }
    let stop_drain = Arc::new(AtomicBool::new(false));
    let drain_thread = {
        let (host, stop) = (host.clone(), stop_drain.clone());
        let mut sink = ZenohSink {
            session: session.clone(),
            publishers: HashMap::new(),
        };
        std::thread::Builder::new()
            .name(format!("strata-drain-{robot}"))
            .spawn(move || {
                let mut pending = Collected::default();
                loop {
                    let done = stop.load(Ordering::Acquire);
                    // Collect under the lock, publish after it: a blocking
                    // put must never hold the host that Zenoh callbacks lock.
                    lock(&host).drain(&mut pending);
                    for (key, payload) in pending.0.drain(..) {
                        sink.put(&key, payload);
                    }
                    if done {
                        return;
                    }
                    std::thread::sleep(DRAIN_PERIOD);
                }
            })?
    };
    let mut handle = ControllerHandle {
        robot: robot.clone(),
        host: host.clone(),
        session: session.clone(),
        shutdown,
        stop_drain,
        loop_thread: Some(loop_thread),
        drain_thread: Some(drain_thread),
        scheduling,
        token: None,
        subscribers: Vec::new(),
        tasks: Vec::new(),
    };

    // Writes: goals, gains, obstacles, robot state.
    type Handler = fn(&mut Host, &str, &[u8], Instant) -> Result<(), WireError>;
    let mut writes: Vec<(String, Handler)> = vec![
        (
            keys::every_primitive(&robot, PrimitiveTopic::Goal),
            |h, key, bytes, at| {
                let (_, p, _) = keys::parse_primitive_key(key)?;
                h.goal(p.as_str(), bytes, at)
            },
        ),
        (
            keys::every_primitive(&robot, PrimitiveTopic::Gains),
            |h, key, bytes, _| {
                let (_, p, _) = keys::parse_primitive_key(key)?;
                h.gains(p.as_str(), bytes)
            },
        ),
        (keys::obstacles(&robot), |h, _, bytes, _| h.obstacles(bytes)),
    ];
    if matches!(config.backend, Backend::External) {
        writes.push((keys::state(&robot), |h, _, bytes, _| {
            h.robot_state_in(bytes)
        }));
    }
    for (key, handler) in writes {
        let host = host.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let at = sent_at(&sample);
                let key = sample.key_expr().as_str();
                let bytes = sample.payload().to_bytes();
                let mut h = lock(&host);
                if let Err(e) = handler(&mut h, key, &bytes, at) {
                    h.reject(key, &e);
                }
            })
            .await
            .map_err(zerr)?;
        handle.subscribers.push(sub);
    }

    // Queries, each answered in turn by a task of its own.
    let queries: [(String, Answer); 4] = [
        (keys::primitives(&robot), |host, query| {
            Box::pin(async move {
                let body = serde_json::to_vec(&lock(&host).primitives()).unwrap_or_default();
                let _ = query.reply(query.key_expr().clone(), body).await;
            })
        }),
        (
            keys::every_primitive(&robot, PrimitiveTopic::Jacobian),
            |host, query| {
                Box::pin(async move { read_out(&host, &query, ReadKind::Jacobian).await })
            },
        ),
        (
            keys::every_primitive(&robot, PrimitiveTopic::EffectiveMass),
            |host, query| {
                Box::pin(async move { read_out(&host, &query, ReadKind::EffectiveMass).await })
            },
        ),
        (keys::behaviour(&robot), |host, query| {
            Box::pin(async move { behaviour_query(&host, &query).await })
        }),
    ];
    for (key, answer) in queries {
        let queryable = session.declare_queryable(key).await.map_err(zerr)?;
        handle
            .tasks
            .push(tokio::spawn(serve(queryable, host.clone(), answer)));
    }

    let (key, payload) = lock(&host).status_event(ControllerStatus::Up, None);
    session.put(key, payload).await.map_err(zerr)?;
    handle.token = Some(
        session
            .liveliness()
            .declare_token(keys::alive(&robot))
            .await
            .map_err(zerr)?,
    );
    Ok(handle)
}

type QueryFuture = std::pin::Pin<Box<dyn std::future::Future<Output = ()> + Send>>;

/// How a queryable's task answers each query.
type Answer = fn(SharedHost, Query) -> QueryFuture;

async fn serve(queryable: Queryable<FifoChannelHandler<Query>>, host: SharedHost, answer: Answer) {
    while let Ok(query) = queryable.recv_async().await {
        answer(host.clone(), query).await;
    }
}

async fn reply_error(host: &SharedHost, query: &Query, err: &WireError) {
    lock(host).reject(query.key_expr().as_str(), err);
    let body = serde_json::to_vec(&ErrorMsg::from(err)).unwrap_or_default();
    let _ = query.reply_err(body).await;
}

async fn read_out(host: &SharedHost, query: &Query, kind: ReadKind) {
    let requested = keys::parse_primitive_key(query.key_expr().as_str())
        .and_then(|(_, p, _)| lock(host).read(p.as_str(), kind));
    let rx = match requested {
        Ok(rx) => rx,
        Err(e) => return reply_error(host, query, &e).await,
    };
    match tokio::time::timeout(READ_TIMEOUT, rx).await {
        Ok(Ok(Ok(body))) => {
            let _ = query.reply(query.key_expr().clone(), body).await;
        }
        Ok(Ok(Err(e))) => reply_error(host, query, &e).await,
        _ => {
            let e = WireError::new(
                code::QUEUE_FULL,
                "",
                "the control loop did not answer in time",
            );
            reply_error(host, query, &e).await;
        }
    }
}

async fn behaviour_query(host: &SharedHost, query: &Query) {
    let payload = query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .filter(|p| !p.is_empty());
    let Some(bytes) = payload else {
        let body = serde_json::to_vec(lock(host).behaviour()).unwrap_or_default();
        let _ = query.reply(query.key_expr().clone(), body).await;
        return;
    };
    let (model, collision) = lock(host).models();
    let prepared =
        tokio::task::spawn_blocking(move || Host::prepare(&model, collision.as_deref(), &bytes))
            .await
            .unwrap_or_else(|e| Err(WireError::new(code::INVALID_HIERARCHY, "", e.to_string())));
    match prepared.and_then(|p| lock(host).install(p)) {
        Ok(spec) => {
            let body = serde_json::to_vec(&spec).unwrap_or_default();
            let _ = query.reply(query.key_expr().clone(), body).await;
        }
        Err(e) => reply_error(host, query, &e).await,
    }
}
