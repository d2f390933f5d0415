//! What crosses between the loop and the rest: fixed-size values moved
//! through preallocated rings (and boxed values through the latest-value
//! slots). Anything that owns heap memory (a goal, a hierarchy, a read
//! buffer, an action) goes back out through the returns ring, so that the
//! loop never frees.

use std::time::Instant;

use strata_control::{
    CycleError, Goal, MAX_LEVEL_ROWS, MAX_OBSTACLES, Primitive, PrimitiveState, SensorFault, Shape,
};
use strata_model::spatial::Vec3;

use super::built::Built;
use super::sensing::{MAX_FORCE_SENSORS, WrenchSample};
use super::slots::{GainsValue, GoalValue};
use strata_estimate::{Fault, ImuReading, MAX_FEET};

/// Most velocity coordinates a robot may have (fixed buffers of the loop):
/// 128, a humanoid with dexterous hands and a floating base. A larger robot
/// is refused at load time ([`crate::ControllerError::TooManyDofs`]).
pub const MAX_NV: usize = 128;

/// One robot state, fixed size.
#[derive(Clone, Copy, Debug)]
pub struct StateSample {
    /// Robot time (s).
    pub stamp: f64,
    /// `nq`.
    pub nq: usize,
    /// `nv`.
    pub nv: usize,
    /// `q[..nq]`.
    pub q: [f64; MAX_NV + 1],
    /// `v[..nv]`.
    pub v: [f64; MAX_NV],
    /// The readings of the robot's force sensors, in its `sensors.json`
    /// order; `None` where the state has none.
    pub wrenches: [Option<WrenchSample>; MAX_FORCE_SENSORS],
    /// Whether `q[..7]` and `v[..6]` hold the floating base as measured;
    /// `false` for a hardware-shaped state, whose base the loop estimates
    /// from the joints, `imu` and `feet`.
    pub base_given: bool,
    /// Whether `v[6..]` holds measured joint rates (else the estimator
    /// differences the positions, and `BaseEstimation::fill` writes its
    /// differenced rates into `v[6..]`).
    pub rates_given: bool,
    /// The base IMU's reading (hardware-shaped states).
    pub imu: Option<ImuReading>,
    /// Force of the ground on each sole, in the sole link's axes
    /// (hardware-shaped states; collision model order).
    pub feet: [[f64; 3]; MAX_FEET],
    /// Moment of the ground on each sole about its centre, in the same
    /// axes (the estimator's centres of pressure).
    pub foot_torques: [[f64; 3]; MAX_FEET],
}

impl StateSample {
    pub(crate) fn new(nq: usize, nv: usize) -> Self {
        StateSample {
            stamp: 0.0,
            nq,
            nv,
            q: [0.0; MAX_NV + 1],
            v: [0.0; MAX_NV],
            wrenches: [None; MAX_FORCE_SENSORS],
            base_given: true,
            rates_given: true,
            imu: None,
            feet: [[0.0; 3]; MAX_FEET],
            foot_torques: [[0.0; 3]; MAX_FEET],
        }
    }
    pub(crate) fn set(&mut self, stamp: f64, q: &[f64], v: &[f64]) {
        self.stamp = stamp;
        self.q[..self.nq].copy_from_slice(&q[..self.nq]);
        self.v[..self.nv].copy_from_slice(&v[..self.nv]);
        self.base_given = true;
        self.rates_given = true;
    }
    /// A hardware-shaped state: the joints (`q[7..]`) and, if given, their
    /// rates (`v[6..]`, else zero); the base is left to the estimator.
    pub(crate) fn set_joints(&mut self, stamp: f64, joints: &[f64], rates: Option<&[f64]>) {
        self.stamp = stamp;
        self.q[7..self.nq].copy_from_slice(joints);
        match rates {
            Some(r) => self.v[6..self.nv].copy_from_slice(r),
            None => self.v[6..self.nv].fill(0.0),
        }
        self.base_given = false;
        self.rates_given = rates.is_some();
    }
    /// `q`.
    pub fn q(&self) -> &[f64] {
        &self.q[..self.nq]
    }
    /// `v`.
    pub fn v(&self) -> &[f64] {
        &self.v[..self.nv]
    }
}

/// A task's or posture's goal as the loop set it, fixed size.
#[derive(Clone, Copy, Debug)]
pub struct HeldGoal {
    /// Frame point or centre of mass (m).
    pub position: Option<[f64; 3]>,
    /// Unit quaternion `[x, y, z, w]`.
    pub orientation: Option<[f64; 4]>,
    /// Posture: how many joints `posture` holds (0: none).
    pub joints: usize,
    /// Posture: `posture[..joints]`.
    pub posture: [f64; MAX_NV],
    /// The force goal, when the loop set it (a task whose force sensor
    /// failed holds with none).
    pub force: Option<[f64; 6]>,
}

impl HeldGoal {
    /// The goal of `p`: the fields its kind has (position, orientation,
    /// posture), none for a support or a constraint.
    pub(crate) fn of(p: &Primitive) -> Option<Self> {
        let k = &p.kind;
        if !(k.takes_position_goal() || k.takes_orientation_goal() || k.takes_posture_goal()) {
            return None;
        }
        let mut held = HeldGoal {
            position: k.takes_position_goal().then(|| p.goal_position()),
            orientation: k.takes_orientation_goal().then(|| p.goal_orientation()),
            joints: 0,
            posture: [0.0; MAX_NV],
            force: None,
        };
        if k.takes_posture_goal() {
            let posture = p.goal_posture();
            held.joints = posture.len();
            held.posture[..posture.len()].copy_from_slice(posture);
        }
        Some(held)
    }

    /// The posture goal, if it has one.
    pub fn posture(&self) -> Option<&[f64]> {
        (self.joints > 0).then(|| &self.posture[..self.joints])
    }
}

/// One command to the robot, fixed size.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CommandOut {
    /// The loop cycle that computed it.
    pub cycle: u64,
    pub stamp: f64,
    pub damping: bool,
    pub n: usize,
    pub tau: [f64; MAX_NV],
}

/// A Jacobian and effective-mass read-out, loaned into the loop and filled.
#[derive(Debug)]
pub(crate) struct ReadBuf {
    pub id: u64,
    pub generation: u64,
    pub index: usize,
    /// Whether the loop filled it (false: the behaviour changed meanwhile).
    pub filled: bool,
    pub stamp: f64,
    pub rows: usize,
    pub nv: usize,
    pub jacobian: Vec<f64>,
    pub prioritized: Vec<f64>,
    pub lambda: Vec<f64>,
    pub lambda_star: Vec<f64>,
}

impl ReadBuf {
    pub(crate) fn new(nv: usize) -> Self {
        ReadBuf {
            id: 0,
            generation: 0,
            index: 0,
            filled: false,
            stamp: 0.0,
            rows: 0,
            nv,
            jacobian: vec![0.0; MAX_LEVEL_ROWS * nv],
            prioritized: vec![0.0; MAX_LEVEL_ROWS * nv],
            lambda: vec![0.0; MAX_LEVEL_ROWS * MAX_LEVEL_ROWS],
            lambda_star: vec![0.0; MAX_LEVEL_ROWS * MAX_LEVEL_ROWS],
        }
    }
}

/// An input on the reserved lane: behaviours, obstacles, read-outs and
/// policy actions. Goals and gains do not use it (they have latest-value
/// slots), so a flood of them cannot fill it.
// Ring slots are fixed-size values: boxing the large variants would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Input {
    /// The world obstacles (controller and in-process simulator): input
    /// `seq` of the host ([`NO_SEQ`] for a behaviour's own obstacles, which
    /// come with it).
    Obstacles {
        shapes: [Shape; MAX_OBSTACLES],
        /// Their linear velocities (m/s, world) where given; the loop
        /// estimates the others ([`super::moving`]).
        velocities: [Option<Vec3>; MAX_OBSTACLES],
        /// Their angular velocities (rad/s, world axes; zero where none
        /// was given).
        angular_velocities: [Vec3; MAX_OBSTACLES],
        n: usize,
        seq: u64,
    },
    /// A built hierarchy to blend in.
    Behaviour(Box<Built>),
    /// A read-out request.
    Read(Box<ReadBuf>),
    /// A policy action's goals, applied together in one cycle.
    Action(Box<Action>),
}

/// What the loop hands back to be freed (or answered) off the loop.
#[derive(Debug)]
pub(crate) enum Back {
    /// A retired hierarchy (or a blend-in replaced before it finished).
    Behaviour(Box<Built>),
    /// A filled read-out.
    Read(Box<ReadBuf>),
    /// An applied action.
    Action(Box<Action>),
    /// A goal taken from its slot.
    Goal(Box<GoalValue>),
    /// Gains taken from their slot.
    Gains(Box<GainsValue>),
}

/// The sequence number of an input that the host did not accept on its
/// own (a behaviour's obstacles, the first behaviour).
pub(crate) const NO_SEQ: u64 = u64::MAX;

/// What a cycle consumed, for the recording (`--record`): the host numbers
/// every input it accepts, and the loop says at which cycle it consumed
/// which (the boxes carry their numbers, and are freed by the recorder).
// Ring slots are fixed-size values: boxing the state would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub(crate) enum Consumed {
    /// The robot state the cycle ran on.
    State(StateSample),
    /// A goal, gains or action box, with the inputs merged into it.
    Back(Back),
    /// Input `seq` (obstacles, a behaviour).
    Seq(u64),
    /// The shutdown ramp began.
    Shutdown,
}

/// One [`Consumed`] and its cycle.
#[derive(Debug)]
pub(crate) struct Tap {
    pub cycle: u64,
    pub consumed: Consumed,
}

/// The goals of one `strata/<robot>/actions` query, validated off the loop
/// against behaviour `generation`.
#[derive(Debug)]
pub(crate) struct Action {
    pub generation: u64,
    /// (primitive index, goal, continuous).
    pub goals: Vec<(usize, Goal, bool)>,
    pub received: Instant,
    /// The host's numbers of the action and of the slot goals merged into it.
    pub seqs: Vec<u64>,
}

/// Events seen by the loop; the host names them.
#[derive(Clone, Copy, Debug)]
pub(crate) enum LoopEvent {
    Feasibility {
        generation: u64,
        index: usize,
        feasible: bool,
        margin: f64,
        stamp: f64,
    },
    Activation {
        generation: u64,
        index: usize,
        active: bool,
        stamp: f64,
    },
    GoalWatchdog {
        generation: u64,
        index: usize,
        silence: f64,
        stamp: f64,
    },
    StateWatchdog {
        silence: f64,
        stamp: f64,
    },
    StateResumed {
        stamp: f64,
    },
    DeadlineMiss {
        cycle: u64,
        overrun_ns: u64,
        stamp: f64,
    },
    CycleFailed {
        error: CycleError,
        stamp: f64,
    },
    /// The base estimator met a fault (reported when it begins).
    Estimation {
        fault: Fault,
        stamp: f64,
    },
    /// A task's force sensor gave no usable reading: it holds.
    SensorFault {
        generation: u64,
        index: usize,
        fault: SensorFault,
        stamp: f64,
    },
    /// An action for a behaviour that is no longer running was ignored.
    Stale {
        generation: u64,
        index: usize,
    },
}

/// An output of the loop and the cycle that produced it.
#[derive(Clone, Debug)]
pub(crate) struct Out {
    pub cycle: u64,
    pub output: Output,
}

/// An output of the loop.
// Ring slots are fixed-size values: boxing the large variants would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub(crate) enum Output {
    Primitive {
        generation: u64,
        index: usize,
        stamp: f64,
        state: PrimitiveState,
    },
    /// Goals the loop set itself, for the host's listing: after a
    /// hierarchy's first cycle the goals it tracks (`unset_only`: those the
    /// behaviour and the goals so far left unset hold the first state), or
    /// the goal watchdog's hold (replacing the goal).
    Held {
        generation: u64,
        index: usize,
        goal: HeldGoal,
        unset_only: bool,
    },
    Event(LoopEvent),
    Stats(crate::LoopStats),
    Robot(StateSample),
}
