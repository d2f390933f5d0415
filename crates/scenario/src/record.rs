//! The per-sample hook: what a scenario reports at every control cycle, for
//! a logger (Rerun, CSV) that the caller plugs in.

use strata_control::Shape;

/// One operational task (or the centre of mass) at one cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSample {
    /// Primitive name (`right_hand`, `com`).
    pub name: String,
    /// Goal position (m, world): frame point or CoM.
    pub goal: [f64; 3],
    /// Current position of the controlled point (m, world).
    pub position: [f64; 3],
    /// Task error norm as the controller reports it (m or rad).
    pub error: f64,
    /// Feasibility flag.
    pub feasible: bool,
    /// Feasibility margin (smallest normalised eigenvalue of `Lambda*^-1`).
    pub margin: f64,
}

/// The effective masses of one operational task (paper Eq. 7): the
/// unconstrained `Lambda = (J A^-1 J^T)^-1` and the prioritized
/// `Lambda* = (J_{k|prev} A^-1 J_{k|prev}^T)^+` under the supports and the
/// constraints, `rows x rows` row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectiveMassSample {
    /// Primitive name.
    pub name: String,
    /// Number of task rows.
    pub rows: usize,
    /// `Lambda` (kg for linear rows).
    pub lambda: Vec<f64>,
    /// `Lambda*`.
    pub lambda_star: Vec<f64>,
}

/// A constraint (joint limits, obstacles, self-collision) at one cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintSample {
    /// Primitive name.
    pub name: String,
    /// Whether any of its rows is active.
    pub active: bool,
    /// Its smallest distance (m, or rad for joint limits) as the controller sees it.
    pub distance: f64,
    /// Active rows.
    pub rows: usize,
    /// Feasibility margin.
    pub margin: f64,
}

/// A support's contact wrench at one cycle: what the controller planned and
/// what the simulated contact delivered.
#[derive(Clone, Debug, PartialEq)]
pub struct SupportSample {
    /// Primitive (and sole) name.
    pub name: String,
    /// Planned wrench (world axes, force then torque, N and N m).
    pub planned: [f64; 6],
    /// Measured sole force (world axes, N).
    pub measured_force: [f64; 3],
}

/// Everything a scenario knows at one control cycle.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Sample {
    /// Simulated time (s).
    pub time: f64,
    /// Configuration (nq: base position, base quaternion x y z w, joints).
    pub q: Vec<f64>,
    /// Operational tasks and the CoM.
    pub tasks: Vec<TaskSample>,
    /// Constraints.
    pub constraints: Vec<ConstraintSample>,
    /// World obstacles the controller avoids.
    pub obstacles: Vec<Shape>,
    /// Supports.
    pub supports: Vec<SupportSample>,
    /// Effective masses of the operational tasks.
    pub effective_masses: Vec<EffectiveMassSample>,
}

/// Receives every sample of a run, in time order, synchronously from the
/// scenario's loop (so it should be quick). The sample's buffers are reused
/// between calls: copy what you keep.
pub trait Recorder {
    /// One control cycle.
    fn record(&mut self, sample: &Sample);
}

impl<F: FnMut(&Sample)> Recorder for F {
    fn record(&mut self, sample: &Sample) {
        self(sample)
    }
}
