//! Stage markers of a control cycle, for profiling: a [`CycleProbe`] passed
//! to [`crate::Controller::update_probed`] is told each time the cycle moves
//! from one stage to the next (a handful of calls per cycle), so that a
//! benchmark can split the cycle's time without timers inside the
//! controller. [`crate::Controller::update`] passes a probe that does nothing.

/// A stage of the control cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CyclePhase {
    /// The model update: kinematics, `A` and its factor, `b + g`, drift
    /// accelerations, centre of mass.
    Dynamics,
    /// Primitive rows, whitening, projections, level solves, postures and
    /// inverse dynamics: everything not in another stage.
    Projections,
    /// The feasibility monitor and the eigen-decompositions: each
    /// primitive's margin (Cholesky test, inverse iteration or
    /// eigen-decomposition of its block) and a level's filtered solve when
    /// its inverse inertia has directions below the discard threshold
    /// (including the eigen-decomposition of rows in transit).
    Feasibility,
    /// The least-torque support forces and their contact inequalities.
    SupportForces,
}

/// Receives the stage changes of a cycle.
pub trait CycleProbe {
    /// The cycle enters `phase` (and leaves the previous one).
    fn enter(&mut self, phase: CyclePhase);
}

/// The probe of [`crate::Controller::update`]: ignores every stage change.
impl CycleProbe for () {
    #[inline(always)]
    fn enter(&mut self, _phase: CyclePhase) {}
}
