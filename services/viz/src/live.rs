//! The live view: a Zenoh client of one controller. Subscriber callbacks
//! copy payloads into a bounded channel (a full channel drops and counts);
//! one logging thread parses them and logs to Rerun; a tokio task queries
//! the primitive listing and the effective masses at a few hertz. Nothing
//! here is on the control loop's path: the controller publishes as it
//! always does, and a slow viewer only fills this crate's channel.

use std::collections::{HashMap, HashSet};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

use strata_behaviours::{ModelCheck, ShapeMsgExt, StateShape};
use strata_schemas::keys::{self, Id, PrimitiveTopic};
use strata_schemas::{
    BaseEstimateMsg, CategoryMsg, EffectiveMassMsg, EventMsg, GoalMsg, KindMsg, PrimitiveInfo,
    PrimitiveStateMsg, RobotStateMsg, ShapeMsg, TelemetryMsg, from_json_slice,
};
use tokio::sync::watch;
use zenoh::pubsub::Subscriber;

use crate::ellipsoid::linear_block;
use crate::error::VizError;
use crate::record::{Every, POSE_PERIOD};
use crate::scene::Scene;

/// Messages waiting for the logging thread at most.
pub const CHANNEL_CAPACITY: usize = 4096;
/// Period of the effective-mass queries (4 Hz).
pub const MASS_QUERY_PERIOD: Duration = Duration::from_millis(250);
/// Period of the primitive listing query (its goals, which tasks to query).
pub const LISTING_PERIOD: Duration = Duration::from_secs(1);
/// How long a query waits for the controller.
const QUERY_TIMEOUT: Duration = Duration::from_secs(1);

/// What the view has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VizStats {
    /// Messages received (subscriptions, query replies, fed states).
    pub received: u64,
    /// Messages dropped because the logging thread was behind.
    pub dropped: u64,
    /// Payloads that did not parse or validate (not logged).
    pub refused: u64,
    /// Robot poses logged.
    pub robot_poses: u64,
    /// Primitive states logged.
    pub primitive_states: u64,
    /// Effective-mass replies logged as ellipsoids.
    pub effective_masses: u64,
    /// Events logged.
    pub events: u64,
    /// Base estimates (telemetry of `--estimate-base`) logged.
    pub base_estimates: u64,
    /// Of them, those with the simulator's true base beside them.
    pub base_truths: u64,
}

pub(crate) enum Input {
    Robot(Vec<u8>),
    RobotState(RobotStateMsg),
    Primitive(Vec<u8>),
    Goal(String, Vec<u8>),
    Obstacles(Vec<u8>),
    Event(Vec<u8>),
    Telemetry(Vec<u8>),
    Listing(Vec<PrimitiveInfo>),
    EffectiveMass(EffectiveMassMsg),
    Stop,
}

/// The sending side shared by callbacks, the query task and the handle.
#[derive(Clone)]
pub(crate) struct Feed {
    tx: SyncSender<Input>,
    stats: watch::Sender<VizStats>,
}

impl Feed {
    pub(crate) fn send(&self, input: Input) {
        match self.tx.try_send(input) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => self.stats.send_modify(|s| s.dropped += 1),
            Err(TrySendError::Disconnected(_)) => {}
        }
    }
}

/// A running view. Dropping it stops the subscriptions and the queries
/// without waiting; [`VizHandle::shutdown`] also flushes the recording.
pub struct VizHandle {
    feed: Feed,
    stats: watch::Receiver<VizStats>,
    subscribers: Vec<Subscriber<()>>,
    queries: Option<tokio::task::JoinHandle<()>>,
    thread: Option<JoinHandle<Result<(), VizError>>>,
}

impl VizHandle {
    /// The counters so far.
    pub fn stats(&self) -> VizStats {
        *self.stats.borrow()
    }

    /// The counters as they change (updated after every message).
    pub fn watch(&self) -> watch::Receiver<VizStats> {
        self.stats.clone()
    }

    /// Logs a robot state that does not travel on `strata/<robot>/state`
    /// (the controller's in-process backend keeps it: feed
    /// `ControllerHandle::robot_state()` here). Never blocks; dropped when
    /// the logging thread is behind.
    pub fn log_robot_state(&self, state: RobotStateMsg) {
        self.feed.send(Input::RobotState(state));
    }

    /// Stops the subscriptions and queries, logs what is queued, flushes
    /// the recording and reports the counters.
    pub async fn shutdown(mut self) -> Result<VizStats, VizError> {
        if let Some(q) = self.queries.take() {
            q.abort();
            let _ = q.await;
        }
        for s in self.subscribers.drain(..) {
            let _ = s.undeclare().await;
        }
        let feed = self.feed.clone();
        let thread = self.thread.take();
        let ended = tokio::task::spawn_blocking(move || {
            // A blocking send: the thread drains the queue before it stops.
            let _ = feed.tx.send(Input::Stop);
            thread.map(|t| t.join())
        })
        .await
        .ok()
        .flatten();
        match ended {
            Some(Ok(result)) => result?,
            Some(Err(_)) => return Err(VizError::Flush("the logging thread panicked".into())),
            None => {}
        }
        Ok(self.stats())
    }
}

impl Drop for VizHandle {
    fn drop(&mut self) {
        if let Some(q) = self.queries.take() {
            q.abort();
        }
        if self.thread.is_some() {
            self.feed.send(Input::Stop);
        }
    }
}

/// Starts the logging thread, the subscriptions and the queries.
pub(crate) async fn run(
    session: zenoh::Session,
    robot: Id,
    scene: Scene,
) -> Result<VizHandle, VizError> {
    let (tx, rx) = sync_channel(CHANNEL_CAPACITY);
    let (stats_tx, stats_rx) = watch::channel(VizStats::default());
    let feed = Feed {
        tx,
        stats: stats_tx,
    };
    let worker = Worker::new(scene, feed.stats.clone());
    let thread = std::thread::Builder::new()
        .name(format!("strata-viz-{robot}"))
        .spawn(move || worker.run(rx))?;
    let mut handle = VizHandle {
        feed: feed.clone(),
        stats: stats_rx,
        subscribers: Vec::new(),
        queries: None,
        thread: Some(thread),
    };

    type Wrap = fn(&str, Vec<u8>) -> Option<Input>;
    let subscriptions: [(String, Wrap); 7] = [
        (keys::state(&robot), |_, b| Some(Input::Robot(b))),
        (
            keys::every_primitive(&robot, PrimitiveTopic::State),
            |_, b| Some(Input::Primitive(b)),
        ),
        (
            keys::every_primitive(&robot, PrimitiveTopic::Goal),
            |key, b| {
                let (_, p, _) = keys::parse_primitive_key(key).ok()?;
                Some(Input::Goal(p.as_str().to_string(), b))
            },
        ),
        (keys::obstacles(&robot), |_, b| Some(Input::Obstacles(b))),
        (keys::events(&robot), |_, b| Some(Input::Event(b))),
        (keys::policy(&robot), |_, b| Some(Input::Event(b))),
        (keys::telemetry(&robot), |_, b| Some(Input::Telemetry(b))),
    ];
    for (key, wrap) in subscriptions {
        let feed = feed.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes().into_owned();
                if let Some(input) = wrap(sample.key_expr().as_str(), bytes) {
                    feed.send(input);
                }
            })
            .await
            .map_err(|e| VizError::Zenoh(e.to_string()))?;
        handle.subscribers.push(sub);
    }
    handle.queries = Some(tokio::spawn(query_loop(session, robot, feed)));
    Ok(handle)
}

/// The payload of the first successful reply of a get on `key`.
async fn get(session: &zenoh::Session, key: &str) -> Option<Vec<u8>> {
    let replies = session.get(key).timeout(QUERY_TIMEOUT).await.ok()?;
    while let Ok(reply) = replies.recv_async().await {
        if let Ok(sample) = reply.result() {
            return Some(sample.payload().to_bytes().into_owned());
        }
    }
    None
}

/// Whether the first three rows of a primitive are its point's x, y, z.
fn positional(info: &PrimitiveInfo) -> bool {
    matches!(info.category, CategoryMsg::Task | CategoryMsg::Balance)
        && match &info.kind {
            KindMsg::Position { axes, .. } | KindMsg::CenterOfMass { axes } => {
                axes.iter().all(|a| *a)
            }
            KindMsg::Pose { axes, .. } => axes[..3].iter().all(|a| *a),
            _ => false,
        }
}

async fn query_loop(session: zenoh::Session, robot: Id, feed: Feed) {
    let mut tick = tokio::time::interval(MASS_QUERY_PERIOD);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let per_listing = (LISTING_PERIOD.as_millis() / MASS_QUERY_PERIOD.as_millis()).max(1) as u64;
    let mut tasks: Vec<Id> = Vec::new();
    let mut n: u64 = 0;
    loop {
        tick.tick().await;
        if n.is_multiple_of(per_listing) || tasks.is_empty() {
            let reply = get(&session, &keys::primitives(&robot)).await;
            if let Some(listing) =
                reply.and_then(|b| from_json_slice::<Vec<PrimitiveInfo>>(&b).ok())
            {
                tasks = listing
                    .iter()
                    .filter(|p| p.enabled && positional(p))
                    .filter_map(|p| Id::new(&p.name).ok())
                    .collect();
                feed.send(Input::Listing(listing));
            }
        }
        n += 1;
        for p in &tasks {
            let reply = get(&session, &keys::effective_mass(&robot, p)).await;
            if let Some(m) = reply.and_then(|b| from_json_slice::<EffectiveMassMsg>(&b).ok()) {
                feed.send(Input::EffectiveMass(m));
            }
        }
    }
}

/// The logging thread's state.
struct Worker {
    scene: Scene,
    stats: watch::Sender<VizStats>,
    /// Latest controller stamp seen.
    stamp: f64,
    robot: Every,
    decimate: HashMap<String, Every>,
    positions: HashMap<String, [f64; 3]>,
    goals: HashMap<String, [f64; 3]>,
    /// Tasks of the latest listing whose first rows are x, y, z.
    positional: HashSet<String>,
    /// The latest base estimate: where a hardware-shaped state is drawn.
    estimate: Option<BaseEstimateMsg>,
}

impl Worker {
    fn new(scene: Scene, stats: watch::Sender<VizStats>) -> Worker {
        Worker {
            scene,
            stats,
            stamp: 0.0,
            robot: Every::new(POSE_PERIOD),
            decimate: HashMap::new(),
            positions: HashMap::new(),
            goals: HashMap::new(),
            positional: HashSet::new(),
            estimate: None,
        }
    }

    fn run(mut self, rx: Receiver<Input>) -> Result<(), VizError> {
        while let Ok(input) = rx.recv() {
            if matches!(input, Input::Stop) {
                break;
            }
            let ok = self.handle(input);
            self.stats.send_modify(|s| {
                s.received += 1;
                if !ok {
                    s.refused += 1;
                }
            });
        }
        self.scene.flush()
    }

    fn due(&mut self, key: &str, stamp: f64) -> bool {
        self.decimate
            .entry(key.to_string())
            .or_insert_with(|| Every::new(POSE_PERIOD))
            .due(stamp)
    }

    /// Logs one input; false when its payload is refused.
    fn handle(&mut self, input: Input) -> bool {
        match input {
            Input::Robot(bytes) => match from_json_slice::<RobotStateMsg>(&bytes) {
                Ok(s) => self.robot_state(s),
                Err(_) => false,
            },
            Input::RobotState(s) => self.robot_state(s),
            Input::Primitive(bytes) => match from_json_slice::<PrimitiveStateMsg>(&bytes) {
                Ok(m) => {
                    self.primitive(&m);
                    true
                }
                Err(_) => false,
            },
            Input::Goal(p, bytes) => match from_json_slice::<GoalMsg>(&bytes) {
                Ok(g) => {
                    if let Some(goal) = g.position.filter(|x| x.iter().all(|v| v.is_finite())) {
                        self.goal(&p, goal);
                    }
                    true
                }
                Err(_) => false,
            },
            Input::Obstacles(bytes) => match from_json_slice::<Vec<ShapeMsg>>(&bytes) {
                Ok(shapes) => {
                    let shapes: Vec<_> = shapes.iter().filter_map(|s| s.to_shape().ok()).collect();
                    self.scene.obstacles(self.stamp, &shapes);
                    true
                }
                Err(_) => false,
            },
            Input::Event(bytes) => match from_json_slice::<EventMsg>(&bytes) {
                Ok(e) => {
                    self.event(&e, &bytes);
                    true
                }
                Err(_) => false,
            },
            Input::Telemetry(bytes) => match from_json_slice::<TelemetryMsg>(&bytes) {
                Ok(t) => {
                    self.telemetry(&t);
                    true
                }
                Err(_) => false,
            },
            Input::Listing(listing) => {
                self.positional = listing
                    .iter()
                    .filter(|p| p.enabled && positional(p))
                    .map(|p| p.name.clone())
                    .collect();
                for p in listing.iter().filter(|p| positional(p)) {
                    if let Some(goal) = p.goal.position {
                        self.goal(&p.name, goal);
                    }
                }
                true
            }
            Input::EffectiveMass(m) => self.effective_mass(&m),
            Input::Stop => true,
        }
    }

    /// Draws a state; a hardware-shaped one (joints only) on the base of
    /// the latest estimate, and not before there is one.
    fn robot_state(&mut self, s: RobotStateMsg) -> bool {
        let model = self.scene.body().model();
        if s.validate(model).is_err() {
            return false;
        }
        let hardware_shaped = s.is_hardware_shaped(model);
        self.stamp = s.stamp;
        if !self.robot.due(s.stamp) {
            return true;
        }
        let q = if hardware_shaped {
            let Some(e) = &self.estimate else {
                return true;
            };
            e.base_pose.iter().chain(&s.q).copied().collect()
        } else {
            s.q
        };
        let ok = self.scene.robot(s.stamp, &q).is_ok();
        if ok {
            self.stats.send_modify(|st| st.robot_poses += 1);
        }
        ok
    }

    fn goal(&mut self, p: &str, goal: [f64; 3]) {
        self.goals.insert(p.to_string(), goal);
        self.scene
            .task_goal(self.stamp, p, &goal, self.positions.get(p));
    }

    fn primitive(&mut self, m: &PrimitiveStateMsg) {
        if !m.stamp.is_finite() {
            return;
        }
        self.stamp = m.stamp;
        let sc = &self.scene;
        let t = m.stamp;
        sc.series(t, &format!("margin/{}", m.name), m.margin);
        sc.series(
            t,
            &format!("feasible/{}", m.name),
            f64::from(u8::from(m.feasible)),
        );
        sc.series(
            t,
            &format!("active/{}", m.name),
            f64::from(u8::from(m.active)),
        );
        sc.series(t, &format!("error/{}", m.name), m.error);
        if let Some(d) = m.distance {
            sc.series(t, &format!("distance/{}", m.name), d);
        }
        self.stats.send_modify(|s| s.primitive_states += 1);
        if !self.due(&m.name, t) {
            return;
        }
        let point = |v: &[f64]| -> Option<[f64; 3]> {
            let p = [*v.first()?, *v.get(1)?, *v.get(2)?];
            p.iter().all(|x| x.is_finite()).then_some(p)
        };
        if let (Some(w), Some(p)) = (m.wrench, point(&m.position)) {
            let planned = [w[0], w[1], w[2]];
            if planned.iter().all(|x| x.is_finite()) {
                self.scene.support(t, &m.name, &p, &planned, None);
            }
            return;
        }
        // Without a listing yet: a task whose rows are all x, y, z (and
        // angular ones for a pose).
        let full = self.positional.contains(&m.name)
            || match m.kind.as_str() {
                "position" | "center_of_mass" => m.position.len() == 3,
                "pose" => m.position.len() == 6,
                _ => false,
            };
        if let (true, Some(p)) = (full, point(&m.position)) {
            self.positions.insert(m.name.clone(), p);
            self.scene.task_position(t, &m.name, &p);
            if let Some(g) = self.goals.get(&m.name) {
                self.scene.task_goal(t, &m.name, g, Some(&p));
            }
        }
    }

    fn effective_mass(&mut self, m: &EffectiveMassMsg) -> bool {
        if m.validate().is_err() {
            return false;
        }
        // A disabled task has no rows: nothing to draw, nothing wrong.
        if m.rows.is_empty() {
            return true;
        }
        let (Some(lambda), Some(lambda_star)) = (
            linear_block(&m.rows, &m.lambda),
            linear_block(&m.rows, &m.prioritized_lambda),
        ) else {
            return false;
        };
        // Drawn at the task's point: not before its first state.
        let Some(center) = self.positions.get(&m.primitive) else {
            return true;
        };
        self.scene
            .effective_mass(m.stamp, &m.primitive, center, &lambda, &lambda_star);
        self.stats.send_modify(|s| s.effective_masses += 1);
        true
    }

    fn event(&mut self, e: &EventMsg, raw: &[u8]) {
        use rerun::TextLogLevel;
        let (stamp, level) = match e {
            EventMsg::Feasibility {
                feasible, stamp, ..
            } => (
                *stamp,
                if *feasible {
                    TextLogLevel::INFO
                } else {
                    TextLogLevel::WARN
                },
            ),
            EventMsg::Activation { stamp, .. } | EventMsg::Controller { stamp, .. } => {
                (*stamp, TextLogLevel::INFO)
            }
            EventMsg::RejectedInput { stamp, .. }
            | EventMsg::Watchdog { stamp, .. }
            | EventMsg::DeadlineMiss { stamp, .. }
            | EventMsg::Recording { stamp, .. }
            | EventMsg::Sensor { stamp, .. }
            | EventMsg::Estimation { stamp, .. }
            | EventMsg::Policy { stamp, .. } => (*stamp, TextLogLevel::WARN),
        };
        let stamp = if stamp.is_finite() { stamp } else { self.stamp };
        self.scene
            .event(stamp, &String::from_utf8_lossy(raw), level);
        self.stats.send_modify(|s| s.events += 1);
    }

    fn telemetry(&mut self, t: &TelemetryMsg) {
        let us = |ns: u64| ns as f64 * 1e-3;
        let sc = &self.scene;
        sc.series(t.stamp, "loop/compute_median_us", us(t.compute_median_ns));
        sc.series(t.stamp, "loop/compute_p99_us", us(t.compute_p99_ns));
        sc.series(t.stamp, "loop/compute_max_us", us(t.compute_max_ns));
        sc.series(t.stamp, "loop/jitter_p99_us", us(t.jitter_p99_ns));
        sc.series(t.stamp, "loop/deadline_misses", t.deadline_misses as f64);
        sc.series(t.stamp, "loop/dropped_outputs", t.dropped_outputs as f64);
        if let Some(e) = t.estimate {
            sc.base_estimate(&e);
            let truth = e.truth.is_some();
            self.stats.send_modify(|s| {
                s.base_estimates += 1;
                s.base_truths += u64::from(truth);
            });
            self.estimate = Some(e);
        }
    }
}

#[cfg(test)]
mod tests {
    use rerun::log::{Chunk, LogMsg};
    use rerun::sink::MemorySinkStorage;
    use rerun::{RecordingStreamBuilder, Scalars, Transform3D};
    use strata_model::PackagePath;
    use strata_schemas::BaseTruthMsg;

    use super::*;
    use crate::body::RobotBody;

    fn jvrc1() -> RobotBody {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1");
        RobotBody::load("jvrc1", &dir, &PackagePath::new()).unwrap()
    }

    /// A logging thread's worker on an in-memory recording of JVRC-1.
    fn worker() -> (Worker, MemorySinkStorage, watch::Receiver<VizStats>) {
        let (rec, storage) = RecordingStreamBuilder::new(crate::APPLICATION_ID)
            .memory()
            .unwrap();
        let (tx, rx) = watch::channel(VizStats::default());
        (Worker::new(Scene::new(rec, jvrc1()), tx), storage, rx)
    }

    /// What was logged so far, as chunks.
    fn logged(storage: &MemorySinkStorage) -> Vec<Chunk> {
        storage
            .take()
            .iter()
            .filter_map(|m| match m {
                LogMsg::ArrowMsg(_, a) => Chunk::from_arrow_msg(a).ok(),
                _ => None,
            })
            .collect()
    }

    fn at<'a>(chunks: &'a [Chunk], path: &'a str) -> impl Iterator<Item = &'a Chunk> {
        chunks
            .iter()
            .filter(move |c| c.entity_path().to_string().trim_start_matches('/') == path)
    }

    /// The values of the time series at `path`, in order.
    fn scalars(chunks: &[Chunk], path: &str) -> Vec<f64> {
        let component = Scalars::descriptor_scalars().component;
        at(chunks, path)
            .flat_map(|c| c.iter_slices::<f64>(component).flatten().copied())
            .collect()
    }

    /// The translations of the transforms at `path`, in order.
    fn translations(chunks: &[Chunk], path: &str) -> Vec<[f32; 3]> {
        let component = Transform3D::descriptor_translation().component;
        at(chunks, path)
            .flat_map(|c| c.iter_slices::<[f32; 3]>(component).flatten().copied())
            .collect()
    }

    /// The estimate's base: 3 mm high, 1 deg about x from the truth's, and
    /// 3 cm/s off in y.
    fn estimate(truth: Option<BaseTruthMsg>) -> BaseEstimateMsg {
        let (s, c) = (0.5f64.to_radians()).sin_cos();
        BaseEstimateMsg {
            stamp: 2.0,
            base_pose: [0.5, 0.2, 0.803, s, 0.0, 0.0, c],
            base_twist: [0.1, 0.03, 0.0, 0.0, 0.0, 0.0],
            position_std: 0.002,
            linear_velocity_std: 0.01,
            tilt_residual: Some(0.5f64.to_radians()),
            gyro_bias: [0.0; 3],
            contacts: [true, false, false, false],
            truth,
        }
    }

    fn truth() -> BaseTruthMsg {
        BaseTruthMsg {
            stamp: 2.0,
            base_pose: [0.5, 0.2, 0.8, 0.0, 0.0, 0.0, 1.0],
            base_twist: [0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        }
    }

    fn telemetry(estimate: Option<BaseEstimateMsg>) -> Input {
        let t = TelemetryMsg {
            stamp: 2.002,
            rate: 1000.0,
            estimate,
            ..TelemetryMsg::default()
        };
        Input::Telemetry(serde_json::to_vec(&t).unwrap())
    }

    fn close(got: &[f64], want: f64) -> bool {
        got.len() == 1 && (got[0] - want).abs() < 1e-6
    }

    #[test]
    fn an_estimate_with_its_truth_logs_both_bases_the_confidence_and_the_errors() {
        let (mut w, storage, stats) = worker();
        assert!(w.handle(telemetry(Some(estimate(Some(truth()))))));
        let chunks = logged(&storage);
        assert_eq!(
            translations(&chunks, "world/estimate/base"),
            [[0.5, 0.2, 0.803]]
        );
        assert_eq!(translations(&chunks, "world/truth/base"), [[0.5, 0.2, 0.8]]);
        assert_eq!(at(&chunks, "world/estimate/base/confidence").count(), 1);
        assert_eq!(at(&chunks, "world/truth/base/marker").count(), 1);
        let series = |name: &str| scalars(&chunks, &format!("plots/estimate/{name}"));
        for (name, want) in [
            ("error/orientation_deg", 1.0),
            ("error/height_mm", 3.0),
            ("error/linear_velocity_cm_s", 3.0),
            ("position_std_mm", 2.0),
            ("linear_velocity_std_cm_s", 1.0),
            ("tilt_residual_deg", 0.5),
            ("contact/left_foot", 1.0),
            ("contact/right_foot", 0.0),
        ] {
            let got = series(name);
            assert!(close(&got, want), "{name}: {got:?}, expected {want}");
        }
        // JVRC-1 has two soles: the two padding contacts are not plotted.
        let contacts = chunks.iter().filter(|c| {
            c.entity_path()
                .to_string()
                .contains("plots/estimate/contact/")
        });
        assert_eq!(contacts.count(), 2);
        let s = *stats.borrow();
        assert_eq!((s.base_estimates, s.base_truths), (1, 1));
    }

    #[test]
    fn an_estimate_without_truth_logs_no_truth_and_no_errors() {
        let (mut w, storage, stats) = worker();
        assert!(w.handle(telemetry(Some(estimate(None)))));
        assert!(w.handle(telemetry(None)));
        let chunks = logged(&storage);
        assert_eq!(translations(&chunks, "world/estimate/base").len(), 1);
        assert_eq!(at(&chunks, "world/truth/base").count(), 0);
        assert!(scalars(&chunks, "plots/estimate/error/height_mm").is_empty());
        assert!(close(
            &scalars(&chunks, "plots/estimate/position_std_mm"),
            2.0
        ));
        // The loop's own series are logged for both.
        assert_eq!(scalars(&chunks, "plots/loop/compute_median_us").len(), 2);
        let s = *stats.borrow();
        assert_eq!((s.base_estimates, s.base_truths), (1, 0));
    }

    /// A hardware-shaped state of JVRC-1 (joints at their neutral, the IMU
    /// reading gravity) at `stamp`.
    fn hardware_state(model: &strata_model::Model, stamp: f64) -> RobotStateMsg {
        RobotStateMsg {
            stamp,
            q: model.neutral()[7..].to_vec(),
            v: Vec::new(),
            contact_forces: Vec::new(),
            dof_names: None,
            imu: Some(strata_schemas::ImuMsg {
                stamp: None,
                orientation: None,
                angular_velocity: [0.0; 3],
                linear_acceleration: [0.0, 0.0, 9.81],
            }),
        }
    }

    #[test]
    fn a_hardware_shaped_state_is_drawn_on_the_latest_estimates_base() {
        let (mut w, storage, stats) = worker();
        let mut body = jvrc1();
        let model = body.model().clone();
        // Before any estimate: valid, so not refused, but nowhere to draw.
        assert!(w.handle(Input::RobotState(hardware_state(&model, 1.0))));
        assert_eq!(stats.borrow().robot_poses, 0);
        let e = estimate(None);
        assert!(w.handle(telemetry(Some(e))));
        assert!(w.handle(Input::RobotState(hardware_state(&model, 2.0))));
        assert_eq!(stats.borrow().robot_poses, 1);
        // The pelvis where the estimate's base and the state's joints put it.
        let q: Vec<f64> = e
            .base_pose
            .iter()
            .chain(&model.neutral()[7..])
            .copied()
            .collect();
        body.update(&q).unwrap();
        let pelvis = body.links().iter().find(|l| l.link == "PELVIS_S").unwrap();
        let want = body.world_from_link(pelvis).translation.0.map(|x| x as f32);
        let chunks = logged(&storage);
        assert_eq!(translations(&chunks, "world/robot/PELVIS_S"), [want]);
        assert!(want[0] > 0.4, "the base's x of the estimate: {want:?}");
    }
}
