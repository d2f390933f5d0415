//! The prioritized whole-body controller: levels of primitives, projections,
//! feasibility, torques.
//!
//! # How the cycle computes (see the crate docs for the notation)
//!
//! With the tree-sparse factor `A = R^T R` (`R = D^{1/2} L`), every Jacobian
//! row `j` is whitened, `ĵ = R^-T j^T`, so that `J A^-1 J^T = Ĵ Ĵ^T` and the
//! dynamically consistent projections of the paper become orthogonal
//! projections in whitened coordinates. The unknown is the whitened
//! acceleration `u = R qdd`; a task's acceleration is `xdd = Ĵ u + Jdot v`.
//! Levels are solved in order: level `k`'s rows are projected onto the
//! complement of every higher level (`Ĵ_{k|prev} = Ĵ_k P_prev`, Eq. 4, 5, 25),
//! their Gram matrix is the prioritized inverse inertia
//! `Lambda*_{k|prev}^-1 = Ĵ_{k|prev} Ĵ_{k|prev}^T` (Eq. 7), whose eigenvalues are
//! the feasibility monitor, and the level adds the minimum-norm correction
//! that makes its rows reach `F*` in its feasible directions. Supports come
//! first with `F* = 0` (contacts do not accelerate, Eq. 22). The torques then
//! follow by inverse dynamics of `qdd = R^-1 u`:
//! `A qdd + b + g = R^T u + b + g = U^T Gamma + J_s^T f_s`, whose six base
//! rows fix the support forces' resultant and whose actuated rows give
//! `Gamma` (Eq. 21). Among the support-force distributions that realise the
//! same motion (internal forces between feet), the one of least torque norm
//! is chosen, subject to the contact inequalities (unilaterality, friction
//! pyramid, centre of pressure) when the internal forces can satisfy them
//! (see `contact`). This equals the paper's `Gamma = sum J*^T (Lambda* F* + mu* + p*)`
//! up to those internal forces, with `mu*` and `p*` compensated exactly.
//!
//! Postures are the exception to the whitened metric: a posture's desired
//! joint-acceleration change is projected onto the null space of every
//! higher level's directions *in joint space* (their images `R^T q`), so
//! that each free joint tracks its own goal; in the kinetic-energy metric
//! light links (fingers) would absorb the error. Either projection leaves
//! the higher levels' accelerations untouched.
//!
//! Whitened rows and basis vectors vanish past their last non-zero DoF (a
//! foot's rows only involve the base and that leg), and every product works
//! on that prefix.
//!
//! # Model, data and stages
//!
//! As Pinocchio splits `Model` and `Data`, a [`Controller`] holds a
//! `HierarchyModel` (`hierarchy/model.rs`: built once by `build.rs` from the
//! spec, read by the cycle) and a `HierarchyData` (`hierarchy/data.rs`:
//! every buffer the cycle writes, allocated at build time, one meaning per
//! buffer). Every stage is a function over the pieces it reads and writes,
//! one module each under `hierarchy/`, run in the order of `cycle.rs`:
//! `goals`, `activation`, `rows` (with the control laws of `laws`),
//! `whiten`, `project`, `readout`, `gram`, `feasibility`, `solve`, `basis`,
//! `postures`, `torques`. Building uses `resolve` and `validate`; the
//! numerical tolerances are named in `tolerances`.

mod activation;
mod basis;
mod build;
mod cycle;
mod data;
mod feasibility;
mod goals;
mod gram;
mod laws;
mod model;
mod postures;
mod project;
mod readout;
mod resolve;
mod rows;
mod solve;
mod tolerances;
mod torques;
mod validate;
mod whiten;

use std::sync::Arc;

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, Model, RobotCollision};

use crate::bounds::{Bounds, DEFAULT_PERIOD};
use crate::error::{ControlError, CycleError};
use crate::geometry::Shape;
use crate::probe::CycleProbe;
use crate::spec::{Category, Gains, Goal, HierarchySpec, Law, Options, PrimitiveKind};
pub(crate) use data::HierarchyData;
use data::{Blend, ConstraintRow, RowsReadout};
use goals::apply_goal;
pub(crate) use model::{HierarchyModel, Resolved};
use strata_model::dense::MAX_DIM;
use validate::check_gains;

/// Most world obstacles the controller tracks at once.
pub const MAX_OBSTACLES: usize = 8;
/// Most rows of one level (the eigen-solver's limit).
pub const MAX_LEVEL_ROWS: usize = MAX_DIM;

/// What a primitive reports after each cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveState {
    /// Operating coordinates of the controlled rows (task rows; posture:
    /// empty; constraints: the smallest distance in `x[0]`).
    pub x: [f64; 6],
    /// Their velocities `J v`.
    pub xdot: [f64; 6],
    /// Number of rows this cycle.
    pub rows: usize,
    /// The task-space force it commands, `Lambda* (F* - ...)` (N, N m).
    pub force: [f64; 6],
    /// Constraints: whether any row is active; others: whether enabled.
    pub active: bool,
    /// Whether the primitive is feasible (with hysteresis).
    pub feasible: bool,
    /// Feasibility margin: smallest eigenvalue of the prioritized inverse
    /// inertia, rows scaled by their block's largest unprioritized diagonal
    /// (1 for an unconstrained, well-conditioned task; 0 when singular). For
    /// supports: the smallest normalised slack of unilaterality, friction and
    /// centre of pressure.
    pub margin: f64,
    /// Number of directions discarded as infeasible.
    pub discarded: usize,
    /// Constraints: rows in the level that the lower levels have released
    /// (they pull away from the limit): blending out, or held at zero weight.
    pub released: usize,
    /// Blend weight in [0, 1].
    pub activation: f64,
    /// Supports: contact wrench at the contact point (world axes, N and N m).
    pub wrench: [f64; 6],
    /// Task error norm (m, rad, or joint-space rad for postures).
    pub error: f64,
    /// The desired task acceleration `F*` of each row from the control law.
    pub fstar: [f64; 6],
    /// Constraints: the rate of change of the distance of the closest row
    /// with a row in the level this cycle (m/s, rad/s; negative while it
    /// approaches its limit), the rate the constraint law damps: for an
    /// obstacle, the robot point's velocity less the obstacle's material
    /// point's, along the normal. 0 when no row is live.
    pub distance_rate: f64,
}

impl PrimitiveState {
    fn new() -> Self {
        PrimitiveState {
            x: [0.0; 6],
            xdot: [0.0; 6],
            rows: 0,
            force: [0.0; 6],
            active: false,
            feasible: true,
            margin: 1.0,
            discarded: 0,
            released: 0,
            activation: 0.0,
            wrench: [0.0; 6],
            error: 0.0,
            fstar: [0.0; 6],
            distance_rate: 0.0,
        }
    }
}

/// A control primitive inside a built hierarchy.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Name.
    pub name: String,
    /// What it controls, as specified.
    pub kind: PrimitiveKind,
    /// Its level index.
    pub level: usize,
    /// Control law.
    pub law: Law,
    /// Current gains.
    pub gains: Gains,
    /// Last cycle's readouts.
    pub state: PrimitiveState,
    blend: Blend,
    /// Constraints: the state of each row (joint limits: one per limit
    /// side; obstacles: `MAX_OBSTACLES` per capsule; self-collision: one
    /// per pair), in the order of the primitive's [`Resolved`] rows.
    rows: Vec<ConstraintRow>,
    goal_position: Vec3,
    goal_orientation: Mat3,
    goal_velocity: [f64; 6],
    goal_acceleration: [f64; 6],
    goal_force: [f64; 6],
    measured_force: [f64; 6],
    goal_posture: Vec<f64>,
    has_goal_position: bool,
    has_goal_orientation: bool,
    has_goal_posture: bool,
    row_start: usize,
    row_count: usize,
    /// Last cycle's eigenvector of the smallest feasibility eigenvalue.
    min_vector: [f64; 6],
    /// Last cycle's rows, for [`Controller::jacobians`] and
    /// [`Controller::effective_masses`].
    readout: RowsReadout,
}

/// A primitive's Jacobians from the last cycle, `rows x nv` row-major, in
/// the model's DoF order (`Model::dof_names`).
#[derive(Clone, Copy, Debug)]
pub struct PrimitiveJacobians<'a> {
    /// Number of rows.
    pub rows: usize,
    /// `J`: the task Jacobian (world axes, linear rows first).
    pub jacobian: &'a [f64],
    /// `J_{k|prev}`: the prioritized Jacobian, `J` in the dynamically
    /// consistent null space of every higher level (Eq. 4, 5, 25); its
    /// `J A^-1 J^T` is `Lambda*^-1`.
    pub prioritized: &'a [f64],
    /// `Jdot v` per row.
    pub drift: &'a [f64],
}

impl Primitive {
    /// The desired position (frame point or CoM).
    pub fn goal_position(&self) -> [f64; 3] {
        self.goal_position.0
    }
    /// The desired orientation as a quaternion `[x, y, z, w]`.
    pub fn goal_orientation(&self) -> [f64; 4] {
        self.goal_orientation.to_quaternion()
    }
    /// The desired force of a hybrid task's force rows (world axes).
    pub fn goal_force(&self) -> [f64; 6] {
        self.goal_force
    }
    /// The measured interaction force `f_int` last written (world axes).
    pub fn measured_force(&self) -> [f64; 6] {
        self.measured_force
    }
    /// The posture's optimal joint values.
    pub fn goal_posture(&self) -> &[f64] {
        &self.goal_posture
    }
    /// Whether its position goal is set: given (by the behaviour or a
    /// goal), or held from the state of the first cycle.
    pub fn has_goal_position(&self) -> bool {
        self.has_goal_position
    }
    /// Whether its orientation goal is set (as [`Self::has_goal_position`]).
    pub fn has_goal_orientation(&self) -> bool {
        self.has_goal_orientation
    }
    /// Whether its posture goal is set (as [`Self::has_goal_position`]).
    pub fn has_goal_posture(&self) -> bool {
        self.has_goal_posture
    }
    /// Whether the primitive is enabled (its blend target).
    pub fn enabled(&self) -> bool {
        self.blend.target
    }
}

/// The result of a cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleOutput {
    /// Actuated joint torques `Gamma` (n_actuated), in model DoF order after the base.
    pub torque: Vec<f64>,
    /// Whether any torque hit its effort limit.
    pub saturated: bool,
    /// Joint accelerations the hierarchy commands (nv).
    pub qdd: Vec<f64>,
    /// Generalized force `A qdd + b + g` (nv).
    pub generalized_force: Vec<f64>,
    /// Implied support reaction forces, stacked per support row.
    pub support_forces: Vec<f64>,
    /// Whether a floating robot had no active support this cycle.
    pub unsupported: bool,
}

/// A feasibility flip of one primitive, reported by [`Controller::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeasibilityFlip {
    /// Primitive index.
    pub primitive: usize,
    /// New flag.
    pub feasible: bool,
    /// Margin at the flip.
    pub margin: f64,
}

/// A constraint activation change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivationChange {
    /// Primitive index.
    pub primitive: usize,
    /// New state.
    pub active: bool,
}

/// Events of the last cycle (preallocated, cleared each cycle).
#[derive(Debug, Default)]
pub struct CycleEvents {
    /// Feasibility flips.
    pub feasibility: Vec<FeasibilityFlip>,
    /// Constraint activations and releases.
    pub activations: Vec<ActivationChange>,
}

/// At most this many feasibility flips and this many activation changes
/// are reported per cycle (the buffers are preallocated; more are dropped).
pub const MAX_CYCLE_EVENTS: usize = 64;

impl CycleEvents {
    fn preallocated() -> Self {
        CycleEvents {
            feasibility: Vec::with_capacity(MAX_CYCLE_EVENTS),
            activations: Vec::with_capacity(MAX_CYCLE_EVENTS),
        }
    }
}

impl Clone for CycleEvents {
    /// Keeps the preallocated capacity (a derived clone would not, and the
    /// cycle, which never grows a buffer, would then report nothing).
    fn clone(&self) -> Self {
        let mut events = CycleEvents::preallocated();
        events.feasibility.extend_from_slice(&self.feasibility);
        events.activations.extend_from_slice(&self.activations);
        events
    }
}

/// The prioritized whole-body controller for one robot.
///
/// Build it once from a [`HierarchySpec`] (validation and every allocation
/// happen here); then call [`Controller::update`] every cycle. Goals and
/// gains change between cycles through [`Controller::set_goal`] and
/// [`Controller::set_gains`] without rebuilding. Gains and goals are
/// checked against the robot's [`Bounds`] at the loop period
/// ([`DEFAULT_PERIOD`], 1 ms, until [`Controller::set_period`]).
#[derive(Clone, Debug)]
pub struct Controller {
    /// What is built once from the spec.
    model: HierarchyModel,
    /// What the cycle writes.
    data: HierarchyData,
    /// The bounds of gains and goals at the loop period.
    bounds: Bounds,
}

impl Controller {
    /// Builds and validates a hierarchy for `model`. `collision` is needed by
    /// obstacle, self-collision and foot primitives. Gains must give a
    /// stable loop at [`DEFAULT_PERIOD`] and goals keep the model's caps
    /// ([`Bounds`]); an infinite `max_force` becomes the force cap.
    pub fn new(
        model: Arc<Model>,
        collision: Option<&RobotCollision>,
        spec: &HierarchySpec,
    ) -> Result<Controller, ControlError> {
        let bounds = Bounds::new(&model, DEFAULT_PERIOD)?;
        let (model, data) = build::build(model, collision, spec, &bounds)?;
        Ok(Controller {
            model,
            data,
            bounds,
        })
    }

    /// The bounds gains and goals are checked against.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The loop period the gains must be stable at (s).
    pub fn period(&self) -> f64 {
        self.bounds.period
    }

    /// Sets the loop period (s, finite and > 0; `1 / rate`) that gains are
    /// checked against, after checking every primitive's current gains at
    /// it: on a refusal (the first unstable primitive, with its bound)
    /// nothing changes. Not for the cycle: call it once after building, or
    /// when the rate changes.
    pub fn set_period(&mut self, period: f64) -> Result<(), ControlError> {
        let bounds = self.bounds.at_period(period)?;
        for p in &self.data.primitives {
            check_gains(&p.name, &p.law, &p.gains, &bounds)?;
        }
        self.bounds = bounds;
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model.robot
    }
    /// Every primitive, in level order.
    pub fn primitives(&self) -> &[Primitive] {
        &self.data.primitives
    }
    /// A primitive's index by name.
    pub fn primitive_index(&self, name: &str) -> Option<usize> {
        self.data.primitives.iter().position(|p| p.name == name)
    }
    /// A primitive's index by name, or [`ControlError::UnknownPrimitive`].
    fn known_primitive(&self, name: &str) -> Result<usize, ControlError> {
        self.primitive_index(name)
            .ok_or_else(|| ControlError::UnknownPrimitive {
                name: name.to_string(),
            })
    }
    /// A primitive by name.
    pub fn primitive(&self, name: &str) -> Option<&Primitive> {
        self.data.primitives.iter().find(|p| p.name == name)
    }
    /// Names and categories of the levels, highest priority first.
    pub fn levels(&self) -> impl Iterator<Item = (&str, Category)> {
        self.model
            .levels
            .iter()
            .filter(|l| !l.sub)
            .map(|l| (l.name.as_str(), l.category))
    }
    /// The kinematics and dynamics workspace of the last cycle.
    pub fn data(&self) -> &Data {
        &self.data.dynamics
    }
    /// Last cycle's output.
    pub fn output(&self) -> &CycleOutput {
        &self.data.output
    }
    /// Last cycle's events.
    pub fn events(&self) -> &CycleEvents {
        &self.data.events
    }
    /// Options.
    pub fn options(&self) -> &Options {
        &self.model.options
    }

    /// The Jacobians of primitive `index` from the last cycle.
    pub fn jacobians(&self, index: usize) -> PrimitiveJacobians<'_> {
        readout::jacobians(&self.data.primitives[index].readout, self.model.robot.nv)
    }

    /// The effective masses of primitive `index` from the last cycle:
    /// `Lambda = (J A^-1 J^T)^-1` (unconstrained) and the prioritized
    /// `Lambda* = (J_{k|prev} A^-1 J_{k|prev}^T)^+` (Eq. 7; the pseudo-inverse
    /// drops directions below `1e-12` of the largest), each `rows x rows`
    /// row-major into the caller's buffers (at least `rows^2` long). Returns
    /// `rows`. Allocation-free.
    pub fn effective_masses(
        &self,
        index: usize,
        lambda: &mut [f64],
        lambda_star: &mut [f64],
    ) -> usize {
        readout::effective_masses(
            &self.data.primitives[index].readout,
            self.model.robot.nv,
            lambda,
            lambda_star,
        )
    }

    /// Writes a goal (validated; unknown fields for the kind are errors,
    /// magnitudes beyond the [`Bounds`] too).
    pub fn set_goal(&mut self, name: &str, goal: &Goal) -> Result<(), ControlError> {
        let i = self.known_primitive(name)?;
        apply_goal(
            &self.model.robot,
            &self.model.limits,
            &self.bounds,
            &mut self.data.primitives[i],
            &self.model.resolved[i],
            goal,
        )
    }

    /// Writes gains (validated: in range and stable at the loop period,
    /// see [`Bounds`]; an infinite `max_force` becomes the force cap).
    pub fn set_gains(&mut self, name: &str, gains: &Gains) -> Result<(), ControlError> {
        let i = self.known_primitive(name)?;
        let p = &mut self.data.primitives[i];
        p.gains = check_gains(&p.name, &p.law, gains, &self.bounds)?;
        Ok(())
    }

    /// Changes a task's control law between cycles (its gains are checked
    /// again under the new law, see [`Bounds`]). The rows stay the same;
    /// from the next cycle they follow the new law: a hybrid task switched
    /// to [`Law::Pd`] holds its goal along its former force rows, which is
    /// how [`crate::force::ForceBinding`] falls back when its sensor fails.
    pub fn set_law(&mut self, name: &str, law: Law) -> Result<(), ControlError> {
        let i = self.known_primitive(name)?;
        let p = &mut self.data.primitives[i];
        p.gains = check_gains(&p.name, &law, &p.gains, &self.bounds)?;
        p.law = law;
        Ok(())
    }

    /// Enables or disables a primitive; it blends in or out over the blend time.
    pub fn set_enabled(&mut self, name: &str, enabled: bool) -> Result<(), ControlError> {
        let i = self.known_primitive(name)?;
        self.data.primitives[i].blend.target = enabled;
        Ok(())
    }

    /// Replaces the world obstacles (at most [`MAX_OBSTACLES`]); velocities
    /// are optional (zero when absent), linear only: the obstacles do not
    /// turn ([`Controller::set_moving_obstacles`] with no angular
    /// velocities).
    pub fn set_obstacles(
        &mut self,
        obstacles: &[Shape],
        velocities: &[Vec3],
    ) -> Result<(), ControlError> {
        self.set_moving_obstacles(obstacles, velocities, &[])
    }

    /// Replaces the world obstacles (at most [`MAX_OBSTACLES`]) with their
    /// rigid motion: `linear[i]` the velocity of obstacle `i`'s reference
    /// point ([`crate::geometry::reference_point`]: a sphere's or box's
    /// centre, a capsule's midpoint; m/s, world) and `angular[i]` its
    /// angular velocity about that point (rad/s, world axes). Either slice
    /// may be empty (zero for every obstacle), or else has one entry per
    /// obstacle; speeds are within the robot's velocity caps
    /// ([`Bounds::velocity`], [`Bounds::angular_velocity`]). The obstacle
    /// rows' distance rate takes the velocity of the obstacle's material
    /// point at its closest point,
    /// [`crate::geometry::obstacle_normal_velocity`]; the obstacle's
    /// acceleration (a turning one's centripetal) is not modelled. Nothing
    /// changes on a refusal.
    pub fn set_moving_obstacles(
        &mut self,
        obstacles: &[Shape],
        linear: &[Vec3],
        angular: &[Vec3],
    ) -> Result<(), ControlError> {
        if obstacles.len() > MAX_OBSTACLES {
            return Err(ControlError::OutOfRange {
                primitive: "obstacles".into(),
                field: "count",
                reason: format!("at most {MAX_OBSTACLES} obstacles"),
            });
        }
        if let Some(i) = obstacles.iter().position(|s| !s.is_valid()) {
            return Err(ControlError::OutOfRange {
                primitive: "obstacles".into(),
                field: "shape",
                reason: format!("obstacle {i} has a non-finite or negative size"),
            });
        }
        if let Some((i, (field, why))) = obstacles
            .iter()
            .enumerate()
            .find_map(|(i, s)| crate::bounds::obstacle_out_of_bounds(s).map(|e| (i, e)))
        {
            return Err(ControlError::OutOfRange {
                primitive: "obstacles".into(),
                field: "shape",
                reason: format!("obstacle {i}: {field}: {why}"),
            });
        }
        check_obstacle_velocities(
            linear,
            obstacles.len(),
            ("velocity", "velocities", "m/s", self.bounds.velocity),
        )?;
        check_obstacle_velocities(
            angular,
            obstacles.len(),
            (
                "angular_velocity",
                "angular_velocities",
                "rad/s",
                self.bounds.angular_velocity,
            ),
        )?;
        self.data.obstacles.clear();
        self.data.obstacles.extend_from_slice(obstacles);
        self.data.obstacle_velocity.clear();
        self.data.obstacle_angular_velocity.clear();
        for i in 0..obstacles.len() {
            self.data
                .obstacle_velocity
                .push(linear.get(i).copied().unwrap_or(Vec3::ZERO));
            self.data
                .obstacle_angular_velocity
                .push(angular.get(i).copied().unwrap_or(Vec3::ZERO));
        }
        Ok(())
    }

    /// The world obstacles.
    pub fn obstacles(&self) -> &[Shape] {
        &self.data.obstacles
    }

    /// The world obstacles' linear velocities (m/s, world: their reference
    /// points'), one per obstacle.
    pub fn obstacle_velocities(&self) -> &[Vec3] {
        &self.data.obstacle_velocity
    }

    /// The world obstacles' angular velocities (rad/s, world axes, about
    /// their reference points), one per obstacle.
    pub fn obstacle_angular_velocities(&self) -> &[Vec3] {
        &self.data.obstacle_angular_velocity
    }

    /// Runs one control cycle at state `(q, v)` advancing blends by `dt`.
    /// Allocation-free. On error the caller should hold safely.
    pub fn update(&mut self, q: &[f64], v: &[f64], dt: f64) -> Result<&CycleOutput, CycleError> {
        self.update_probed(q, v, dt, &mut ())
    }

    /// [`Controller::update`], telling `probe` each time the cycle moves
    /// from one [`CyclePhase`](crate::CyclePhase) to the next (for profiling; the result is the
    /// same). The cycle starts in [`crate::CyclePhase::Dynamics`] and ends in
    /// [`crate::CyclePhase::Projections`].
    pub fn update_probed(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        probe: &mut dyn CycleProbe,
    ) -> Result<&CycleOutput, CycleError> {
        cycle::run(&self.model, &mut self.data, q, v, dt, probe)?;
        Ok(&self.data.output)
    }
}

/// Checks one kind of obstacle velocity, `(field, list, unit, cap)`: each
/// finite and at most `cap`, and none or one per obstacle.
fn check_obstacle_velocities(
    velocities: &[Vec3],
    obstacles: usize,
    (field, list, unit, cap): (&'static str, &'static str, &str, f64),
) -> Result<(), ControlError> {
    if let Some(i) = velocities.iter().position(|v| !v.is_finite()) {
        return Err(ControlError::NonFinite {
            primitive: format!("obstacle {i}"),
            field,
        });
    }
    if let Some((i, v)) = velocities.iter().enumerate().find(|(_, v)| v.norm() > cap) {
        return Err(ControlError::OutOfRange {
            primitive: format!("obstacle {i}"),
            field,
            reason: format!(
                "{} {unit} is beyond the robot's {} cap of {cap} {unit}",
                v.norm(),
                field.replace('_', " ")
            ),
        });
    }
    if !velocities.is_empty() && velocities.len() != obstacles {
        return Err(ControlError::WrongSize {
            primitive: "obstacles".into(),
            field: list,
            got: velocities.len(),
            expected: obstacles,
        });
    }
    Ok(())
}
