//! The Zenoh face of a controller (DESIGN.md §5): subscribers and
//! queryables feed the host, a drain thread publishes what the loop sends
//! out, the control thread runs the loop, and a watch task declares the
//! loop dead when it ends without a shutdown request or stalls.
//!
//! Payloads are size-checked before they are read and parsed before the
//! host's lock is taken. A panic in a subscriber callback, a query handler
//! or a drain is caught and logged, and that subscriber, queryable or the
//! drain thread goes on.

use std::collections::HashMap;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime};

use futures_util::FutureExt;
use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{BehaviourSpec, ControllerStatus, ErrorMsg, RobotStateMsg, WireError, code};
use tokio::sync::{oneshot, watch};
use zenoh::Wait;
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::{Query, Queryable};
use zenoh::sample::Sample;

use crate::config::{Backend, Clock, ControllerConfig};
use crate::error::ControllerError;
use crate::limits::{
    MAX_ACTION_PAYLOAD, MAX_BEHAVIOUR_PAYLOAD, MAX_GOAL_PAYLOAD, MAX_OBSTACLES_PAYLOAD,
    MAX_STATE_PAYLOAD, check_size,
};
use crate::realtime::{
    self, Host, LoopEnd, Parts, Preparer, ReadKind, RtLoop, Scheduling, Shared, Sink,
};
use crate::stats::{LoopReport, LoopStats};

/// How often the drain thread empties the loop's output rings.
const DRAIN_PERIOD: Duration = Duration::from_micros(250);
/// How long a read-out query waits for the loop.
const READ_TIMEOUT: Duration = Duration::from_secs(2);
/// With the simulated clock, a loop that runs no cycle for this long (wall
/// clock) is declared stalled: its cycles have no deadline, so only a hang
/// is a fault.
pub const SIMULATED_STALL_TIMEOUT: Duration = Duration::from_secs(10);

type SharedHost = Arc<Mutex<Host>>;

/// Locks `mutex`, poisoned or not: a panic under the lock is caught and
/// logged where it happens, and what it guards stays usable.
fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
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

/// The drain thread: its stop flag and its handle, joined by whoever stops
/// it first (a shutdown, or the watch task when the loop dies).
#[derive(Clone)]
struct Drain {
    stop: Arc<AtomicBool>,
    thread: Arc<Mutex<Option<JoinHandle<()>>>>,
}

impl Drain {
    /// Stops the thread after one last drain and waits for it.
    async fn stop(&self) {
        self.stop.store(true, Ordering::Release);
        let thread = lock(&self.thread).take();
        let _ = tokio::task::spawn_blocking(move || thread.map(|t| t.join())).await;
    }
}

/// Closes the recording, if there is one, after the drain's last pass
/// (its reason to have stopped early is already logged and published).
async fn finish_recording(host: &SharedHost) {
    let host = host.clone();
    let _ = tokio::task::spawn_blocking(move || lock(&host).finish_recording()).await;
}

type SharedToken = Arc<Mutex<Option<LivelinessToken>>>;

async fn withdraw(token: &SharedToken) {
    let token = lock(token).take();
    if let Some(token) = token {
        let _ = token.undeclare().await;
    }
}

/// A running controller. Dropping it stops the loop too (with the ramp),
/// without waiting; [`ControllerHandle::shutdown`] waits and reports.
pub struct ControllerHandle {
    robot: Id,
    host: SharedHost,
    session: zenoh::Session,
    shared: Arc<Shared>,
    drain: Drain,
    loop_thread: Option<JoinHandle<LoopStats>>,
    scheduling: Scheduling,
    token: SharedToken,
    failed: watch::Receiver<Option<String>>,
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

    /// Why the loop died, once it has: it ended without a shutdown request
    /// (a cycle panicked, the simulator failed) or stalled. By then the
    /// final `damping` command (external backend) and the `controller`
    /// down event carrying the reason are published and the `alive` token
    /// is withdrawn.
    pub fn failure(&self) -> Option<String> {
        self.failed.borrow().clone()
    }

    /// Resolves with the reason of [`ControllerHandle::failure`] when the
    /// loop dies; never, while it runs or after a shutdown.
    pub fn failed(&self) -> impl Future<Output = String> + Send + 'static {
        let mut failed = self.failed.clone();
        async move {
            let reason = failed
                .wait_for(Option::is_some)
                .await
                .ok()
                .and_then(|r| r.clone());
            match reason {
                Some(reason) => reason,
                None => std::future::pending().await,
            }
        }
    }

    /// Ramps the torques to the damping hold, stops the loop, publishes the
    /// `controller` down event, withdraws the liveliness token and every
    /// declaration, and reports.
    pub async fn shutdown(mut self) -> LoopReport {
        self.shared.request_shutdown();
        // A loop declared stalled may never return: it is not waited for.
        let failed = self.failure().is_some();
        let loop_thread = self
            .loop_thread
            .take()
            .filter(|t| !failed || t.is_finished());
        let ended = tokio::task::spawn_blocking(move || loop_thread.map(|t| t.join()))
            .await
            .ok()
            .flatten();
        self.drain.stop().await;
        finish_recording(&self.host).await;
        let (stats, ramped) = match ended {
            Some(Ok(stats)) => (stats, !failed),
            _ => (lock(&self.host).stats(), false),
        };
        if !failed {
            let (key, payload) =
                lock(&self.host).status_event(ControllerStatus::Down, Some("shut down".into()));
            let _ = self.session.put(key, payload).await;
        }
        for t in self.tasks.drain(..) {
            t.abort();
        }
        self.subscribers.clear();
        withdraw(&self.token).await;
        LoopReport { stats, ramped }
    }
}

impl Drop for ControllerHandle {
    fn drop(&mut self) {
        self.shared.request_shutdown();
        self.drain.stop.store(true, Ordering::Release);
        for t in &self.tasks {
            t.abort();
        }
    }
}

/// What the watch task needs to declare the loop dead.
struct LoopWatch {
    robot: Id,
    shared: Arc<Shared>,
    host: SharedHost,
    session: zenoh::Session,
    external: bool,
    stall_timeout: Duration,
    ended: oneshot::Receiver<LoopEnd>,
    drain: Drain,
    token: SharedToken,
    failed: watch::Sender<Option<String>>,
}

impl LoopWatch {
    /// Waits for the loop to end or stall; when it dies, makes it safe and
    /// visible.
    async fn run(mut self) {
        let mut tick =
            tokio::time::interval((self.stall_timeout / 10).max(Duration::from_millis(1)));
        let mut last = (self.shared.cycles(), Instant::now());
        let reason = loop {
            tokio::select! {
                ended = &mut self.ended => match ended {
                    Ok(LoopEnd::Shutdown) => return,
                    Ok(LoopEnd::Failed(reason)) => break reason,
                    Err(_) if self.shared.shutdown_requested() => return,
                    Err(_) => break "the control thread ended without a report".to_string(),
                },
                _ = tick.tick() => {
                    let cycles = self.shared.cycles();
                    if cycles != last.0 || self.shared.shutdown_requested() {
                        last = (cycles, Instant::now());
                    } else if last.1.elapsed() > self.stall_timeout {
                        self.shared.abort();
                        break format!(
                            "the control loop stalled: no cycle for {:?} (after cycle {cycles})",
                            self.stall_timeout
                        );
                    }
                }
            }
        };
        self.declare_dead(reason).await;
    }

    /// After the drain's last publication: the final `damping` command
    /// (external backend), the `controller` down event with the reason, the
    /// `alive` token withdrawn.
    async fn declare_dead(self, reason: String) {
        tracing::error!("controller of {}: {reason}", self.robot);
        self.drain.stop().await;
        finish_recording(&self.host).await;
        let (command, event) = {
            let h = lock(&self.host);
            (
                h.damping_command(),
                h.status_event(ControllerStatus::Down, Some(reason.clone())),
            )
        };
        if self.external {
            let _ = self.session.put(command.0, command.1).await;
        }
        let _ = self.session.put(event.0, event.1).await;
        withdraw(&self.token).await;
        let _ = self.failed.send(Some(reason));
    }
}

/// Starts a controller on `session`: loads the robot, builds the initial
/// behaviour, starts the control thread and declares the Zenoh API of
/// DESIGN.md §5 (the liveliness token last, so that it means ready).
pub async fn start(
    session: zenoh::Session,
    config: ControllerConfig,
) -> Result<ControllerHandle, ControllerError> {
    let parts = realtime::split(&config)?;
    start_parts(session, config, parts).await
}

/// [`start`] with the two halves already split (the crate's tests inject
/// faults into them first).
///
/// The steps run in this order: the control thread, the drain thread, the
/// write subscribers, the queryables, the watch task, then the `controller`
/// up event and the `alive` token. A step after the two threads that fails
/// drops the handle built so far, which requests the loop's shutdown, stops
/// the drain and aborts the tasks.
pub(crate) async fn start_parts(
    session: zenoh::Session,
    config: ControllerConfig,
    parts: Parts,
) -> Result<ControllerHandle, ControllerError> {
    let Parts { host, rt, shared } = parts;
    let robot = config.robot.clone();
    refuse_if_alive(&session, &robot).await?;
    let preparer = host.preparer();
    let host: SharedHost = Arc::new(Mutex::new(host));

    let (loop_thread, scheduling, ended) = spawn_loop(&robot, rt, config.realtime_priority)?;
    let drain = Drain::spawn(&robot, &host, &session).inspect_err(|_| {
        // No handle owns the loop yet: stop it here (with the ramp).
        shared.request_shutdown();
    })?;
    let (failed_tx, failed_rx) = watch::channel(None);
    let mut handle = ControllerHandle {
        robot: robot.clone(),
        host,
        session,
        shared,
        drain,
        loop_thread: Some(loop_thread),
        scheduling,
        token: Arc::new(Mutex::new(None)),
        failed: failed_rx,
        subscribers: Vec::new(),
        tasks: Vec::new(),
    };
    handle
        .declare_writes(writes(&robot, &config.backend, preparer))
        .await?;
    handle.declare_queryables(queries(&robot)).await?;
    handle.watch_loop(&config, ended, failed_tx);
    handle.announce().await?;
    Ok(handle)
}

/// The longest [`refuse_if_alive`] waits for the replies (it ends as soon
/// as Zenoh says they are all in).
const ALIVE_QUERY_TIMEOUT: Duration = Duration::from_secs(2);

/// Refuses `robot` when another controller's `alive` token for it is
/// declared (seen by this session: through a router, or once the peers
/// have met). Two controllers starting at the same instant can both pass.
async fn refuse_if_alive(session: &zenoh::Session, robot: &Id) -> Result<(), ControllerError> {
    let replies = session
        .liveliness()
        .get(keys::alive(robot))
        .timeout(ALIVE_QUERY_TIMEOUT)
        .await
        .map_err(zenoh_error)?;
    while let Ok(reply) = replies.recv_async().await {
        if reply.result().is_ok() {
            return Err(ControllerError::RobotAlive {
                robot: robot.to_string(),
            });
        }
    }
    Ok(())
}

/// Spawns the control thread (`strata-rt-<robot>`), which schedules itself
/// at `priority`, runs `rt` until it ends and reports how on the returned
/// receiver. Returns once the thread has said what scheduling it got (a
/// refusal is logged).
fn spawn_loop(
    robot: &Id,
    rt: RtLoop,
    priority: Option<u8>,
) -> std::io::Result<(
    JoinHandle<LoopStats>,
    Scheduling,
    oneshot::Receiver<LoopEnd>,
)> {
    let (scheduled_tx, scheduled_rx) = std::sync::mpsc::sync_channel(1);
    let (ended_tx, ended_rx) = oneshot::channel();
    let loop_thread = std::thread::Builder::new()
        .name(format!("strata-rt-{robot}"))
        .spawn(move || {
            let _ = scheduled_tx.send(Scheduling::apply(priority));
            let outcome = rt.run();
            let _ = ended_tx.send(outcome.end);
            outcome.stats
        })?;
    // The thread's first act; it cannot block longer than a system call.
    let scheduling = scheduled_rx.recv().unwrap_or(Scheduling::Normal);
    if let Scheduling::Refused { .. } = &scheduling {
        tracing::warn!("control loop of {robot}: {scheduling}");
    }
    Ok((loop_thread, scheduling, ended_rx))
}

impl Drain {
    /// Spawns the drain thread (`strata-drain-<robot>`), publishing what the
    /// loop sends out on `session`.
    fn spawn(robot: &Id, host: &SharedHost, session: &zenoh::Session) -> std::io::Result<Drain> {
        let stop = Arc::new(AtomicBool::new(false));
        let sink = ZenohSink {
            session: session.clone(),
            publishers: HashMap::new(),
        };
        let thread = {
            let (robot, host, stop) = (robot.clone(), host.clone(), stop.clone());
            std::thread::Builder::new()
                .name(format!("strata-drain-{robot}"))
                .spawn(move || drain_until_stopped(&robot, &host, &stop, sink))?
        };
        Ok(Drain {
            stop,
            thread: Arc::new(Mutex::new(Some(thread))),
        })
    }
}

/// The drain thread's body: every [`DRAIN_PERIOD`], empties the host's
/// output rings into `sink`; once `stop` is set, flushes the pending
/// rejections, drains a last time and returns. A panicking drain is logged
/// and the thread goes on.
fn drain_until_stopped(robot: &Id, host: &SharedHost, stop: &AtomicBool, mut sink: ZenohSink) {
    let mut pending = Collected::default();
    loop {
        let done = stop.load(Ordering::Acquire);
        // Collect under the lock, publish after it: a blocking put must
        // never hold the host that Zenoh callbacks lock.
        let drained = panic::catch_unwind(AssertUnwindSafe(|| {
            let mut h = lock(host);
            if done {
                h.flush_rejections();
            }
            h.drain(&mut pending);
        }));
        if let Err(p) = drained {
            tracing::error!(
                "controller of {robot}: a drain panicked ({}); the drain thread goes on",
                realtime::panic_message(&*p)
            );
        }
        for (key, payload) in pending.0.drain(..) {
            sink.put(&key, payload);
        }
        if done {
            return;
        }
        std::thread::sleep(DRAIN_PERIOD);
    }
}

/// A write key: its key expression, its payload cap in bytes, its handler.
type Write = (String, usize, WriteHandler);

/// The write keys: goals, gains, obstacles and, with the external backend,
/// the robot state (parsed by `preparer`, against the model); each payload
/// parsed before the host is locked.
fn writes(robot: &Id, backend: &Backend, preparer: Preparer) -> Vec<Write> {
    let mut writes: Vec<Write> = vec![
        (
            keys::every_primitive(robot, PrimitiveTopic::Goal),
            MAX_GOAL_PAYLOAD,
            handler(|host, key, bytes, at| {
                let (_, p, _) = keys::parse_primitive_key(key)?;
                let parsed = Host::parse_goal(bytes, at)?;
                lock(host).queue_goal(p.as_str(), parsed)
            }),
        ),
        (
            keys::every_primitive(robot, PrimitiveTopic::Gains),
            MAX_GOAL_PAYLOAD,
            handler(|host, key, bytes, _| {
                let (_, p, _) = keys::parse_primitive_key(key)?;
                let parsed = Host::parse_gains(bytes)?;
                lock(host).queue_gains(p.as_str(), parsed)
            }),
        ),
        (
            keys::obstacles(robot),
            MAX_OBSTACLES_PAYLOAD,
            handler(|host, _, bytes, _| {
                let parsed = Host::parse_obstacles(bytes)?;
                lock(host).queue_obstacles(parsed)
            }),
        ),
    ];
    if matches!(backend, Backend::External) {
        writes.push((
            keys::state(robot),
            MAX_STATE_PAYLOAD,
            handler(move |host, _, bytes, _| {
                let parsed = preparer.parse_state(bytes)?;
                lock(host).queue_state(parsed)
            }),
        ));
    }
    writes
}

/// The queryables: the primitive list, the Jacobian and effective-mass
/// read-outs, the behaviour, the actions and the body.
fn queries(robot: &Id) -> [(String, Answer); 6] {
    [
        (keys::body(robot), |host, query| {
            Box::pin(async move { body_query(&host, &query).await })
        }),
        (keys::primitives(robot), |host, query| {
            Box::pin(async move {
                let body = serde_json::to_vec(&lock(&host).primitives()).unwrap_or_default();
                let _ = query.reply(query.key_expr().clone(), body).await;
            })
        }),
        (
            keys::every_primitive(robot, PrimitiveTopic::Jacobian),
            |host, query| {
                Box::pin(async move { read_out(&host, &query, ReadKind::Jacobian).await })
            },
        ),
        (
            keys::every_primitive(robot, PrimitiveTopic::EffectiveMass),
            |host, query| {
                Box::pin(async move { read_out(&host, &query, ReadKind::EffectiveMass).await })
            },
        ),
        (keys::behaviour(robot), |host, query| {
            Box::pin(async move { behaviour_query(&host, &query).await })
        }),
        (keys::actions(robot), |host, query| {
            Box::pin(async move { action_query(&host, &query).await })
        }),
    ]
}

/// How long the loop may run no cycle before it is declared stalled: the
/// configured timeout, at least [`SIMULATED_STALL_TIMEOUT`] with the
/// simulated clock.
fn stall_timeout(config: &ControllerConfig) -> Duration {
    match config.backend {
        Backend::InProcess {
            clock: Clock::Simulated,
            ..
        } => config.stall_timeout.max(SIMULATED_STALL_TIMEOUT),
        _ => config.stall_timeout,
    }
}

fn zenoh_error(e: zenoh::Error) -> ControllerError {
    ControllerError::Zenoh(e.to_string())
}

/// The start-up steps of [`start_parts`] after the two threads, each adding
/// what it declares or spawns to the handle (so that a later failure drops
/// it).
impl ControllerHandle {
    /// Declares a subscriber on each write key, in order.
    async fn declare_writes(&mut self, writes: Vec<Write>) -> Result<(), ControllerError> {
        for (key, max, handler) in writes {
            let host = self.host.clone();
            let sub = self
                .session
                .declare_subscriber(key)
                .callback(move |sample| write(&host, &sample, max, &handler))
                .await
                .map_err(zenoh_error)?;
            self.subscribers.push(sub);
        }
        Ok(())
    }

    /// Declares each queryable, in order, answered in turn by a task of
    /// its own.
    async fn declare_queryables(
        &mut self,
        queries: impl IntoIterator<Item = (String, Answer)>,
    ) -> Result<(), ControllerError> {
        for (key, answer) in queries {
            let queryable = self
                .session
                .declare_queryable(key)
                .await
                .map_err(zenoh_error)?;
            self.tasks
                .push(tokio::spawn(serve(queryable, self.host.clone(), answer)));
        }
        Ok(())
    }

    /// Spawns the watch task: it declares the loop dead on `failed` when it
    /// reports an end on `ended` without a shutdown request, or stalls.
    fn watch_loop(
        &mut self,
        config: &ControllerConfig,
        ended: oneshot::Receiver<LoopEnd>,
        failed: watch::Sender<Option<String>>,
    ) {
        let watch = LoopWatch {
            robot: self.robot.clone(),
            shared: self.shared.clone(),
            host: self.host.clone(),
            session: self.session.clone(),
            external: matches!(config.backend, Backend::External),
            stall_timeout: stall_timeout(config),
            ended,
            drain: self.drain.clone(),
            token: self.token.clone(),
            failed,
        };
        self.tasks.push(tokio::spawn(watch.run()));
    }

    /// Publishes the `controller` up event, then declares the `alive`
    /// token: ready.
    async fn announce(&self) -> Result<(), ControllerError> {
        let (key, payload) = lock(&self.host).status_event(ControllerStatus::Up, None);
        self.session.put(key, payload).await.map_err(zenoh_error)?;
        let token = self
            .session
            .liveliness()
            .declare_token(keys::alive(&self.robot))
            .await
            .map_err(zenoh_error)?;
        *lock(&self.token) = Some(token);
        Ok(())
    }
}

/// How a subscriber hands a payload (already size-checked) to the host:
/// `(host, key, payload, sent_at)`.
type WriteHandler =
    Box<dyn Fn(&SharedHost, &str, &[u8], Instant) -> Result<(), WireError> + Send + Sync>;

fn handler(
    f: impl Fn(&SharedHost, &str, &[u8], Instant) -> Result<(), WireError> + Send + Sync + 'static,
) -> WriteHandler {
    Box::new(f)
}

/// One sample on a write key: refused as `too_large` past `max` bytes
/// before it is read, else handled; a refusal is reported, a panic caught
/// and logged (the subscriber goes on).
fn write(host: &SharedHost, sample: &Sample, max: usize, handler: &WriteHandler) {
    let key = sample.key_expr().as_str();
    let handled = panic::catch_unwind(AssertUnwindSafe(|| {
        check_size(sample.payload().len(), max)?;
        let at = sent_at(sample);
        let bytes = sample.payload().to_bytes();
        handler(host, key, &bytes, at)
    }));
    match handled {
        Ok(Ok(())) => {}
        Ok(Err(e)) => lock(host).reject(key, &e),
        Err(p) => tracing::error!(
            "the handler of {key} panicked ({}); the subscriber goes on",
            realtime::panic_message(&*p)
        ),
    }
}

type QueryFuture = std::pin::Pin<Box<dyn std::future::Future<Output = ()> + Send>>;

/// How a queryable's task answers each query.
type Answer = fn(SharedHost, Query) -> QueryFuture;

/// Answers the queries of `queryable` in turn; one whose handler panics is
/// dropped (its client sees no reply) and logged, and the next is answered.
async fn serve(queryable: Queryable<FifoChannelHandler<Query>>, host: SharedHost, answer: Answer) {
    while let Ok(query) = queryable.recv_async().await {
        let key = query.key_expr().to_string();
        if let Err(p) = AssertUnwindSafe(answer(host.clone(), query))
            .catch_unwind()
            .await
        {
            tracing::error!(
                "the query on {key} panicked ({}); the queryable goes on",
                realtime::panic_message(&*p)
            );
        }
    }
}

async fn reply_error(host: &SharedHost, query: &Query, err: &WireError) {
    lock(host).reject(query.key_expr().as_str(), err);
    let body = serde_json::to_vec(&ErrorMsg::from(err)).unwrap_or_default();
    let _ = query.reply_err(body).await;
}

/// The query's payload, refused as `too_large` past `max` bytes before it
/// is read; `None` without one.
fn query_payload(query: &Query, max: usize) -> Result<Option<Vec<u8>>, WireError> {
    match query.payload() {
        Some(p) if !p.is_empty() => {
            check_size(p.len(), max)?;
            Ok(Some(p.to_bytes().into_owned()))
        }
        _ => Ok(None),
    }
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

/// Replies the body, or before the first robot state an error (not
/// counted as a refused input: nothing was wrong with the query).
async fn body_query(host: &SharedHost, query: &Query) {
    let body = lock(host).body();
    match body {
        Some(body) => {
            let body = serde_json::to_vec(&body).unwrap_or_default();
            let _ = query.reply(query.key_expr().clone(), body).await;
        }
        None => {
            let e = WireError::new(code::NOT_APPLICABLE, "", "no robot state yet");
            let body = serde_json::to_vec(&ErrorMsg::from(&e)).unwrap_or_default();
            let _ = query.reply_err(body).await;
        }
    }
}

async fn behaviour_query(host: &SharedHost, query: &Query) {
    let bytes = match query_payload(query, MAX_BEHAVIOUR_PAYLOAD) {
        Ok(Some(bytes)) => bytes,
        Ok(None) => {
            let body = serde_json::to_vec(lock(host).behaviour()).unwrap_or_default();
            let _ = query.reply(query.key_expr().clone(), body).await;
            return;
        }
        Err(e) => return reply_error(host, query, &e).await,
    };
    let preparer = lock(host).preparer();
    let prepared = tokio::task::spawn_blocking(move || preparer.prepare(&bytes))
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

/// `strata/<robot>/actions`: a policy's goals, parsed before the lock,
/// checked all or nothing and queued on the reserved lane; the reply is the
/// accepted `ActionMsg`.
async fn action_query(host: &SharedHost, query: &Query) {
    let accepted = query_payload(query, MAX_ACTION_PAYLOAD)
        .and_then(|bytes| Host::parse_action(&bytes.unwrap_or_default()))
        .and_then(|parsed| lock(host).queue_action(parsed));
    match accepted {
        Ok(msg) => {
            let body = serde_json::to_vec(&msg).unwrap_or_default();
            let _ = query.reply(query.key_expr().clone(), body).await;
        }
        Err(e) => reply_error(host, query, &e).await,
    }
}

#[cfg(test)]
#[path = "service_tests.rs"]
mod tests;
