//! `strata replay FILE.mcap`: rebuilds the controller of a recording
//! ([`crate::record`]) from its metadata and runs it again, cycle by cycle,
//! with no clock and no network: before each cycle the inputs that the
//! recorded cycle consumed go through the same host (in the order the host
//! accepted them) and the robot state it ran on into the states ring; the
//! same loop runs the cycle. Every output is then compared with the
//! recorded one, bit for bit.
//!
//! Compared: the torque commands, the primitive states and the telemetry's
//! deterministic fields (`stamp`, `rate`, `cycles`, `goals_applied`,
//! `inputs_applied`, `max_torque_fraction`, `non_finite_torques`,
//! `commanding`), and the loop's events (feasibility, activation,
//! watchdogs, the controller's own up and down). Not compared, because they
//! measure the machine or the network rather than the control: compute
//! times, jitter, goal latency, dropped, coalesced and rejected counts,
//! deadline misses, refused-input and recording events.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use serde_json::Value;
use strata_schemas::keys::{Id, Key, PrimitiveTopic, RobotTopic};
use strata_schemas::{WireError, code};

use crate::config::{Backend, Clock, ControllerConfig};
use crate::error::ControllerError;
use crate::realtime::{CycleStatus, Host, Parts, Sink, Wiring, split_with};
use crate::record::{METADATA_NAME, RecordingMeta, sha256_hex};

/// Telemetry fields that depend on the control alone.
const DETERMINISTIC_TELEMETRY: [&str; 8] = [
    "stamp",
    "rate",
    "cycles",
    "goals_applied",
    "inputs_applied",
    "max_torque_fraction",
    "non_finite_torques",
    "commanding",
];

/// Event types the loop itself emits (the others come from the host or
/// the machine: refused inputs, deadline misses, the recording).
const LOOP_EVENTS: [&str; 4] = ["feasibility", "activation", "watchdog", "controller"];

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The file cannot be read.
    #[error("cannot read {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// It is not a Strata recording, or is damaged.
    #[error("{path} is not a Strata recording: {reason}")]
    Format {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// The controller cannot be rebuilt (robot folder missing, behaviour
    /// refused).
    #[error("cannot rebuild the recorded controller: {0}")]
    Controller(#[from] ControllerError),
    /// The controller of a direct recording ([`crate::direct`]) cannot be
    /// rebuilt.
    #[error("cannot rebuild the recorded controller: {reason}")]
    Direct {
        /// Why.
        reason: String,
    },
}

/// The first output that differs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// The loop cycle of the recorded output (or of the replayed one when
    /// the recording has none there).
    pub cycle: u64,
    /// The channel (its Zenoh key).
    pub channel: String,
    /// The JSON path of the first field that differs (`tau[3]`); empty
    /// when a whole message is missing on one side.
    pub field: String,
    /// The recorded value (`null`: no message).
    pub recorded: Value,
    /// The replayed value (`null`: no message).
    pub replayed: Value,
}

/// What a replay found.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Cycles replayed.
    pub cycles: u64,
    /// Every compared output is bit for bit the recorded one.
    pub identical: bool,
    /// The first that is not.
    pub first_divergence: Option<Divergence>,
    /// The largest `|tau_recorded - tau_replayed|` over the commands
    /// compared (N m).
    pub max_abs_torque_difference: f64,
    /// Messages compared.
    pub compared: u64,
    /// Differences between the recording's Strata or robot files and
    /// these (the replay still runs).
    pub warnings: Vec<String>,
}

/// A recording read into memory.
pub(crate) struct Recording {
    pub meta: RecordingMeta,
    /// Per cycle: the inputs consumed, `(sequence, key, payload)`.
    pub inputs: BTreeMap<u64, Vec<(u32, String, Vec<u8>)>>,
    /// Per cycle: the robot state it ran on.
    pub states: HashMap<u64, Vec<u8>>,
    shutdown: Option<u64>,
    /// Per output channel: `(cycle, payload)` in order.
    outputs: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    pub last_cycle: u64,
}

/// What running a recording again gave.
pub(crate) struct Rerun {
    /// Cycles run.
    pub cycles: u64,
    /// Per output channel: `(cycle, payload)` in order.
    pub outputs: BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    /// The first recorded input (or state) the replay refused: its cycle,
    /// key and why.
    pub refused: Option<(u64, String, WireError)>,
}

/// The outputs go nowhere: the memory recorder keeps them.
struct Nowhere;

impl Sink for Nowhere {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

/// Replays the recording at `path`. `robot_dir` replaces the robot folder
/// named in the metadata; `git_revision` is this build's (a warning names
/// a different one).
pub fn replay(
    path: &Path,
    robot_dir: Option<&Path>,
    git_revision: &str,
) -> Result<ReplayReport, ReplayError> {
    let recording = read(path)?;
    let config = rebuild(&recording.meta, robot_dir);
    let warnings = warnings(&recording.meta, &config, git_revision);
    let Rerun {
        cycles,
        outputs: replayed,
        refused,
    } = if recording.meta.backend == crate::direct::DIRECT {
        crate::direct::rerun(&recording, &config.robot_dir)?
    } else {
        rerun(&recording, &config)?
    };
    let mut report = compare(&recording.outputs, &replayed);
    if let Some((cycle, channel, e)) = refused {
        let refusal = Divergence {
            cycle,
            channel,
            field: e.path.clone(),
            recorded: Value::String("accepted".into()),
            replayed: Value::String(format!("refused: {}", e.message)),
        };
        if report
            .first_divergence
            .as_ref()
            .is_none_or(|d| d.cycle > cycle)
        {
            report.first_divergence = Some(refusal);
        }
        report.identical = false;
    }
    report.cycles = cycles;
    report.warnings = warnings;
    Ok(report)
}

/// Runs a recording of the service again through its host and loop.
fn rerun(recording: &Recording, config: &ControllerConfig) -> Result<Rerun, ReplayError> {
    let Parts {
        mut host,
        mut rt,
        shared,
    } = split_with(config, Wiring::Replay)?;
    let mut run = Rerun {
        cycles: 0,
        outputs: BTreeMap::new(),
        refused: None,
    };
    for cycle in 0..=recording.last_cycle {
        if recording.shutdown == Some(cycle) {
            shared.request_shutdown();
        }
        for (_, key, payload) in recording.inputs.get(&cycle).into_iter().flatten() {
            if let Err(e) = feed(&mut host, key, payload) {
                run.refused.get_or_insert((cycle, key.clone(), e));
            }
        }
        if let Some(state) = recording.states.get(&cycle)
            && let Err(e) = host.robot_state_in(state)
        {
            run.refused.get_or_insert((cycle, "state".into(), e));
        }
        let status = rt.cycle();
        run.cycles += 1;
        host.drain(&mut Nowhere);
        for (c, key, payload) in host.take_recorded() {
            run.outputs.entry(key).or_default().push((c, payload));
        }
        if status == CycleStatus::Stopped {
            break;
        }
    }
    Ok(run)
}

/// Hands a recorded input to the host as its Zenoh handler would.
fn feed(host: &mut Host, key: &str, payload: &[u8]) -> Result<(), WireError> {
    let unknown = || WireError::new(code::INVALID_KEY, "", format!("'{key}' is not an input"));
    match Key::parse(key)? {
        Key::Primitive {
            primitive, topic, ..
        } => match topic {
            PrimitiveTopic::Goal => host.goal(primitive.as_str(), payload, Instant::now()),
            PrimitiveTopic::Gains => host.gains(primitive.as_str(), payload),
            _ => Err(unknown()),
        },
        Key::Robot { topic, .. } => match topic {
            RobotTopic::Obstacles => host.obstacles(payload),
            RobotTopic::Actions => host.action(payload).map(drop),
            RobotTopic::Behaviour => {
                let prepared = host.preparer().prepare(payload)?;
                host.install(prepared).map(drop)
            }
            _ => Err(unknown()),
        },
    }
}

/// The metadata of the recording at `path`.
pub fn recording_meta(path: &Path) -> Result<RecordingMeta, ReplayError> {
    let bytes = read_bytes(path)?;
    metadata(&bytes).map_err(|reason| ReplayError::Format {
        path: path.display().to_string(),
        reason,
    })
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, ReplayError> {
    std::fs::read(path).map_err(|e| ReplayError::Read {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

fn read(path: &Path) -> Result<Recording, ReplayError> {
    let bytes = read_bytes(path)?;
    let format = |reason: String| ReplayError::Format {
        path: path.display().to_string(),
        reason,
    };
    let meta = metadata(&bytes).map_err(format)?;
    let robot = Id::new(&meta.robot).map_err(|e| format(e.message))?;
    let shutdown_key = format!("strata/{robot}/shutdown");
    let mut r = Recording {
        meta,
        inputs: BTreeMap::new(),
        states: HashMap::new(),
        shutdown: None,
        outputs: BTreeMap::new(),
        last_cycle: 0,
    };
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| format(e.to_string()))?;
    for message in stream {
        let m = message.map_err(|e| format(format!("{e} (was the recording closed?)")))?;
        let cycle = m.log_time / r.meta.period_ns;
        r.last_cycle = r.last_cycle.max(cycle);
        let topic = m.channel.topic.as_str();
        let payload = m.data.into_owned();
        if topic == shutdown_key {
            r.shutdown = Some(cycle);
            continue;
        }
        match Key::parse(topic) {
            Ok(Key::Robot {
                topic: RobotTopic::State,
                ..
            }) => {
                r.states.insert(cycle, payload);
            }
            Ok(Key::Primitive {
                topic: PrimitiveTopic::Goal | PrimitiveTopic::Gains,
                ..
            })
            | Ok(Key::Robot {
                topic: RobotTopic::Obstacles | RobotTopic::Actions | RobotTopic::Behaviour,
                ..
            }) => r
                .inputs
                .entry(cycle)
                .or_default()
                .push((m.sequence, topic.to_string(), payload)),
            _ => r
                .outputs
                .entry(topic.to_string())
                .or_default()
                .push((cycle, payload)),
        }
    }
    for inputs in r.inputs.values_mut() {
        inputs.sort_by_key(|i| i.0);
    }
    Ok(r)
}

fn metadata(bytes: &[u8]) -> Result<RecordingMeta, String> {
    for record in mcap::read::LinearReader::new(bytes).map_err(|e| e.to_string())? {
        if let Ok(mcap::records::Record::Metadata(m)) = record
            && m.name == METADATA_NAME
        {
            let json = m
                .metadata
                .get("recording")
                .ok_or("its metadata has no 'recording'")?;
            return serde_json::from_str(json).map_err(|e| format!("its metadata: {e}"));
        }
    }
    Err(format!("no '{METADATA_NAME}' metadata record"))
}

/// The recorded controller's configuration.
fn rebuild(meta: &RecordingMeta, robot_dir: Option<&Path>) -> ControllerConfig {
    let robot = Id::new(&meta.robot).unwrap_or_else(|_| Id::new("robot").expect("an id"));
    let dir = robot_dir.map_or_else(|| PathBuf::from(&meta.robot_dir), Path::to_path_buf);
    let mut config = ControllerConfig::new(robot, dir, meta.behaviour.clone());
    config.set_timings(&meta.timings);
    config.backend = match meta.backend.as_str() {
        "external" => Backend::External,
        _ => Backend::InProcess {
            sim: strata_sim::SimConfig::default(),
            clock: Clock::Simulated,
        },
    };
    config
}

/// What differs between the recording's Strata and robot files and these.
fn warnings(meta: &RecordingMeta, config: &ControllerConfig, revision: &str) -> Vec<String> {
    let mut w = Vec::new();
    let version = env!("CARGO_PKG_VERSION");
    if meta.strata_version != version {
        w.push(format!(
            "recorded by Strata {}, replayed by {version}",
            meta.strata_version
        ));
    }
    if meta.git_revision != revision {
        w.push(format!(
            "recorded at revision {}, replayed at {revision}",
            meta.git_revision
        ));
    }
    for (file, recorded, path) in [
        ("URDF", &meta.urdf_sha256, config.urdf_path()),
        (
            "collision.json",
            &meta.collision_sha256,
            config.robot_dir.join("collision.json"),
        ),
    ] {
        let now = sha256_hex(&path);
        if &now != recorded {
            w.push(format!(
                "the robot's {file} ({}) differs from the recorded one: sha256 {now}, recorded {recorded}",
                path.display()
            ));
        }
    }
    w
}

/// Compares every compared channel, message by message.
fn compare(
    recorded: &BTreeMap<String, Vec<(u64, Vec<u8>)>>,
    replayed: &BTreeMap<String, Vec<(u64, Vec<u8>)>>,
) -> ReplayReport {
    let mut report = ReplayReport {
        cycles: 0,
        identical: true,
        first_divergence: None,
        max_abs_torque_difference: 0.0,
        compared: 0,
        warnings: Vec::new(),
    };
    let empty = Vec::new();
    let channels = recorded.keys().chain(replayed.keys());
    let mut seen = std::collections::BTreeSet::new();
    for channel in channels.filter(|c| seen.insert(c.as_str())) {
        let Some(kind) = compared(channel) else {
            continue;
        };
        let a = messages(recorded.get(channel).unwrap_or(&empty), kind);
        let b = messages(replayed.get(channel).unwrap_or(&empty), kind);
        for i in 0..a.len().max(b.len()) {
            let divergence = match (a.get(i), b.get(i)) {
                (Some((cycle, x)), Some((_, y))) => {
                    report.compared += 1;
                    if kind == Kind::Command {
                        torque_difference(x, y, &mut report.max_abs_torque_difference);
                    }
                    first_difference(x, y, "").map(|(field, r, p)| (*cycle, field, r, p))
                }
                (Some((cycle, x)), None) => Some((*cycle, String::new(), x.clone(), Value::Null)),
                (None, Some((cycle, y))) => Some((*cycle, String::new(), Value::Null, y.clone())),
                (None, None) => None,
            };
            if let Some((cycle, field, rec, rep)) = divergence {
                report.identical = false;
                if report
                    .first_divergence
                    .as_ref()
                    .is_none_or(|d| d.cycle > cycle)
                {
                    report.first_divergence = Some(Divergence {
                        cycle,
                        channel: channel.clone(),
                        field,
                        recorded: rec,
                        replayed: rep,
                    });
                }
                break;
            }
        }
    }
    report
}

/// How a channel is compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Command,
    PrimitiveState,
    Telemetry,
    Events,
}

fn compared(channel: &str) -> Option<Kind> {
    match Key::parse(channel).ok()? {
        Key::Robot { topic, .. } => match topic {
            RobotTopic::Command => Some(Kind::Command),
            RobotTopic::Telemetry => Some(Kind::Telemetry),
            RobotTopic::Events => Some(Kind::Events),
            _ => None,
        },
        Key::Primitive {
            topic: PrimitiveTopic::State,
            ..
        } => Some(Kind::PrimitiveState),
        Key::Primitive { .. } => None,
    }
}

/// A channel's messages as compared: telemetry reduced to its
/// deterministic fields, events to the loop's own.
fn messages(raw: &[(u64, Vec<u8>)], kind: Kind) -> Vec<(u64, Value)> {
    raw.iter()
        .filter_map(|(cycle, payload)| {
            let v: Value = serde_json::from_slice(payload).ok()?;
            let v = match kind {
                Kind::Telemetry => Value::Object(
                    DETERMINISTIC_TELEMETRY
                        .iter()
                        .filter_map(|f| Some((f.to_string(), v.get(*f)?.clone())))
                        .collect(),
                ),
                Kind::Events => {
                    let t = v.get("type").and_then(Value::as_str)?;
                    if !LOOP_EVENTS.contains(&t) {
                        return None;
                    }
                    v
                }
                Kind::Command | Kind::PrimitiveState => v,
            };
            Some((*cycle, v))
        })
        .collect()
}

/// The path and both values of the first difference; numbers differ when
/// their bits do.
fn first_difference(a: &Value, b: &Value, path: &str) -> Option<(String, Value, Value)> {
    let here = || Some((path.to_string(), a.clone(), b.clone()));
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let same = match (x.as_f64(), y.as_f64()) {
                (Some(p), Some(q)) => p.to_bits() == q.to_bits(),
                _ => x == y,
            };
            if same { None } else { here() }
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                return here();
            }
            x.iter()
                .zip(y)
                .enumerate()
                .find_map(|(i, (p, q))| first_difference(p, q, &format!("{path}[{i}]")))
        }
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let field = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => first_difference(p, q, &field),
                    (p, q) => Some((
                        field,
                        p.cloned().unwrap_or(Value::Null),
                        q.cloned().unwrap_or(Value::Null),
                    )),
                }
            })
        }
        _ if a == b => None,
        _ => here(),
    }
}

/// Folds the largest torque difference of two commands into `max`.
fn torque_difference(a: &Value, b: &Value, max: &mut f64) {
    let tau = |v: &Value| -> Vec<f64> {
        v.get("tau")
            .and_then(Value::as_array)
            .map(|t| t.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default()
    };
    for (x, y) in tau(a).iter().zip(tau(b)) {
        *max = max.max((x - y).abs());
    }
}

#[cfg(test)]
mod tests {
    use super::first_difference;
    use serde_json::json;

    #[test]
    fn the_first_difference_names_the_json_path_of_the_first_differing_bit() {
        let a = json!({"stamp": 1.0, "tau": [0.5, 0.25, -1.0]});
        let b = json!({"stamp": 1.0, "tau": [0.5, 0.250_000_000_000_000_06, -1.0]});
        let (field, rec, rep) = first_difference(&a, &b, "").unwrap();
        assert_eq!(field, "tau[1]");
        assert_eq!((rec, rep), (json!(0.25), json!(0.250_000_000_000_000_06)));
        assert_eq!(first_difference(&a, &a.clone(), ""), None);
        let negative_zero = json!({"x": -0.0});
        assert!(
            first_difference(&json!({"x": 0.0}), &negative_zero, "").is_some(),
            "0 and -0 differ in their bits"
        );
    }
}
