//! The off-loop side: validates and converts every input before it is
//! queued to the loop, builds behaviours, and turns the loop's outputs into
//! wire messages. Owned by the Zenoh callbacks and the drain thread (behind
//! a mutex that the loop never touches).

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rtrb::{Consumer, Producer};
use strata_behaviours::{
    GainsMsgExt, GoalMsgExt, ModelCheck, build_controller, primitive_info, primitive_state_msg,
    row_labels, shapes, wire_error,
};
use strata_control::{Category, ControlError, Controller, MAX_OBSTACLES, PrimitiveKind, Shape};
use strata_model::spatial::Vec3;
use strata_model::{Model, RobotCollision};
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    BehaviourSpec, CommandMode, CommandMsg, ControllerStatus, EffectiveMassMsg, EventMsg, GainsMsg,
    GoalMsg, JacobianMsg, PrimitiveInfo, RobotStateMsg, ShapeMsg, Watchdog, WireError, code,
    from_json_slice,
};
use tokio::sync::oneshot;

use super::built::Built;
use super::messages::{CommandOut, Input, LoopEvent, Output, ReadBuf, StateSample};
use crate::stats::LoopStats;

/// Read-outs in flight at most.
const MAX_READS: usize = 8;

/// Where the host's wire messages go (Zenoh in the service; a recorder in tests).
pub trait Sink {
    /// Publishes `payload` (JSON) on `key`.
    fn put(&mut self, key: &str, payload: Vec<u8>);
}

/// What a read-out query answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReadKind {
    /// `J` and `J*`.
    Jacobian,
    /// `Lambda` and `Lambda*`.
    EffectiveMass,
}

/// A filled read-out, as JSON.
pub type ReadReply = Result<Vec<u8>, WireError>;

/// A behaviour validated and built off the loop, ready for [`Host::install`].
pub struct Prepared {
    spec: BehaviourSpec,
    controller: Controller,
}

impl Prepared {
    /// The accepted behaviour.
    pub fn spec(&self) -> &BehaviourSpec {
        &self.spec
    }
    pub(crate) fn controller(&self) -> &Controller {
        &self.controller
    }
    pub(crate) fn obstacles(&self) -> &[Shape] {
        self.controller.obstacles()
    }
}

/// The active behaviour as the host knows it.
struct Active {
    generation: u64,
    spec: BehaviourSpec,
    /// A copy of the hierarchy that never runs: goals and gains are
    /// validated against it (and it keeps them for the listing).
    validator: Controller,
    levels: Vec<(String, Category)>,
    names: Vec<String>,
    kinds: Vec<PrimitiveKind>,
    state_keys: Vec<String>,
}

/// The host's side of the rings.
pub(crate) struct HostRings {
    pub inputs: Producer<Input>,
    pub returns: Consumer<Input>,
    pub outputs: Consumer<Output>,
    pub states: Option<Producer<StateSample>>,
    pub commands: Option<Consumer<CommandOut>>,
}

/// The off-loop side of a controller.
pub struct Host {
    robot: Id,
    model: Arc<Model>,
    collision: Option<Arc<RobotCollision>>,
    rings: HostRings,
    active: Active,
    /// Names of the behaviour before the active one (events of a blend).
    previous: Option<(u64, Vec<String>)>,
    dropped_inputs: Arc<AtomicU64>,
    /// Boxes, because a box is what moves through the rings.
    #[allow(clippy::vec_box)]
    spare_reads: Vec<Box<ReadBuf>>,
    reads: HashMap<u64, (ReadKind, oneshot::Sender<ReadReply>)>,
    next_read: u64,
    pending_events: Vec<EventMsg>,
    stamp: f64,
    stats: LoopStats,
    robot_state: Option<RobotStateMsg>,
    keys: Keys,
}

struct Keys {
    events: String,
    telemetry: String,
    command: String,
}

impl Host {
    pub(crate) fn new(
        robot: Id,
        model: Arc<Model>,
        collision: Option<Arc<RobotCollision>>,
        rings: HostRings,
        prepared: Prepared,
        generation: u64,
        dropped_inputs: Arc<AtomicU64>,
    ) -> Self {
        let active = active(&robot, generation, prepared.spec, prepared.controller);
        Host {
            keys: Keys {
                events: keys::events(&robot),
                telemetry: keys::telemetry(&robot),
                command: keys::command(&robot),
            },
            robot,
            model,
            collision,
            rings,
            active,
            previous: None,
            dropped_inputs,
            spare_reads: Vec::new(),
            reads: HashMap::new(),
            next_read: 0,
            pending_events: Vec::new(),
            stamp: 0.0,
            stats: LoopStats::default(),
            robot_state: None,
        }
    }

    /// The robot id.
    pub fn robot(&self) -> &Id {
        &self.robot
    }

    /// Controller time of the latest cycle seen (s).
    pub fn stamp(&self) -> f64 {
        self.stamp
    }

    /// The latest loop statistics.
    pub fn stats(&self) -> LoopStats {
        self.stats
    }

    /// The latest robot state the loop used (published at the publish rate).
    pub fn robot_state(&self) -> Option<RobotStateMsg> {
        self.robot_state.clone()
    }

    /// The active behaviour.
    pub fn behaviour(&self) -> &BehaviourSpec {
        &self.active.spec
    }

    /// The `strata/<robot>/primitives` listing, in level order.
    pub fn primitives(&self) -> Vec<PrimitiveInfo> {
        self.active
            .validator
            .primitives()
            .iter()
            .map(|p| {
                let (name, category) = &self.active.levels[p.level];
                primitive_info(p, name, *category)
            })
            .collect()
    }

    /// Queues an event for publication (a rejected input).
    pub fn report(&mut self, event: EventMsg) {
        self.pending_events.push(event);
    }

    /// A rejected-input event for `key`, stamped now.
    pub fn reject(&mut self, key: &str, err: &WireError) {
        let e = EventMsg::rejected(key, err, self.stamp);
        self.report(e);
    }

    fn index(&self, primitive: &str) -> Result<usize, WireError> {
        self.active
            .validator
            .primitive_index(primitive)
            .ok_or_else(|| {
                WireError::new(
                    code::UNKNOWN_PRIMITIVE,
                    "",
                    format!(
                        "the active behaviour '{}' has no primitive '{primitive}'",
                        self.active.spec.name
                    ),
                )
            })
    }

    fn push(&mut self, input: Input) -> Result<(), WireError> {
        self.rings.inputs.push(input).map_err(|_| {
            self.dropped_inputs.fetch_add(1, Ordering::Relaxed);
            WireError::new(
                code::QUEUE_FULL,
                "",
                "the control loop's input queue is full",
            )
        })
    }

    /// Queues `input` once `checked`, the same change made to the host's
    /// copy of the active hierarchy, succeeded: the loop only gets inputs
    /// that copy accepted.
    fn push_checked(
        &mut self,
        checked: Result<(), ControlError>,
        input: Input,
    ) -> Result<(), WireError> {
        checked.map_err(|e| wire_error(&e))?;
        self.push(input)
    }

    /// A goal payload for `primitive`: parsed, validated against the active
    /// hierarchy and queued. `received` is when it arrived (goal latency).
    pub fn goal(
        &mut self,
        primitive: &str,
        payload: &[u8],
        received: Instant,
    ) -> Result<(), WireError> {
        let msg: GoalMsg = from_json_slice(payload)?;
        let goal = msg.to_goal()?;
        let index = self.index(primitive)?;
        let checked = self.active.validator.set_goal(primitive, &goal);
        self.push_checked(
            checked,
            Input::Goal {
                generation: self.active.generation,
                index,
                goal,
                continuous: msg.continuous,
                received,
            },
        )
    }

    /// A gains payload for `primitive`: parsed, merged into its current
    /// gains, validated and queued.
    pub fn gains(&mut self, primitive: &str, payload: &[u8]) -> Result<(), WireError> {
        let msg: GainsMsg = from_json_slice(payload)?;
        let index = self.index(primitive)?;
        let gains = msg.apply_to(&self.active.validator.primitives()[index].gains)?;
        let checked = self.active.validator.set_gains(primitive, &gains);
        self.push_checked(
            checked,
            Input::Gains {
                generation: self.active.generation,
                index,
                gains,
            },
        )
    }

    /// An obstacles payload (a JSON array of shapes): replaces the world
    /// obstacles of the controller and of the in-process simulator.
    pub fn obstacles(&mut self, payload: &[u8]) -> Result<(), WireError> {
        let msg: Vec<ShapeMsg> = from_json_slice(payload)?;
        let shapes = shapes(&msg)?;
        let checked = self.active.validator.set_obstacles(&shapes, &[]);
        self.push_checked(checked, obstacles_input(&shapes))
    }

    /// A robot state payload (external backend): parsed, validated against
    /// the model and queued.
    pub fn robot_state_in(&mut self, payload: &[u8]) -> Result<(), WireError> {
        let msg: RobotStateMsg = from_json_slice(payload)?;
        msg.validate(&self.model)?;
        let Some(states) = &mut self.rings.states else {
            return Err(WireError::new(
                code::INVALID_VALUE,
                "",
                "this controller drives its in-process simulator",
            ));
        };
        let mut s = StateSample::new(self.model.nq, self.model.nv);
        s.set(msg.stamp, &msg.q, &msg.v);
        states.push(s).map_err(|_| {
            self.dropped_inputs.fetch_add(1, Ordering::Relaxed);
            WireError::new(
                code::QUEUE_FULL,
                "",
                "the control loop's state queue is full",
            )
        })
    }

    /// Validates a behaviour and builds its hierarchy (slow: call it
    /// without holding the host's lock); see [`Host::install`].
    pub fn prepare(
        model: &Arc<Model>,
        collision: Option<&RobotCollision>,
        payload: &[u8],
    ) -> Result<Prepared, WireError> {
        let spec: BehaviourSpec = from_json_slice(payload)?;
        prepare_spec(model, collision, spec)
    }

    /// The model and collision model, for [`Host::prepare`].
    pub fn models(&self) -> (Arc<Model>, Option<Arc<RobotCollision>>) {
        (self.model.clone(), self.collision.clone())
    }

    /// Queues a prepared behaviour to blend in; its obstacles replace the
    /// world's. Returns the accepted behaviour.
    pub fn install(&mut self, prepared: Prepared) -> Result<BehaviourSpec, WireError> {
        if self.rings.inputs.slots() < 2 {
            self.dropped_inputs.fetch_add(1, Ordering::Relaxed);
            return Err(WireError::new(
                code::QUEUE_FULL,
                "",
                "the control loop's input queue is full",
            ));
        }
        let generation = self.active.generation + 1;
        let mut built = Box::new(Built::new(generation, prepared.controller.clone()));
        let _ = built.controller.set_obstacles(prepared.obstacles(), &[]);
        self.push(Input::Behaviour(built))?;
        self.push(obstacles_input(prepared.obstacles()))?;
        let spec = prepared.spec.clone();
        let old = std::mem::replace(
            &mut self.active,
            active(&self.robot, generation, prepared.spec, prepared.controller),
        );
        self.previous = Some((old.generation, old.names));
        Ok(spec)
    }

    /// Queues a read-out of `primitive`'s Jacobians or effective masses;
    /// the receiver gets the reply JSON once the loop has filled it.
    pub fn read(
        &mut self,
        primitive: &str,
        kind: ReadKind,
    ) -> Result<oneshot::Receiver<ReadReply>, WireError> {
        let index = self.index(primitive)?;
        if self.reads.len() >= MAX_READS {
            return Err(WireError::new(
                code::QUEUE_FULL,
                "",
                "too many read-outs in flight",
            ));
        }
        let mut buf = self
            .spare_reads
            .pop()
            .unwrap_or_else(|| Box::new(ReadBuf::new(self.model.nv)));
        self.next_read += 1;
        buf.id = self.next_read;
        buf.generation = self.active.generation;
        buf.index = index;
        self.push(Input::Read(buf))?;
        let (tx, rx) = oneshot::channel();
        self.reads.insert(self.next_read, (kind, tx));
        Ok(rx)
    }

    /// Takes everything the loop sent and publishes it on `sink`; drops
    /// what the loop handed back.
    pub fn drain(&mut self, sink: &mut dyn Sink) {
        while let Ok(back) = self.rings.returns.pop() {
            if let Input::Read(buf) = back {
                self.answer(buf);
            }
        }
        if let Some(commands) = &mut self.rings.commands {
            while let Ok(c) = commands.pop() {
                let msg = if c.damping {
                    CommandMsg {
                        stamp: c.stamp,
                        mode: CommandMode::Damping,
                        tau: Vec::new(),
                        dof_names: None,
                    }
                } else {
                    CommandMsg {
                        stamp: c.stamp,
                        mode: CommandMode::Torque,
                        tau: c.tau[..c.n].to_vec(),
                        dof_names: None,
                    }
                };
                sink.put(&self.keys.command, json(&msg));
            }
        }
        while let Ok(out) = self.rings.outputs.pop() {
            match out {
                Output::Primitive {
                    generation,
                    index,
                    stamp,
                    state,
                } => {
                    if generation != self.active.generation {
                        continue;
                    }
                    let a = &self.active;
                    let msg = primitive_state_msg(&a.names[index], &a.kinds[index], &state, stamp);
                    sink.put(&a.state_keys[index], json(&msg));
                }
                Output::Event(e) => {
                    if let Some(msg) = self.event(e) {
                        sink.put(&self.keys.events, json(&msg));
                    }
                }
                Output::Stats(s) => {
                    self.stats = s;
                    self.stamp = s.stamp;
                    sink.put(&self.keys.telemetry, json(&s));
                }
                Output::Robot(s) => {
                    self.stamp = s.stamp;
                    self.robot_state = Some(RobotStateMsg {
                        stamp: s.stamp,
                        q: s.q().to_vec(),
                        v: s.v().to_vec(),
                        contact_forces: Vec::new(),
                        dof_names: None,
                    });
                }
            }
        }
        for e in std::mem::take(&mut self.pending_events) {
            sink.put(&self.keys.events, json(&e));
        }
    }

    /// The `controller` up/down event.
    pub fn status_event(
        &self,
        status: ControllerStatus,
        reason: Option<String>,
    ) -> (String, Vec<u8>) {
        let e = EventMsg::Controller {
            status,
            reason,
            stamp: self.stamp,
        };
        (self.keys.events.clone(), json(&e))
    }

    fn name(&self, generation: u64, index: usize) -> String {
        if generation == self.active.generation {
            return self.active.names.get(index).cloned().unwrap_or_default();
        }
        match &self.previous {
            Some((g, names)) if *g == generation => names.get(index).cloned().unwrap_or_default(),
            _ => format!("#{index}"),
        }
    }

    fn event(&self, e: LoopEvent) -> Option<EventMsg> {
        Some(match e {
            LoopEvent::Feasibility {
                generation,
                index,
                feasible,
                margin,
                stamp,
            } => EventMsg::Feasibility {
                primitive: self.name(generation, index),
                feasible,
                margin,
                stamp,
            },
            LoopEvent::Activation {
                generation,
                index,
                active,
                stamp,
            } => EventMsg::Activation {
                primitive: self.name(generation, index),
                active,
                stamp,
            },
            LoopEvent::GoalWatchdog {
                generation,
                index,
                silence,
                stamp,
            } => EventMsg::Watchdog {
                tripped: Watchdog::GoalStream,
                primitive: Some(self.name(generation, index)),
                silence,
                stamp,
            },
            LoopEvent::StateWatchdog { silence, stamp } => EventMsg::Watchdog {
                tripped: Watchdog::RobotState,
                primitive: None,
                silence,
                stamp,
            },
            LoopEvent::StateResumed { stamp } => EventMsg::Controller {
                status: ControllerStatus::Up,
                reason: Some("commanding torques again".into()),
                stamp,
            },
            LoopEvent::DeadlineMiss {
                cycle,
                overrun_ns,
                stamp,
            } => EventMsg::DeadlineMiss {
                cycle,
                overrun_ns,
                stamp,
            },
            LoopEvent::CycleFailed { error, stamp } => EventMsg::Controller {
                status: ControllerStatus::Down,
                reason: Some(format!("{error}: holding with joint damping")),
                stamp,
            },
            LoopEvent::Stale {
                generation,
                index,
                stamp,
            } => EventMsg::RejectedInput {
                key: String::new(),
                code: code::UNKNOWN_PRIMITIVE.to_string(),
                path: String::new(),
                reason: format!(
                    "input for '{}' arrived after its behaviour was replaced",
                    self.name(generation, index)
                ),
                stamp,
            },
        })
    }

    fn answer(&mut self, buf: Box<ReadBuf>) {
        if let Some((kind, tx)) = self.reads.remove(&buf.id) {
            let reply = if !buf.filled || buf.generation != self.active.generation {
                Err(WireError::new(
                    code::UNKNOWN_PRIMITIVE,
                    "",
                    "the behaviour changed before the read-out was taken",
                ))
            } else {
                Ok(self.read_reply(kind, &buf))
            };
            let _ = tx.send(reply);
        }
        if self.spare_reads.len() < MAX_READS {
            self.spare_reads.push(buf);
        }
    }

    fn read_reply(&self, kind: ReadKind, buf: &ReadBuf) -> Vec<u8> {
        let (rows, nv) = (buf.rows, buf.nv);
        let name = self.active.names[buf.index].clone();
        let labels = row_labels(&self.active.kinds[buf.index])
            .filter(|l| l.len() == rows)
            .unwrap_or_else(|| (0..rows).map(|i| format!("row{i}")).collect());
        let matrix = |m: &[f64], cols: usize| -> Vec<Vec<f64>> {
            (0..rows)
                .map(|i| m[i * cols..(i + 1) * cols].to_vec())
                .collect()
        };
        match kind {
            ReadKind::Jacobian => json(&JacobianMsg {
                primitive: name,
                stamp: buf.stamp,
                dof_names: self.model.dof_names.clone(),
                rows: labels,
                jacobian: matrix(&buf.jacobian, nv),
                prioritized_jacobian: matrix(&buf.prioritized, nv),
            }),
            ReadKind::EffectiveMass => json(&EffectiveMassMsg {
                primitive: name,
                stamp: buf.stamp,
                rows: labels,
                lambda: matrix(&buf.lambda, rows),
                prioritized_lambda: matrix(&buf.lambda_star, rows),
            }),
        }
    }
}

fn active(robot: &Id, generation: u64, spec: BehaviourSpec, validator: Controller) -> Active {
    let levels = validator
        .levels()
        .map(|(n, c)| (n.to_string(), c))
        .collect();
    let names: Vec<String> = validator
        .primitives()
        .iter()
        .map(|p| p.name.clone())
        .collect();
    let kinds = validator
        .primitives()
        .iter()
        .map(|p| p.kind.clone())
        .collect();
    let state_keys = names
        .iter()
        .map(|n| {
            Id::new(n)
                .map(|p| keys::primitive_state(robot, &p))
                .unwrap_or_default()
        })
        .collect();
    Active {
        generation,
        spec,
        validator,
        levels,
        names,
        kinds,
        state_keys,
    }
}

/// Validates `spec` and builds its hierarchy with its obstacles.
pub(crate) fn prepare_spec(
    model: &Arc<Model>,
    collision: Option<&RobotCollision>,
    spec: BehaviourSpec,
) -> Result<Prepared, WireError> {
    let controller = build_controller(model, collision, &spec)?;
    Ok(Prepared { spec, controller })
}

fn obstacles_input(shapes: &[Shape]) -> Input {
    let mut fixed = [Shape::Sphere {
        center: Vec3::ZERO,
        radius: 0.0,
    }; MAX_OBSTACLES];
    let n = shapes.len().min(MAX_OBSTACLES);
    fixed[..n].copy_from_slice(&shapes[..n]);
    Input::Obstacles { shapes: fixed, n }
}

fn json<T: serde::Serialize>(value: &T) -> Vec<u8> {
    serde_json::to_vec(value).unwrap_or_default()
}
