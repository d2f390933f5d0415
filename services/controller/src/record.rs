//! `--record FILE.mcap`: every input the loop consumed, at the cycle it
//! consumed it, and every output, in an MCAP file that `strata replay`
//! feeds back through the same host and loop.
//!
//! The loop only says what it consumed (a [`Tap`] through a ring of its
//! own); the host numbers each input it accepts and hands its payload here;
//! a writer thread of its own joins the two and writes, so that neither
//! the loop nor the drain ever waits for the disk. A write error, or a
//! recording that cannot keep up, stops the recording and is reported once
//! (an event); the control loop goes on.
//!
//! Layout: one channel per key (`strata/<robot>/state`,
//! `.../primitives/<p>/goal`, `.../command`, `.../events`, ...), JSON
//! messages with the key's JSON Schema as the channel's schema. An input's
//! MCAP `sequence` is the host's number of it (replay feeds them in that
//! order), and every message's `log_time` is its cycle times the period
//! (`period_ns` in the metadata); `publish_time` is the robot stamp for
//! states and commands. The metadata record `strata` says how to rebuild
//! the controller ([`RecordingMeta`]). One more channel, not a Zenoh key:
//! `strata/<robot>/shutdown`, the cycle at which the shutdown ramp began.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use strata_schemas::keys::{self, Id, Key, PrimitiveTopic, RobotTopic};
use strata_schemas::{BehaviourSpec, RobotStateMsg, all_schemas};

use crate::config::{Backend, ControllerConfig, LoopTimings};
use crate::realtime::{Back, Consumed, SensorTable, StateSample, Tap};

/// Items waiting for the writer at most (about 4 s at 1 kHz): past this,
/// the recording is incomplete and stops (the drain never waits for it).
const WRITER_QUEUE: usize = 1 << 14;

/// Name of the MCAP metadata record.
pub const METADATA_NAME: &str = "strata";

/// The MCAP schema encoding and message encoding of every channel.
const SCHEMA_ENCODING: &str = "jsonschema";
const MESSAGE_ENCODING: &str = "json";

/// What `--record` asks for.
#[derive(Clone, Debug, Default)]
pub struct RecordConfig {
    /// The MCAP file, created (or truncated) at start.
    pub path: PathBuf,
    /// Where the behaviours came from (metadata only).
    pub behaviour_files: Vec<PathBuf>,
    /// The command-line options of the run (metadata only).
    pub options: BTreeMap<String, String>,
    /// The git revision Strata was built from (metadata only).
    pub git_revision: String,
}

/// The metadata record: everything replay rebuilds the controller from,
/// and what it warns about when it differs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecordingMeta {
    /// `CARGO_PKG_VERSION` of the recording Strata.
    pub strata_version: String,
    /// Its git revision (`unknown` outside a checkout).
    pub git_revision: String,
    /// The robot id.
    pub robot: String,
    /// Its folder when recorded.
    pub robot_dir: String,
    /// sha256 of `<robot>.urdf`, hex.
    pub urdf_sha256: String,
    /// sha256 of `collision.json`, hex.
    pub collision_sha256: String,
    /// `in-process` (the loop stepped its own simulator) or `external`.
    pub backend: String,
    /// The loop's rates and timings (flattened: `rate`, `publish_rate`,
    /// ... at the top level of the JSON).
    #[serde(flatten)]
    pub timings: LoopTimings,
    /// `log_time` of cycle `k` is `k * period_ns`.
    pub period_ns: u64,
    /// The behaviour the controller started with.
    pub behaviour: BehaviourSpec,
    /// The behaviour files of the run.
    pub behaviour_files: Vec<String>,
    /// The command-line options of the run.
    pub options: BTreeMap<String, String>,
}

/// A file's sha256, hex; empty when it cannot be read.
pub(crate) fn sha256_hex(path: &Path) -> String {
    std::fs::read(path)
        .map(|bytes| {
            Sha256::digest(bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect()
        })
        .unwrap_or_default()
}

/// `log_time` units per cycle at `rate`.
pub(crate) fn period_ns(rate: f64) -> u64 {
    ((1e9 / rate).round() as u64).max(1)
}

impl RecordingMeta {
    /// The metadata of a run of `config`.
    pub fn of(config: &ControllerConfig, record: &RecordConfig) -> Self {
        RecordingMeta {
            strata_version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: record.git_revision.clone(),
            robot: config.robot.to_string(),
            robot_dir: std::fs::canonicalize(&config.robot_dir)
                .unwrap_or_else(|_| config.robot_dir.clone())
                .display()
                .to_string(),
            urdf_sha256: sha256_hex(&config.urdf_path()),
            collision_sha256: sha256_hex(&config.robot_dir.join("collision.json")),
            backend: match config.backend {
                Backend::InProcess { .. } => "in-process",
                Backend::External => "external",
            }
            .to_string(),
            timings: config.timings(),
            period_ns: period_ns(config.rate),
            behaviour: config.behaviour.clone(),
            behaviour_files: record
                .behaviour_files
                .iter()
                .map(|p| p.display().to_string())
                .collect(),
            options: record.options.clone(),
        }
    }

    /// The MCAP metadata record: the fields a person looks for first, and
    /// the whole as JSON under `recording`.
    fn record(&self) -> mcap::records::Metadata {
        let mut metadata = BTreeMap::from([
            ("strata_version".into(), self.strata_version.clone()),
            ("git_revision".into(), self.git_revision.clone()),
            ("robot".into(), self.robot.clone()),
            ("urdf_sha256".into(), self.urdf_sha256.clone()),
            ("collision_sha256".into(), self.collision_sha256.clone()),
            ("rate".into(), self.timings.rate.to_string()),
        ]);
        metadata.insert(
            "recording".into(),
            serde_json::to_string(self).unwrap_or_default(),
        );
        mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata,
        }
    }
}

/// Why a recording could not start.
#[derive(Debug, thiserror::Error)]
#[error("cannot record to {path}: {reason}")]
pub struct RecordError {
    /// The file.
    pub path: String,
    /// Why.
    pub reason: String,
}

/// What the host hands the writer.
pub(crate) enum Item {
    /// Input `seq`, accepted on `key`: written once a cycle consumes it.
    Accepted {
        seq: u64,
        key: String,
        payload: Vec<u8>,
    },
    /// What a cycle consumed (boxed: a state is 2 KB, the queue's slots
    /// are not).
    Tap(Box<Tap>),
    /// An output of `cycle` on `key`, with the robot stamp of a command.
    Output {
        cycle: u64,
        key: String,
        payload: Vec<u8>,
        stamp: Option<f64>,
    },
}

/// The host's handle on a recording: a file written by its own thread, or
/// (replay) the outputs kept in memory.
pub(crate) enum Recorder {
    File(FileRecorder),
    Memory(Vec<(u64, String, Vec<u8>)>),
}

impl Recorder {
    /// Hands `item` on, never waiting.
    pub(crate) fn send(&mut self, item: Item) {
        match self {
            Recorder::File(f) => f.send(item),
            Recorder::Memory(outputs) => {
                if let Item::Output {
                    cycle,
                    key,
                    payload,
                    ..
                } = item
                {
                    outputs.push((cycle, key, payload));
                }
            }
        }
    }

    /// Stops the recording for `reason` (the file keeps what was written).
    pub(crate) fn stop(&mut self, reason: String) {
        if let Recorder::File(f) = self {
            stop(&f.problem, reason);
            f.tx = None;
        }
    }

    /// Why the recording stopped, the first time it is asked after it did.
    pub(crate) fn take_problem(&mut self) -> Option<String> {
        match self {
            Recorder::File(f) => f.take_problem(),
            Recorder::Memory(_) => None,
        }
    }
}

/// A recording to a file.
pub(crate) struct FileRecorder {
    tx: Option<SyncSender<Item>>,
    thread: Option<JoinHandle<()>>,
    problem: Arc<Mutex<Option<String>>>,
    reported: bool,
}

impl FileRecorder {
    /// Creates `config.path` and writes the metadata; the writer thread
    /// takes it from there.
    pub(crate) fn create(
        robot: &Id,
        sensors: Arc<SensorTable>,
        meta: &RecordingMeta,
        config: &RecordConfig,
    ) -> Result<Self, RecordError> {
        let error = |reason: String| RecordError {
            path: config.path.display().to_string(),
            reason,
        };
        let channels = Channels::create(&config.path, meta).map_err(error)?;
        let (tx, rx) = std::sync::mpsc::sync_channel(WRITER_QUEUE);
        let problem = Arc::new(Mutex::new(None));
        let writing = Writing {
            channels: Some(channels),
            robot: robot.clone(),
            sensors,
            pending: BTreeMap::new(),
            problem: problem.clone(),
        };
        let thread = std::thread::Builder::new()
            .name(format!("strata-record-{robot}"))
            .spawn(move || writing.run(rx))
            .map_err(|e| error(describe(&e)))?;
        Ok(FileRecorder {
            tx: Some(tx),
            thread: Some(thread),
            problem,
            reported: false,
        })
    }

    fn send(&mut self, item: Item) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(item) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => {
                stop(
                    &self.problem,
                    "the recording could not keep up with the loop".into(),
                );
                self.tx = None;
            }
            Err(TrySendError::Disconnected(_)) => self.tx = None,
        }
    }

    fn take_problem(&mut self) -> Option<String> {
        if self.reported {
            return None;
        }
        let problem = self.problem.lock().ok()?.clone();
        self.reported = problem.is_some();
        problem
    }

    /// Writes what is queued and the summary, and closes the file.
    pub(crate) fn finish(&mut self) {
        self.tx = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for FileRecorder {
    fn drop(&mut self) {
        self.finish();
    }
}

/// An error and its sources: MCAP's I/O error names the OS error only as
/// its source (`No space left on device`).
pub(crate) fn describe(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// Records the first reason the recording stopped.
fn stop(problem: &Mutex<Option<String>>, reason: String) {
    if let Ok(mut p) = problem.lock()
        && p.is_none()
    {
        tracing::error!("recording stopped: {reason}");
        *p = Some(reason);
    }
}

/// The writer thread's state.
struct Writing {
    /// `None` once a write failed.
    channels: Option<Channels>,
    robot: Id,
    /// The force sensors whose readings a state carries.
    sensors: Arc<SensorTable>,
    /// Accepted inputs not consumed yet, by number.
    pending: BTreeMap<u64, (String, Vec<u8>)>,
    problem: Arc<Mutex<Option<String>>>,
}

/// An MCAP file of Strata channels: the metadata record first, then one
/// channel per key with its payload's JSON Schema, each message at log
/// time `cycle * period_ns`.
pub(crate) struct Channels {
    writer: mcap::Writer<BufWriter<File>>,
    period_ns: u64,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, u16>,
    /// Messages written per output channel.
    sequences: HashMap<u16, u32>,
}

/// A message to write: channel key, payload, cycle, MCAP sequence (the
/// channel's count when `None`) and publish time.
pub(crate) struct Message<'a> {
    pub key: &'a str,
    pub payload: &'a [u8],
    pub cycle: u64,
    pub sequence: Option<u32>,
    pub stamp: Option<f64>,
}

impl Writing {
    fn run(mut self, rx: Receiver<Item>) {
        while let Ok(item) = rx.recv() {
            if self.channels.is_some()
                && let Err(e) = self.item(item)
            {
                stop(&self.problem, describe(&e));
                self.channels = None;
            }
        }
        if let Some(mut c) = self.channels.take()
            && let Err(e) = c.finish()
        {
            stop(&self.problem, describe(&e));
        }
    }

    fn item(&mut self, item: Item) -> Result<(), mcap::McapError> {
        match item {
            Item::Accepted { seq, key, payload } => {
                self.pending.insert(seq, (key, payload));
                Ok(())
            }
            Item::Output {
                cycle,
                key,
                payload,
                stamp,
            } => self.write(Message {
                key: &key,
                payload: &payload,
                cycle,
                sequence: None,
                stamp,
            }),
            Item::Tap(tap) => {
                let Tap { cycle, consumed } = *tap;
                self.consumed(cycle, consumed)
            }
        }
    }

    fn consumed(&mut self, cycle: u64, consumed: Consumed) -> Result<(), mcap::McapError> {
        let seqs = match consumed {
            Consumed::State(s) => return self.state(cycle, &s),
            Consumed::Shutdown => {
                let key = format!("strata/{}/shutdown", self.robot);
                let payload = format!("{{\"cycle\":{cycle}}}");
                return self.write(Message {
                    key: &key,
                    payload: payload.as_bytes(),
                    cycle,
                    sequence: None,
                    stamp: None,
                });
            }
            Consumed::Seq(seq) => vec![seq],
            // The boxes are freed here, off the loop.
            Consumed::Back(Back::Goal(g)) => g.seqs,
            Consumed::Back(Back::Gains(g)) => g.seqs,
            Consumed::Back(Back::Action(a)) => a.seqs,
            Consumed::Back(_) => Vec::new(),
        };
        for seq in seqs {
            if let Some((key, payload)) = self.pending.remove(&seq) {
                self.write(Message {
                    key: &key,
                    payload: &payload,
                    cycle,
                    sequence: Some(seq as u32),
                    stamp: None,
                })?;
            }
        }
        Ok(())
    }

    fn state(&mut self, cycle: u64, s: &StateSample) -> Result<(), mcap::McapError> {
        let msg = RobotStateMsg {
            stamp: s.stamp,
            q: s.q().to_vec(),
            v: s.v().to_vec(),
            contact_forces: self.sensors.contact_forces(s),
            dof_names: None,
            imu: None,
        };
        let payload = serde_json::to_vec(&msg).unwrap_or_default();
        let key = keys::state(&self.robot);
        self.write(Message {
            key: &key,
            payload: &payload,
            cycle,
            sequence: None,
            stamp: Some(s.stamp),
        })
    }

    fn write(&mut self, m: Message<'_>) -> Result<(), mcap::McapError> {
        self.channels
            .as_mut()
            .ok_or(mcap::McapError::UnexpectedEof)?
            .write(m)
    }
}

impl Channels {
    /// Creates the file at `path` and writes the metadata record of `meta`.
    pub(crate) fn create(path: &Path, meta: &RecordingMeta) -> Result<Self, String> {
        let file = File::create(path).map_err(|e| describe(&e))?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("strata")
            .create(BufWriter::new(file))
            .map_err(|e| describe(&e))?;
        writer
            .write_metadata(&meta.record())
            .map_err(|e| describe(&e))?;
        Ok(Channels {
            writer,
            period_ns: meta.period_ns,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            sequences: HashMap::new(),
        })
    }

    fn channel(&mut self, key: &str) -> Result<u16, mcap::McapError> {
        if let Some(&id) = self.channels.get(key) {
            return Ok(id);
        }
        let name = schema_name(key);
        let schema = match self.schemas.get(name) {
            Some(&id) => id,
            None => {
                let text = schema_text(name);
                let id = self
                    .writer
                    .add_schema(name, SCHEMA_ENCODING, text.as_bytes())?;
                self.schemas.insert(name, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema, key, MESSAGE_ENCODING, &BTreeMap::new())?;
        self.channels.insert(key.to_string(), id);
        Ok(id)
    }

    /// Writes one message.
    pub(crate) fn write(&mut self, m: Message<'_>) -> Result<(), mcap::McapError> {
        let channel_id = self.channel(m.key)?;
        let log_time = m.cycle * self.period_ns;
        let sequence = match m.sequence {
            Some(s) => s,
            None => {
                let n = self.sequences.entry(channel_id).or_insert(0);
                *n += 1;
                *n
            }
        };
        let publish_time = m
            .stamp
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map_or(log_time, |s| (s * 1e9).round() as u64);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time,
        };
        self.writer.write_to_known_channel(&header, m.payload)
    }

    /// Writes the summary and closes the file.
    pub(crate) fn finish(&mut self) -> Result<(), mcap::McapError> {
        self.writer.finish().map(drop)
    }
}

/// The schema (by its name in `strata_schemas::schema`) of a key's payload.
pub(crate) fn schema_name(key: &str) -> &'static str {
    match Key::parse(key) {
        Ok(Key::Robot { topic, .. }) => match topic {
            RobotTopic::State => "robot_state",
            RobotTopic::Command => "command",
            RobotTopic::Behaviour => "behaviour",
            RobotTopic::Events | RobotTopic::Policy => "event",
            RobotTopic::Telemetry => "telemetry",
            RobotTopic::Obstacles => "obstacles",
            RobotTopic::Actions => "actions",
            RobotTopic::Body => "body",
            RobotTopic::Primitives | RobotTopic::Alive => "primitives",
        },
        Ok(Key::Primitive { topic, .. }) => match topic {
            PrimitiveTopic::State => "primitive_state",
            PrimitiveTopic::Goal => "goal",
            PrimitiveTopic::Gains => "gains",
            PrimitiveTopic::Jacobian => "jacobian",
            PrimitiveTopic::EffectiveMass => "effective_mass",
        },
        Err(_) => "shutdown",
    }
}

/// The JSON Schema text of schema `name`.
fn schema_text(name: &str) -> String {
    if name == "shutdown" {
        return r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"Shutdown","description":"The cycle at which the shutdown ramp began (recording only).","type":"object","properties":{"cycle":{"type":"integer","minimum":0}},"required":["cycle"]}"#.to_string();
    }
    all_schemas()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| v.to_string())
        .unwrap_or_default()
}
