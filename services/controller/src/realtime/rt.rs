//! The control loop: one cycle reads the robot state, applies the queued
//! inputs, runs the hierarchy (blending during a swap), writes torques and
//! sends its outputs. Nothing in a cycle allocates, frees, locks or formats.

use std::panic::{self, AssertUnwindSafe};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rtrb::{Consumer, Producer};
use strata_control::{CycleError, MAX_OBSTACLES, Shape, Switcher};
use strata_model::spatial::{Vec3, shortest_arc_from_z};
use strata_schemas::MAX_PRIMITIVES;
use strata_sim::Simulator;

use super::built::Built;
use super::estimation::BaseEstimation;
use super::messages::{
    Back, CommandOut, Consumed, HeldGoal, Input, LoopEvent, MAX_NV, NO_SEQ, Out, Output,
    StateSample, Tap,
};
use super::moving::MovingObstacles;
use super::sensing::WrenchSample;
use super::{INPUT_CAPACITY, Shared};
use crate::config::{Clock, FaultDrill, LoopTimings};
use crate::stats::{Histogram, LoopStats};

/// Reserved-lane inputs applied per cycle at most (the rest wait for the
/// next cycle). Goal and gains slots are all taken every cycle.
const INPUTS_PER_CYCLE: usize = 32;
/// Goals whose latency one cycle records at most.
const LATENCY_SLOTS: usize = 16;
/// Where unused simulator obstacle slots are parked (far below the ground).
pub(crate) const PARKED: [f64; 3] = [0.0, 0.0, -1.0e4];

/// The robot the loop drives.
pub(crate) enum Robot {
    /// `strata-sim`, stepped once per cycle; with `recorded`, each cycle's
    /// torques also go to the recording.
    Sim {
        sim: Box<Simulator>,
        recorded: Option<Producer<CommandOut>>,
    },
    /// States from a ring, commands to a ring.
    External {
        states: Consumer<StateSample>,
        commands: Producer<CommandOut>,
    },
    /// A recorded run of the in-process simulator, replayed (`strata
    /// replay`): its states from a ring, and the torques it would have
    /// stepped the simulator with to a ring.
    Replayed {
        states: Consumer<StateSample>,
        commands: Producer<CommandOut>,
    },
}

/// The hierarchies of the loop: the current one and, during a swap, the
/// one blending in (each with its goal bookkeeping).
type Hierarchies = Switcher<Box<Built>>;

/// The hierarchy with this generation, if it is running.
fn by_generation(h: &mut Hierarchies, generation: u64) -> Option<&mut Built> {
    if h.current().generation == generation {
        return Some(&mut **h.current_mut());
    }
    h.next_mut()
        .map(|b| &mut **b)
        .filter(|b| b.generation == generation)
}

/// The room in the output ring a cycle may need: a state of every
/// primitive of two hierarchies, the goals of a hierarchy's first cycle,
/// and events.
const CYCLE_OUTPUTS: usize = 3 * MAX_PRIMITIVES + 32;

/// The longest the simulated clock waits for the host before a cycle.
const HOST_WAIT: Duration = Duration::from_secs(1);

/// Where the boxes of consumed inputs go: to the recording when there is
/// one (it frees them), else back to the host.
struct Handback<'a> {
    returns: &'a mut Producer<Back>,
    taps: &'a mut Option<Producer<Tap>>,
    cycle: u64,
    /// Inputs the recording missed because its ring was full.
    unrecorded: &'a AtomicU64,
}

impl Handback<'_> {
    /// Room for `n` more boxes.
    fn room(&self, n: usize) -> bool {
        self.returns.slots() >= n
    }

    /// Hands `back` on; the caller checked the room.
    fn give(&mut self, back: Back) {
        let cycle = self.cycle;
        let back = match self.taps {
            Some(taps) => match taps.push(Tap {
                cycle,
                consumed: Consumed::Back(back),
            }) {
                Ok(()) => return,
                Err(rtrb::PushError::Full(Tap {
                    consumed: Consumed::Back(back),
                    ..
                })) => {
                    self.unrecorded.fetch_add(1, Ordering::Relaxed);
                    back
                }
                Err(rtrb::PushError::Full(_)) => return,
            },
            None => back,
        };
        let _ = self.returns.push(back);
    }
}

/// Tells the recording, if there is one, what cycle `cycle` consumed
/// (counted in `unrecorded` when its ring is full).
fn tap(taps: &mut Option<Producer<Tap>>, unrecorded: &AtomicU64, cycle: u64, consumed: Consumed) {
    if let Some(taps) = taps
        && taps.push(Tap { cycle, consumed }).is_err()
    {
        unrecorded.fetch_add(1, Ordering::Relaxed);
    }
}

/// Where applied goals' arrival times go (goal latency).
struct LatencySlots<'a> {
    at: &'a mut [Instant; LATENCY_SLOTS],
    n: &'a mut usize,
}

/// Takes hierarchy `b`'s waiting goals and gains out of its slots, applies
/// them and hands their boxes back (leaving a value in its slot when the
/// returns ring is full: it is taken next cycle). Returns the number of
/// goals applied; counts goals and gains in `applied`.
fn take_slots(
    b: &mut Built,
    handback: &mut Handback<'_>,
    latency: &mut LatencySlots<'_>,
    now: f64,
    applied: &mut u64,
) -> u64 {
    let mut goals = 0;
    for index in 0..b.slots.len() {
        if !handback.room(2) {
            break;
        }
        if let Some(g) = b.slots.goal(index).take() {
            // Validated off the loop against the same hierarchy.
            let _ = b.controller.set_goal(&b.names[index], &g.goal);
            if g.goal.force.is_some() {
                b.rearm(index);
            }
            b.continuous[index] = g.continuous;
            b.last_goal[index] = now;
            if *latency.n < LATENCY_SLOTS {
                latency.at[*latency.n] = g.received;
                *latency.n += 1;
            }
            goals += 1;
            // Room was checked above.
            handback.give(Back::Goal(g));
        }
        if let Some(gains) = b.slots.gains(index).take() {
            let _ = b.controller.set_gains(&b.names[index], &gains.gains);
            *applied += 1;
            handback.give(Back::Gains(gains));
        }
    }
    *applied += goals;
    goals
}

/// Pushes `item` to the host through `ring`, or counts it in `dropped` when
/// the ring is full: the loop never waits for the host.
fn send<T>(ring: &mut Producer<T>, dropped: &mut u64, item: T) {
    if ring.push(item).is_err() {
        *dropped += 1;
    }
}

/// The loop's side of the rings.
pub(crate) struct LoopRings {
    /// The reserved lane.
    pub inputs: Consumer<Input>,
    pub returns: Producer<Back>,
    pub outputs: Producer<Out>,
    /// What each cycle consumed, for the recording (`--record`).
    pub taps: Option<Producer<Tap>>,
}

/// Settings of the loop: its clock, rates and timings.
pub(crate) struct LoopSettings {
    pub clock: Clock,
    pub timings: LoopTimings,
}

/// How [`RtLoop::run`] ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LoopEnd {
    /// A shutdown was requested: the torques were ramped to the hold.
    Shutdown,
    /// It stopped without a shutdown request, for this reason: a cycle
    /// panicked, the simulator failed, or it was aborted as stalled.
    Failed(String),
}

/// What [`RtLoop::run`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopOutcome {
    /// The final statistics.
    pub stats: LoopStats,
    /// Why it ended.
    pub end: LoopEnd,
}

/// The control loop. [`RtLoop::cycle`] is one cycle; [`RtLoop::run`] paces
/// cycles until shutdown on the thread that calls it.
pub struct RtLoop {
    robot: Robot,
    rings: LoopRings,
    hierarchies: Hierarchies,
    settings: LoopSettings,
    period: f64,
    floating: bool,
    nv: usize,
    state: StateSample,
    have_state: bool,
    fresh: bool,
    last_state_time: f64,
    state_tripped: bool,
    failed: bool,
    tau: [f64; MAX_NV],
    /// The torques of the last torque command, for the slew limit.
    last_tau: [f64; MAX_NV],
    /// Whether `last_tau` was commanded by the previous cycle (false at
    /// the start and after damping): the slew limit starts from it.
    slewing: bool,
    /// The actuators' effort limits, actuated joints in order (N m or N).
    effort: [f64; MAX_NV],
    /// The world obstacles and how they move between updates.
    world: MovingObstacles,
    obstacles_applied: usize,
    /// The floating base's estimator (`--estimate-base`).
    pub(crate) estimation: Option<Box<BaseEstimation>>,
    loop_time: f64,
    cycle: u64,
    publish_every: u64,
    telemetry_every: u64,
    compute: Histogram,
    jitter: Histogram,
    latency: Histogram,
    applied_at: [Instant; LATENCY_SLOTS],
    applied: usize,
    goals_applied: u64,
    inputs_applied: u64,
    /// The largest `|tau_i| / effort_i` commanded.
    max_torque_fraction: f64,
    /// Non-finite torques found at the command and replaced by 0.
    non_finite_torques: u64,
    deadline_misses: u64,
    last_deadline_event: f64,
    dropped_outputs: u64,
    shared: Arc<Shared>,
    ramp: Option<u64>,
    ramp_cycles: u64,
    stopped: bool,
    /// Why the loop stopped by itself (a simulator failure, an abort).
    failure: Option<&'static str>,
    /// A failure to rehearse (`ControllerConfig::fault_drill`).
    pub(crate) fault_drill: Option<FaultDrill>,
}

/// Clamps each torque to its actuator's limit `effort[i]`; a non-finite
/// one (the hold of a non-finite velocity) becomes zero: the hold and the
/// shutdown ramp never command more than the actuators give, nor a NaN.
fn saturate(tau: &mut [f64], effort: &[f64]) {
    for (t, e) in tau.iter_mut().zip(effort) {
        *t = if t.is_finite() { t.clamp(-e, *e) } else { 0.0 };
    }
}

/// The slew limit: moves each torque at most `max_step` away from the one
/// commanded the cycle before (`max_step` = rate limit x period).
fn slew(tau: &mut [f64], last: &[f64], max_step: f64) {
    for (t, l) in tau.iter_mut().zip(last) {
        *t = t.clamp(l - max_step, l + max_step);
    }
}

/// The text of a panic's payload.
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("a panic without a message")
}

/// What a cycle left the loop doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CycleStatus {
    /// Keep cycling.
    Running,
    /// Shut down (after the ramp) or the simulator failed: stop.
    Stopped,
}

impl RtLoop {
    pub(crate) fn new(
        robot: Robot,
        rings: LoopRings,
        built: Box<Built>,
        settings: LoopSettings,
        shared: Arc<Shared>,
    ) -> Self {
        let model = built.controller.model();
        let (nq, nv) = (model.nq, model.nv);
        let floating = model.is_floating();
        let period = 1.0 / settings.timings.rate;
        let every = |hz: f64| ((settings.timings.rate / hz).round() as u64).max(1);
        let now = Instant::now();
        let first = if floating { 6 } else { 0 };
        let mut effort = [f64::INFINITY; MAX_NV];
        for (e, lim) in effort.iter_mut().zip(&model.dof_limits()[first..]) {
            *e = lim.effort;
        }
        RtLoop {
            robot,
            rings,
            hierarchies: Switcher::new(built, settings.timings.blend_time),
            period,
            floating,
            nv,
            state: StateSample::new(nq, nv),
            have_state: false,
            fresh: false,
            last_state_time: 0.0,
            state_tripped: false,
            failed: false,
            tau: [0.0; MAX_NV],
            last_tau: [0.0; MAX_NV],
            slewing: false,
            effort,
            world: MovingObstacles::new(),
            obstacles_applied: 0,
            estimation: None,
            loop_time: 0.0,
            cycle: 0,
            publish_every: every(settings.timings.publish_rate),
            telemetry_every: every(settings.timings.telemetry_rate),
            compute: Histogram::new(),
            jitter: Histogram::new(),
            latency: Histogram::new(),
            applied_at: [now; LATENCY_SLOTS],
            applied: 0,
            goals_applied: 0,
            inputs_applied: 0,
            max_torque_fraction: 0.0,
            non_finite_torques: 0,
            deadline_misses: 0,
            last_deadline_event: f64::NEG_INFINITY,
            dropped_outputs: 0,
            shared,
            ramp: None,
            ramp_cycles: ((settings.timings.shutdown_ramp * settings.timings.rate).round() as u64)
                .max(1),
            settings,
            stopped: false,
            failure: None,
            fault_drill: None,
        }
    }

    /// Runs cycles until shutdown: paced by the clock for real time, back to
    /// back for the simulated clock. Returns the final statistics and why it
    /// ended. A cycle that panics is caught: the loop then commands the
    /// damping hold (external backend) and ends with [`LoopEnd::Failed`].
    pub fn run(mut self) -> LoopOutcome {
        let period = Duration::from_secs_f64(self.period);
        let paced = self.settings.clock == Clock::RealTime;
        let mut deadline = Instant::now();
        loop {
            if paced {
                let now = Instant::now();
                if deadline > now {
                    std::thread::sleep(deadline - now);
                }
                let start = Instant::now();
                let late = start.saturating_duration_since(deadline);
                self.jitter.record(late.as_nanos() as u64);
                deadline += period;
                // A cycle late by more than a period is not made up.
                if start > deadline {
                    deadline = start;
                }
            } else {
                std::thread::yield_now();
                self.wait_for_host();
            }
            match panic::catch_unwind(AssertUnwindSafe(|| self.cycle())) {
                Ok(CycleStatus::Running) => {}
                Ok(CycleStatus::Stopped) => {
                    let end = match self.failure {
                        Some(reason) => LoopEnd::Failed(reason.to_string()),
                        None => LoopEnd::Shutdown,
                    };
                    return self.outcome(end);
                }
                Err(payload) => {
                    let reason = format!("a control cycle panicked: {}", panic_message(&*payload));
                    self.stop_with_damping();
                    return self.outcome(LoopEnd::Failed(reason));
                }
            }
        }
    }

    /// Whether a ring to the host lacks the room of a cycle's outputs
    /// (primitive states of two hierarchies and events; a recorded
    /// command; the recording's share of the reserved lane and a state).
    fn host_behind(&self) -> bool {
        let outputs = self.rings.outputs.slots() < CYCLE_OUTPUTS;
        let taps = self
            .rings
            .taps
            .as_ref()
            .is_some_and(|t| t.slots() < INPUT_CAPACITY + 1);
        let commands =
            matches!(&self.robot, Robot::Sim { recorded: Some(r), .. } if r.slots() == 0);
        outputs || taps || commands
    }

    /// With the simulated clock, which runs cycles back to back, waits (at
    /// most [`HOST_WAIT`]) for the host to make room rather than drop what
    /// it could not take: a loaded machine then slows the run down instead
    /// of losing its outputs or its recording. Real-time pacing never
    /// waits.
    fn wait_for_host(&self) {
        let start = Instant::now();
        while self.host_behind()
            && start.elapsed() < HOST_WAIT
            && !self.shared.abort.load(Ordering::Acquire)
        {
            std::thread::sleep(Duration::from_micros(100));
        }
    }

    fn outcome(&self, end: LoopEnd) -> LoopOutcome {
        LoopOutcome {
            stats: self.stats(),
            end,
        }
    }

    /// Stops now, commanding the damping hold (external backend) and
    /// sending the final statistics.
    fn stop_with_damping(&mut self) {
        self.stopped = true;
        self.hold_torques();
        if let Robot::External { commands, .. } = &mut self.robot {
            let cmd = CommandOut {
                cycle: self.cycle,
                stamp: self.state.stamp,
                damping: true,
                n: self.nv - if self.floating { 6 } else { 0 },
                tau: self.tau,
            };
            send(commands, &mut self.dropped_outputs, cmd);
        }
        self.emit_output(Output::Stats(self.stats()));
    }

    /// Rehearses the drilled failure at its cycle.
    fn drill(&mut self) {
        match self.fault_drill {
            Some(FaultDrill::Panic(at)) if self.cycle == at => {
                panic!("fault drill at cycle {at}")
            }
            Some(FaultDrill::Stall(at)) if self.cycle == at => {
                while !self.shared.abort.load(Ordering::Acquire) {
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
            _ => {}
        }
    }

    /// One control cycle. Allocation-free.
    pub fn cycle(&mut self) -> CycleStatus {
        if self.stopped {
            return CycleStatus::Stopped;
        }
        if self.fault_drill.is_some() {
            self.drill();
        }
        let start = Instant::now();
        self.read_state();
        self.apply_inputs();
        if self.world.moving() {
            self.world.advance(self.loop_time);
            self.place_world();
        }
        let commanding = self.have_state && !self.state_tripped;
        if commanding && self.fresh {
            self.compute_torques();
            self.goal_watchdog();
        }
        self.shutdown_ramp();
        self.write_command(commanding);
        self.publish();
        let compute = start.elapsed().as_nanos() as u64;
        self.compute.record(compute);
        let period_ns = (self.period * 1e9) as u64;
        if compute > period_ns {
            self.deadline_misses += 1;
            if self.loop_time - self.last_deadline_event
                >= self.settings.timings.deadline_event_interval
            {
                self.last_deadline_event = self.loop_time;
                self.emit(LoopEvent::DeadlineMiss {
                    cycle: self.cycle,
                    overrun_ns: compute - period_ns,
                    stamp: self.state.stamp,
                });
            }
        }
        self.cycle += 1;
        self.shared.cycles.store(self.cycle, Ordering::Relaxed);
        self.loop_time += self.period;
        if self.stopped {
            CycleStatus::Stopped
        } else {
            CycleStatus::Running
        }
    }

    fn read_state(&mut self) {
        self.fresh = false;
        match &mut self.robot {
            Robot::Sim { sim, .. } => {
                let s = sim.sensors();
                match &mut self.estimation {
                    Some(e) => e.read_sim(sim, &mut self.state),
                    None => self.state.set(s.time, &s.q, &s.v),
                }
                for (slot, w) in self.state.wrenches.iter_mut().zip(&s.wrenches) {
                    let [fx, fy, fz] = w.force;
                    let [mx, my, mz] = w.torque;
                    *slot = Some(WrenchSample {
                        stamp: s.time,
                        wrench: [fx, fy, fz, mx, my, mz],
                        local: false,
                    });
                }
                self.fresh = true;
            }
            Robot::External { states, .. } | Robot::Replayed { states, .. } => {
                while let Ok(s) = states.pop() {
                    self.state = s;
                    self.fresh = true;
                }
            }
        }
        if self.fresh && !self.state.base_given {
            self.fresh = self.estimate_base();
        }
        if self.fresh {
            let state = Consumed::State(self.state);
            tap(
                &mut self.rings.taps,
                &self.shared.unrecorded,
                self.cycle,
                state,
            );
            self.have_state = true;
            self.last_state_time = self.loop_time;
            if self.state_tripped {
                self.state_tripped = false;
                self.emit(LoopEvent::StateResumed {
                    stamp: self.state.stamp,
                });
            }
        } else if self.have_state
            && !self.state_tripped
            && self.loop_time - self.last_state_time > self.settings.timings.state_timeout
        {
            self.state_tripped = true;
            self.emit(LoopEvent::StateWatchdog {
                silence: self.loop_time - self.last_state_time,
                stamp: self.state.stamp,
            });
        }
    }

    /// Fills the base of a hardware-shaped state from the estimator;
    /// reports the faults that begin. False when the state is not to be used.
    fn estimate_base(&mut self) -> bool {
        let Some(e) = &mut self.estimation else {
            return false;
        };
        let mut faults = [None; 2 + strata_estimate::MAX_FEET];
        let mut n = 0;
        let usable = e.fill(&mut self.state, |f| {
            if n < faults.len() {
                faults[n] = Some(f);
                n += 1;
            }
        });
        let stamp = self.state.stamp;
        for fault in faults.into_iter().flatten() {
            self.emit(LoopEvent::Estimation { fault, stamp });
        }
        usable
    }

    /// The in-process simulator's time and true configuration and
    /// velocity `(t, q, v)`: what a base estimate is compared with.
    pub fn ground_truth(&self) -> Option<(f64, &[f64], &[f64])> {
        match &self.robot {
            Robot::Sim { sim, .. } => Some((sim.time(), sim.q(), sim.v())),
            _ => None,
        }
    }

    /// The in-process simulator, for scenarios and tests that act on the
    /// plant (a push).
    pub fn simulator_mut(&mut self) -> Option<&mut Simulator> {
        match &mut self.robot {
            Robot::Sim { sim, .. } => Some(sim),
            _ => None,
        }
    }

    /// The base estimate of the last state (`--estimate-base`).
    pub fn base_estimate(&self) -> Option<strata_schemas::BaseEstimateMsg> {
        self.estimation.as_ref().and_then(|e| e.telemetry())
    }

    fn apply_inputs(&mut self) {
        self.applied = 0;
        let now = self.loop_time;
        // Slots first, then the lane: an action queued after a goal wins.
        let mut goals = 0;
        let mut latency = LatencySlots {
            at: &mut self.applied_at,
            n: &mut self.applied,
        };
        let mut handback = Handback {
            returns: &mut self.rings.returns,
            taps: &mut self.rings.taps,
            cycle: self.cycle,
            unrecorded: &self.shared.unrecorded,
        };
        goals += take_slots(
            self.hierarchies.current_mut(),
            &mut handback,
            &mut latency,
            now,
            &mut self.inputs_applied,
        );
        if let Some(next) = self.hierarchies.next_mut() {
            goals += take_slots(
                next,
                &mut handback,
                &mut latency,
                now,
                &mut self.inputs_applied,
            );
        }
        self.goals_applied += goals;
        self.apply_lane();
    }

    /// Applies up to [`INPUTS_PER_CYCLE`] inputs of the reserved lane, in order.
    fn apply_lane(&mut self) {
        let now = self.loop_time;
        for _ in 0..INPUTS_PER_CYCLE {
            // Room to hand back the input and a hierarchy it retires, so
            // nothing is ever dropped here.
            if self.rings.returns.slots() < 2 {
                return;
            }
            let Ok(input) = self.rings.inputs.pop() else {
                return;
            };
            let back = match input {
                Input::Obstacles {
                    shapes,
                    velocities,
                    angular_velocities,
                    n,
                    seq,
                } => {
                    self.world.update(
                        &shapes[..n],
                        &velocities[..n],
                        &angular_velocities[..n],
                        now,
                    );
                    self.place_world();
                    self.consumed_seq(seq);
                    None
                }
                Input::Behaviour(mut built) => {
                    let current = &self.hierarchies.current().controller;
                    let _ = built.controller.set_moving_obstacles(
                        current.obstacles(),
                        current.obstacle_velocities(),
                        current.obstacle_angular_velocities(),
                    );
                    self.consumed_seq(built.seq);
                    self.hierarchies.switch_to(built).map(Back::Behaviour)
                }
                Input::Read(mut buf) => {
                    buf.filled = false;
                    if let Some(b) = by_generation(&mut self.hierarchies, buf.generation) {
                        let c = &b.controller;
                        let j = c.jacobians(buf.index);
                        let n = j.jacobian.len();
                        buf.rows = j.rows;
                        buf.jacobian[..n].copy_from_slice(j.jacobian);
                        buf.prioritized[..n].copy_from_slice(j.prioritized);
                        c.effective_masses(buf.index, &mut buf.lambda, &mut buf.lambda_star);
                        buf.stamp = self.state.stamp;
                        buf.filled = true;
                    }
                    Some(Back::Read(buf))
                }
                Input::Action(action) => {
                    match by_generation(&mut self.hierarchies, action.generation) {
                        Some(b) => {
                            for (index, goal, continuous) in &action.goals {
                                // Validated off the loop against the same hierarchy.
                                let _ = b.controller.set_goal(&b.names[*index], goal);
                                if goal.force.is_some() {
                                    b.rearm(*index);
                                }
                                b.continuous[*index] = *continuous;
                                b.last_goal[*index] = now;
                            }
                            let n = action.goals.len() as u64;
                            self.goals_applied += n;
                            self.inputs_applied += n;
                            if self.applied < LATENCY_SLOTS {
                                self.applied_at[self.applied] = action.received;
                                self.applied += 1;
                            }
                        }
                        None => {
                            let index = action.goals.first().map_or(0, |g| g.0);
                            self.stale(action.generation, index);
                        }
                    }
                    Some(Back::Action(action))
                }
            };
            match back {
                Some(back @ Back::Action(_)) => {
                    let mut handback = Handback {
                        returns: &mut self.rings.returns,
                        taps: &mut self.rings.taps,
                        cycle: self.cycle,
                        unrecorded: &self.shared.unrecorded,
                    };
                    handback.give(back);
                }
                Some(back) => {
                    // Room was checked above.
                    let _ = self.rings.returns.push(back);
                }
                None => {}
            }
        }
    }

    /// Tells the recording that this cycle consumed input `seq`.
    fn consumed_seq(&mut self, seq: u64) {
        if seq != NO_SEQ {
            let consumed = Consumed::Seq(seq);
            tap(
                &mut self.rings.taps,
                &self.shared.unrecorded,
                self.cycle,
                consumed,
            );
        }
    }

    fn stale(&mut self, generation: u64, index: usize) {
        self.emit(LoopEvent::Stale { generation, index });
    }

    /// Sets the world obstacles before the first cycle (a behaviour's own:
    /// fixed).
    pub(crate) fn init_obstacles(&mut self, shapes: &[Shape]) {
        self.world.update(
            shapes,
            &[Some(Vec3::ZERO); MAX_OBSTACLES],
            &[],
            self.loop_time,
        );
        self.place_world();
    }

    /// The world obstacles where they are now, moving and turning at their
    /// velocities (the constraint's distance rate), into both hierarchies
    /// and the in-process simulator.
    fn place_world(&mut self) {
        let w = &self.world;
        let motion = (w.shapes(), w.velocities(), w.angular_velocities());
        let (shapes, velocities, angular) = motion;
        set_world(&mut self.hierarchies.current_mut().controller, motion);
        if let Some(next) = self.hierarchies.next_mut() {
            set_world(&mut next.controller, motion);
        }
        if let Robot::Sim { sim, .. } = &mut self.robot {
            for i in 0..MAX_OBSTACLES.max(self.obstacles_applied) {
                if let Some(o) = sim.obstacle_mut(i) {
                    match shapes.get(i) {
                        Some(s) => {
                            place(o, s);
                            o.linear_velocity = velocities[i].0;
                            o.angular_velocity = angular[i].0;
                        }
                        None => park(o),
                    }
                }
            }
        }
        self.obstacles_applied = shapes.len();
    }

    /// Feeds the force readings to the tasks bound to sensors (both
    /// hierarchies during a swap); reports each task that falls back.
    fn sense(&mut self) {
        let (state, cycle) = (&self.state, self.cycle);
        let (outputs, dropped) = (&mut self.rings.outputs, &mut self.dropped_outputs);
        let current = self.hierarchies.current_mut();
        let generation = current.generation;
        let mut report = |generation, index, fault, held: Option<HeldGoal>| {
            if let Some(goal) = held {
                let output = Output::Held {
                    generation,
                    index,
                    goal,
                    unset_only: false,
                };
                send(outputs, dropped, Out { cycle, output });
            }
            let output = Output::Event(LoopEvent::SensorFault {
                generation,
                index,
                fault,
                stamp: state.stamp,
            });
            send(outputs, dropped, Out { cycle, output });
        };
        current.sense(state, |index, fault, held| {
            report(generation, index, fault, held)
        });
        if let Some(next) = self.hierarchies.next_mut() {
            let generation = next.generation;
            next.sense(state, |index, fault, held| {
                report(generation, index, fault, held)
            });
        }
    }

    fn compute_torques(&mut self) {
        self.sense();
        let (q, v) = (
            &self.state.q[..self.state.nq],
            &self.state.v[..self.state.nv],
        );
        match self.hierarchies.update(q, v, self.period) {
            Ok(torque) => {
                self.tau[..torque.len()].copy_from_slice(torque);
                if let Some(old) = self.hierarchies.take_retired() {
                    // apply_inputs left room.
                    let _ = self.rings.returns.push(Back::Behaviour(old));
                }
                if self.failed {
                    self.failed = false;
                    self.emit(LoopEvent::StateResumed {
                        stamp: self.state.stamp,
                    });
                }
                let now = Instant::now();
                for i in 0..self.applied {
                    let ns = now.saturating_duration_since(self.applied_at[i]).as_nanos() as u64;
                    self.latency.record(ns);
                }
                self.applied = 0;
                self.cycle_events();
                self.announce_goals();
            }
            Err(error) => {
                self.hold_torques();
                if !self.failed {
                    self.failed = true;
                    self.emit(LoopEvent::CycleFailed {
                        error,
                        stamp: self.state.stamp,
                    });
                }
            }
        }
    }

    fn cycle_events(&mut self) {
        let (stamp, cycle) = (self.state.stamp, self.cycle);
        for b in self.hierarchies.hierarchies() {
            let events = b.controller.events();
            let flips = events.feasibility.iter().map(|f| LoopEvent::Feasibility {
                generation: b.generation,
                index: f.primitive,
                feasible: f.feasible,
                margin: f.margin,
                stamp,
            });
            let activations = events.activations.iter().map(|a| LoopEvent::Activation {
                generation: b.generation,
                index: a.primitive,
                active: a.active,
                stamp,
            });
            for e in flips.chain(activations) {
                let output = Output::Event(e);
                send(
                    &mut self.rings.outputs,
                    &mut self.dropped_outputs,
                    Out { cycle, output },
                );
            }
        }
    }

    /// After the first cycle of the hierarchy blending in (or running),
    /// tells the host the goals it tracks: the listing then shows the goal
    /// held where the robot was, not the kind's default.
    fn announce_goals(&mut self) {
        let cycle = self.cycle;
        let b = self.hierarchies.target_mut();
        if b.announced {
            return;
        }
        b.announced = true;
        for (index, p) in b.controller.primitives().iter().enumerate() {
            if let Some(goal) = HeldGoal::of(p) {
                let output = Output::Held {
                    generation: b.generation,
                    index,
                    goal,
                    unset_only: true,
                };
                send(
                    &mut self.rings.outputs,
                    &mut self.dropped_outputs,
                    Out { cycle, output },
                );
            }
        }
    }

    /// Continuous goal streams silent past the timeout hold where they are.
    fn goal_watchdog(&mut self) {
        let (now, timeout, stamp) = (
            self.loop_time,
            self.settings.timings.goal_timeout,
            self.state.stamp,
        );
        let cycle = self.cycle;
        let b = self.hierarchies.target_mut();
        for i in 0..b.continuous.len() {
            if b.continuous[i] && now - b.last_goal[i] > timeout {
                b.continuous[i] = false;
                if b.hold(i)
                    && let Some(goal) = HeldGoal::of(&b.controller.primitives()[i])
                {
                    let output = Output::Held {
                        generation: b.generation,
                        index: i,
                        goal,
                        unset_only: false,
                    };
                    send(
                        &mut self.rings.outputs,
                        &mut self.dropped_outputs,
                        Out { cycle, output },
                    );
                }
                let e = LoopEvent::GoalWatchdog {
                    generation: b.generation,
                    index: i,
                    silence: now - b.last_goal[i],
                    stamp,
                };
                let output = Output::Event(e);
                send(
                    &mut self.rings.outputs,
                    &mut self.dropped_outputs,
                    Out { cycle, output },
                );
            }
        }
    }

    /// The damping hold: `tau = -D qdot` on the actuated joints.
    fn hold_torques(&mut self) {
        let first = if self.floating { 6 } else { 0 };
        let na = self.nv - first;
        for i in 0..na {
            self.tau[i] = -self.settings.timings.hold_damping * self.state.v[first + i];
        }
        saturate(&mut self.tau[..na], &self.effort[..na]);
    }

    fn shutdown_ramp(&mut self) {
        if self.ramp.is_none() && self.shared.shutdown.load(Ordering::Acquire) {
            self.ramp = Some(0);
            let shutdown = Consumed::Shutdown;
            tap(
                &mut self.rings.taps,
                &self.shared.unrecorded,
                self.cycle,
                shutdown,
            );
        }
        let Some(k) = self.ramp else { return };
        let first = if self.floating { 6 } else { 0 };
        let w = ((k + 1) as f64 / self.ramp_cycles as f64).min(1.0);
        for i in 0..self.nv - first {
            let hold = -self.settings.timings.hold_damping * self.state.v[first + i];
            self.tau[i] = (1.0 - w) * self.tau[i] + w * hold;
        }
        let na = self.nv - first;
        saturate(&mut self.tau[..na], &self.effort[..na]);
        self.ramp = Some(k + 1);
        if k + 1 >= self.ramp_cycles {
            self.stopped = true;
        }
    }

    /// The last guard before the actuators: a non-finite torque becomes 0
    /// (and is counted); records the largest fraction of its effort limit
    /// that any torque uses.
    fn check_command(&mut self, na: usize) {
        for (t, e) in self.tau[..na].iter_mut().zip(&self.effort[..na]) {
            if !t.is_finite() {
                *t = 0.0;
                self.non_finite_torques += 1;
            }
            let fraction = t.abs() / e;
            if fraction > self.max_torque_fraction {
                self.max_torque_fraction = fraction;
            }
        }
    }

    fn write_command(&mut self, commanding: bool) {
        if self.shared.abort.load(Ordering::Acquire) {
            self.failure = Some("aborted: the control loop was declared stalled");
            self.stop_with_damping();
            return;
        }
        let na = self.nv - if self.floating { 6 } else { 0 };
        if self.failed && self.ramp.is_none() {
            self.hold_torques();
        }
        // What goes out: torques (the simulator steps with every commanded
        // cycle), a damping command (external), or nothing (external, no
        // new state: the robot keeps the last torques).
        let (torque, damping) = match &self.robot {
            Robot::Sim { .. } | Robot::Replayed { .. } => (commanding, false),
            Robot::External { .. } => {
                let damping = !commanding || self.failed || self.stopped;
                (!damping && (self.fresh || self.ramp.is_some()), damping)
            }
        };
        if let Some(rate) = self.settings.timings.max_torque_rate {
            if torque {
                if self.slewing {
                    slew(
                        &mut self.tau[..na],
                        &self.last_tau[..na],
                        rate * self.period,
                    );
                }
                self.last_tau[..na].copy_from_slice(&self.tau[..na]);
            }
            self.slewing = torque || (self.slewing && !damping);
        }
        if torque {
            self.check_command(na);
        }
        let cmd = CommandOut {
            cycle: self.cycle,
            stamp: self.state.stamp,
            damping,
            n: na,
            tau: self.tau,
        };
        match &mut self.robot {
            Robot::Sim { sim, recorded } => {
                if !commanding {
                    return;
                }
                if let Some(recorded) = recorded {
                    send(recorded, &mut self.dropped_outputs, cmd);
                }
                if sim.step(&self.tau[..na]).is_err() {
                    self.stopped = true;
                    self.failure = Some("the simulator failed: non-finite state");
                    self.emit(LoopEvent::CycleFailed {
                        error: CycleError::NonFiniteState,
                        stamp: self.state.stamp,
                    });
                }
            }
            Robot::External { commands, .. } => {
                if damping || torque {
                    send(commands, &mut self.dropped_outputs, cmd);
                }
            }
            Robot::Replayed { commands, .. } => {
                if commanding {
                    send(commands, &mut self.dropped_outputs, cmd);
                }
            }
        }
    }

    fn publish(&mut self) {
        if self.have_state && self.cycle.is_multiple_of(self.publish_every) {
            let stamp = self.state.stamp;
            let b = self.hierarchies.target();
            let cycle = self.cycle;
            for (index, p) in b.controller.primitives().iter().enumerate() {
                let mut state = p.state.clone();
                if let Some(wrench) = b.measured(index) {
                    state.wrench = wrench;
                }
                let output = Output::Primitive {
                    generation: b.generation,
                    index,
                    stamp,
                    state,
                };
                let out = Out { cycle, output };
                send(&mut self.rings.outputs, &mut self.dropped_outputs, out);
            }
            self.emit_output(Output::Robot(self.state));
        }
        if self.cycle.is_multiple_of(self.telemetry_every) || self.stopped {
            self.emit_output(Output::Stats(self.stats()));
        }
    }

    fn emit(&mut self, event: LoopEvent) {
        self.emit_output(Output::Event(event));
    }

    fn emit_output(&mut self, output: Output) {
        let out = Out {
            cycle: self.cycle,
            output,
        };
        send(&mut self.rings.outputs, &mut self.dropped_outputs, out);
    }

    /// The torques `Gamma` of the actuated joints as the last cycle
    /// commanded them (blended during a swap, the hold after a failure,
    /// ramped during shutdown).
    pub fn torque(&self) -> &[f64] {
        &self.tau[..self.nv - if self.floating { 6 } else { 0 }]
    }

    /// The statistics so far.
    pub fn stats(&self) -> LoopStats {
        LoopStats {
            stamp: self.state.stamp,
            rate: self.settings.timings.rate,
            cycles: self.cycle,
            compute_median_ns: self.compute.quantile(0.5),
            compute_p99_ns: self.compute.quantile(0.99),
            compute_max_ns: self.compute.quantile(1.0),
            jitter_p99_ns: self.jitter.quantile(0.99),
            deadline_misses: self.deadline_misses,
            dropped_inputs: self.shared.dropped_inputs.load(Ordering::Relaxed),
            dropped_outputs: self.dropped_outputs,
            goal_latency_median_ns: self.latency.quantile(0.5),
            goal_latency_p99_ns: self.latency.quantile(0.99),
            goals_applied: self.goals_applied,
            inputs_applied: self.inputs_applied,
            max_torque_fraction: self.max_torque_fraction,
            non_finite_torques: self.non_finite_torques,
            inputs_coalesced: self.shared.coalesced.load(Ordering::Relaxed),
            inputs_rejected: self.shared.rejected.load(Ordering::Relaxed),
            commanding: self.have_state && !self.state_tripped && !self.failed && !self.stopped,
            estimate: self.estimation.as_ref().and_then(|e| e.telemetry()),
        }
    }
}

/// Sets a controller's world obstacles `(shapes, velocities, angular
/// velocities)`; at rest if it refuses their velocities (an estimate
/// beyond a small robot's velocity bound: given ones were checked by the
/// host against the same bounds), and left as they were if it refuses the
/// shapes.
fn set_world(
    controller: &mut strata_control::Controller,
    (shapes, velocities, angular): (&[Shape], &[Vec3], &[Vec3]),
) {
    if controller
        .set_moving_obstacles(shapes, velocities, angular)
        .is_err()
    {
        let _ = controller.set_obstacles(shapes, &[]);
    }
}

/// Moves a simulator obstacle slot onto a controller shape.
fn place(o: &mut strata_sim::Obstacle, s: &Shape) {
    o.linear_velocity = [0.0; 3];
    o.angular_velocity = [0.0; 3];
    match *s {
        Shape::Sphere { center, radius } => {
            o.shape = strata_sim::Shape::Sphere { radius };
            o.position = center.0;
            o.orientation = [0.0, 0.0, 0.0, 1.0];
        }
        Shape::Capsule { a, b, radius } => {
            let d = [b.0[0] - a.0[0], b.0[1] - a.0[1], b.0[2] - a.0[2]];
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            o.shape = strata_sim::Shape::Capsule {
                half_length: 0.5 * len,
                radius,
            };
            o.position = [
                0.5 * (a.0[0] + b.0[0]),
                0.5 * (a.0[1] + b.0[1]),
                0.5 * (a.0[2] + b.0[2]),
            ];
            o.orientation = shortest_arc_from_z(&Vec3(d));
        }
        Shape::Box {
            center,
            rotation,
            half_extents,
        } => {
            o.shape = strata_sim::Shape::Box {
                half_extents: half_extents.0,
            };
            o.position = center.0;
            o.orientation = rotation.to_quaternion();
        }
    }
}

/// Parks an unused simulator obstacle slot far from everything.
pub(crate) fn park(o: &mut strata_sim::Obstacle) {
    o.shape = strata_sim::Shape::Sphere { radius: 0.01 };
    o.position = PARKED;
    o.orientation = [0.0, 0.0, 0.0, 1.0];
    o.linear_velocity = [0.0; 3];
    o.angular_velocity = [0.0; 3];
}

#[cfg(test)]
mod tests {
    use super::{saturate, slew};

    #[test]
    fn the_slew_limit_moves_each_torque_at_most_its_step_from_the_last() {
        let mut tau = [10.0, -10.0, 0.05, 1.0];
        slew(&mut tau, &[0.0, 0.0, 0.0, 1.5], 0.1);
        assert_eq!(tau, [0.1, -0.1, 0.05, 1.4]);
    }

    #[test]
    fn hold_torques_are_clamped_to_the_actuator_limits_and_never_nan() {
        let mut tau = [5.0, -50.0, f64::NAN, f64::INFINITY, 0.5];
        saturate(&mut tau, &[10.0, 20.0, 10.0, 10.0, f64::INFINITY]);
        assert_eq!(tau, [5.0, -20.0, 0.0, 0.0, 0.5]);
    }
}
