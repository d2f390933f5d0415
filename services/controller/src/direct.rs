//! Recordings of a controller driven directly, with no host and no loop
//! (`strata scenario --record`: the scenario's script gives it goals and
//! obstacles and steps it against its simulator), and their replay.
//!
//! The file is laid out as the service's ([`crate::record`]), with the
//! backend `direct` in its metadata: the inputs on their keys' channels
//! (goals, obstacles; the MCAP `sequence` is their order), the robot state
//! of every cycle on `state`, and the outputs on theirs: the torque command
//! of every cycle, the cycle's events (feasibility, activation) and the
//! primitive states every [`STATE_EVERY`] cycles. The replay rebuilds the
//! controller from the recorded behaviour, applies each cycle's inputs as
//! the script did (the wire form, converted as the service converts it),
//! runs `Controller::update` on the recorded state, and builds the outputs
//! with the recorder's own function, [`outputs`].

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use strata_behaviours::{
    GoalMsgExt, angular_velocities, build_controller, cycle_events, primitive_state_msg, shapes,
    velocities,
};
use strata_control::Controller;
use strata_model::LoadedRobot;
use strata_schemas::keys::{self, Id, Key, PrimitiveTopic, RobotTopic};
use strata_schemas::{
    BehaviourSpec, CommandMode, CommandMsg, GoalMsg, ObstaclesMsg, RobotStateMsg, ShapeMsg,
    WireError, code, from_json_slice,
};

use crate::config::LoopTimings;
use crate::record::{
    Channels, Message, RecordConfig, RecordError, RecordingMeta, period_ns, sha256_hex,
};
use crate::replay::{Recording, ReplayError, Rerun};

/// The backend of a direct recording's metadata.
pub const DIRECT: &str = "direct";

/// The primitive states are recorded every this many cycles (100 Hz at
/// 1 kHz; commands and events every cycle).
pub const STATE_EVERY: u64 = 10;

/// The metadata option holding the control period (s), exactly.
const DT_OPTION: &str = "dt";

impl RecordingMeta {
    /// The metadata of a controller of `robot` (folder `robot_dir`) built
    /// from `behaviour` and driven directly every `dt` seconds;
    /// `record.options` says by what (the scenario, its seed and length).
    pub fn direct(
        robot: &Id,
        robot_dir: &Path,
        behaviour: &BehaviourSpec,
        dt: f64,
        record: &RecordConfig,
    ) -> Self {
        let rate = 1.0 / dt;
        let mut options = record.options.clone();
        options.insert(DT_OPTION.into(), format!("{dt:?}"));
        RecordingMeta {
            strata_version: env!("CARGO_PKG_VERSION").to_string(),
            git_revision: record.git_revision.clone(),
            robot: robot.to_string(),
            robot_dir: std::fs::canonicalize(robot_dir)
                .unwrap_or_else(|_| robot_dir.to_path_buf())
                .display()
                .to_string(),
            urdf_sha256: sha256_hex(&strata_model::robot::urdf_path(robot_dir, robot.as_str())),
            collision_sha256: sha256_hex(&robot_dir.join("collision.json")),
            backend: DIRECT.to_string(),
            timings: LoopTimings {
                rate,
                publish_rate: rate / STATE_EVERY as f64,
                telemetry_rate: 0.0,
                goal_timeout: 0.0,
                state_timeout: 0.0,
                blend_time: 0.0,
                shutdown_ramp: 0.0,
                hold_damping: 0.0,
                deadline_event_interval: 0.0,
                max_torque_rate: None,
            },
            period_ns: period_ns(rate),
            behaviour: behaviour.clone(),
            behaviour_files: record
                .behaviour_files
                .iter()
                .map(|p| p.display().to_string())
                .collect(),
            options,
        }
    }
}

/// A direct recording being written, synchronously (the script's loop is
/// not a real-time one). The first write error stops it; [`Self::finish`]
/// reports it.
pub struct DirectRecorder {
    channels: Option<Channels>,
    robot: Id,
    path: String,
    /// Inputs written, for their MCAP sequence.
    inputs: u32,
    problem: Option<String>,
    outputs: Vec<(String, Vec<u8>)>,
}

impl DirectRecorder {
    /// Creates `path` and writes the metadata.
    pub fn create(path: &Path, meta: &RecordingMeta) -> Result<Self, RecordError> {
        let error = |reason: String| RecordError {
            path: path.display().to_string(),
            reason,
        };
        let robot = Id::new(&meta.robot).map_err(|e| error(e.message))?;
        Ok(DirectRecorder {
            channels: Some(Channels::create(path, meta).map_err(error)?),
            robot,
            path: path.display().to_string(),
            inputs: 0,
            problem: None,
            outputs: Vec::new(),
        })
    }

    /// A goal of `primitive` applied before `cycle`.
    pub fn goal(&mut self, cycle: u64, primitive: &str, goal: &GoalMsg) {
        match Id::new(primitive) {
            Ok(p) => self.input(cycle, &keys::goal(&self.robot, &p), &json(goal)),
            Err(e) => self.fail(format!("primitive '{primitive}': {}", e.message)),
        }
    }

    /// World obstacles applied before `cycle`.
    pub fn obstacles(&mut self, cycle: u64, obstacles: &[ShapeMsg]) {
        let key = keys::obstacles(&self.robot);
        self.input(cycle, &key, &json(&obstacles));
    }

    fn input(&mut self, cycle: u64, key: &str, payload: &[u8]) {
        self.inputs += 1;
        let sequence = Some(self.inputs);
        self.write(Message {
            key,
            payload,
            cycle,
            sequence,
            stamp: None,
        });
    }

    /// Cycle `cycle`: the state `(q, v)` at `stamp` it ran on, and what
    /// `controller` gave after it.
    pub fn cycle(&mut self, cycle: u64, stamp: f64, q: &[f64], v: &[f64], controller: &Controller) {
        let state = RobotStateMsg {
            stamp,
            q: q.to_vec(),
            v: v.to_vec(),
            contact_forces: Vec::new(),
            dof_names: None,
            imu: None,
        };
        let key = keys::state(&self.robot);
        self.write(Message {
            key: &key,
            payload: &json(&state),
            cycle,
            sequence: None,
            stamp: Some(stamp),
        });
        let mut out = std::mem::take(&mut self.outputs);
        outputs(&self.robot, cycle, stamp, controller, &mut out);
        for (key, payload) in out.drain(..) {
            self.write(Message {
                key: &key,
                payload: &payload,
                cycle,
                sequence: None,
                stamp: Some(stamp),
            });
        }
        self.outputs = out;
    }

    fn write(&mut self, m: Message<'_>) {
        if let Some(c) = &mut self.channels
            && let Err(e) = c.write(m)
        {
            self.fail(crate::record::describe(&e));
        }
    }

    fn fail(&mut self, reason: String) {
        self.channels = None;
        self.problem.get_or_insert(reason);
    }

    /// Writes the summary and closes the file; the first error of the
    /// recording, if any.
    pub fn finish(mut self) -> Result<(), RecordError> {
        if let Some(mut c) = self.channels.take()
            && let Err(e) = c.finish()
        {
            self.fail(crate::record::describe(&e));
        }
        match self.problem {
            None => Ok(()),
            Some(reason) => Err(RecordError {
                path: self.path,
                reason,
            }),
        }
    }
}

/// The outputs of a cycle, `(key, payload)` into `out`: the torque command,
/// the cycle's events and, every [`STATE_EVERY`] cycles, the primitive
/// states.
pub fn outputs(
    robot: &Id,
    cycle: u64,
    stamp: f64,
    controller: &Controller,
    out: &mut Vec<(String, Vec<u8>)>,
) {
    let command = CommandMsg {
        stamp,
        mode: CommandMode::Torque,
        tau: controller.output().torque.clone(),
        dof_names: None,
    };
    out.push((keys::command(robot), json(&command)));
    let primitives = controller.primitives();
    for event in cycle_events(controller.events(), primitives, stamp) {
        out.push((keys::events(robot), json(&event)));
    }
    if !cycle.is_multiple_of(STATE_EVERY) {
        return;
    }
    for p in primitives {
        if let Ok(id) = Id::new(&p.name) {
            let msg = primitive_state_msg(&p.name, &p.kind, &p.state, stamp);
            out.push((keys::primitive_state(robot, &id), json(&msg)));
        }
    }
}

/// Runs a direct recording again: the controller rebuilt from the
/// recorded behaviour on the robot of `robot_dir`.
pub(crate) fn rerun(recording: &Recording, robot_dir: &Path) -> Result<Rerun, ReplayError> {
    let meta = &recording.meta;
    let rebuild = |reason: String| ReplayError::Direct { reason };
    let robot = Id::new(&meta.robot).map_err(|e| rebuild(e.message))?;
    let loaded = LoadedRobot::with_collision_file(
        strata_model::robot::urdf_path(robot_dir, robot.as_str()),
        &robot_dir.join("collision.json"),
    )
    .map_err(|e| rebuild(e.to_string()))?;
    let model = Arc::new(loaded.model);
    let mut controller = build_controller(&model, Some(&loaded.collision), &meta.behaviour)
        .map_err(|e| rebuild(format!("behaviour {}: {e}", meta.behaviour.name)))?;
    let dt = meta
        .options
        .get(DT_OPTION)
        .and_then(|d| d.parse::<f64>().ok())
        .unwrap_or(1.0 / meta.timings.rate);
    let mut run = Rerun {
        cycles: 0,
        outputs: BTreeMap::new(),
        refused: None,
    };
    let mut out = Vec::new();
    for cycle in 0..=recording.last_cycle {
        for (_, key, payload) in recording.inputs.get(&cycle).into_iter().flatten() {
            if let Err(e) = apply(&mut controller, key, payload) {
                run.refused.get_or_insert((cycle, key.clone(), e));
            }
        }
        let Some(state) = recording.states.get(&cycle) else {
            break;
        };
        let stamp = match step(&mut controller, state, dt) {
            Ok(stamp) => stamp,
            Err(e) => {
                run.refused.get_or_insert((cycle, keys::state(&robot), e));
                break;
            }
        };
        run.cycles += 1;
        outputs(&robot, cycle, stamp, &controller, &mut out);
        for (key, payload) in out.drain(..) {
            run.outputs.entry(key).or_default().push((cycle, payload));
        }
    }
    Ok(run)
}

/// Applies a recorded input as the script did.
fn apply(controller: &mut Controller, key: &str, payload: &[u8]) -> Result<(), WireError> {
    let refused = |e: strata_control::ControlError| strata_behaviours::wire_error(&e);
    match Key::parse(key)? {
        Key::Primitive {
            primitive,
            topic: PrimitiveTopic::Goal,
            ..
        } => {
            let msg: GoalMsg = from_json_slice(payload)?;
            controller
                .set_goal(primitive.as_str(), &msg.to_goal()?)
                .map_err(refused)
        }
        Key::Robot {
            topic: RobotTopic::Obstacles,
            ..
        } => {
            let msg: ObstaclesMsg = from_json_slice(payload)?;
            controller
                .set_moving_obstacles(
                    &shapes(&msg)?,
                    &velocities(&msg)?,
                    &angular_velocities(&msg)?,
                )
                .map_err(refused)
        }
        _ => Err(WireError::new(
            code::INVALID_KEY,
            "",
            format!("'{key}' is not an input of a direct recording"),
        )),
    }
}

/// One cycle on a recorded state; its stamp.
fn step(controller: &mut Controller, state: &[u8], dt: f64) -> Result<f64, WireError> {
    let msg: RobotStateMsg = from_json_slice(state)?;
    controller
        .update(&msg.q, &msg.v, dt)
        .map_err(|e| WireError::new(code::INVALID_VALUE, "", e.to_string()))?;
    Ok(msg.stamp)
}

fn json<T: serde::Serialize>(value: &T) -> Vec<u8> {
    serde_json::to_vec(value).unwrap_or_default()
}
