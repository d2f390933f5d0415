//! The off-loop side: parses, validates and converts every input before it
//! reaches the loop, builds behaviours, and turns the loop's outputs into
//! wire messages. Owned by the Zenoh callbacks and the drain thread (behind
//! a mutex that the loop never touches).
//!
//! Parsing happens before the lock: each input has a `parse_*` function
//! (size check, JSON, conversion) that needs no host, and a `queue_*`
//! method that only checks the parsed value against the active hierarchy
//! and hands it to the loop. `goal`, `gains`, `obstacles`,
//! `robot_state_in` and `action` do both, for callers that hold the host.

#[cfg(test)]
use std::cell::Cell;
use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use rtrb::{Consumer, Producer};
use strata_behaviours::{
    BehaviourSpecExt, GainsMsgExt, GoalMsgExt, ModelCheck, StateShape, angular_velocities,
    build_controller, given_velocities, primitive_info, primitive_state_msg, row_labels, shapes,
    wire_error,
};
use strata_control::{Category, Controller, Gains, Goal, MAX_OBSTACLES, PrimitiveKind, Shape};
use strata_estimate::ImuReading;
use strata_model::spatial::Vec3;
use strata_model::{Model, RobotCollision};
use strata_schemas::keys::{self, Id};
use strata_schemas::{
    ActionMsg, BehaviourSpec, BodyMsg, CommandMode, CommandMsg, ControllerStatus, EffectiveMassMsg,
    EventMsg, GainsMsg, GoalMsg, JacobianMsg, MAX_ACTION_GOALS, ObstaclesMsg, PrimitiveInfo,
    RobotStateMsg, Watchdog, WireError, WrenchAxes, code, from_json_slice,
};
use tokio::sync::oneshot;

use super::built::Built;
use super::messages::{
    Action, Back, CommandOut, HeldGoal, Input, LoopEvent, NO_SEQ, Out, Output, ReadBuf,
    StateSample, Tap,
};
use super::sensing::{Bound, SensorTable};
use super::slots::{GainsValue, GoalValue, Slots, merge_goal};
use super::{LANE_RESERVE, Shared};
use crate::limits::{
    MAX_ACTION_PAYLOAD, MAX_BEHAVIOUR_PAYLOAD, MAX_GOAL_PAYLOAD, MAX_OBSTACLES_PAYLOAD,
    MAX_STATE_PAYLOAD, check_size,
};
use crate::record::{Item, Recorder};
use crate::stats::LoopStats;

/// Read-outs in flight at most.
const MAX_READS: usize = 8;

/// Rejection events are coalesced over this much loop time (s): the first
/// refusal of a key and code in an interval is published at once, the
/// ones after it as one event with their `count` when the interval ends
/// (at the first telemetry after it).
pub const REJECTION_INTERVAL: f64 = 0.1;

/// Keys and codes whose refusals an interval tells apart; refusals beyond
/// them are counted together in one more event.
pub const MAX_REJECTION_REASONS: usize = 32;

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
    /// Its tasks bound to force sensors.
    sensing: Vec<Bound>,
    /// The payload it came from (the recording's input).
    payload: Vec<u8>,
}

impl Prepared {
    /// The accepted behaviour.
    pub fn spec(&self) -> &BehaviourSpec {
        &self.spec
    }
    pub(crate) fn obstacles(&self) -> &[Shape] {
        self.controller.obstacles()
    }
    /// The hierarchy for the loop, generation `generation`.
    pub(crate) fn built(&self, generation: u64) -> Built {
        Built::new(generation, self.controller.clone(), self.sensing.clone())
    }
}

/// A goal payload parsed and converted ([`Host::parse_goal`]).
#[derive(Debug)]
pub struct ParsedGoal {
    goal: Goal,
    continuous: bool,
    received: Instant,
    payload: Vec<u8>,
}

/// A gains payload parsed ([`Host::parse_gains`]); merged into the
/// primitive's gains when queued.
#[derive(Debug)]
pub struct ParsedGains(GainsMsg, Vec<u8>);

/// An obstacles payload parsed and converted ([`Host::parse_obstacles`]):
/// the shapes, the velocities given with them and the payload.
#[derive(Debug)]
pub struct ParsedObstacles(Vec<Shape>, Vec<Option<Vec3>>, Vec<Vec3>, Vec<u8>);

/// A robot state parsed and checked against the model ([`Host::parse_state`]).
#[derive(Debug)]
pub struct ParsedState(Box<StateSample>);

/// An action payload parsed and converted ([`Host::parse_action`]).
#[derive(Debug)]
pub struct ParsedAction {
    msg: ActionMsg,
    /// (primitive, goal, continuous), in the message's order.
    goals: Vec<(String, Goal, bool)>,
    payload: Vec<u8>,
}

/// A handler of the host that the crate's tests make panic once.
#[cfg(test)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum PanicIn {
    /// `Host::primitives` (the listing query).
    Listing,
    /// `Host::queue_goal` (the goal subscriber).
    Goal,
    /// `Host::drain` (the drain thread).
    Drain,
}

/// The active behaviour as the host knows it.
struct Active {
    generation: u64,
    spec: BehaviourSpec,
    /// A copy of the hierarchy that never runs: goals and gains are
    /// validated against it (and it keeps them for the listing).
    validator: Controller,
    /// The latest-value slots of the loop's copy.
    slots: Arc<Slots>,
    levels: Vec<(String, Category)>,
    names: Vec<String>,
    kinds: Vec<PrimitiveKind>,
    /// The force sensor each primitive reads, if any.
    sensors: Vec<Option<String>>,
    state_keys: Vec<String>,
}

/// The host's side of the rings.
pub(crate) struct HostRings {
    /// The reserved lane.
    pub inputs: Producer<Input>,
    pub returns: Consumer<Back>,
    pub outputs: Consumer<Out>,
    pub states: Option<Producer<StateSample>>,
    pub commands: Option<Consumer<CommandOut>>,
    /// Whether the commands go to the robot (external) or only to the
    /// recording (the in-process simulator's torques).
    pub publish_commands: bool,
    /// What each cycle consumed, for the recording.
    pub taps: Option<Consumer<Tap>>,
}

/// The refusals of one key and code in the current interval.
struct Reason {
    key: String,
    code: &'static str,
    path: String,
    reason: String,
    stamp: f64,
    /// Refusals not published yet.
    pending: u64,
}

impl Reason {
    fn update(&mut self, err: &WireError, stamp: f64) {
        self.path.clone_from(&err.path);
        self.reason.clone_from(&err.message);
        self.stamp = stamp;
        self.pending += 1;
    }
    fn event(&self, reason: String) -> EventMsg {
        EventMsg::RejectedInput {
            key: self.key.clone(),
            code: self.code.to_string(),
            path: self.path.clone(),
            reason,
            count: self.pending,
            stamp: self.stamp,
        }
    }
}

/// Rejection events, coalesced per interval ([`REJECTION_INTERVAL`]).
#[derive(Default)]
struct Rejections {
    /// Loop time the interval began (s).
    started: f64,
    reasons: Vec<Reason>,
    /// Refusals beyond [`MAX_REJECTION_REASONS`] keys and codes.
    overflow: Option<Reason>,
}

/// The off-loop side of a controller.
pub struct Host {
    robot: Id,
    /// The models and the loop's period `dt`: behaviours are built for it.
    models: Preparer,
    rings: HostRings,
    active: Active,
    /// Names of the behaviour before the active one (events of a blend).
    previous: Option<Active>,
    shared: Arc<Shared>,
    /// Boxes, because a box is what moves through the rings.
    #[allow(clippy::vec_box)]
    spare_reads: Vec<Box<ReadBuf>>,
    reads: HashMap<u64, (ReadKind, oneshot::Sender<ReadReply>)>,
    next_read: u64,
    /// Events to publish at the next drain (bounded by the coalescing).
    pending_events: Vec<EventMsg>,
    rejections: Rejections,
    stamp: f64,
    /// Loop time of the latest statistics (s).
    loop_time: f64,
    stats: LoopStats,
    robot_state: Option<RobotStateMsg>,
    keys: Keys,
    /// The recording (`--record`), if any.
    recorder: Option<Recorder>,
    /// The number of the next input accepted (the recording's order).
    next_seq: u64,
    /// The latest cycle seen in an output.
    cycle: u64,
    /// Inputs the loop's recording ring missed, as last reported.
    unrecorded: u64,
    #[cfg(test)]
    pub(crate) panic_in: Cell<Option<PanicIn>>,
}

struct Keys {
    events: String,
    telemetry: String,
    command: String,
    actions: String,
    obstacles: String,
    behaviour: String,
}

impl Host {
    pub(crate) fn new(
        robot: Id,
        models: Preparer,
        rings: HostRings,
        prepared: Prepared,
        slots: Arc<Slots>,
        shared: Arc<Shared>,
    ) -> Self {
        let active = active(&robot, 0, prepared.spec, prepared.controller, slots);
        Host {
            keys: Keys {
                events: keys::events(&robot),
                telemetry: keys::telemetry(&robot),
                command: keys::command(&robot),
                actions: keys::actions(&robot),
                obstacles: keys::obstacles(&robot),
                behaviour: keys::behaviour(&robot),
            },
            robot,
            models,
            rings,
            active,
            previous: None,
            shared,
            spare_reads: Vec::new(),
            reads: HashMap::new(),
            next_read: 0,
            pending_events: Vec::new(),
            rejections: Rejections::default(),
            stamp: 0.0,
            loop_time: 0.0,
            stats: LoopStats::default(),
            robot_state: None,
            recorder: None,
            next_seq: 0,
            cycle: 0,
            unrecorded: 0,
            #[cfg(test)]
            panic_in: Cell::new(None),
        }
    }

    #[cfg(test)]
    fn injected(&self, at: PanicIn) {
        if self.panic_in.get() == Some(at) {
            self.panic_in.set(None);
            panic!("injected in {at:?}");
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

    /// The `strata/<robot>/body` reply, from the latest robot state the
    /// loop used; none before it used one.
    pub fn body(&self) -> Option<BodyMsg> {
        let v = &self.active.validator;
        Some(crate::body::body_msg(
            &self.models.model,
            self.models.collision.as_deref(),
            self.robot_state.as_ref()?,
            v.obstacles(),
            v.obstacle_velocities(),
            v.obstacle_angular_velocities(),
        ))
    }

    /// The `strata/<robot>/primitives` listing, in level order.
    pub fn primitives(&self) -> Vec<PrimitiveInfo> {
        #[cfg(test)]
        self.injected(PanicIn::Listing);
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

    /// Counts a refused input on `key` and publishes it coalesced: the
    /// first refusal of a key and code in an interval at once, the ones
    /// after it as one event with their count when the interval ends.
    pub fn reject(&mut self, key: &str, err: &WireError) {
        self.shared.rejected.fetch_add(1, Ordering::Relaxed);
        let stamp = self.stamp;
        let r = &mut self.rejections;
        if let Some(reason) = r
            .reasons
            .iter_mut()
            .find(|x| x.code == err.code && x.key == key)
        {
            reason.update(err, stamp);
        } else if r.reasons.len() < MAX_REJECTION_REASONS {
            r.reasons.push(Reason {
                key: key.to_string(),
                code: err.code,
                path: err.path.clone(),
                reason: err.message.clone(),
                stamp,
                pending: 0,
            });
            self.pending_events
                .push(EventMsg::rejected(key, err, stamp));
        } else {
            r.overflow
                .get_or_insert_with(|| Reason {
                    key: key.to_string(),
                    code: err.code,
                    path: String::new(),
                    reason: String::new(),
                    stamp,
                    pending: 0,
                })
                .update(err, stamp);
        }
    }

    /// Publishes (at the next drain) the refusals counted in the current
    /// interval and starts the next one.
    pub fn flush_rejections(&mut self) {
        let r = &mut self.rejections;
        for reason in r.reasons.drain(..).filter(|x| x.pending > 0) {
            let text = reason.reason.clone();
            self.pending_events.push(reason.event(text));
        }
        if let Some(o) = r.overflow.take() {
            let text = format!(
                "refused on keys and codes beyond the first {MAX_REJECTION_REASONS} of this \
                 interval; the last, on {}: {}",
                o.key, o.reason
            );
            self.pending_events.push(o.event(text));
        }
        r.started = self.loop_time;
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

    fn queue_full(&self, what: &str) -> WireError {
        self.shared.dropped_inputs.fetch_add(1, Ordering::Relaxed);
        WireError::new(
            code::QUEUE_FULL,
            "",
            format!("the control loop's {what} queue is full"),
        )
    }

    /// Room on the reserved lane for `n` inputs, beyond `reserve` places.
    fn lane_room(&self, n: usize, reserve: usize) -> Result<(), WireError> {
        if self.rings.inputs.slots() < n + reserve {
            return Err(self.queue_full("input"));
        }
        Ok(())
    }

    /// Parses a goal payload (at most [`MAX_GOAL_PAYLOAD`] bytes) and
    /// converts it; `received` is when it arrived (goal latency). Needs no
    /// host: call it before taking the host's lock.
    pub fn parse_goal(payload: &[u8], received: Instant) -> Result<ParsedGoal, WireError> {
        check_size(payload.len(), MAX_GOAL_PAYLOAD)?;
        let msg: GoalMsg = from_json_slice(payload)?;
        Ok(ParsedGoal {
            goal: msg.to_goal()?,
            continuous: msg.continuous,
            received,
            payload: payload.to_vec(),
        })
    }

    /// Checks a parsed goal for `primitive` against the active hierarchy
    /// and puts it in the primitive's latest-value slot: a goal the loop
    /// has not taken yet is replaced (its fields that this one leaves
    /// unset are kept) and counted as coalesced. Never blocks, never full.
    pub fn queue_goal(&mut self, primitive: &str, parsed: ParsedGoal) -> Result<(), WireError> {
        #[cfg(test)]
        self.injected(PanicIn::Goal);
        let index = self.index(primitive)?;
        self.active
            .validator
            .set_goal(primitive, &parsed.goal)
            .map_err(|e| wire_error(&e))?;
        let key = primitive_key(&self.robot, primitive, keys::goal);
        let seq = self.accepted(key, parsed.payload);
        let mut value = Box::new(GoalValue {
            goal: parsed.goal,
            continuous: parsed.continuous,
            received: parsed.received,
            seqs: vec![seq],
        });
        let slot = self.active.slots.goal(index);
        if let Some(older) = slot.take() {
            merge_goal(&mut value.goal, older.goal);
            value.seqs.splice(0..0, older.seqs);
            self.shared.coalesced.fetch_add(1, Ordering::Relaxed);
        }
        // Only the host puts, under its lock: the slot is empty here.
        drop(slot.put(value));
        Ok(())
    }

    /// A goal payload for `primitive`: [`Host::parse_goal`], then
    /// [`Host::queue_goal`].
    pub fn goal(
        &mut self,
        primitive: &str,
        payload: &[u8],
        received: Instant,
    ) -> Result<(), WireError> {
        let parsed = Self::parse_goal(payload, received)?;
        self.queue_goal(primitive, parsed)
    }

    /// Parses a gains payload (at most [`MAX_GOAL_PAYLOAD`] bytes).
    pub fn parse_gains(payload: &[u8]) -> Result<ParsedGains, WireError> {
        check_size(payload.len(), MAX_GOAL_PAYLOAD)?;
        Ok(ParsedGains(from_json_slice(payload)?, payload.to_vec()))
    }

    /// Merges parsed gains into `primitive`'s current gains, validates them
    /// and puts them in its latest-value slot (replacing, and counting as
    /// coalesced, gains the loop has not taken yet).
    pub fn queue_gains(&mut self, primitive: &str, parsed: ParsedGains) -> Result<(), WireError> {
        let index = self.index(primitive)?;
        let gains: Gains = parsed
            .0
            .apply_to(&self.active.validator.primitives()[index].gains)?;
        self.active
            .validator
            .set_gains(primitive, &gains)
            .map_err(|e| wire_error(&e))?;
        let key = primitive_key(&self.robot, primitive, keys::gains);
        let seq = self.accepted(key, parsed.1);
        let mut value = Box::new(GainsValue {
            gains,
            seqs: vec![seq],
        });
        let slot = self.active.slots.gains(index);
        if let Some(older) = slot.take() {
            value.seqs.splice(0..0, older.seqs);
            self.shared.coalesced.fetch_add(1, Ordering::Relaxed);
        }
        // Only the host puts, under its lock: the slot is empty here.
        drop(slot.put(value));
        Ok(())
    }

    /// A gains payload for `primitive`: [`Host::parse_gains`], then
    /// [`Host::queue_gains`].
    pub fn gains(&mut self, primitive: &str, payload: &[u8]) -> Result<(), WireError> {
        let parsed = Self::parse_gains(payload)?;
        self.queue_gains(primitive, parsed)
    }

    /// Parses an obstacles payload (a JSON array of shapes, at most
    /// [`MAX_OBSTACLES_PAYLOAD`] bytes) and converts it.
    pub fn parse_obstacles(payload: &[u8]) -> Result<ParsedObstacles, WireError> {
        check_size(payload.len(), MAX_OBSTACLES_PAYLOAD)?;
        let msg: ObstaclesMsg = from_json_slice(payload)?;
        Ok(ParsedObstacles(
            shapes(&msg)?,
            given_velocities(&msg)?,
            angular_velocities(&msg)?,
            payload.to_vec(),
        ))
    }

    /// Queues parsed obstacles on the reserved lane, leaving
    /// [`LANE_RESERVE`] places free: they replace the world obstacles of
    /// the controller and of the in-process simulator.
    pub fn queue_obstacles(&mut self, parsed: ParsedObstacles) -> Result<(), WireError> {
        self.lane_room(1, LANE_RESERVE)?;
        self.active
            .validator
            .set_moving_obstacles(&parsed.0, &at_rest_where_none(&parsed.1), &parsed.2)
            .map_err(|e| wire_error(&e))?;
        let seq = self.accepted(self.keys.obstacles.clone(), parsed.3);
        self.push(obstacles_input(&parsed.0, (&parsed.1, &parsed.2), seq))
    }

    /// An obstacles payload: [`Host::parse_obstacles`], then
    /// [`Host::queue_obstacles`].
    pub fn obstacles(&mut self, payload: &[u8]) -> Result<(), WireError> {
        let parsed = Self::parse_obstacles(payload)?;
        self.queue_obstacles(parsed)
    }

    /// Queues a parsed robot state for the loop.
    pub fn queue_state(&mut self, parsed: ParsedState) -> Result<(), WireError> {
        let Some(states) = &mut self.rings.states else {
            return Err(WireError::new(
                code::INVALID_VALUE,
                "",
                "this controller drives its in-process simulator",
            ));
        };
        if states.push(*parsed.0).is_err() {
            return Err(self.queue_full("state"));
        }
        Ok(())
    }

    /// A robot state payload: [`Preparer::parse_state`], then
    /// [`Host::queue_state`].
    pub fn robot_state_in(&mut self, payload: &[u8]) -> Result<(), WireError> {
        let parsed = self.models.parse_state(payload)?;
        self.queue_state(parsed)
    }

    /// Parses an `actions` payload (an `ActionMsg` of at most
    /// [`MAX_ACTION_GOALS`] goals, at most [`MAX_ACTION_PAYLOAD`] bytes)
    /// and converts its goals.
    pub fn parse_action(payload: &[u8]) -> Result<ParsedAction, WireError> {
        check_size(payload.len(), MAX_ACTION_PAYLOAD)?;
        let msg: ActionMsg = from_json_slice(payload)?;
        if msg.goals.len() > MAX_ACTION_GOALS {
            return Err(WireError::new(
                code::WRONG_LENGTH,
                "goals",
                format!(
                    "an action carries at most {MAX_ACTION_GOALS} goals, not {}",
                    msg.goals.len()
                ),
            ));
        }
        let goals = msg
            .goals
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let goal = g
                    .goal
                    .to_goal()
                    .map_err(|e| e.within(&format!("goals[{i}].goal")))?;
                Ok((g.primitive.clone(), goal, g.goal.continuous))
            })
            .collect::<Result<_, WireError>>()?;
        Ok(ParsedAction {
            msg,
            goals,
            payload: payload.to_vec(),
        })
    }

    /// Checks every goal of a parsed action against the active hierarchy
    /// and queues them together on the reserved lane (a goal flood cannot
    /// fill it): all or nothing. Goals still waiting in the slots of these
    /// primitives are merged under the action's (they were put before it).
    /// Returns the accepted action.
    pub fn queue_action(&mut self, parsed: ParsedAction) -> Result<ActionMsg, WireError> {
        self.lane_room(1, 0)?;
        let mut goals = Vec::with_capacity(parsed.goals.len());
        for (i, (name, goal, continuous)) in parsed.goals.into_iter().enumerate() {
            let index = self
                .index(&name)
                .map_err(|e| e.within(&format!("goals[{i}].primitive")))?;
            goals.push((index, goal, continuous));
        }
        let saved: Vec<Goal> = goals.iter().map(|g| self.listed_goal(g.0)).collect();
        for (k, (index, goal, _)) in goals.iter().enumerate() {
            let name = &self.active.names[*index];
            if let Err(e) = self.active.validator.set_goal(name, goal) {
                for ((index, ..), goal) in goals[..k].iter().zip(&saved).rev() {
                    let _ = self
                        .active
                        .validator
                        .set_goal(&self.active.names[*index], goal);
                }
                return Err(wire_error(&e).within(&format!("goals[{k}].goal")));
            }
        }
        let mut seqs = Vec::new();
        for (index, goal, _) in &mut goals {
            if let Some(older) = self.active.slots.goal(*index).take() {
                merge_goal(goal, older.goal);
                seqs.extend(older.seqs);
                self.shared.coalesced.fetch_add(1, Ordering::Relaxed);
            }
        }
        seqs.push(self.accepted(self.keys.actions.clone(), parsed.payload));
        self.push(Input::Action(Box::new(Action {
            generation: self.active.generation,
            goals,
            received: Instant::now(),
            seqs,
        })))?;
        Ok(parsed.msg)
    }

    /// An `actions` payload: [`Host::parse_action`], then
    /// [`Host::queue_action`].
    pub fn action(&mut self, payload: &[u8]) -> Result<ActionMsg, WireError> {
        let parsed = Self::parse_action(payload)?;
        self.queue_action(parsed)
    }

    /// Primitive `index`'s goal as the listing shows it (position,
    /// orientation, posture): what an action that is refused restores.
    fn listed_goal(&self, index: usize) -> Goal {
        let p = &self.active.validator.primitives()[index];
        let (level, category) = &self.active.levels[p.level];
        primitive_info(p, level, *category)
            .goal
            .to_goal()
            .unwrap_or_default()
    }

    fn push(&mut self, input: Input) -> Result<(), WireError> {
        if self.rings.inputs.push(input).is_err() {
            return Err(self.queue_full("input"));
        }
        Ok(())
    }

    /// What building a behaviour needs, to build it off the host's lock
    /// ([`Preparer::prepare`], then [`Host::install`]).
    pub fn preparer(&self) -> Preparer {
        self.models.clone()
    }

    /// The robot model.
    pub fn model(&self) -> &Arc<Model> {
        &self.models.model
    }

    /// Queues a prepared behaviour on the reserved lane to blend in; its
    /// obstacles replace the world's. Returns the accepted behaviour.
    pub fn install(&mut self, mut prepared: Prepared) -> Result<BehaviourSpec, WireError> {
        self.lane_room(2, 0)?;
        let generation = self.active.generation + 1;
        let mut built = Box::new(prepared.built(generation));
        let _ = built.controller.set_obstacles(prepared.obstacles(), &[]);
        let payload = std::mem::take(&mut prepared.payload);
        built.seq = self.accepted(self.keys.behaviour.clone(), payload);
        let slots = built.slots.clone();
        self.push(Input::Behaviour(built))?;
        self.push(obstacles_input(prepared.obstacles(), (&FIXED, &[]), NO_SEQ))?;
        let spec = prepared.spec.clone();
        let old = std::mem::replace(
            &mut self.active,
            active(
                &self.robot,
                generation,
                prepared.spec,
                prepared.controller,
                slots,
            ),
        );
        self.previous = Some(old);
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
            .unwrap_or_else(|| Box::new(ReadBuf::new(self.models.model.nv)));
        self.next_read += 1;
        buf.id = self.next_read;
        buf.generation = self.active.generation;
        buf.index = index;
        self.push(Input::Read(buf))?;
        let (tx, rx) = oneshot::channel();
        self.reads.insert(self.next_read, (kind, tx));
        Ok(rx)
    }

    /// A behaviour the loop retired: goals or gains still in its slots
    /// arrived after it was replaced, and are refused.
    fn retire(&mut self, built: &Built) {
        for index in built.slots.clear() {
            let name = built.names[index].clone();
            let key = Id::new(&name)
                .map(|p| keys::goal(&self.robot, &p))
                .unwrap_or_default();
            let err = WireError::new(
                code::UNKNOWN_PRIMITIVE,
                "",
                format!("a goal or gains for '{name}' arrived after its behaviour was replaced"),
            );
            self.reject(&key, &err);
        }
    }

    /// Takes everything the loop sent and publishes it on `sink`; frees
    /// what the loop handed back.
    pub fn drain(&mut self, sink: &mut dyn Sink) {
        #[cfg(test)]
        self.injected(PanicIn::Drain);
        while let Ok(back) = self.rings.returns.pop() {
            match back {
                Back::Read(buf) => self.answer(buf),
                Back::Behaviour(built) => self.retire(&built),
                // Freed here, off the loop.
                Back::Action(action) => drop(action),
                Back::Goal(goal) => drop(goal),
                Back::Gains(gains) => drop(gains),
            }
        }
        if let Some(taps) = &mut self.rings.taps {
            while let Ok(tap) = taps.pop() {
                if let Some(r) = &mut self.recorder {
                    r.send(Item::Tap(Box::new(tap)));
                }
            }
        }
        self.drain_commands(sink);
        self.drain_outputs(sink);
        self.check_recording();
        for e in std::mem::take(&mut self.pending_events) {
            let payload = json(&e);
            self.record(self.cycle, &self.keys.events.clone(), &payload, None);
            sink.put(&self.keys.events, payload);
        }
    }

    fn drain_commands(&mut self, sink: &mut dyn Sink) {
        let Some(commands) = &mut self.rings.commands else {
            return;
        };
        while let Ok(c) = commands.pop() {
            let msg = if c.damping {
                damping(c.stamp)
            } else {
                CommandMsg {
                    stamp: c.stamp,
                    mode: CommandMode::Torque,
                    tau: c.tau[..c.n].to_vec(),
                    dof_names: None,
                }
            };
            let payload = json(&msg);
            if let Some(r) = &mut self.recorder {
                r.send(Item::Output {
                    cycle: c.cycle,
                    key: self.keys.command.clone(),
                    payload: payload.clone(),
                    stamp: Some(c.stamp),
                });
            }
            if self.rings.publish_commands {
                sink.put(&self.keys.command, payload);
            }
        }
    }

    /// Hands output `payload` of `cycle` on `key` to the recording.
    fn record(&mut self, cycle: u64, key: &str, payload: &[u8], stamp: Option<f64>) {
        if let Some(r) = &mut self.recorder {
            r.send(Item::Output {
                cycle,
                key: key.to_string(),
                payload: payload.to_vec(),
                stamp,
            });
        }
    }

    /// Numbers an accepted input (the recording's order) and hands its
    /// payload to the recording.
    fn accepted(&mut self, key: String, payload: Vec<u8>) -> u64 {
        let seq = self.next_seq;
        self.next_seq += 1;
        if let Some(r) = &mut self.recorder {
            r.send(Item::Accepted { seq, key, payload });
        }
        seq
    }

    /// Records this run into `recorder` (set before the loop starts).
    pub(crate) fn record_to(&mut self, recorder: Recorder) {
        self.recorder = Some(recorder);
    }

    /// Writes what the recording has queued and closes it.
    pub(crate) fn finish_recording(&mut self) {
        if let Some(Recorder::File(mut f)) = self.recorder.take() {
            f.finish();
        }
    }

    /// The outputs recorded in memory since the last call (replay).
    pub(crate) fn take_recorded(&mut self) -> Vec<(u64, String, Vec<u8>)> {
        match &mut self.recorder {
            Some(Recorder::Memory(outputs)) => std::mem::take(outputs),
            _ => Vec::new(),
        }
    }

    /// A recording that stopped, or that missed inputs, gets its event once.
    fn check_recording(&mut self) {
        let Some(r) = &mut self.recorder else { return };
        let unrecorded = self.shared.unrecorded.load(Ordering::Relaxed);
        if unrecorded > self.unrecorded {
            self.unrecorded = unrecorded;
            r.stop(format!(
                "the loop's recording ring was full: {unrecorded} inputs were not recorded"
            ));
        }
        if let Some(reason) = r.take_problem() {
            self.pending_events.push(EventMsg::Recording {
                reason,
                stamp: self.stamp,
            });
        }
    }

    fn drain_outputs(&mut self, sink: &mut dyn Sink) {
        while let Ok(Out { cycle, output }) = self.rings.outputs.pop() {
            self.cycle = cycle;
            match output {
                Output::Primitive {
                    generation,
                    index,
                    stamp,
                    state,
                } => {
                    let active = generation == self.active.generation;
                    let a = match &self.previous {
                        _ if active => &self.active,
                        Some(p) if p.generation == generation => p,
                        _ => continue,
                    };
                    let mut msg =
                        primitive_state_msg(&a.names[index], &a.kinds[index], &state, stamp);
                    if a.sensors[index].is_some() {
                        msg.wrench = Some(state.wrench);
                    }
                    let (key, payload) = (a.state_keys[index].clone(), json(&msg));
                    self.record(cycle, &key, &payload, None);
                    if active {
                        sink.put(&key, payload);
                    }
                }
                Output::Held {
                    generation,
                    index,
                    goal,
                    unset_only,
                } => {
                    if generation == self.active.generation {
                        self.adopt_held(index, &goal, unset_only);
                    }
                }
                Output::Event(LoopEvent::Stale {
                    generation, index, ..
                }) => {
                    let err = WireError::new(
                        code::UNKNOWN_PRIMITIVE,
                        "",
                        format!(
                            "an action for '{}' arrived after its behaviour was replaced",
                            self.name(generation, index)
                        ),
                    );
                    let key = self.keys.actions.clone();
                    self.reject(&key, &err);
                }
                Output::Event(e) => {
                    if let Some(msg) = self.event(e) {
                        let (key, payload) = (self.keys.events.clone(), json(&msg));
                        self.record(cycle, &key, &payload, None);
                        sink.put(&key, payload);
                    }
                }
                Output::Stats(s) => {
                    if s.dropped_outputs > self.stats.dropped_outputs
                        && let Some(r) = &mut self.recorder
                    {
                        r.stop(format!(
                            "the loop's output ring was full: {} outputs were neither published nor recorded",
                            s.dropped_outputs
                        ));
                    }
                    self.stats = s;
                    self.stamp = s.stamp;
                    self.loop_time = s.cycles as f64 / s.rate;
                    if self.loop_time - self.rejections.started >= REJECTION_INTERVAL {
                        self.flush_rejections();
                    }
                    let (key, payload) = (self.keys.telemetry.clone(), json(&s));
                    self.record(cycle, &key, &payload, None);
                    sink.put(&key, payload);
                }
                Output::Robot(s) => {
                    self.stamp = s.stamp;
                    self.robot_state = Some(RobotStateMsg {
                        stamp: s.stamp,
                        q: s.q().to_vec(),
                        v: s.v().to_vec(),
                        contact_forces: self.models.sensors.contact_forces(&s),
                        dof_names: None,
                        imu: None,
                    });
                }
            }
        }
    }

    /// Takes into the active behaviour's validator (what the listing
    /// shows) a goal the loop set: with `unset_only`, only the fields still
    /// unset there, since a goal accepted since then is newer.
    fn adopt_held(&mut self, index: usize, held: &HeldGoal, unset_only: bool) {
        let v = &mut self.active.validator;
        let p = &v.primitives()[index];
        let keep = |set: bool| !unset_only || !set;
        let goal = Goal {
            position: held.position.filter(|_| keep(p.has_goal_position())),
            orientation: held.orientation.filter(|_| keep(p.has_goal_orientation())),
            posture: held
                .posture()
                .filter(|_| keep(p.has_goal_posture()))
                .map(<[f64]>::to_vec),
            force: held.force,
            ..Goal::default()
        };
        if goal == Goal::default() {
            return;
        }
        let name = p.name.clone();
        if let Err(e) = v.set_goal(&name, &goal) {
            tracing::debug!(primitive = %name, error = %e, "a goal the loop holds is outside the listing's bounds");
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

    /// A `damping` command on `strata/<robot>/command`, stamped with the
    /// latest state: the final command when the loop is declared dead.
    pub fn damping_command(&self) -> (String, Vec<u8>) {
        (self.keys.command.clone(), json(&damping(self.stamp)))
    }

    /// The behaviour of generation `generation`, if the host still knows it.
    fn generation(&self, generation: u64) -> Option<&Active> {
        if generation == self.active.generation {
            return Some(&self.active);
        }
        self.previous
            .as_ref()
            .filter(|p| p.generation == generation)
    }

    fn name(&self, generation: u64, index: usize) -> String {
        match self.generation(generation) {
            Some(a) => a.names.get(index).cloned().unwrap_or_default(),
            None => format!("#{index}"),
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
            LoopEvent::SensorFault {
                generation,
                index,
                fault,
                stamp,
            } => EventMsg::Sensor {
                primitive: self.name(generation, index),
                sensor: self
                    .generation(generation)
                    .and_then(|a| a.sensors.get(index).cloned().flatten())
                    .unwrap_or_default(),
                reason: format!("{fault}: holding position until a goal with a force"),
                stamp,
            },
            LoopEvent::Estimation { fault, stamp } => EventMsg::Estimation {
                reason: fault.to_string(),
                stamp,
            },
            LoopEvent::Stale { .. } => return None,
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
                dof_names: self.models.model.dof_names.clone(),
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

fn active(
    robot: &Id,
    generation: u64,
    spec: BehaviourSpec,
    validator: Controller,
    slots: Arc<Slots>,
) -> Active {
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
    let sensors = names
        .iter()
        .map(|n| {
            spec.levels
                .iter()
                .flat_map(|l| &l.primitives)
                .find(|p| p.name == *n)
                .and_then(|p| p.sensor.clone())
        })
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
        slots,
        levels,
        names,
        kinds,
        sensors,
        state_keys,
    }
}

/// Builds behaviours and reads robot states for a controller: its models,
/// its force sensors and its loop period.
#[derive(Clone)]
pub struct Preparer {
    model: Arc<Model>,
    collision: Option<Arc<RobotCollision>>,
    sensors: Arc<SensorTable>,
    period: f64,
    /// Whether the loop estimates the base (hardware-shaped states are taken).
    estimating: bool,
}

impl Preparer {
    pub(crate) fn new(
        model: Arc<Model>,
        collision: Option<Arc<RobotCollision>>,
        sensors: Arc<SensorTable>,
        period: f64,
        estimating: bool,
    ) -> Self {
        Preparer {
            model,
            collision,
            sensors,
            period,
            estimating,
        }
    }

    /// Parses a robot state payload (external backend, at most
    /// [`MAX_STATE_PAYLOAD`] bytes), validates it against the model and
    /// takes the readings of the robot's force sensors from its
    /// `contact_forces`.
    pub fn parse_state(&self, payload: &[u8]) -> Result<ParsedState, WireError> {
        check_size(payload.len(), MAX_STATE_PAYLOAD)?;
        let msg: RobotStateMsg = from_json_slice(payload)?;
        msg.validate(&self.model)?;
        let mut s = Box::new(StateSample::new(self.model.nq, self.model.nv));
        if msg.is_hardware_shaped(&self.model) {
            self.hardware_shaped(&msg, &mut s)?;
        } else {
            s.set(msg.stamp, &msg.q, &msg.v);
        }
        self.sensors.read(&mut s, msg.stamp, &msg.contact_forces);
        Ok(ParsedState(s))
    }

    /// A state without the floating base: its joints, IMU and a
    /// sensor-axes force per sole, for the estimator.
    fn hardware_shaped(&self, msg: &RobotStateMsg, s: &mut StateSample) -> Result<(), WireError> {
        if !self.estimating {
            return Err(WireError::new(
                code::MISSING_FIELD,
                "q",
                format!(
                    "{} values are the joints alone: the floating base (q[0..7], v[0..6]) is missing, \
                     and this controller does not estimate it (run it with --estimate-base)",
                    msg.q.len()
                ),
            ));
        }
        let soles = self.collision.as_deref().map_or(&[][..], |c| &c.soles[..]);
        for (i, sole) in soles.iter().enumerate().take(s.feet.len()) {
            let Some((k, c)) = msg
                .contact_forces
                .iter()
                .enumerate()
                .find(|(_, c)| c.name == sole.name)
            else {
                return Err(WireError::new(
                    code::MISSING_FIELD,
                    "contact_forces",
                    format!(
                        "no wrench for the sole '{}': the base estimator needs every sole's force",
                        sole.name
                    ),
                ));
            };
            if c.axes != WrenchAxes::Sensor {
                return Err(WireError::new(
                    code::INVALID_VALUE,
                    format!("contact_forces[{k}].axes"),
                    "a sole's wrench in a state without the base must be in the sensor's axes",
                ));
            }
            s.feet[i] = [c.wrench[0], c.wrench[1], c.wrench[2]];
            s.foot_torques[i] = [c.wrench[3], c.wrench[4], c.wrench[5]];
        }
        let imu = msg.imu.as_ref().map(|m| ImuReading {
            stamp: m.stamp.unwrap_or(msg.stamp),
            orientation: m.orientation,
            angular_velocity: m.angular_velocity,
            linear_acceleration: m.linear_acceleration,
        });
        s.set_joints(msg.stamp, &msg.q, (!msg.v.is_empty()).then_some(&msg.v[..]));
        s.imu = imu;
        Ok(())
    }

    /// Validates a behaviour (at most [`MAX_BEHAVIOUR_PAYLOAD`] bytes) and
    /// builds its hierarchy (slow: call it without holding the host's
    /// lock); see [`Host::install`].
    pub fn prepare(&self, payload: &[u8]) -> Result<Prepared, WireError> {
        check_size(payload.len(), MAX_BEHAVIOUR_PAYLOAD)?;
        let spec: BehaviourSpec = from_json_slice(payload)?;
        let mut prepared = prepare_spec(
            &self.model,
            self.collision.as_deref(),
            &self.sensors,
            spec,
            self.period,
        )?;
        prepared.payload = payload.to_vec();
        Ok(prepared)
    }
}

/// Validates `spec` and builds its hierarchy with its obstacles, its gains
/// checked against the loop's period `dt` (the discrete stability bounds of
/// `strata_control::Bounds`), and its tasks' bindings to the robot's force
/// `sensors`.
pub(crate) fn prepare_spec(
    model: &Arc<Model>,
    collision: Option<&RobotCollision>,
    sensors: &SensorTable,
    spec: BehaviourSpec,
    period: f64,
) -> Result<Prepared, WireError> {
    let mut controller = build_controller(model, collision, &spec)?;
    controller.set_period(period).map_err(|e| spec.locate(&e))?;
    let sensing = sensors.bindings(&spec, &controller)?;
    Ok(Prepared {
        spec,
        controller,
        sensing,
        payload: Vec::new(),
    })
}

/// The velocities of a behaviour's own obstacles: none, and none to
/// estimate.
const FIXED: [Option<Vec3>; MAX_OBSTACLES] = [Some(Vec3::ZERO); MAX_OBSTACLES];

/// Given velocities, at rest where none is given.
fn at_rest_where_none(given: &[Option<Vec3>]) -> Vec<Vec3> {
    given.iter().map(|v| v.unwrap_or(Vec3::ZERO)).collect()
}

/// The obstacles input of `shapes` with the velocities given for them
/// (`None`: the loop estimates one) and their angular velocities (none:
/// not turning).
fn obstacles_input(
    shapes: &[Shape],
    (velocities, angular): (&[Option<Vec3>], &[Vec3]),
    seq: u64,
) -> Input {
    let mut fixed = [Shape::Sphere {
        center: Vec3::ZERO,
        radius: 0.0,
    }; MAX_OBSTACLES];
    let mut moving = [None; MAX_OBSTACLES];
    let mut turning = [Vec3::ZERO; MAX_OBSTACLES];
    let n = shapes.len().min(MAX_OBSTACLES);
    fixed[..n].copy_from_slice(&shapes[..n]);
    let m = velocities.len().min(n);
    moving[..m].copy_from_slice(&velocities[..m]);
    let m = angular.len().min(n);
    turning[..m].copy_from_slice(&angular[..m]);
    Input::Obstacles {
        shapes: fixed,
        velocities: moving,
        angular_velocities: turning,
        n,
        seq,
    }
}

/// `strata/<robot>/primitives/<primitive>/<topic>` by `key`, empty for a
/// name that is not an id (never one of a built behaviour).
fn primitive_key(robot: &Id, primitive: &str, key: fn(&Id, &Id) -> String) -> String {
    Id::new(primitive)
        .map(|p| key(robot, &p))
        .unwrap_or_default()
}

fn damping(stamp: f64) -> CommandMsg {
    CommandMsg {
        stamp,
        mode: CommandMode::Damping,
        tau: Vec::new(),
        dof_names: None,
    }
}

fn json<T: serde::Serialize>(value: &T) -> Vec<u8> {
    serde_json::to_vec(value).unwrap_or_default()
}
