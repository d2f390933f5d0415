//! The control loop: one cycle reads the robot state, applies the queued
//! inputs, runs the hierarchy (blending during a swap), writes torques and
//! sends its outputs. Nothing here allocates, frees, locks or formats.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use rtrb::{Consumer, Producer};
use strata_control::{CycleError, MAX_OBSTACLES, Shape, Switcher};
use strata_model::spatial::{Vec3, shortest_arc_from_z};
use strata_sim::Simulator;

use super::built::Built;
use super::messages::{CommandOut, Input, LoopEvent, MAX_NV, Output, StateSample};
use crate::config::Clock;
use crate::stats::{Histogram, LoopStats};

/// Inputs applied per cycle at most (the rest wait for the next cycle).
const INPUTS_PER_CYCLE: usize = 32;
/// Goals whose latency one cycle records at most.
const LATENCY_SLOTS: usize = 16;
/// Where unused simulator obstacle slots are parked (far below the ground).
pub(crate) const PARKED: [f64; 3] = [0.0, 0.0, -1.0e4];

/// The robot the loop drives.
pub(crate) enum Robot {
    /// `strata-sim`, stepped once per cycle.
    Sim(Box<Simulator>),
    /// States from a ring, commands to a ring.
    External {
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

/// Pushes `item` to the host through `ring`, or counts it in `dropped` when
/// the ring is full: the loop never waits for the host.
fn send<T>(ring: &mut Producer<T>, dropped: &mut u64, item: T) {
    if ring.push(item).is_err() {
        *dropped += 1;
    }
}

/// The loop's side of the rings.
pub(crate) struct LoopRings {
    pub inputs: Consumer<Input>,
    pub returns: Producer<Input>,
    pub outputs: Producer<Output>,
}

/// Settings of the loop, in loop units.
pub(crate) struct LoopSettings {
    pub rate: f64,
    pub clock: Clock,
    pub publish_rate: f64,
    pub telemetry_rate: f64,
    pub goal_timeout: f64,
    pub state_timeout: f64,
    pub blend_time: f64,
    pub shutdown_ramp: f64,
    pub hold_damping: f64,
    pub deadline_event_interval: f64,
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
    /// The actuators' effort limits, actuated joints in order (N m or N).
    effort: [f64; MAX_NV],
    obstacles_applied: usize,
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
    deadline_misses: u64,
    last_deadline_event: f64,
    dropped_outputs: u64,
    dropped_inputs: Arc<AtomicU64>,
    shutdown: Arc<AtomicBool>,
    ramp: Option<u64>,
    ramp_cycles: u64,
    stopped: bool,
}

/// Clamps each torque to its actuator's limit `effort[i]`; a non-finite
/// one (the hold of a non-finite velocity) becomes zero: the hold and the
/// shutdown ramp never command more than the actuators give, nor a NaN.
fn saturate(tau: &mut [f64], effort: &[f64]) {
    for (t, e) in tau.iter_mut().zip(effort) {
        *t = if t.is_finite() { t.clamp(-e, *e) } else { 0.0 };
    }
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
        dropped_inputs: Arc<AtomicU64>,
        shutdown: Arc<AtomicBool>,
    ) -> Self {
        let model = built.controller.model();
        let (nq, nv) = (model.nq, model.nv);
        let floating = model.is_floating();
        let period = 1.0 / settings.rate;
        let every = |hz: f64| ((settings.rate / hz).round() as u64).max(1);
        let now = Instant::now();
        let first = if floating { 6 } else { 0 };
        let mut effort = [f64::INFINITY; MAX_NV];
        for (e, lim) in effort.iter_mut().zip(&model.dof_limits()[first..]) {
            *e = lim.effort;
        }
        RtLoop {
            robot,
            rings,
            hierarchies: Switcher::new(built, settings.blend_time),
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
            effort,
            obstacles_applied: 0,
            loop_time: 0.0,
            cycle: 0,
            publish_every: every(settings.publish_rate),
            telemetry_every: every(settings.telemetry_rate),
            compute: Histogram::new(),
            jitter: Histogram::new(),
            latency: Histogram::new(),
            applied_at: [now; LATENCY_SLOTS],
            applied: 0,
            goals_applied: 0,
            deadline_misses: 0,
            last_deadline_event: f64::NEG_INFINITY,
            dropped_outputs: 0,
            dropped_inputs,
            shutdown,
            ramp: None,
            ramp_cycles: ((settings.shutdown_ramp * settings.rate).round() as u64).max(1),
            settings,
            stopped: false,
        }
    }

    /// Runs cycles until shutdown: paced by the clock for real time, back to
    /// back for the simulated clock. Returns the final statistics.
    pub fn run(mut self) -> LoopStats {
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
            }
            if self.cycle() == CycleStatus::Stopped {
                return self.stats();
            }
        }
    }

    /// One control cycle. Allocation-free.
    pub fn cycle(&mut self) -> CycleStatus {
        if self.stopped {
            return CycleStatus::Stopped;
        }
        let start = Instant::now();
        self.read_state();
        self.apply_inputs();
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
            if self.loop_time - self.last_deadline_event >= self.settings.deadline_event_interval {
                self.last_deadline_event = self.loop_time;
                self.emit(LoopEvent::DeadlineMiss {
                    cycle: self.cycle,
                    overrun_ns: compute - period_ns,
                    stamp: self.state.stamp,
                });
            }
        }
        self.cycle += 1;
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
            Robot::Sim(sim) => {
                let s = sim.sensors();
                self.state.set(s.time, &s.q, &s.v);
                self.fresh = true;
            }
            Robot::External { states, .. } => {
                while let Ok(s) = states.pop() {
                    self.state = s;
                    self.fresh = true;
                }
            }
        }
        if self.fresh {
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
            && self.loop_time - self.last_state_time > self.settings.state_timeout
        {
            self.state_tripped = true;
            self.emit(LoopEvent::StateWatchdog {
                silence: self.loop_time - self.last_state_time,
                stamp: self.state.stamp,
            });
        }
    }

    fn apply_inputs(&mut self) {
        self.applied = 0;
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
                Input::Goal {
                    generation,
                    index,
                    goal,
                    continuous,
                    received,
                } => {
                    let now = self.loop_time;
                    match by_generation(&mut self.hierarchies, generation) {
                        Some(b) => {
                            // Validated off the loop against the same hierarchy.
                            let _ = b.controller.set_goal(&b.names[index], &goal);
                            b.continuous[index] = continuous;
                            b.last_goal[index] = now;
                            if self.applied < LATENCY_SLOTS {
                                self.applied_at[self.applied] = received;
                                self.applied += 1;
                            }
                            self.goals_applied += 1;
                        }
                        None => self.stale(generation, index),
                    }
                    Some(Input::Goal {
                        generation,
                        index,
                        goal,
                        continuous,
                        received,
                    })
                }
                Input::Gains {
                    generation,
                    index,
                    gains,
                } => {
                    match by_generation(&mut self.hierarchies, generation) {
                        Some(b) => {
                            let _ = b.controller.set_gains(&b.names[index], &gains);
                        }
                        None => self.stale(generation, index),
                    }
                    None
                }
                Input::Obstacles { shapes, n } => {
                    self.set_obstacles(&shapes[..n]);
                    None
                }
                Input::Behaviour(mut built) => {
                    let _ = built
                        .controller
                        .set_obstacles(self.hierarchies.current().controller.obstacles(), &[]);
                    self.hierarchies.switch_to(built).map(Input::Behaviour)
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
                    Some(Input::Read(buf))
                }
            };
            if let Some(back) = back {
                // Room was checked above.
                let _ = self.rings.returns.push(back);
            }
        }
    }

    fn stale(&mut self, generation: u64, index: usize) {
        let stamp = self.state.stamp;
        self.emit(LoopEvent::Stale {
            generation,
            index,
            stamp,
        });
    }

    /// Sets the world obstacles before the first cycle.
    pub(crate) fn init_obstacles(&mut self, shapes: &[Shape]) {
        self.set_obstacles(shapes);
    }

    fn set_obstacles(&mut self, shapes: &[Shape]) {
        let _ = self
            .hierarchies
            .current_mut()
            .controller
            .set_obstacles(shapes, &[]);
        if let Some(next) = self.hierarchies.next_mut() {
            let _ = next.controller.set_obstacles(shapes, &[]);
        }
        if let Robot::Sim(sim) = &mut self.robot {
            for i in 0..MAX_OBSTACLES.max(self.obstacles_applied) {
                if let Some(o) = sim.obstacle_mut(i) {
                    match shapes.get(i) {
                        Some(s) => place(o, s),
                        None => park(o),
                    }
                }
            }
        }
        self.obstacles_applied = shapes.len();
    }

    fn compute_torques(&mut self) {
        let (q, v) = (
            &self.state.q[..self.state.nq],
            &self.state.v[..self.state.nv],
        );
        match self.hierarchies.update(q, v, self.period) {
            Ok(torque) => {
                self.tau[..torque.len()].copy_from_slice(torque);
                if let Some(old) = self.hierarchies.take_retired() {
                    // apply_inputs left room.
                    let _ = self.rings.returns.push(Input::Behaviour(old));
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
        let stamp = self.state.stamp;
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
                send(
                    &mut self.rings.outputs,
                    &mut self.dropped_outputs,
                    Output::Event(e),
                );
            }
        }
    }

    /// Continuous goal streams silent past the timeout hold where they are.
    fn goal_watchdog(&mut self) {
        let (now, timeout, stamp) = (self.loop_time, self.settings.goal_timeout, self.state.stamp);
        let b = self.hierarchies.target_mut();
        for i in 0..b.continuous.len() {
            if b.continuous[i] && now - b.last_goal[i] > timeout {
                b.continuous[i] = false;
                b.hold(i);
                let e = LoopEvent::GoalWatchdog {
                    generation: b.generation,
                    index: i,
                    silence: now - b.last_goal[i],
                    stamp,
                };
                send(
                    &mut self.rings.outputs,
                    &mut self.dropped_outputs,
                    Output::Event(e),
                );
            }
        }
    }

    /// The damping hold: `tau = -D qdot` on the actuated joints.
    fn hold_torques(&mut self) {
        let first = if self.floating { 6 } else { 0 };
        let na = self.nv - first;
        for i in 0..na {
            self.tau[i] = -self.settings.hold_damping * self.state.v[first + i];
        }
        saturate(&mut self.tau[..na], &self.effort[..na]);
    }

    fn shutdown_ramp(&mut self) {
        if self.ramp.is_none() && self.shutdown.load(Ordering::Acquire) {
            self.ramp = Some(0);
        }
        let Some(k) = self.ramp else { return };
        let first = if self.floating { 6 } else { 0 };
        let w = ((k + 1) as f64 / self.ramp_cycles as f64).min(1.0);
        for i in 0..self.nv - first {
            let hold = -self.settings.hold_damping * self.state.v[first + i];
            self.tau[i] = (1.0 - w) * self.tau[i] + w * hold;
        }
        let na = self.nv - first;
        saturate(&mut self.tau[..na], &self.effort[..na]);
        self.ramp = Some(k + 1);
        if k + 1 >= self.ramp_cycles {
            self.stopped = true;
        }
    }

    fn write_command(&mut self, commanding: bool) {
        let na = self.nv - if self.floating { 6 } else { 0 };
        if self.failed && self.ramp.is_none() {
            self.hold_torques();
        }
        match &mut self.robot {
            Robot::Sim(sim) => {
                if !commanding {
                    return;
                }
                if sim.step(&self.tau[..na]).is_err() {
                    self.stopped = true;
                    self.emit(LoopEvent::CycleFailed {
                        error: CycleError::NonFiniteState,
                        stamp: self.state.stamp,
                    });
                }
            }
            Robot::External { commands, .. } => {
                let damping = !commanding || self.failed || self.stopped;
                if !damping && !self.fresh && self.ramp.is_none() {
                    return;
                }
                let cmd = CommandOut {
                    stamp: self.state.stamp,
                    damping,
                    n: na,
                    tau: self.tau,
                };
                send(commands, &mut self.dropped_outputs, cmd);
            }
        }
    }

    fn publish(&mut self) {
        if self.have_state && self.cycle.is_multiple_of(self.publish_every) {
            let stamp = self.state.stamp;
            let b = self.hierarchies.target();
            for (index, p) in b.controller.primitives().iter().enumerate() {
                let out = Output::Primitive {
                    generation: b.generation,
                    index,
                    stamp,
                    state: p.state.clone(),
                };
                send(&mut self.rings.outputs, &mut self.dropped_outputs, out);
            }
            let robot = Output::Robot(self.state);
            send(&mut self.rings.outputs, &mut self.dropped_outputs, robot);
        }
        if self.cycle.is_multiple_of(self.telemetry_every) || self.stopped {
            let stats = Output::Stats(self.stats());
            send(&mut self.rings.outputs, &mut self.dropped_outputs, stats);
        }
    }

    fn emit(&mut self, event: LoopEvent) {
        send(
            &mut self.rings.outputs,
            &mut self.dropped_outputs,
            Output::Event(event),
        );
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
            rate: self.settings.rate,
            cycles: self.cycle,
            compute_median_ns: self.compute.quantile(0.5),
            compute_p99_ns: self.compute.quantile(0.99),
            compute_max_ns: self.compute.quantile(1.0),
            jitter_p99_ns: self.jitter.quantile(0.99),
            deadline_misses: self.deadline_misses,
            dropped_inputs: self.dropped_inputs.load(Ordering::Relaxed),
            dropped_outputs: self.dropped_outputs,
            goal_latency_p99_ns: self.latency.quantile(0.99),
            goals_applied: self.goals_applied,
            commanding: self.have_state && !self.state_tripped && !self.failed && !self.stopped,
        }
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
    use super::saturate;

    #[test]
    fn hold_torques_are_clamped_to_the_actuator_limits_and_never_nan() {
        let mut tau = [5.0, -50.0, f64::NAN, f64::INFINITY, 0.5];
        saturate(&mut tau, &[10.0, 20.0, 10.0, 10.0, f64::INFINITY]);
        assert_eq!(tau, [5.0, -20.0, 0.0, 0.0, 0.5]);
    }
}
