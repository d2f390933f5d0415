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

use std::sync::Arc;

use strata_model::dense;
use strata_model::dense::{MAX_DIM, symmetric_eigen};
use strata_model::spatial::{Mat3, Se3, Vec3};
use strata_model::{
    BodyId, Data, FrameId, JointKind, Model, Reference, RobotCollision, cholesky_r_mul,
    cholesky_r_solve, cholesky_rt_mul, cholesky_rt_solve, frame_classical_acceleration,
    frame_jacobian, point_classical_acceleration, point_jacobian_row, update_dynamics,
};

use crate::contact::ContactRows;
use crate::error::{ControlError, CycleError};
use crate::geometry::{Proximity, Shape, capsule_shape, segment_segment};
use crate::kernels::{dot, dot4, short_dot, sub_scaled_pair};
use crate::probe::{CyclePhase, CycleProbe};
use crate::spec::{Category, Gains, Goal, HierarchySpec, Law, Options, PrimitiveKind};

/// Most world obstacles the controller tracks at once.
pub const MAX_OBSTACLES: usize = 8;
/// Most rows of one level (the eigen-solver's limit).
pub const MAX_LEVEL_ROWS: usize = MAX_DIM;

/// Blend state of a primitive or a constraint row.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Blend {
    target: bool,
    alpha: f64,
}

impl Blend {
    fn new(on: bool) -> Self {
        Blend {
            target: on,
            alpha: if on { 1.0 } else { 0.0 },
        }
    }
    fn step(&mut self, dt: f64, blend_time: f64) {
        let rate = if blend_time > 0.0 {
            dt / blend_time
        } else {
            1.0
        };
        if self.target {
            self.alpha = (self.alpha + rate).min(1.0);
        } else {
            self.alpha = (self.alpha - rate).max(0.0);
        }
    }
    /// Smoothstep of the linear ramp: continuous slope at both ends.
    fn weight(&self) -> f64 {
        let a = self.alpha;
        a * a * (3.0 - 2.0 * a)
    }
    fn live(&self) -> bool {
        self.alpha > 0.0 || self.target
    }
}

/// One distance-type constraint row (a joint-limit side, an obstacle pair,
/// a self-collision pair).
#[derive(Clone, Copy, Debug, PartialEq)]
struct ConstraintRow {
    blend: Blend,
    distance: f64,
    /// Positive when the lower levels would move away from the limit.
    pressure: f64,
    /// Last cycle's desired distance acceleration from the constraint law
    /// (positive while it brakes an approach or pushes back).
    demand: f64,
    /// Row of this cycle's level, when live.
    row: Option<usize>,
    /// Distance rows (obstacles, self-collision): this cycle's closest
    /// points, found once by the activation test and reused for the row.
    proximity: Proximity,
    /// Whether the row has a row in its level (see [`update_row_activation`]).
    engaged: bool,
}

impl ConstraintRow {
    fn new() -> Self {
        ConstraintRow {
            blend: Blend::new(false),
            distance: f64::INFINITY,
            pressure: 0.0,
            demand: 0.0,
            row: None,
            proximity: Proximity {
                distance: f64::INFINITY,
                point_robot: Vec3::ZERO,
                point_other: Vec3::ZERO,
                normal: Vec3::new(0.0, 0.0, 1.0),
            },
            engaged: false,
        }
    }
}

/// Closest points between two of the robot's capsules (in the world):
/// `point_robot` on the first, `point_other` on the second, the normal
/// pointing from the second to the first.
fn capsule_pair_proximity(k1: &CapsuleRef, o1: &Se3, k2: &CapsuleRef, o2: &Se3) -> Proximity {
    let (p1, p2) = segment_segment(
        &o1.act_point(&k1.a),
        &o1.act_point(&k1.b),
        &o2.act_point(&k2.a),
        &o2.act_point(&k2.b),
    );
    let diff = p1 - p2;
    let len = diff.norm();
    let normal = if len > 1e-12 {
        diff.scale(1.0 / len)
    } else {
        Vec3::new(0.0, 0.0, 1.0)
    };
    Proximity {
        distance: len - k1.radius - k2.radius,
        point_robot: p1 - normal.scale(k1.radius),
        point_other: p2 + normal.scale(k2.radius),
        normal,
    }
}

#[derive(Clone, Debug)]
struct LimitRow {
    dof: usize,
    /// +1: the lower limit (distance `q - lower`); -1: the upper limit (`upper - q`).
    side: f64,
    limit: f64,
    state: ConstraintRow,
}

#[derive(Clone, Debug)]
struct CapsuleRef {
    body: BodyId,
    a: Vec3,
    b: Vec3,
    radius: f64,
}

#[derive(Clone, Debug)]
enum Resolved {
    /// Position / orientation / pose of a frame point. `sel[..n]` lists the
    /// controlled rows (0-2 linear, 3-5 angular).
    Frame {
        frame: FrameId,
        body: BodyId,
        offset: Vec3,
        sel: [usize; 6],
        n: usize,
    },
    Com {
        sel: [usize; 6],
        n: usize,
    },
    JointPosture {
        dofs: Vec<usize>,
    },
    EffortPosture {
        dofs: Vec<usize>,
    },
    Symmetry {
        pairs: Vec<(usize, usize, f64)>,
    },
    JointLimits {
        rows: Vec<LimitRow>,
    },
    Obstacles {
        capsules: Vec<usize>,
        rows: Vec<ConstraintRow>,
    },
    SelfCollision {
        pairs: Vec<(usize, usize)>,
        rows: Vec<ConstraintRow>,
    },
    Foot {
        frame: FrameId,
        body: BodyId,
        offset: Vec3,
        sole_from_body: Mat3,
        half: [f64; 2],
        friction: f64,
    },
    Point {
        frame: FrameId,
        body: BodyId,
        offset: Vec3,
        friction: f64,
    },
}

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
    resolved: Resolved,
    blend: Blend,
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

/// A primitive's rows of the last cycle (row-major, `rows x nv`).
#[derive(Clone, Debug, Default)]
struct RowsReadout {
    rows: usize,
    jacobian: Vec<f64>,
    prioritized: Vec<f64>,
    white: Vec<f64>,
    white_prioritized: Vec<f64>,
    drift: Vec<f64>,
    /// One past the last non-zero DoF of each kept row.
    hi: Vec<usize>,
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
    /// The posture's optimal joint values.
    pub fn goal_posture(&self) -> &[f64] {
        &self.goal_posture
    }
    /// Whether the primitive is enabled (its blend target).
    pub fn enabled(&self) -> bool {
        self.blend.target
    }
    /// Number of rows it can have at most.
    fn max_rows(&self) -> usize {
        match &self.resolved {
            Resolved::Frame { n, .. } | Resolved::Com { n, .. } => *n,
            Resolved::JointLimits { rows } => rows.len(),
            Resolved::Obstacles { rows, .. } | Resolved::SelfCollision { rows, .. } => rows.len(),
            Resolved::Foot { .. } => 6,
            Resolved::Point { .. } => 3,
            _ => 0,
        }
    }
}

#[derive(Clone, Debug)]
struct Level {
    name: String,
    category: Category,
    primitives: Vec<usize>,
    max_rows: usize,
    /// The second half of a specified level split in two (a constraint
    /// level's distance rows after its joint limits): not listed by
    /// [`Controller::levels`].
    sub: bool,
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

/// Preallocated per-cycle buffers.
#[derive(Clone, Debug)]
struct Workspace {
    /// Raw Jacobian rows of the current level (row-major, rows x nv).
    jac: Vec<f64>,
    /// Whitened rows `R^-T j^T` of the current level.
    white: Vec<f64>,
    /// Projected whitened rows.
    proj: Vec<f64>,
    /// The same projections applied to the raw rows.
    raw_proj: Vec<f64>,
    /// Jdot v per row.
    drift: Vec<f64>,
    /// F* per row.
    fstar: Vec<f64>,
    /// Row weights (blend).
    weight: Vec<f64>,
    /// Hybrid control: the commanded force of a force-controlled row (NaN
    /// for every other row).
    force_row: Vec<f64>,
    /// Normalisation block of each row: rows of one primitive with the same
    /// units (linear or angular) share a scale.
    block: Vec<usize>,
    /// Orthonormal basis of the higher levels' whitened directions (rows).
    basis: Vec<f64>,
    basis_keep: Vec<f64>,
    /// One past the last non-zero entry of each basis vector.
    basis_hi: Vec<usize>,
    /// One past the last non-zero entry of each projected row.
    row_hi: Vec<usize>,
    /// One past the last non-zero entry of each whitened row.
    white_hi: Vec<usize>,
    basis_rank: usize,
    /// Posture projection scratch: the higher levels' directions as
    /// joint-space rows `R^T q`, their Gram and solve.
    held_jac: Vec<f64>,
    held_gram: Vec<f64>,
    held_coef: Vec<f64>,
    /// The basis in decreasing projection weight, and those weights.
    held_order: Vec<usize>,
    held_weight: Vec<f64>,
    chol: Vec<f64>,
    /// Gram matrices and eigen scratch.
    gram: Vec<f64>,
    gram0_diag: Vec<f64>,
    eig_a: Vec<f64>,
    eig_vals: Vec<f64>,
    eig_vecs: Vec<f64>,
    /// Whitened acceleration and scratch.
    u: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    rhs: Vec<f64>,
    coef: Vec<f64>,
    scaled: Vec<f64>,
    /// 6 x nv scratch for frame Jacobians (row-major).
    frame_j: Vec<f64>,
    /// Lower-level residual bookkeeping for constraint release.
    lower_u: Vec<f64>,
    lower_levels: usize,
    posture_white: Vec<f64>,
    /// Whether `posture_white` still holds the joint-space change, to be
    /// whitened when a constraint row first asks for it.
    posture_white_pending: bool,
    /// Whether `CycleOutput::qdd` already holds `R^-1 u` (set by a posture
    /// level, cleared by any level after it).
    qdd_current: bool,
    /// Normalised projected whitened directions of live constraint rows.
    dirs: Vec<f64>,
    dir_base: usize,
    /// Support rows: raw Jacobians (row-major) and metadata.
    support_jac: Vec<f64>,
    support_rows: usize,
    support_weight: Vec<f64>,
    support_end: Vec<usize>,
    /// Support force solve scratch.
    h: Vec<f64>,
    /// `LDL^T` scratch (one row).
    ldl: Vec<f64>,
    kb: Vec<f64>,
    lambda: Vec<f64>,
    /// Contact inequalities of the support forces.
    contact: ContactRows,
    subtree_mass: Vec<f64>,
    subtree_moment: Vec<Vec3>,
    grad: Vec<f64>,
}

/// The prioritized whole-body controller for one robot.
///
/// Build it once from a [`HierarchySpec`] (validation and every allocation
/// happen here); then call [`Controller::update`] every cycle. Goals and
/// gains change between cycles through [`Controller::set_goal`] and
/// [`Controller::set_gains`] without rebuilding.
#[derive(Clone, Debug)]
pub struct Controller {
    model: Arc<Model>,
    data: Data,
    options: Options,
    levels: Vec<Level>,
    primitives: Vec<Primitive>,
    capsules: Vec<CapsuleRef>,
    obstacles: Vec<Shape>,
    obstacle_velocity: Vec<Vec3>,
    ws: Workspace,
    output: CycleOutput,
    events: CycleEvents,
    actuated: Vec<usize>,
    effort: Vec<f64>,
    limits: Vec<strata_model::JointLimits>,
    first_cycle: bool,
    q: Vec<f64>,
    v: Vec<f64>,
}

fn normalize_rows(axes: &[bool]) -> ([usize; 6], usize) {
    let mut sel = [0usize; 6];
    let mut n = 0;
    for (i, &on) in axes.iter().enumerate() {
        if on {
            sel[n] = i;
            n += 1;
        }
    }
    (sel, n)
}

fn finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Validates gains for a primitive.
fn check_gains(name: &str, law: &Law, g: &Gains) -> Result<(), ControlError> {
    let bad = |field: &'static str, reason: &str| ControlError::OutOfRange {
        primitive: name.to_string(),
        field,
        reason: reason.to_string(),
    };
    let nf = |field| ControlError::NonFinite {
        primitive: name.to_string(),
        field,
    };
    if !finite(&g.stiffness) {
        return Err(nf("stiffness"));
    }
    if !finite(&g.damping) {
        return Err(nf("damping"));
    }
    if !finite(&g.inertia) {
        return Err(nf("inertia"));
    }
    for (field, x) in [
        ("max_velocity", g.max_velocity),
        ("max_angular_velocity", g.max_angular_velocity),
        ("max_force", g.max_force),
        ("force_gain", g.force_gain),
        ("safety_distance", g.safety_distance),
        ("activation_distance", g.activation_distance),
        ("hysteresis", g.hysteresis),
    ] {
        if x.is_nan()
            || (x.is_infinite()
                && !matches!(field, "max_velocity" | "max_angular_velocity" | "max_force"))
        {
            return Err(nf(field));
        }
    }
    if g.stiffness.iter().any(|x| *x < 0.0) {
        return Err(bad("stiffness", "must be >= 0"));
    }
    if g.damping.iter().any(|x| *x < 0.0) {
        return Err(bad("damping", "must be >= 0"));
    }
    if matches!(law, Law::Impedance) && g.inertia.iter().any(|x| *x <= 0.0) {
        return Err(bad("inertia", "must be > 0 for impedance control"));
    }
    if g.max_velocity <= 0.0 || g.max_angular_velocity <= 0.0 {
        return Err(bad("max_velocity", "must be > 0"));
    }
    if g.max_force <= 0.0 {
        return Err(bad("max_force", "must be > 0"));
    }
    if g.force_gain < 0.0 {
        return Err(bad("force_gain", "must be >= 0"));
    }
    if g.safety_distance < 0.0 {
        return Err(bad("safety_distance", "must be >= 0"));
    }
    if g.activation_distance <= g.safety_distance {
        return Err(bad(
            "activation_distance",
            "must be greater than safety_distance",
        ));
    }
    if g.hysteresis < 0.0 {
        return Err(bad("hysteresis", "must be >= 0"));
    }
    Ok(())
}

impl Controller {
    /// Builds and validates a hierarchy for `model`. `collision` is needed by
    /// obstacle, self-collision and foot primitives.
    pub fn new(
        model: Arc<Model>,
        collision: Option<&RobotCollision>,
        spec: &HierarchySpec,
    ) -> Result<Controller, ControlError> {
        let nv = model.nv;
        let floating = model.is_floating();
        let actuated: Vec<usize> = if floating {
            (6..nv).collect()
        } else {
            (0..nv).collect()
        };
        let limits = model.dof_limits();
        let effort: Vec<f64> = actuated.iter().map(|&d| limits[d].effort).collect();
        let o = &spec.options;
        for (field, x) in [
            ("discard_threshold", o.discard_threshold),
            ("feasibility_threshold", o.feasibility_threshold),
            ("feasibility_hysteresis", o.feasibility_hysteresis),
            ("blend_time", o.blend_time),
        ] {
            if !x.is_finite() || x < 0.0 {
                return Err(ControlError::OutOfRange {
                    primitive: "options".into(),
                    field,
                    reason: "must be finite and >= 0".into(),
                });
            }
        }
        if spec.levels.is_empty() {
            return Err(ControlError::Invalid {
                reason: "the hierarchy has no levels".into(),
            });
        }
        let mut capsules = Vec::new();
        let mut capsule_names = Vec::new();
        if let Some(c) = collision {
            for cap in &c.capsules {
                let f = model
                    .frame_id(&cap.link)
                    .ok_or_else(|| ControlError::UnknownFrame {
                        primitive: cap.name.clone(),
                        name: cap.link.clone(),
                    })?;
                let fr = &model.frames[f.0];
                let Some(body) = fr.body else { continue };
                let x = fr.body_from_frame;
                capsules.push(CapsuleRef {
                    body,
                    a: x.act_point(&Vec3(cap.a)),
                    b: x.act_point(&Vec3(cap.b)),
                    radius: cap.radius,
                });
                capsule_names.push(cap.name.clone());
            }
        }
        let mut levels = Vec::new();
        let mut primitives: Vec<Primitive> = Vec::new();
        let mut previous: Option<Category> = None;
        for (li, lspec) in spec.levels.iter().enumerate() {
            if let Some(p) = previous
                && lspec.category < p
            {
                return Err(ControlError::LevelOrder {
                    level: lspec.name.clone(),
                    category: lspec.category.name(),
                    previous: p.name(),
                });
            }
            previous = Some(lspec.category);
            if lspec.primitives.is_empty() {
                return Err(ControlError::Invalid {
                    reason: format!("level '{}' has no primitives", lspec.name),
                });
            }
            let mut level = Level {
                name: lspec.name.clone(),
                category: lspec.category,
                primitives: Vec::new(),
                max_rows: 0,
                sub: false,
            };
            for ps in &lspec.primitives {
                if primitives.iter().any(|p| p.name == ps.name) {
                    return Err(ControlError::DuplicateName {
                        name: ps.name.clone(),
                    });
                }
                let cat = ps.kind.category();
                let fits = cat == lspec.category
                    || (cat == Category::Task && lspec.category == Category::Balance);
                if !fits {
                    return Err(ControlError::WrongCategory {
                        primitive: ps.name.clone(),
                        kind: cat.name(),
                        level: lspec.category.name(),
                    });
                }
                check_gains(&ps.name, &ps.law, &ps.gains)?;
                let resolved = resolve(
                    &model,
                    collision,
                    &capsule_names,
                    &capsules,
                    &actuated,
                    &limits,
                    ps,
                )?;
                let mut prim = Primitive {
                    name: ps.name.clone(),
                    kind: ps.kind.clone(),
                    level: li,
                    law: ps.law,
                    gains: ps.gains,
                    state: PrimitiveState::new(),
                    resolved,
                    blend: Blend::new(ps.enabled),
                    goal_position: Vec3::ZERO,
                    goal_orientation: Mat3::IDENTITY,
                    goal_velocity: [0.0; 6],
                    goal_acceleration: [0.0; 6],
                    goal_force: [0.0; 6],
                    measured_force: [0.0; 6],
                    goal_posture: Vec::new(),
                    has_goal_position: false,
                    has_goal_orientation: false,
                    has_goal_posture: false,
                    row_start: 0,
                    row_count: 0,
                    min_vector: [1.0; 6],
                    readout: RowsReadout::default(),
                };
                let cap = prim.max_rows().min(MAX_LEVEL_ROWS);
                prim.readout = RowsReadout {
                    rows: 0,
                    jacobian: vec![0.0; cap * nv],
                    prioritized: vec![0.0; cap * nv],
                    white: vec![0.0; cap * nv],
                    white_prioritized: vec![0.0; cap * nv],
                    drift: vec![0.0; cap],
                    hi: vec![nv; cap],
                };
                let n_posture = match &prim.resolved {
                    Resolved::JointPosture { dofs } => dofs.len(),
                    _ => 0,
                };
                prim.goal_posture = vec![0.0; n_posture];
                apply_goal(&model, &limits, &mut prim, &ps.goal)?;
                level.max_rows += prim.max_rows();
                level.primitives.push(primitives.len());
                primitives.push(prim);
            }
            // Constraint levels activate only a few rows at once; cap them.
            let cap = if lspec.category == Category::Support {
                6 * 4
            } else {
                MAX_LEVEL_ROWS
            };
            if lspec.category != Category::Constraint
                && lspec.category != Category::Posture
                && level.max_rows > cap
            {
                return Err(ControlError::Invalid {
                    reason: format!(
                        "level '{}' has {} rows, more than {}",
                        lspec.name, level.max_rows, cap
                    ),
                });
            }
            level.max_rows = level.max_rows.min(cap);
            // Joint limits are hard stops: in a constraint level they take
            // precedence over the distance constraints (solved as a sub-level
            // first, the distance rows in its null space), so that a
            // distance row never drives a joint through its limit.
            let (limits_first, rest): (Vec<usize>, Vec<usize>) = level
                .primitives
                .iter()
                .partition(|&&i| matches!(primitives[i].resolved, Resolved::JointLimits { .. }));
            if level.category == Category::Constraint
                && !limits_first.is_empty()
                && !rest.is_empty()
            {
                let rows = |ids: &[usize]| {
                    ids.iter()
                        .map(|&i| primitives[i].max_rows())
                        .sum::<usize>()
                        .min(MAX_LEVEL_ROWS)
                };
                levels.push(Level {
                    name: level.name.clone(),
                    category: level.category,
                    max_rows: rows(&limits_first),
                    primitives: limits_first,
                    sub: false,
                });
                level.max_rows = rows(&rest);
                level.primitives = rest;
                level.sub = true;
            }
            levels.push(level);
        }
        let max_rows = levels.iter().map(|l| l.max_rows).max().unwrap_or(0).max(6);
        let total_rank: usize = levels.iter().map(|l| l.max_rows).sum::<usize>().min(nv);
        let nb = model.n_bodies();
        let constraint_rows: usize = levels
            .iter()
            .filter(|l| l.category == Category::Constraint)
            .map(|l| l.max_rows)
            .sum();
        let support_rows: usize = levels
            .iter()
            .filter(|l| l.category == Category::Support)
            .map(|l| l.max_rows)
            .sum::<usize>()
            .max(1);
        let ws = Workspace {
            jac: vec![0.0; max_rows * nv],
            white: vec![0.0; max_rows * nv],
            proj: vec![0.0; max_rows * nv],
            raw_proj: vec![0.0; max_rows * nv],
            drift: vec![0.0; max_rows],
            fstar: vec![0.0; max_rows],
            weight: vec![0.0; max_rows],
            force_row: vec![f64::NAN; max_rows],
            block: vec![0; max_rows],
            basis: vec![0.0; total_rank.max(1) * nv],
            basis_keep: vec![0.0; total_rank.max(1)],
            basis_hi: vec![0; total_rank.max(1)],
            row_hi: vec![0; max_rows],
            white_hi: vec![0; max_rows],
            basis_rank: 0,
            held_jac: vec![0.0; total_rank.max(1) * nv],
            held_gram: vec![0.0; total_rank.max(1) * total_rank.max(1)],
            held_coef: vec![0.0; total_rank.max(1)],
            held_order: vec![0; total_rank.max(1)],
            held_weight: vec![0.0; total_rank.max(1)],
            chol: vec![0.0; MAX_DIM * MAX_DIM],
            gram: vec![0.0; max_rows * max_rows],
            gram0_diag: vec![0.0; max_rows],
            eig_a: vec![0.0; MAX_DIM * MAX_DIM],
            eig_vals: vec![0.0; MAX_DIM],
            eig_vecs: vec![0.0; MAX_DIM * MAX_DIM],
            u: vec![0.0; nv],
            tmp: vec![0.0; nv],
            tmp2: vec![0.0; nv],
            rhs: vec![0.0; max_rows],
            coef: vec![0.0; max_rows],
            scaled: vec![0.0; max_rows],
            frame_j: vec![0.0; 6 * nv],
            lower_u: vec![0.0; levels.len() * nv],
            lower_levels: 0,
            posture_white: vec![0.0; nv],
            posture_white_pending: false,
            qdd_current: false,
            dirs: vec![0.0; constraint_rows.max(1) * nv],
            dir_base: 0,
            support_jac: vec![0.0; support_rows * nv],
            support_rows: 0,
            support_weight: vec![0.0; support_rows],
            support_end: vec![0; support_rows],
            h: vec![0.0; (support_rows + 6) * (support_rows + 6)],
            kb: vec![0.0; (support_rows + 6) * (support_rows + 6)],
            ldl: vec![0.0; (support_rows + 6).max(MAX_DIM)],
            lambda: vec![0.0; support_rows + 6],
            contact: ContactRows::new(ContactRows::max_rows(support_rows), support_rows),
            subtree_mass: vec![0.0; nb],
            subtree_moment: vec![Vec3::ZERO; nb],
            grad: vec![0.0; nv],
        };
        let na = actuated.len();
        Ok(Controller {
            data: Data::new(&model),
            options: spec.options,
            levels,
            primitives,
            capsules,
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            obstacle_velocity: Vec::with_capacity(MAX_OBSTACLES),
            ws,
            output: CycleOutput {
                torque: vec![0.0; na],
                saturated: false,
                qdd: vec![0.0; nv],
                generalized_force: vec![0.0; nv],
                support_forces: vec![0.0; support_rows],
                unsupported: false,
            },
            events: CycleEvents::preallocated(),
            actuated,
            effort,
            limits,
            first_cycle: true,
            q: vec![0.0; model.nq],
            v: vec![0.0; nv],
            model,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Every primitive, in level order.
    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }
    /// A primitive's index by name.
    pub fn primitive_index(&self, name: &str) -> Option<usize> {
        self.primitives.iter().position(|p| p.name == name)
    }
    /// A primitive by name.
    pub fn primitive(&self, name: &str) -> Option<&Primitive> {
        self.primitives.iter().find(|p| p.name == name)
    }
    /// Names and categories of the levels, highest priority first.
    pub fn levels(&self) -> impl Iterator<Item = (&str, Category)> {
        self.levels
            .iter()
            .filter(|l| !l.sub)
            .map(|l| (l.name.as_str(), l.category))
    }
    /// The kinematics and dynamics workspace of the last cycle.
    pub fn data(&self) -> &Data {
        &self.data
    }
    /// Last cycle's output.
    pub fn output(&self) -> &CycleOutput {
        &self.output
    }
    /// Last cycle's events.
    pub fn events(&self) -> &CycleEvents {
        &self.events
    }
    /// Options.
    pub fn options(&self) -> &Options {
        &self.options
    }

    /// The Jacobians of primitive `index` from the last cycle.
    pub fn jacobians(&self, index: usize) -> PrimitiveJacobians<'_> {
        let r = &self.primitives[index].readout;
        let nv = self.model.nv;
        PrimitiveJacobians {
            rows: r.rows,
            jacobian: &r.jacobian[..r.rows * nv],
            prioritized: &r.prioritized[..r.rows * nv],
            drift: &r.drift[..r.rows],
        }
    }

    /// The effective masses of primitive `index` from the last cycle:
    /// `Lambda = (J A^-1 J^T)^-1` (unconstrained) and the prioritized
    /// `Lambda* = (J_{k|prev} A^-1 J_{k|prev}^T)^+` (Eq. 7; the pseudo-inverse
    /// drops directions below 1e-12 of the largest), each `rows x rows`
    /// row-major into the caller's buffers (at least `rows^2` long). Returns
    /// `rows`. Allocation-free.
    pub fn effective_masses(
        &self,
        index: usize,
        lambda: &mut [f64],
        lambda_star: &mut [f64],
    ) -> usize {
        let r = &self.primitives[index].readout;
        let (n, nv) = (r.rows.min(MAX_DIM), self.model.nv);
        for (rows, out) in [
            (&r.white, &mut *lambda),
            (&r.white_prioritized, &mut *lambda_star),
        ] {
            let mut a = [0.0; MAX_DIM * MAX_DIM];
            let mut vals = [0.0; MAX_DIM];
            let mut vecs = [0.0; MAX_DIM * MAX_DIM];
            for i in 0..n {
                for j in 0..n {
                    a[i * n + j] = dot(&rows[i * nv..(i + 1) * nv], &rows[j * nv..(j + 1) * nv]);
                }
            }
            symmetric_eigen(n, &mut a, &mut vals, &mut vecs);
            let top = vals[..n].iter().cloned().fold(0.0, f64::max);
            for i in 0..n {
                for j in 0..n {
                    let mut s = 0.0;
                    for k in 0..n {
                        if vals[k] > 1e-12 * top {
                            s += vecs[i * n + k] * vecs[j * n + k] / vals[k];
                        }
                    }
                    out[i * n + j] = s;
                }
            }
        }
        n
    }

    /// Writes a goal (validated; unknown fields for the kind are errors).
    pub fn set_goal(&mut self, name: &str, goal: &Goal) -> Result<(), ControlError> {
        let i = self
            .primitive_index(name)
            .ok_or_else(|| ControlError::UnknownPrimitive {
                name: name.to_string(),
            })?;
        apply_goal(&self.model, &self.limits, &mut self.primitives[i], goal)
    }

    /// Writes gains (validated).
    pub fn set_gains(&mut self, name: &str, gains: &Gains) -> Result<(), ControlError> {
        let i = self
            .primitive_index(name)
            .ok_or_else(|| ControlError::UnknownPrimitive {
                name: name.to_string(),
            })?;
        let p = &mut self.primitives[i];
        check_gains(&p.name, &p.law, gains)?;
        p.gains = *gains;
        Ok(())
    }

    /// Enables or disables a primitive; it blends in or out over the blend time.
    pub fn set_enabled(&mut self, name: &str, enabled: bool) -> Result<(), ControlError> {
        let i = self
            .primitive_index(name)
            .ok_or_else(|| ControlError::UnknownPrimitive {
                name: name.to_string(),
            })?;
        self.primitives[i].blend.target = enabled;
        Ok(())
    }

    /// Replaces the world obstacles (at most [`MAX_OBSTACLES`]); velocities
    /// are optional (zero when absent).
    pub fn set_obstacles(
        &mut self,
        obstacles: &[Shape],
        velocities: &[Vec3],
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
        if let Some(i) = velocities.iter().position(|v| !v.is_finite()) {
            return Err(ControlError::NonFinite {
                primitive: format!("obstacle {i}"),
                field: "velocity",
            });
        }
        if !velocities.is_empty() && velocities.len() != obstacles.len() {
            return Err(ControlError::WrongSize {
                primitive: "obstacles".into(),
                field: "velocities",
                got: velocities.len(),
                expected: obstacles.len(),
            });
        }
        self.obstacles.clear();
        self.obstacles.extend_from_slice(obstacles);
        self.obstacle_velocity.clear();
        for i in 0..obstacles.len() {
            self.obstacle_velocity
                .push(velocities.get(i).copied().unwrap_or(Vec3::ZERO));
        }
        Ok(())
    }

    /// The world obstacles.
    pub fn obstacles(&self) -> &[Shape] {
        &self.obstacles
    }

    /// Runs one control cycle at state `(q, v)` advancing blends by `dt`.
    /// Allocation-free. On error the caller should hold safely.
    pub fn update(&mut self, q: &[f64], v: &[f64], dt: f64) -> Result<&CycleOutput, CycleError> {
        self.update_probed(q, v, dt, &mut ())
    }

    /// [`Controller::update`], telling `probe` each time the cycle moves
    /// from one [`CyclePhase`] to the next (for profiling; the result is the
    /// same). The cycle starts in [`CyclePhase::Dynamics`] and ends in
    /// [`CyclePhase::Projections`].
    pub fn update_probed(
        &mut self,
        q: &[f64],
        v: &[f64],
        dt: f64,
        probe: &mut dyn CycleProbe,
    ) -> Result<&CycleOutput, CycleError> {
        let model = self.model.clone();
        let m = &*model;
        let nv = m.nv;
        if q.len() != m.nq || v.len() != nv {
            return Err(CycleError::WrongStateSize);
        }
        if !finite(q) || !finite(v) || !dt.is_finite() {
            return Err(CycleError::NonFiniteState);
        }
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.events.feasibility.clear();
        self.events.activations.clear();

        // Model update: A and its factor, b + g, drift accelerations.
        probe.enter(CyclePhase::Dynamics);
        update_dynamics(m, &mut self.data, q, v);
        probe.enter(CyclePhase::Projections);

        if self.first_cycle {
            self.hold_current_goals();
            self.first_cycle = false;
        }
        let blend_time = self.options.blend_time;
        for p in &mut self.primitives {
            p.blend.step(dt, blend_time);
        }
        self.update_constraint_activation(dt);

        self.ws.u.fill(0.0);
        self.ws.basis_rank = 0;
        self.ws.support_rows = 0;
        self.ws.lower_levels = 0;
        self.ws.dir_base = 0;
        self.ws.posture_white.fill(0.0);
        self.ws.posture_white_pending = false;
        self.ws.qdd_current = false;
        let mut have_support = false;
        for li in 0..self.levels.len() {
            let category = self.levels[li].category;
            if category == Category::Posture {
                self.solve_postures(li);
            } else {
                let rows = self.fill_level_rows(li);
                if rows > 0 {
                    if category == Category::Support {
                        have_support = true;
                    }
                    self.solve_level(li, rows, probe);
                }
            }
        }
        self.update_constraint_pressure();
        self.compute_torques(have_support, probe)?;
        Ok(&self.output)
    }

    /// Goals left unset hold the state of the first cycle.
    fn hold_current_goals(&mut self) {
        let d = &self.data;
        for p in &mut self.primitives {
            match &p.resolved {
                Resolved::Frame { frame, offset, .. } => {
                    let o = d.world_from_frame[frame.0];
                    if !p.has_goal_position {
                        p.goal_position = o.act_point(offset);
                        p.has_goal_position = true;
                    }
                    if !p.has_goal_orientation {
                        p.goal_orientation = o.rotation;
                        p.has_goal_orientation = true;
                    }
                }
                Resolved::Com { .. } if !p.has_goal_position => {
                    p.goal_position = d.com;
                    p.has_goal_position = true;
                }
                Resolved::JointPosture { dofs } if !p.has_goal_posture => {
                    for (k, &dof) in dofs.iter().enumerate() {
                        p.goal_posture[k] =
                            self.q[dof + 1 - usize::from(!self.model.is_floating())];
                    }
                    p.has_goal_posture = true;
                }
                _ => {}
            }
        }
    }

    /// Distances and activation of constraint rows.
    fn update_constraint_activation(&mut self, dt: f64) {
        let blend_time = self.options.blend_time;
        let floating = self.model.is_floating();
        for pi in 0..self.primitives.len() {
            let gains = self.primitives[pi].gains;
            let enabled = self.primitives[pi].blend.target;
            let (zone, release) = (
                gains.activation_distance,
                gains.activation_distance * (1.0 + gains.hysteresis),
            );
            let was_active = self.primitives[pi].state.active;
            let mut any_active = false;
            let mut released = 0;
            let mut min_d = f64::INFINITY;
            let q = &self.q;
            match &mut self.primitives[pi].resolved {
                Resolved::JointLimits { rows } => {
                    for r in rows.iter_mut() {
                        let qj = if floating { q[r.dof + 1] } else { q[r.dof] };
                        let dist = r.side * (qj - r.limit);
                        r.state.distance = dist;
                        update_row_activation(
                            &mut r.state,
                            enabled,
                            zone,
                            release,
                            gains.safety_distance,
                            dt,
                            blend_time,
                        );
                        any_active |= r.state.blend.target;
                        released += usize::from(r.state.engaged && !r.state.blend.target);
                        min_d = min_d.min(dist);
                    }
                }
                Resolved::Obstacles { capsules, rows } => {
                    for (ci, &c) in capsules.iter().enumerate() {
                        let cap = &self.capsules[c];
                        let o = self.data.world_from_body[cap.body.0];
                        let (a, b) = (o.act_point(&cap.a), o.act_point(&cap.b));
                        for oi in 0..MAX_OBSTACLES {
                            let r = &mut rows[ci * MAX_OBSTACLES + oi];
                            if let Some(s) = self.obstacles.get(oi) {
                                r.proximity = capsule_shape(&a, &b, cap.radius, s);
                                r.distance = r.proximity.distance;
                            } else {
                                r.distance = f64::INFINITY;
                            }
                            update_row_activation(
                                r,
                                enabled,
                                zone,
                                release,
                                gains.safety_distance,
                                dt,
                                blend_time,
                            );
                            any_active |= r.blend.target;
                            released += usize::from(r.engaged && !r.blend.target);
                            min_d = min_d.min(r.distance);
                        }
                    }
                }
                Resolved::SelfCollision { pairs, rows } => {
                    for (k, &(c1, c2)) in pairs.iter().enumerate() {
                        let (k1, k2) = (&self.capsules[c1], &self.capsules[c2]);
                        let r = &mut rows[k];
                        r.proximity = capsule_pair_proximity(
                            k1,
                            &self.data.world_from_body[k1.body.0],
                            k2,
                            &self.data.world_from_body[k2.body.0],
                        );
                        r.distance = r.proximity.distance;
                        update_row_activation(
                            r,
                            enabled,
                            zone,
                            release,
                            gains.safety_distance,
                            dt,
                            blend_time,
                        );
                        any_active |= r.blend.target;
                        released += usize::from(r.engaged && !r.blend.target);
                        min_d = min_d.min(r.distance);
                    }
                }
                _ => continue,
            }
            let p = &mut self.primitives[pi];
            p.state.active = any_active;
            p.state.x[0] = min_d;
            p.state.released = released;
            if any_active != was_active
                && self.events.activations.len() < self.events.activations.capacity()
            {
                self.events.activations.push(ActivationChange {
                    primitive: pi,
                    active: any_active,
                });
            }
        }
    }

    /// Fills the raw Jacobian rows, drifts and desired accelerations of a
    /// level (constraint and support rows only when live). Returns the row count.
    fn fill_level_rows(&mut self, li: usize) -> usize {
        let mut row = 0;
        let level_cap = self.levels[li].max_rows;
        for k in 0..self.levels[li].primitives.len() {
            let pi = self.levels[li].primitives[k];
            let start = row;
            let alpha_p = self.primitives[pi].blend.weight();
            if !self.primitives[pi].blend.live() {
                self.primitives[pi].row_start = start;
                self.primitives[pi].row_count = 0;
                self.primitives[pi].state.rows = 0;
                self.primitives[pi].state.activation = 0.0;
                continue;
            }
            row = self.fill_primitive_rows(pi, row, level_cap, alpha_p);
            let p = &mut self.primitives[pi];
            p.row_start = start;
            p.row_count = row - start;
            p.state.rows = row - start;
            p.state.activation = alpha_p;
            if !matches!(p.kind.category(), Category::Constraint) {
                p.state.active = p.blend.target;
            }
        }
        row
    }

    fn fill_primitive_rows(
        &mut self,
        pi: usize,
        mut row: usize,
        cap: usize,
        alpha_p: f64,
    ) -> usize {
        let m = &*self.model;
        let nv = m.nv;
        let d = &self.data;
        let ws = &mut self.ws;
        let v = &self.v;
        let p = &mut self.primitives[pi];
        let support_rows = match p.resolved {
            Resolved::Foot { .. } => 6,
            _ => 3,
        };
        match &mut p.resolved {
            Resolved::Frame {
                frame,
                body,
                offset,
                sel,
                n,
            } => {
                let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
                frame_jacobian(m, d, *frame, Reference::LocalWorldAligned, fj);
                let o = d.world_from_frame[frame.0];
                shift_linear_rows(&mut ws.frame_j, nv, &o.rotation.mul_vec(offset));
                let acc = frame_classical_acceleration(m, d, *frame, Reference::LocalWorldAligned);
                let pd = point_classical_acceleration(
                    d,
                    *body,
                    &(m.frames[frame.0].body_from_frame.act_point(offset)),
                );
                let drift6 = [
                    pd.x(),
                    pd.y(),
                    pd.z(),
                    acc.angular.x(),
                    acc.angular.y(),
                    acc.angular.z(),
                ];
                let pos = o.act_point(offset);
                let err_lin = p.goal_position - pos;
                let err_ang = p.goal_orientation.mul_mat_tr(&o.rotation).log();
                let err6 = [
                    err_lin.x(),
                    err_lin.y(),
                    err_lin.z(),
                    err_ang.x(),
                    err_ang.y(),
                    err_ang.z(),
                ];
                let x6 = [pos.x(), pos.y(), pos.z(), 0.0, 0.0, 0.0];
                let mut vel6 = [0.0; 6];
                for (r, out) in vel6.iter_mut().enumerate() {
                    *out = dot(&ws.frame_j[r * nv..(r + 1) * nv], v);
                }
                let fstar = task_law(
                    p.law,
                    &p.gains,
                    &err6,
                    &vel6,
                    &p.goal_velocity,
                    &p.goal_acceleration,
                    &p.measured_force,
                );
                let mut err2 = 0.0;
                for (i, &s) in sel[..*n].iter().enumerate() {
                    ws.jac[(row + i) * nv..(row + i + 1) * nv]
                        .copy_from_slice(&ws.frame_j[s * nv..(s + 1) * nv]);
                    ws.drift[row + i] = drift6[s];
                    ws.fstar[row + i] = fstar[s];
                    ws.weight[row + i] = alpha_p;
                    ws.block[row + i] = 2 * pi + usize::from(s >= 3);
                    ws.force_row[row + i] =
                        hybrid_force(&p.law, &p.gains, s, &p.goal_force, &p.measured_force);
                    p.state.fstar[i] = fstar[s];
                    p.state.x[i] = x6[s];
                    p.state.xdot[i] = vel6[s];
                    err2 += err6[s] * err6[s];
                }
                p.state.error = err2.sqrt();
                row += *n;
            }
            Resolved::Com { sel, n } => {
                let com = d.com;
                let err = p.goal_position - com;
                let mut vel = [0.0; 6];
                for (r, out) in vel.iter_mut().enumerate().take(3) {
                    *out = (0..nv).map(|c| d.com_jacobian[3 * c + r] * v[c]).sum();
                }
                let err6 = [err.x(), err.y(), err.z(), 0.0, 0.0, 0.0];
                let fstar = task_law(
                    p.law,
                    &p.gains,
                    &err6,
                    &vel,
                    &p.goal_velocity,
                    &p.goal_acceleration,
                    &p.measured_force,
                );
                let mut err2 = 0.0;
                for (i, &s) in sel[..*n].iter().enumerate() {
                    let out = &mut ws.jac[(row + i) * nv..(row + i + 1) * nv];
                    for (c, o) in out.iter_mut().enumerate() {
                        *o = d.com_jacobian[3 * c + s];
                    }
                    ws.drift[row + i] = d.com_drift.0[s];
                    ws.fstar[row + i] = fstar[s];
                    ws.weight[row + i] = alpha_p;
                    ws.block[row + i] = 2 * pi;
                    ws.force_row[row + i] =
                        hybrid_force(&p.law, &p.gains, s, &p.goal_force, &p.measured_force);
                    p.state.fstar[i] = fstar[s];
                    p.state.x[i] = com.0[s];
                    p.state.xdot[i] = vel[s];
                    err2 += err6[s] * err6[s];
                }
                p.state.error = err2.sqrt();
                row += *n;
            }
            Resolved::JointLimits { rows } => {
                let g = p.gains;
                for r in rows.iter_mut() {
                    r.state.row = None;
                    if !r.state.engaged || row >= cap {
                        continue;
                    }
                    let out = &mut ws.jac[row * nv..(row + 1) * nv];
                    out.fill(0.0);
                    out[r.dof] = r.side;
                    let rate = r.side * v[r.dof];
                    ws.drift[row] = 0.0;
                    ws.fstar[row] = constraint_law(&g, r.state.distance, rate);
                    r.state.demand = ws.fstar[row];
                    ws.weight[row] = alpha_p * r.state.weight(&g);
                    r.state.row = Some(ws.dir_base + row);
                    ws.block[row] = usize::MAX - row;
                    ws.force_row[row] = f64::NAN;
                    row += 1;
                }
            }
            Resolved::Obstacles { capsules, rows } => {
                let g = p.gains;
                for (ci, &c) in capsules.iter().enumerate() {
                    let capr = &self.capsules[c];
                    let o = d.world_from_body[capr.body.0];
                    for oi in 0..self.obstacles.len() {
                        let r = &mut rows[ci * MAX_OBSTACLES + oi];
                        r.row = None;
                        if !r.engaged || row >= cap {
                            continue;
                        }
                        let prox = r.proximity;
                        let out = &mut ws.jac[row * nv..(row + 1) * nv];
                        point_jacobian_row(m, d, capr.body, &prox.point_robot, &prox.normal, out);
                        let local = o.inv_act_point(&prox.point_robot);
                        let rate = dot(out, v) - prox.normal.dot(&self.obstacle_velocity[oi]);
                        ws.drift[row] = prox
                            .normal
                            .dot(&point_classical_acceleration(d, capr.body, &local));
                        ws.fstar[row] = constraint_law(&g, prox.distance, rate);
                        r.demand = ws.fstar[row];
                        ws.weight[row] = alpha_p * r.weight(&g);
                        r.row = Some(ws.dir_base + row);
                        ws.block[row] = usize::MAX - row;
                        ws.force_row[row] = f64::NAN;
                        row += 1;
                    }
                }
            }
            Resolved::SelfCollision { pairs, rows } => {
                let g = p.gains;
                for (k, &(c1, c2)) in pairs.iter().enumerate() {
                    let r = &mut rows[k];
                    r.row = None;
                    if !r.engaged || row >= cap {
                        continue;
                    }
                    let (k1, k2) = (&self.capsules[c1], &self.capsules[c2]);
                    let (o1, o2) = (d.world_from_body[k1.body.0], d.world_from_body[k2.body.0]);
                    let prox = r.proximity;
                    let (s1, s2, n) = (prox.point_robot, prox.point_other, prox.normal);
                    let out = &mut ws.jac[row * nv..(row + 1) * nv];
                    point_jacobian_row(m, d, k1.body, &s1, &n, out);
                    point_jacobian_row(m, d, k2.body, &s2, &n, &mut ws.tmp2);
                    for (o, t) in out.iter_mut().zip(&ws.tmp2) {
                        *o -= t;
                    }
                    let rate = dot(out, v);
                    let a1 = point_classical_acceleration(d, k1.body, &o1.inv_act_point(&s1));
                    let a2 = point_classical_acceleration(d, k2.body, &o2.inv_act_point(&s2));
                    ws.drift[row] = n.dot(&(a1 - a2));
                    ws.fstar[row] = constraint_law(&g, prox.distance, rate);
                    r.demand = ws.fstar[row];
                    ws.weight[row] = alpha_p * r.weight(&g);
                    r.row = Some(ws.dir_base + row);
                    ws.block[row] = usize::MAX - row;
                    ws.force_row[row] = f64::NAN;
                    row += 1;
                }
            }
            Resolved::Foot {
                frame,
                body,
                offset,
                ..
            }
            | Resolved::Point {
                frame,
                body,
                offset,
                ..
            } => {
                let n = support_rows;
                let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
                frame_jacobian(m, d, *frame, Reference::LocalWorldAligned, fj);
                let ob = d.world_from_body[body.0];
                let pw = ob.act_point(offset);
                let r_off = pw - d.world_from_frame[frame.0].translation;
                shift_linear_rows(&mut ws.frame_j, nv, &r_off);
                let lin_acc = point_classical_acceleration(d, *body, offset);
                let ang_acc = ob.rotation.mul_vec(&d.acceleration[body.0].angular);
                let drift6 = [
                    lin_acc.x(),
                    lin_acc.y(),
                    lin_acc.z(),
                    ang_acc.x(),
                    ang_acc.y(),
                    ang_acc.z(),
                ];
                for i in 0..n {
                    ws.jac[(row + i) * nv..(row + i + 1) * nv]
                        .copy_from_slice(&ws.frame_j[i * nv..(i + 1) * nv]);
                    ws.drift[row + i] = drift6[i];
                    ws.fstar[row + i] = 0.0;
                    ws.weight[row + i] = alpha_p;
                    ws.block[row + i] = 2 * pi + usize::from(i >= 3);
                    ws.force_row[row + i] = f64::NAN;
                    p.state.xdot[i] = dot(&ws.frame_j[i * nv..(i + 1) * nv], v);
                }
                p.state.x[..3].copy_from_slice(&pw.0);
                row += n;
            }
            _ => {}
        }
        row
    }

    /// Solves one level of `rows` rows (already filled).
    fn solve_level(&mut self, li: usize, rows: usize, probe: &mut dyn CycleProbe) {
        let m = &*self.model;
        let nv = m.nv;
        let d = &self.data;
        let ws = &mut self.ws;
        ws.qdd_current = false;
        let is_support = self.levels[li].category == Category::Support;
        // Whiten each row. Rows and basis vectors vanish past their last
        // non-zero DoF (supports only touch the base and legs): every
        // product below works on that prefix.
        for r in 0..rows {
            let w = &mut ws.white[r * nv..(r + 1) * nv];
            w.copy_from_slice(&ws.jac[r * nv..(r + 1) * nv]);
            cholesky_rt_solve(m, d, w);
            let mut hi = nv;
            while hi > 0 && w[hi - 1] == 0.0 {
                hi -= 1;
            }
            ws.white_hi[r] = hi;
            ws.row_hi[r] = hi;
            ws.gram0_diag[r] = dot(&w[..hi], &w[..hi]);
            // Residual: F* - Jdot v - J qdd_so_far (= ĵ . u).
            ws.rhs[r] = ws.fstar[r] - ws.drift[r] - dot(&w[..hi], &ws.u[..hi]);
            ws.proj[r * nv..(r + 1) * nv].copy_from_slice(w);
            ws.raw_proj[r * nv..(r + 1) * nv].copy_from_slice(&ws.jac[r * nv..(r + 1) * nv]);
        }
        // Project the rows onto the complement of the higher levels' basis
        // by modified Gram-Schmidt (one basis vector after the other, each
        // row seeing the previous removals), four rows at a time. The same
        // projection is carried out on the raw rows (R^T proj) with the
        // joint-space images b = R^T q of the basis: the posture needs the
        // joint-space rows and this avoids a triangular product each.
        for b in 0..ws.basis_rank {
            let hb = ws.basis_hi[b];
            let q = &ws.basis[b * nv..b * nv + hb];
            let keep = ws.basis_keep[b];
            let mut r0 = 0;
            while r0 < rows {
                let k = (rows - r0).min(4);
                let mut c = [0.0; 4];
                if k == 4 {
                    let p = |r: usize| &ws.proj[r * nv..r * nv + hb];
                    let g = dot4(q, [p(r0), p(r0 + 1), p(r0 + 2), p(r0 + 3)]);
                    for (c, g) in c.iter_mut().zip(g) {
                        *c = keep * g;
                    }
                } else {
                    for (i, c) in c[..k].iter_mut().enumerate() {
                        let r = r0 + i;
                        *c = keep * dot(q, &ws.proj[r * nv..r * nv + hb]);
                    }
                }
                for (i, &c) in c[..k].iter().enumerate() {
                    if c == 0.0 {
                        continue;
                    }
                    let r = r0 + i;
                    ws.row_hi[r] = ws.row_hi[r].max(hb);
                    sub_scaled_pair(
                        &mut ws.proj[r * nv..r * nv + hb],
                        &mut ws.raw_proj[r * nv..r * nv + hb],
                        c,
                        q,
                        &ws.held_jac[b * nv..b * nv + hb],
                    );
                }
                r0 += k;
            }
        }
        // Keep each primitive's rows for the read-out API.
        for k in 0..self.levels[li].primitives.len() {
            let p = &mut self.primitives[self.levels[li].primitives[k]];
            let (start, count) = (p.row_start, p.row_count.min(p.readout.drift.len()));
            let r = &mut p.readout;
            r.rows = count;
            // Rows are zero past their last non-zero DoF: copy that prefix
            // and clear what a longer row of an earlier cycle left.
            for i in 0..count {
                let (h, old) = (ws.row_hi[start + i], r.hi[i]);
                let (dst, src) = (i * nv, (start + i) * nv);
                for (out, from) in [
                    (&mut r.jacobian, &ws.jac),
                    (&mut r.prioritized, &ws.raw_proj),
                    (&mut r.white, &ws.white),
                    (&mut r.white_prioritized, &ws.proj),
                ] {
                    out[dst..dst + h].copy_from_slice(&from[src..src + h]);
                    if old > h {
                        out[dst + h..dst + old].fill(0.0);
                    }
                }
                r.hi[i] = h;
            }
            r.drift[..count].copy_from_slice(&ws.drift[start..start + count]);
        }
        if is_support {
            let n0 = ws.support_rows;
            ws.support_jac[n0 * nv..(n0 + rows) * nv].copy_from_slice(&ws.jac[..rows * nv]);
            ws.support_weight[n0..n0 + rows].copy_from_slice(&ws.weight[..rows]);
            ws.support_rows += rows;
        }
        // Gram of the projected rows: the prioritized inverse inertia. Rows
        // are zero past their `row_hi`, so row i's prefix covers each dot;
        // four rows j at a time.
        for i in 0..rows {
            let hi = ws.row_hi[i];
            let pi = &ws.proj[i * nv..i * nv + hi];
            let row = |j: usize| &ws.proj[j * nv..j * nv + hi];
            let mut j = i;
            while j + 4 <= rows {
                let g = dot4(pi, [row(j), row(j + 1), row(j + 2), row(j + 3)]);
                for (r, g) in g.into_iter().enumerate() {
                    ws.gram[i * rows + j + r] = g;
                    ws.gram[(j + r) * rows + i] = g;
                }
                j += 4;
            }
            for j in j..rows {
                let g = dot(pi, row(j));
                ws.gram[i * rows + j] = g;
                ws.gram[j * rows + i] = g;
            }
        }
        // Hybrid position/force (Eq. 13): a force row's task force is the
        // commanded one, c_f = f, and the motion rows solve for what is left,
        // G_mm c_m = r_m - G_mf f; force rows drop out of the level solve
        // (weight 0) and are added back after it.
        let mut any_force = false;
        for i in 0..rows {
            let f = ws.force_row[i];
            if f.is_nan() {
                continue;
            }
            any_force = true;
            for j in 0..rows {
                if ws.force_row[j].is_nan() {
                    ws.rhs[j] -= ws.gram[j * rows + i] * ws.weight[i] * f;
                }
            }
        }
        if any_force {
            for i in 0..rows {
                if !ws.force_row[i].is_nan() {
                    ws.force_row[i] *= ws.weight[i];
                    ws.weight[i] = 0.0;
                }
            }
        }
        // Rows are normalised by their unprioritized inverse inertia
        // (s_i = diag(Ĵ Ĵ^T)^-1/2), so that eigenvalues are dimensionless:
        // the fraction of a row's mobility that the higher levels leave it.
        // Scale per block (a primitive's linear or angular rows): the largest
        // unprioritized diagonal, so that a row whose own mobility collapses
        // (a stretched arm) shows up as a small eigenvalue.
        for i in 0..rows {
            let mut g0: f64 = 0.0;
            for j in 0..rows {
                if ws.block[j] == ws.block[i] {
                    g0 = g0.max(ws.gram0_diag[j]);
                }
            }
            ws.scaled[i] = if g0 > 1e-300 { 1.0 / g0.sqrt() } else { 0.0 };
        }
        ws.gram0_diag[..rows].copy_from_slice(&ws.scaled[..rows]);
        // Per-primitive feasibility from its normalised diagonal block.
        probe.enter(CyclePhase::Feasibility);
        let level_prims = self.levels[li].primitives.len();
        let opts = self.options;
        for k in 0..level_prims {
            let pi = self.levels[li].primitives[k];
            let (start, count) = (self.primitives[pi].row_start, self.primitives[pi].row_count);
            if count == 0 || is_support {
                continue;
            }
            let n = count.min(MAX_DIM);
            for i in 0..n {
                for j in 0..n {
                    let (si, sj) = (ws.gram0_diag[start + i], ws.gram0_diag[start + j]);
                    ws.eig_a[i * n + j] = si * ws.gram[(start + i) * rows + start + j] * sj;
                }
            }
            // Well-conditioned blocks (Gn - tau I positive definite): the
            // smallest eigenvalue by inverse iteration on the Cholesky factor,
            // warm-started from last cycle's vector. Otherwise a full
            // eigen-decomposition also counts the damped directions.
            ws.chol[..n * n].copy_from_slice(&ws.eig_a[..n * n]);
            for i in 0..n {
                ws.chol[i * n + i] -= opts.discard_threshold;
            }
            let well_conditioned = n <= 6 && dense::cholesky_in_place(&mut ws.chol, n);
            ws.chol[..n * n].copy_from_slice(&ws.eig_a[..n * n]);
            let (margin, discarded) = if n <= 6 && dense::cholesky_in_place(&mut ws.chol, n) {
                // Positive definite: the smallest eigenvalue by inverse
                // iteration; the damped directions, if any, are counted by
                // Sylvester's law of inertia on Gn - tau I.
                let x = &mut self.primitives[pi].min_vector;
                let margin = smallest_eigenvalue(&ws.eig_a, &ws.chol, n, x);
                let discarded = if well_conditioned {
                    0
                } else {
                    negative_pivots(&ws.eig_a, n, opts.discard_threshold, &mut ws.eig_vecs)
                };
                (margin, discarded)
            } else {
                symmetric_eigen(n, &mut ws.eig_a, &mut ws.eig_vals, &mut ws.eig_vecs);
                let x = &mut self.primitives[pi].min_vector;
                for i in 0..n.min(6) {
                    x[i] = ws.eig_vecs[i * n];
                }
                (
                    ws.eig_vals[0].max(0.0),
                    ws.eig_vals[..n]
                        .iter()
                        .filter(|&&l| l < opts.discard_threshold)
                        .count(),
                )
            };
            let p = &mut self.primitives[pi];
            p.state.margin = margin;
            p.state.discarded = discarded;
            let was = p.state.feasible;
            let now = if was {
                margin >= opts.feasibility_threshold
            } else {
                margin > opts.feasibility_threshold * (1.0 + opts.feasibility_hysteresis)
            };
            p.state.feasible = now;
            if now != was && self.events.feasibility.len() < self.events.feasibility.capacity() {
                self.events.feasibility.push(FeasibilityFlip {
                    primitive: pi,
                    feasible: now,
                    margin,
                });
            }
        }
        probe.enter(CyclePhase::Projections);
        // Weighted, damped level solve (exact when every weight is 1):
        // omega_i = w_i s_i, Gn = Omega G Omega + diag(1 - w).
        let n = rows.min(MAX_DIM);
        for i in 0..n {
            ws.coef[i] = ws.weight[i] * ws.gram0_diag[i];
        }
        for i in 0..n {
            for j in 0..n {
                let g = ws.coef[i] * ws.gram[i * rows + j] * ws.coef[j];
                ws.eig_a[i * n + j] = g + if i == j { 1.0 - ws.weight[i] } else { 0.0 };
            }
        }
        // Supports are physical: they are never damped, only rank-checked.
        let tau = if is_support {
            1e-9
        } else {
            opts.discard_threshold
        };
        for i in 0..n {
            ws.scaled[i] = ws.coef[i] * ws.rhs[i];
        }
        // Fast path: if Gn - tau I is positive definite every direction is
        // solved exactly, by Cholesky (Gn = L L^T, basis rows L^-1 Omega proj).
        // Otherwise, singular-value filtering by eigen-decomposition:
        // lambda >= tau exact, below the gain lambda / tau^2 fades to zero
        // (damped least squares), so nothing jumps when a direction becomes
        // infeasible. Either way `eig_vecs` ends as T (basis row k =
        // sum_i T[k][i] omega_i proj_i) and `eig_vals` as the keep weights.
        ws.chol[..n * n].copy_from_slice(&ws.eig_a[..n * n]);
        for i in 0..n {
            ws.chol[i * n + i] -= tau;
        }
        if dense::cholesky_in_place(&mut ws.chol, n) {
            ws.chol[..n * n].copy_from_slice(&ws.eig_a[..n * n]);
            dense::cholesky_in_place(&mut ws.chol, n);
            // rhs = Gn^-1 scaled
            ws.rhs[..n].copy_from_slice(&ws.scaled[..n]);
            dense::solve(&ws.chol, n, &mut ws.rhs);
            // T = L^-1 (lower triangular), keep = 1: column k is the forward
            // substitution of e_k, zero above entry k (so it starts there).
            for k in 0..n {
                let x = &mut ws.eig_vecs[k * n..(k + 1) * n];
                x[..k].fill(0.0);
                x[k] = 1.0 / ws.chol[k * n + k];
                for i in k + 1..n {
                    let li = &ws.chol[i * n + k..i * n + i];
                    let s = li.iter().zip(&x[k..i]).fold(0.0, |s, (a, b)| s - a * b);
                    x[i] = s / ws.chol[i * n + i];
                }
                ws.eig_vals[k] = 1.0;
            }
            // eig_vecs row k now holds L^-1 e_k as a column: transpose into T.
            for k in 0..n {
                for i in 0..k {
                    ws.eig_vecs.swap(k * n + i, i * n + k);
                }
            }
        } else {
            probe.enter(CyclePhase::Feasibility);
            symmetric_eigen(n, &mut ws.eig_a, &mut ws.eig_vals, &mut ws.eig_vecs);
            for i in 0..n {
                ws.rhs[i] = 0.0;
            }
            for k in 0..n {
                let lam = ws.eig_vals[k];
                if lam <= 0.0 {
                    continue;
                }
                let mut s = 0.0;
                for i in 0..n {
                    s += ws.eig_vecs[i * n + k] * ws.scaled[i];
                }
                s *= if lam >= tau {
                    1.0 / lam
                } else {
                    lam / (tau * tau)
                };
                for i in 0..n {
                    ws.rhs[i] += ws.eig_vecs[i * n + k] * s;
                }
            }
            // T[k][i] = v_ik sqrt(keep_k / lambda_k), keep = min(1, (lambda / tau)^2).
            ws.chol[..n * n].copy_from_slice(&ws.eig_vecs[..n * n]);
            for k in 0..n {
                let lam = ws.eig_vals[k];
                let keep = if lam >= tau {
                    1.0
                } else {
                    (lam / tau) * (lam / tau)
                };
                let (f, keep) = if lam > 0.0 {
                    ((keep / lam).sqrt(), keep)
                } else {
                    (0.0, 0.0)
                };
                for i in 0..n {
                    ws.eig_vecs[k * n + i] = ws.chol[i * n + k] * f;
                }
                ws.eig_vals[k] = keep;
            }
            probe.enter(CyclePhase::Projections);
        }
        // Rows in transit (weight w < 1): the directions T Omega proj are
        // neither orthonormal nor fully removed from the lower levels. What
        // the level takes from them is the soft projector
        // S = (T Z)^T (T Z), Z = Omega proj, whose eigenvalues in [0, 1]
        // fade with w (0 at w = 0) and with the damping keep weights. Its
        // n x n image C = T Z Z^T T^T = diag(keep) - T (I - W) T^T
        // (T Gn T^T = diag(keep)) is eigen-decomposed, C = U Gamma U^T, and
        // the basis becomes the orthonormal eigenvectors (rows U^T T) with
        // Gamma as their projection weights. (Force rows, weight 0 in the
        // solve, are not in transit: they reach the basis below.)
        let in_transit = (0..n).any(|i| ws.weight[i] < 1.0 && ws.force_row[i].is_nan());
        if in_transit {
            probe.enter(CyclePhase::Feasibility);
            transit_basis(
                n,
                &ws.weight[..n],
                &mut ws.eig_vecs,
                &mut ws.eig_vals,
                &mut ws.eig_a,
                &mut ws.chol,
            );
            probe.enter(CyclePhase::Projections);
        }
        for i in 0..n {
            ws.rhs[i] *= ws.coef[i];
        }
        // Now rhs holds the level's row forces Lambda* r, coef the row scales.
        core::mem::swap(&mut ws.rhs, &mut ws.coef);
        if any_force {
            for i in 0..n {
                if !ws.force_row[i].is_nan() {
                    ws.coef[i] = ws.force_row[i];
                }
            }
        }
        // Commanded task forces Lambda* r per primitive (reporting) and the
        // max-force limit.
        for k in 0..level_prims {
            let pi = self.levels[li].primitives[k];
            let (start, count) = (self.primitives[pi].row_start, self.primitives[pi].row_count);
            let p = &mut self.primitives[pi];
            if count == 0 {
                continue;
            }
            let mut norm2 = 0.0;
            for i in 0..count.min(6) {
                p.state.force[i] = ws.coef[start + i];
                norm2 += ws.coef[start + i] * ws.coef[start + i];
            }
            let norm = norm2.sqrt();
            if norm > p.gains.max_force && !is_support {
                let s = p.gains.max_force / norm;
                for i in start..start + count {
                    ws.coef[i] *= s;
                }
                for f in p.state.force.iter_mut().take(count.min(6)) {
                    *f *= s;
                }
            }
        }
        // u += P^T coef (projected rows), and extend the basis with the
        // level's kept directions: q_k = W proj^T v_k / sqrt(lambda_k).
        for i in 0..n {
            let c = ws.coef[i];
            if c != 0.0 {
                let h = ws.row_hi[i];
                let p = &ws.proj[i * nv..i * nv + h];
                for (x, y) in ws.u[..h].iter_mut().zip(p) {
                    *x += c * y;
                }
            }
        }
        let level_rank0 = ws.basis_rank;
        for k in 0..n {
            let keep = ws.eig_vals[k];
            if keep < 1e-6 || ws.basis_rank * nv >= ws.basis.len() {
                continue;
            }
            let b0 = ws.basis_rank * nv;
            ws.basis[b0..b0 + nv].fill(0.0);
            ws.held_jac[b0..b0 + nv].fill(0.0);
            // Unit direction; its projection weight is kept apart.
            let unit = 1.0 / keep.sqrt();
            let mut hb = 0;
            for i in 0..n {
                let c = unit * ws.eig_vecs[k * n + i] * ws.rhs[i];
                if c != 0.0 {
                    let h = ws.row_hi[i];
                    hb = hb.max(h);
                    sub_scaled_pair(
                        &mut ws.basis[b0..b0 + h],
                        &mut ws.held_jac[b0..b0 + h],
                        -c,
                        &ws.proj[i * nv..i * nv + h],
                        &ws.raw_proj[i * nv..i * nv + h],
                    );
                }
            }
            ws.basis_hi[ws.basis_rank] = hb;
            ws.basis_keep[ws.basis_rank] = keep;
            ws.basis_rank += 1;
        }
        // Force rows are task directions too: lower levels must not move
        // along them. Add their projected rows to the basis (Gram-Schmidt
        // against this level's directions, in both whitened and joint space).
        if any_force {
            for i in 0..n {
                if ws.force_row[i].is_nan() || ws.basis_rank * nv >= ws.basis.len() {
                    continue;
                }
                let b0 = ws.basis_rank * nv;
                for c in 0..nv {
                    ws.basis[b0 + c] = ws.proj[i * nv + c];
                    ws.held_jac[b0 + c] = ws.raw_proj[i * nv + c];
                }
                for b in level_rank0..ws.basis_rank {
                    let (head, tail) = ws.basis.split_at_mut(b0);
                    let q = &head[b * nv..(b + 1) * nv];
                    let c = ws.basis_keep[b] * dot(q, &tail[..nv]);
                    for (x, y) in tail[..nv].iter_mut().zip(q) {
                        *x -= c * y;
                    }
                    let (hh, ht) = ws.held_jac.split_at_mut(b0);
                    for (x, y) in ht[..nv].iter_mut().zip(&hh[b * nv..(b + 1) * nv]) {
                        *x -= c * y;
                    }
                }
                let norm = dot(&ws.basis[b0..b0 + nv], &ws.basis[b0..b0 + nv]).sqrt();
                if norm < 1e-9 {
                    continue;
                }
                for c in 0..nv {
                    ws.basis[b0 + c] /= norm;
                    ws.held_jac[b0 + c] /= norm;
                }
                ws.basis_keep[ws.basis_rank] = 1.0;
                ws.basis_hi[ws.basis_rank] = nv;
                ws.basis_rank += 1;
            }
        }
        if self.levels[li].category == Category::Constraint {
            let base = ws.dir_base;
            for r in 0..rows {
                let p = &ws.proj[r * nv..(r + 1) * nv];
                let norm = dot(p, p).sqrt();
                let out = &mut ws.dirs[(base + r) * nv..(base + r + 1) * nv];
                if norm > 0.0 {
                    for (o, x) in out.iter_mut().zip(p) {
                        *o = x / norm;
                    }
                } else {
                    out.fill(0.0);
                }
            }
            ws.dir_base += rows;
        }
        // For the release test of live constraint rows: what this level
        // would do on its own, its minimum-norm whitened acceleration
        // u_l = Ĵ^T (Ĵ Ĵ^T)^-1 (F* - Jdot v), ignoring every higher level.
        if !is_support && self.levels[li].category != Category::Constraint && ws.dir_base > 0 {
            let slot = ws.lower_levels;
            if slot < ws.lower_u.len() / nv {
                let n = rows.min(MAX_DIM);
                let mut dmax: f64 = 0.0;
                for i in 0..n {
                    let hi = ws.white_hi[i];
                    let wi = &ws.white[i * nv..i * nv + hi];
                    for j in i..n {
                        let h = hi.min(ws.white_hi[j]);
                        let g = dot(&wi[..h], &ws.white[j * nv..j * nv + h]);
                        ws.eig_a[i * n + j] = g;
                        ws.eig_a[j * n + i] = g;
                    }
                    dmax = dmax.max(ws.eig_a[i * n + i]);
                    ws.scaled[i] = ws.fstar[i] - ws.drift[i];
                }
                for i in 0..n {
                    ws.eig_a[i * n + i] += 1e-6 * dmax;
                }
                ldlt_solve(&mut ws.eig_a, n, &mut ws.scaled, &mut ws.ldl);
                let out = &mut ws.lower_u[slot * nv..(slot + 1) * nv];
                out.fill(0.0);
                for i in 0..n {
                    let (y, hi) = (ws.scaled[i], ws.white_hi[i]);
                    for (o, w) in out[..hi].iter_mut().zip(&ws.white[i * nv..i * nv + hi]) {
                        *o += y * w;
                    }
                }
                ws.lower_levels += 1;
            }
        }
    }

    /// Postures of a level: the desired joint-acceleration change, projected
    /// onto the residual null space of the higher levels, is added.
    fn solve_postures(&mut self, li: usize) {
        if self.levels[li]
            .primitives
            .iter()
            .any(|&p| matches!(self.primitives[p].resolved, Resolved::EffortPosture { .. }))
        {
            self.compute_subtree_moments();
        }
        let m = &*self.model;
        let nv = m.nv;
        let floating = m.is_floating();
        let qoff = usize::from(floating);
        // Current qdd of the higher levels.
        self.ws.tmp.copy_from_slice(&self.ws.u);
        cholesky_r_solve(m, &self.data, &mut self.ws.tmp);
        self.ws.tmp2.fill(0.0);
        for k in 0..self.levels[li].primitives.len() {
            let pi = self.levels[li].primitives[k];
            let alpha = self.primitives[pi].blend.weight();
            let p = &self.primitives[pi];
            if alpha <= 0.0 {
                continue;
            }
            let g = p.gains;
            let (kp, kd) = (g.stiffness[0], g.damping[0]);
            let vmax = g.max_velocity;
            let ws = &mut self.ws;
            let mut err2 = 0.0;
            match &p.resolved {
                Resolved::JointPosture { dofs } => {
                    for (i, &dof) in dofs.iter().enumerate() {
                        let e = p.goal_posture[i] - self.q[dof + qoff];
                        err2 += e * e;
                        let vdes = if kd > 0.0 {
                            (kp / kd * e).clamp(-vmax, vmax)
                        } else {
                            0.0
                        };
                        let acc = if kd > 0.0 {
                            kd * (vdes - self.v[dof])
                        } else {
                            kp * e
                        };
                        ws.tmp2[dof] += alpha * (acc - ws.tmp[dof]);
                    }
                }
                Resolved::EffortPosture { dofs } => {
                    effort_gradient(
                        m,
                        &self.data,
                        dofs,
                        &ws.subtree_mass,
                        &ws.subtree_moment,
                        &mut ws.grad,
                    );
                    for &dof in dofs.iter() {
                        let gr = ws.grad[dof];
                        err2 += gr * gr;
                        let vdes = (-kp * gr / kd.max(1e-9)).clamp(-vmax, vmax);
                        let acc = kd * (vdes - self.v[dof]);
                        ws.tmp2[dof] += alpha * (acc - ws.tmp[dof]);
                    }
                }
                Resolved::Symmetry { pairs } => {
                    for &(l, r, s) in pairs.iter() {
                        let e = self.q[l + qoff] - s * self.q[r + qoff];
                        let ed = self.v[l] - s * self.v[r];
                        err2 += e * e;
                        // Desired change of (qdd_l - s qdd_r), split between the two joints.
                        let change = -(kp * e + kd * ed) - (ws.tmp[l] - s * ws.tmp[r]);
                        ws.tmp2[l] += alpha * 0.5 * change;
                        ws.tmp2[r] -= alpha * 0.5 * s * change;
                    }
                }
                _ => {}
            }
            self.primitives[pi].state.error = err2.sqrt();
            self.primitives[pi].state.activation = alpha;
            self.primitives[pi].state.active = self.primitives[pi].blend.target;
        }
        let ws = &mut self.ws;
        // Project the desired joint-acceleration change onto the null space
        // of every higher level's directions, Euclidean in joint space (so
        // that each free joint tracks its own goal; any such change leaves
        // the higher levels' accelerations untouched). The directions are the
        // whitened basis mapped back to joint-space rows, b_k = R^T q_k, with
        // their projection weights g_k in [0, 1] (what the higher levels hold
        // of each direction: 1 once settled, fading to 0 with a blend weight
        // or a damped direction). The projection is the average over a
        // threshold t in [0, 1] of the exact projection onto the null space
        // of the directions with g_k >= t:
        //   D' = integral_0^1 N({k : g_k >= t}) D dt
        //      = D - sum_k g_(k) (c_k . D) c_k,
        // with c_k the Gram-Schmidt orthonormalisation (Euclidean, joint
        // space) of the b_k sorted by decreasing weight: as
        // D - B^T L^-T G L^-1 B D with M = B B^T = L L^T in that order.
        // Exact where every g = 1; a direction fades out continuously as its
        // g goes to 0; settled directions are never disturbed (every term
        // projects them out); directions of equal weight enter together,
        // so neither ties nor the basis spanning them matter.
        ws.posture_white.copy_from_slice(&ws.tmp2);
        ws.posture_white_pending = true;
        let nh = ws.basis_rank;
        let order = &mut ws.held_order[..nh];
        for (i, o) in order.iter_mut().enumerate() {
            *o = i;
        }
        // Stable insertion sort by decreasing weight (a few dozen entries).
        for i in 1..nh {
            let mut j = i;
            while j > 0 && ws.basis_keep[order[j - 1]] < ws.basis_keep[order[j]] {
                order.swap(j - 1, j);
                j -= 1;
            }
        }
        // Rows are zero past their `basis_hi`: each dot runs over row i's
        // prefix, four rows j at a time.
        for (i, &oi) in order.iter().enumerate() {
            ws.held_weight[i] = ws.basis_keep[oi];
            let hi = ws.basis_hi[oi];
            let bi = &ws.held_jac[oi * nv..oi * nv + hi];
            ws.held_coef[i] = dot(bi, &ws.tmp2[..hi]);
            let row = |j: usize| &ws.held_jac[order[j] * nv..order[j] * nv + hi];
            let mut j = i;
            while j + 4 <= nh {
                let g = dot4(bi, [row(j), row(j + 1), row(j + 2), row(j + 3)]);
                for (r, g) in g.into_iter().enumerate() {
                    ws.held_gram[i * nh + j + r] = g;
                    ws.held_gram[(j + r) * nh + i] = g;
                }
                j += 4;
            }
            for j in j..nh {
                let g = dot(bi, row(j));
                ws.held_gram[i * nh + j] = g;
                ws.held_gram[j * nh + i] = g;
            }
        }
        weighted_semidefinite_solve(&mut ws.held_gram, nh, &mut ws.held_coef, &ws.held_weight);
        for (i, &oi) in order.iter().enumerate() {
            let c = ws.held_coef[i];
            let hi = ws.basis_hi[oi];
            if c != 0.0 {
                for (x, y) in ws.tmp2[..hi]
                    .iter_mut()
                    .zip(&ws.held_jac[oi * nv..oi * nv + hi])
                {
                    *x -= c * y;
                }
            }
        }
        // qdd = R^-1 u is now the higher levels' qdd plus the projected
        // change: no triangular solve for it unless a later level moves u.
        for ((q, a), b) in self.output.qdd.iter_mut().zip(&ws.tmp).zip(&ws.tmp2) {
            *q = a + b;
        }
        ws.qdd_current = true;
        cholesky_r_mul(m, &self.data, &mut ws.tmp2);
        for (x, y) in ws.u.iter_mut().zip(&ws.tmp2) {
            *x += y;
        }
    }

    /// Subtree masses and first moments (world) for the effort posture.
    fn compute_subtree_moments(&mut self) {
        let m = &*self.model;
        let d = &self.data;
        let ws = &mut self.ws;
        for (i, b) in m.bodies.iter().enumerate() {
            ws.subtree_mass[i] = b.inertia.mass;
            ws.subtree_moment[i] = d.world_from_body[i]
                .act_point(&b.inertia.com())
                .scale(b.inertia.mass);
        }
        for i in (0..m.n_bodies()).rev() {
            if let Some(p) = m.bodies[i].parent {
                let (mm, h) = (ws.subtree_mass[i], ws.subtree_moment[i]);
                ws.subtree_mass[p.0] += mm;
                ws.subtree_moment[p.0] += h;
            }
        }
    }

    /// After the solve: the lower levels' pull on each live constraint row
    /// (positive when moving away from the limit would help them).
    fn update_constraint_pressure(&mut self) {
        let m = &*self.model;
        let d = &self.data;
        let nv = m.nv;
        let ws = &mut self.ws;
        // The highest lower level with an opinion along the row decides;
        // postures only when no task cares (their whitened change is formed
        // then, once).
        let mut pressure = |row: Option<usize>| -> f64 {
            let Some(i) = row else { return 0.0 };
            let dir = &ws.dirs[i * nv..(i + 1) * nv];
            for l in 0..ws.lower_levels {
                let u = &ws.lower_u[l * nv..(l + 1) * nv];
                let p = dot(dir, u);
                if p.abs() > 1e-3 * dot(u, u).sqrt() {
                    return p;
                }
            }
            if ws.posture_white_pending {
                cholesky_r_mul(m, d, &mut ws.posture_white);
                ws.posture_white_pending = false;
            }
            dot(dir, &ws.posture_white)
        };
        for p in &mut self.primitives {
            match &mut p.resolved {
                Resolved::JointLimits { rows } => {
                    for r in rows.iter_mut() {
                        r.state.pressure = pressure(r.state.row);
                    }
                }
                Resolved::Obstacles { rows, .. } | Resolved::SelfCollision { rows, .. } => {
                    for r in rows.iter_mut() {
                        r.pressure = pressure(r.row);
                    }
                }
                _ => {}
            }
        }
    }

    /// Inverse dynamics of the commanded acceleration and the support forces.
    fn compute_torques(
        &mut self,
        have_support: bool,
        probe: &mut dyn CycleProbe,
    ) -> Result<(), CycleError> {
        let m = &*self.model;
        let nv = m.nv;
        let d = &self.data;
        let ws = &mut self.ws;
        let out = &mut self.output;
        if !ws.qdd_current {
            out.qdd.copy_from_slice(&ws.u);
            cholesky_r_solve(m, d, &mut out.qdd);
        }
        out.generalized_force.copy_from_slice(&ws.u);
        cholesky_rt_mul(m, d, &mut out.generalized_force);
        for (f, n) in out.generalized_force.iter_mut().zip(&d.nonlinear_effects) {
            *f += n;
        }
        // Interaction-force compensation of impedance tasks (Eq. 10): the
        // measured force acts on the robot (A qdd + b + g = Gamma + J^T f),
        // so cancelling it takes -J^T f.
        for p in &self.primitives {
            if let (Law::Impedance, Resolved::Frame { frame, .. }) = (&p.law, &p.resolved)
                && p.measured_force.iter().any(|x| *x != 0.0)
            {
                let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
                frame_jacobian(m, d, *frame, Reference::LocalWorldAligned, fj);
                for c in 0..nv {
                    let mut s = 0.0;
                    for r in 0..6 {
                        s += ws.frame_j[r * nv + c] * p.measured_force[r];
                    }
                    out.generalized_force[c] -= p.blend.weight() * s;
                }
            }
        }
        let floating = m.is_floating();
        let ns = ws.support_rows;
        out.support_forces.fill(0.0);
        out.unsupported = floating && !have_support;
        if floating && have_support && ns > 0 {
            probe.enter(CyclePhase::SupportForces);
            solve_support_forces(ws, &out.generalized_force, nv, ns);
            fill_contact_rows(&self.primitives, d, &mut ws.contact, &ws.lambda, ns);
            constrain_support_forces(ws, ns);
            out.support_forces[..ns].copy_from_slice(&ws.lambda[..ns]);
            probe.enter(CyclePhase::Projections);
        }
        // Gamma = f_act - J_s,act^T lambda.
        out.saturated = false;
        for (i, &dof) in self.actuated.iter().enumerate() {
            let mut t = out.generalized_force[dof];
            if floating && have_support {
                for r in 0..ns {
                    t -= ws.support_jac[r * nv + dof] * ws.lambda[r];
                }
            }
            if !t.is_finite() {
                return Err(CycleError::NonFiniteTorque);
            }
            if self.options.saturate_torques && t.abs() > self.effort[i] {
                t = t.signum() * self.effort[i];
                out.saturated = true;
            }
            out.torque[i] = t;
        }
        // Support feasibility and wrenches.
        let mut row = 0;
        for (pi, p) in self.primitives.iter_mut().enumerate() {
            match &p.resolved {
                Resolved::Foot {
                    sole_from_body,
                    half,
                    friction,
                    body,
                    ..
                } => {
                    if p.row_count == 0 {
                        continue;
                    }
                    let l = &ws.lambda[row..row + 6];
                    p.state.wrench.copy_from_slice(l);
                    let r = d.world_from_body[body.0]
                        .rotation
                        .mul_mat(&sole_from_body.transpose());
                    let f = r.tr_mul_vec(&Vec3::new(l[0], l[1], l[2]));
                    let t = r.tr_mul_vec(&Vec3::new(l[3], l[4], l[5]));
                    p.state.margin = contact_margin(&f, Some((&t, half)), *friction);
                    row += 6;
                }
                Resolved::Point { friction, .. } => {
                    if p.row_count == 0 {
                        continue;
                    }
                    let l = &ws.lambda[row..row + 3];
                    p.state.wrench[..3].copy_from_slice(l);
                    p.state.margin = contact_margin(&Vec3::new(l[0], l[1], l[2]), None, *friction);
                    row += 3;
                }
                _ => continue,
            }
            let was = p.state.feasible;
            let now = if was {
                p.state.margin > 0.0
            } else {
                p.state.margin > 0.02
            };
            p.state.feasible = now;
            p.state.active = p.row_count > 0;
            if now != was && self.events.feasibility.len() < self.events.feasibility.capacity() {
                self.events.feasibility.push(FeasibilityFlip {
                    primitive: pi,
                    feasible: now,
                    margin: p.state.margin,
                });
            }
        }
        Ok(())
    }
}

/// Moves the linear rows of a 6 x nv world-aligned Jacobian (row-major) from
/// its frame origin to the point `origin + r`: `lin += ang x r`.
fn shift_linear_rows(j: &mut [f64], nv: usize, r: &Vec3) {
    for c in 0..nv {
        let ang = Vec3::new(j[3 * nv + c], j[4 * nv + c], j[5 * nv + c]);
        let add = ang.cross(r);
        for k in 0..3 {
            j[k * nv + c] += add.0[k];
        }
    }
}

/// The potential-field law of a distance constraint (Eq. 14), as a desired
/// acceleration of the distance `d`: inside the safety distance, a spring
/// back to it; everywhere, damping of the motion; and braking, at least the
/// deceleration that stops an approach before the safety distance
/// (`-d' |d'| / 2 room`, continuous in `d'`, so the law never jumps).
fn constraint_law(g: &Gains, distance: f64, rate: f64) -> f64 {
    let (kp, kd) = (g.stiffness[0], g.damping[0]);
    let s = g.safety_distance;
    let spring = if distance < s {
        kp * (s - distance)
    } else {
        0.0
    };
    let room = (distance - s).max(0.5 * distance).max(0.2 * s).max(1e-3);
    let braking = -rate * rate.abs() / (2.0 * room);
    (spring - kd * rate).max(braking)
}

/// Updates a constraint row's activation. A row is engaged (it has a row in
/// its level, weighted by [`ConstraintRow::weight`]) from the cycle it
/// enters the activation zone, at full blend weight (its proximity weight is
/// zero at the zone's edge, so nothing jumps), until it is beyond
/// `activation_distance * (1 + hysteresis)` (or its primitive is disabled)
/// and has blended out. Inside the zone and outside the safety distance it is
/// released while the lower levels pull away from the limit and its law asks
/// for no push (the distance is not closing): its blend
/// weight fades to zero over the blend time and stays there, the row still
/// engaged so that the lower levels' pull keeps being measured along it, and
/// blends back in over the blend time once they push toward the limit again.
fn update_row_activation(
    r: &mut ConstraintRow,
    enabled: bool,
    zone: f64,
    release: f64,
    safety: f64,
    dt: f64,
    blend_time: f64,
) {
    if !enabled || r.distance > release {
        r.blend.target = false;
    } else if r.distance < zone {
        if r.engaged {
            r.blend.target = !(r.distance >= safety && r.pressure > 0.0 && r.demand <= 0.0);
        } else {
            r.engaged = true;
            r.blend = Blend::new(true);
        }
    }
    r.blend.step(dt, blend_time);
    if r.blend.alpha == 0.0 && (!enabled || r.distance > release) {
        r.engaged = false;
    }
}

impl ConstraintRow {
    /// Row weight: a smooth proximity ramp across the zone (0 at the
    /// activation distance, 1 at the safety distance and closer) times the
    /// release blend. Lower levels keep part of a joint's motion until it is
    /// at its safety distance, and nothing jumps as a row goes live.
    fn weight(&self, g: &Gains) -> f64 {
        let span = (g.activation_distance - g.safety_distance).max(1e-12);
        let x = ((g.activation_distance - self.distance) / span).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x) * self.blend.weight()
    }
}

/// PD (with velocity saturation), impedance or hybrid law for 6 task rows.
fn task_law(
    law: Law,
    g: &Gains,
    err: &[f64; 6],
    vel: &[f64; 6],
    v_goal: &[f64; 6],
    a_goal: &[f64; 6],
    f_int: &[f64; 6],
) -> [f64; 6] {
    let mut out = [0.0; 6];
    match law {
        Law::Impedance => {
            for i in 0..6 {
                out[i] = a_goal[i]
                    + (g.damping[i] * (v_goal[i] - vel[i]) + g.stiffness[i] * err[i] + f_int[i])
                        / g.inertia[i];
            }
        }
        Law::Pd | Law::Hybrid { .. } => {
            for (block, vmax) in [(0usize, g.max_velocity), (3usize, g.max_angular_velocity)] {
                let mut vdes = [0.0; 3];
                let mut norm2 = 0.0;
                for i in 0..3 {
                    let k = block + i;
                    vdes[i] = if g.damping[k] > 0.0 {
                        g.stiffness[k] / g.damping[k] * err[k]
                    } else {
                        0.0
                    };
                    norm2 += vdes[i] * vdes[i];
                }
                let norm = norm2.sqrt();
                let nu = if norm > vmax { vmax / norm } else { 1.0 };
                for i in 0..3 {
                    let k = block + i;
                    out[k] = if g.damping[k] > 0.0 {
                        a_goal[k] + g.damping[k] * (nu * vdes[i] + v_goal[k] - vel[k])
                    } else {
                        a_goal[k] + g.stiffness[k] * err[k]
                    };
                }
            }
            if let Law::Hybrid { force_axes } = law {
                for i in 0..6 {
                    if force_axes[i] {
                        // Force rows: F* is filled with the force itself; the
                        // level solve scales by the task inverse inertia.
                        out[i] = 0.0;
                    }
                }
            }
        }
    }
    out
}

/// The commanded force of row `s` of a hybrid task, `f_d + k_f (f_d - f_m)`,
/// or NaN when the row is motion-controlled (or the law is not hybrid).
fn hybrid_force(law: &Law, g: &Gains, s: usize, goal: &[f64; 6], measured: &[f64; 6]) -> f64 {
    match law {
        Law::Hybrid { force_axes } if force_axes[s] => {
            goal[s] + g.force_gain * (goal[s] - measured[s])
        }
        _ => f64::NAN,
    }
}

/// Smallest normalised slack of a contact wrench: normal force, friction
/// cone and (for feet) centre of pressure. `f`, `t` in the sole frame
/// (z normal, pointing from the ground into the foot).
fn contact_margin(f: &Vec3, torque: Option<(&Vec3, &[f64; 2])>, mu: f64) -> f64 {
    let fz = f.z();
    if fz <= 0.0 {
        return fz.min(0.0) / (1.0 + f.norm());
    }
    let ft = (f.x() * f.x() + f.y() * f.y()).sqrt();
    let mut margin = (mu * fz - ft) / (mu * fz);
    if let Some((t, half)) = torque {
        // CoP: p_x = -t_y / f_z, p_y = t_x / f_z.
        let cx = -t.y() / fz;
        let cy = t.x() / fz;
        margin = margin
            .min(1.0 - cx.abs() / half[0])
            .min(1.0 - cy.abs() / half[1]);
    }
    margin
}

/// Support forces `lambda` of least torque norm that balance the base rows:
/// minimize `|f_a - J_a^T lambda|^2 + eps |lambda|_W^2` s.t. `J_b^T lambda = f_b`.
fn solve_support_forces(ws: &mut Workspace, f: &[f64], nv: usize, ns: usize) {
    let nk = ns + 6;
    let h = &mut ws.h;
    h[..nk * nk].fill(0.0);
    let rhs = &mut ws.lambda;
    // Support rows end at their limb's last DoF: dot over that prefix.
    for i in 0..ns {
        let r = &ws.support_jac[i * nv..(i + 1) * nv];
        ws.support_end[i] = r
            .iter()
            .rposition(|x| *x != 0.0)
            .map_or(6, |k| (k + 1).max(6));
    }
    for i in 0..ns {
        let ji = &ws.support_jac[i * nv..(i + 1) * nv];
        let hi = ws.support_end[i];
        for j in i..ns {
            let jj = &ws.support_jac[j * nv..(j + 1) * nv];
            let h_ij = hi.min(ws.support_end[j]);
            let s = short_dot(&ji[6..h_ij], &jj[6..h_ij]);
            h[i * nk + j] = s;
            h[j * nk + i] = s;
        }
        let w = ws.support_weight[i].max(1e-3);
        let eps = if i % 6 < 3 { 1e-6 } else { 1e-4 };
        h[i * nk + i] += eps / (w * w);
        rhs[i] = short_dot(&ji[6..hi], &f[6..hi]);
        for b in 0..6 {
            h[i * nk + ns + b] = ji[b];
            h[(ns + b) * nk + i] = ji[b];
        }
    }
    rhs[ns..ns + 6].copy_from_slice(&f[..6]);
    // Solve the symmetric indefinite KKT system by LDL^T without pivoting on
    // the (positive definite) H block first: Schur complement on the
    // multipliers.
    let kb = &mut ws.kb;
    kb[..nk * nk].copy_from_slice(&h[..nk * nk]);
    ldlt_solve(kb, nk, rhs, &mut ws.ldl);
}

/// The contact inequalities of the live supports, in their row order, for
/// the least-torque forces `lambda` (their resultant's normal force sets the
/// smallest normal force per contact).
fn fill_contact_rows(
    primitives: &[Primitive],
    d: &Data,
    contact: &mut ContactRows,
    lambda: &[f64],
    ns: usize,
) {
    let sole = |p: &Primitive| match &p.resolved {
        Resolved::Foot {
            sole_from_body,
            half,
            friction,
            body,
            ..
        } if p.row_count > 0 => Some((
            d.world_from_body[body.0]
                .rotation
                .mul_mat(&sole_from_body.transpose()),
            *friction,
            Some(*half),
            6,
        )),
        Resolved::Point { friction, .. } if p.row_count > 0 => {
            Some((Mat3::IDENTITY, *friction, None, 3))
        }
        _ => None,
    };
    let (mut normal, mut count, mut col) = (0.0, 0, 0);
    for p in primitives {
        if let Some((r, _, _, n)) = sole(p) {
            let z = r.mul_vec(&Vec3::new(0.0, 0.0, 1.0));
            normal += z.dot(&Vec3::new(lambda[col], lambda[col + 1], lambda[col + 2]));
            count += 1;
            col += n;
        }
    }
    let f_min = ContactRows::min_normal(normal, count);
    contact.clear(ns);
    col = 0;
    for p in primitives {
        if let Some((r, friction, half, n)) = sole(p) {
            let w = p.blend.weight();
            contact.add_contact(col, &r, friction, half.as_ref(), w * f_min);
            col += n;
        }
    }
}

/// Imposes the contact inequalities on the least-torque support forces of
/// [`solve_support_forces`] (whose KKT factor `ws.kb` it reuses): nothing to
/// do when they already hold; otherwise the reduced inverse `K` and the
/// dual solve.
fn constrain_support_forces(ws: &mut Workspace, ns: usize) {
    if ws.contact.satisfied(&ws.lambda[..ns]) {
        return;
    }
    ws.contact.set_reduced_inverse(&ws.kb);
    ws.contact.solve(&mut ws.lambda[..ns]);
}

/// The orthonormal directions of a level with rows in transit and their
/// projection weights (see the level solve): on entry `t` holds
/// `T` (row `k`: direction `k` as a combination of the weighted rows) and
/// `keep` its weights, with `T Gn T^T = diag(keep)`; on exit `t` holds
/// `U^T T` and `keep` the eigenvalues of `C = diag(keep) - T (I - W) T^T`,
/// clamped to [0, 1]. `c` and `u` are `n x n` scratch.
fn transit_basis(
    n: usize,
    w: &[f64],
    t: &mut [f64],
    keep: &mut [f64],
    c: &mut [f64],
    u: &mut [f64],
) {
    for k in 0..n {
        for l in k..n {
            let mut s = 0.0;
            for (i, &wi) in w.iter().enumerate() {
                if wi < 1.0 {
                    s += (1.0 - wi) * t[k * n + i] * t[l * n + i];
                }
            }
            let diag = if k == l { keep[k] } else { 0.0 };
            c[k * n + l] = diag - s;
            c[l * n + k] = diag - s;
        }
    }
    symmetric_eigen(n, c, keep, u);
    for g in keep[..n].iter_mut() {
        *g = g.clamp(0.0, 1.0);
    }
    // c <- U^T T
    for j in 0..n {
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += u[k * n + j] * t[k * n + i];
            }
            c[j * n + i] = s;
        }
    }
    t[..n * n].copy_from_slice(&c[..n * n]);
}

/// Smallest eigenvalue of the symmetric positive-definite `a` (factor `l`)
/// by three steps of inverse iteration from `x` (updated in place), as the
/// Rayleigh quotient, which never falls below the true value.
fn smallest_eigenvalue(a: &[f64], l: &[f64], n: usize, x: &mut [f64; 6]) -> f64 {
    let n6 = n.min(6);
    let mut norm = x[..n6].iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 1e-12 || !norm.is_finite() {
        x[..n6].fill(1.0);
        norm = (n6 as f64).sqrt();
    }
    for v in x[..n6].iter_mut() {
        *v /= norm;
    }
    for _ in 0..3 {
        dense::solve(l, n6, &mut x[..n6]);
        let norm = x[..n6].iter().map(|v| v * v).sum::<f64>().sqrt();
        for v in x[..n6].iter_mut() {
            *v /= norm;
        }
    }
    let mut rq = 0.0;
    for i in 0..n6 {
        let mut ax = 0.0;
        for j in 0..n6 {
            ax += a[i * n + j] * x[j];
        }
        rq += x[i] * ax;
    }
    rq
}

/// Number of eigenvalues of the symmetric `a` below `shift`: the negative
/// pivots of an `LDL^T` of `a - shift I` (Sylvester's law of inertia).
/// `scratch` holds at least `n^2` values.
fn negative_pivots(a: &[f64], n: usize, shift: f64, scratch: &mut [f64]) -> usize {
    let l = &mut scratch[..n * n];
    l.copy_from_slice(&a[..n * n]);
    let mut negative = 0;
    for j in 0..n {
        let mut d = l[j * n + j] - shift;
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k] * l[k * n + k];
        }
        if d.abs() < 1e-300 {
            d = -1e-300;
        }
        l[j * n + j] = d;
        if d < 0.0 {
            negative += 1;
        }
        for i in j + 1..n {
            let mut s = l[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k] * l[k * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    negative
}

/// `x = L^-T W L^-1 b` for a symmetric positive semi-definite `A = L L^T`
/// (Cholesky in place) and the diagonal weights `W = diag(w)`: with `w = 1`
/// the solve of `A x = b`. Pivots below `1e-10` of the diagonal are treated
/// as dependent rows (their unknowns are set to zero).
fn weighted_semidefinite_solve(a: &mut [f64], n: usize, b: &mut [f64], w: &[f64]) {
    let scale = (0..n).map(|i| a[i * n + i]).fold(0.0, f64::max).max(1e-300);
    for j in 0..n {
        let (top, bottom) = a[..n * n].split_at_mut((j + 1) * n);
        let row_j = &mut top[j * n..];
        let d = row_j[j] - short_dot(&row_j[..j], &row_j[..j]);
        if d <= 1e-10 * scale {
            row_j[j] = 0.0;
            for row_i in bottom.chunks_exact_mut(n) {
                row_i[j] = 0.0;
            }
            continue;
        }
        let d = d.sqrt();
        row_j[j] = d;
        let lj = &row_j[..j];
        for row_i in bottom.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - short_dot(&row_i[..j], lj)) / d;
        }
    }
    for i in 0..n {
        let l = &a[i * n..i * n + i + 1];
        if l[i] == 0.0 {
            b[i] = 0.0;
            continue;
        }
        b[i] = (b[i] - short_dot(&l[..i], &b[..i])) / l[i];
    }
    for (x, wi) in b[..n].iter_mut().zip(w) {
        *x *= wi;
    }
    for i in (0..n).rev() {
        if a[i * n + i] == 0.0 {
            b[i] = 0.0;
            continue;
        }
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
}

/// In-place `LDL^T` solve of a symmetric quasi-definite matrix (H positive
/// definite, then the negative definite Schur block): stable without pivoting.
/// `scratch` holds at least `n` values.
fn ldlt_solve(a: &mut [f64], n: usize, b: &mut [f64], scratch: &mut [f64]) {
    ldlt_factor(a, n, scratch);
    ldlt_apply(a, n, b);
}

/// `A = L D L^T` in place (unit `L` below the diagonal, `D` on it), without
/// pivoting; `scratch` holds `n` entries.
fn ldlt_factor(a: &mut [f64], n: usize, scratch: &mut [f64]) {
    let t = &mut scratch[..n];
    for j in 0..n {
        let (top, bottom) = a[..n * n].split_at_mut((j + 1) * n);
        let (above, row_j) = top.split_at_mut(j * n);
        // t_k = L_jk d_k, so that row i's update is L_i . t.
        for (k, tk) in t[..j].iter_mut().enumerate() {
            *tk = row_j[k] * above[k * n + k];
        }
        let mut dj = row_j[j] - short_dot(&row_j[..j], &t[..j]);
        if dj.abs() < 1e-300 {
            dj = -1e-12;
        }
        row_j[j] = dj;
        for row_i in bottom.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - short_dot(&row_i[..j], &t[..j])) / dj;
        }
    }
}

/// Solves `L D L^T x = b` in place with the factor of [`ldlt_factor`].
fn ldlt_apply(a: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        b[i] -= short_dot(&a[i * n..i * n + i], &b[..i]);
    }
    for i in 0..n {
        b[i] /= a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s;
    }
}

/// Gradient of `1/2 sum_j g_j^2` over the selected revolute joints, with
/// `g_j = -a_j . (r_j x g)`, `r_j = h_j - m_j o_j` the subtree's first
/// moment about the joint (see the crate docs for the derivative).
fn effort_gradient(
    m: &Model,
    d: &Data,
    dofs: &[usize],
    mass: &[f64],
    moment: &[Vec3],
    grad: &mut [f64],
) {
    grad.fill(0.0);
    let g = m.gravity;
    let axis_of = |b: usize| -> Option<(Vec3, Vec3)> {
        match m.bodies[b].kind {
            JointKind::Revolute { axis } => {
                let o = &d.world_from_body[b];
                Some((o.rotation.mul_vec(&axis), o.translation))
            }
            _ => None,
        }
    };
    let body_of_dof = |dof: usize| {
        m.bodies
            .iter()
            .position(|b| b.idx_v == dof && b.mimic.is_none())
    };
    for &j in dofs {
        let Some(bj) = body_of_dof(j) else { continue };
        let Some((aj, oj)) = axis_of(bj) else {
            continue;
        };
        let rj = moment[bj] - oj.scale(mass[bj]);
        let gj = -aj.dot(&rj.cross(&g));
        for &i in dofs {
            let Some(bi) = body_of_dof(i) else { continue };
            let Some((ai, oi)) = axis_of(bi) else {
                continue;
            };
            let dg = if is_ancestor_or_self(m, bi, bj) {
                -((ai.cross(&aj)).dot(&rj.cross(&g)) + aj.dot(&(ai.cross(&rj)).cross(&g)))
            } else if is_ancestor_or_self(m, bj, bi) {
                let ri = moment[bi] - oi.scale(mass[bi]);
                -aj.dot(&(ai.cross(&ri)).cross(&g))
            } else {
                0.0
            };
            grad[i] += gj * dg;
        }
    }
}

fn is_ancestor_or_self(m: &Model, a: usize, mut b: usize) -> bool {
    loop {
        if a == b {
            return true;
        }
        match m.bodies[b].parent {
            Some(p) => b = p.0,
            None => return false,
        }
    }
}

fn apply_goal(
    model: &Model,
    limits: &[strata_model::JointLimits],
    p: &mut Primitive,
    goal: &Goal,
) -> Result<(), ControlError> {
    let name = &p.name;
    let nf = |field| ControlError::NonFinite {
        primitive: name.clone(),
        field,
    };
    let na = |field| ControlError::NotApplicable {
        primitive: name.clone(),
        kind: p.kind.name(),
        field,
    };
    let is_task = matches!(p.resolved, Resolved::Frame { .. } | Resolved::Com { .. });
    let has_orientation = matches!(
        p.kind,
        PrimitiveKind::Orientation { .. } | PrimitiveKind::Pose { .. }
    );
    let has_position = matches!(
        p.kind,
        PrimitiveKind::Position { .. }
            | PrimitiveKind::Pose { .. }
            | PrimitiveKind::CenterOfMass { .. }
    );
    if let Some(x) = &goal.position {
        if !has_position {
            return Err(na("position"));
        }
        if !finite(x) {
            return Err(nf("position"));
        }
    }
    if let Some(x) = &goal.orientation {
        if !has_orientation {
            return Err(na("orientation"));
        }
        if !finite(x) {
            return Err(nf("orientation"));
        }
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(ControlError::OutOfRange {
                primitive: name.clone(),
                field: "orientation",
                reason: format!("quaternion norm {n} is not 1"),
            });
        }
    }
    for (field, x) in [
        ("velocity", &goal.velocity),
        ("acceleration", &goal.acceleration),
        ("force", &goal.force),
        ("measured_force", &goal.measured_force),
    ] {
        if let Some(x) = x {
            if !is_task {
                return Err(na(field));
            }
            if !finite(x) {
                return Err(nf(field));
            }
        }
    }
    if let Some(x) = &goal.posture {
        let Resolved::JointPosture { dofs } = &p.resolved else {
            return Err(na("posture"));
        };
        if x.len() != dofs.len() {
            return Err(ControlError::WrongSize {
                primitive: name.clone(),
                field: "posture",
                got: x.len(),
                expected: dofs.len(),
            });
        }
        if !finite(x) {
            return Err(nf("posture"));
        }
        for (k, (&dof, &val)) in dofs.iter().zip(x).enumerate() {
            let l = limits[dof];
            if val < l.lower || val > l.upper {
                return Err(ControlError::OutOfRange {
                    primitive: name.clone(),
                    field: "posture",
                    reason: format!(
                        "value {k} ({}) = {val} is outside [{}, {}]",
                        model.dof_names[dof], l.lower, l.upper
                    ),
                });
            }
        }
    }
    // Everything valid: apply.
    if let Some(x) = goal.position {
        p.goal_position = Vec3(x);
        p.has_goal_position = true;
    }
    if let Some(x) = goal.orientation {
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        p.goal_orientation = Mat3::from_quaternion(&[x[0] / n, x[1] / n, x[2] / n, x[3] / n]);
        p.has_goal_orientation = true;
    }
    if let Some(x) = goal.velocity {
        p.goal_velocity = x;
    }
    if let Some(x) = goal.acceleration {
        p.goal_acceleration = x;
    }
    if let Some(x) = goal.force {
        p.goal_force = x;
    }
    if let Some(x) = goal.measured_force {
        p.measured_force = x;
    }
    if let Some(x) = &goal.posture {
        p.goal_posture.copy_from_slice(x);
        p.has_goal_posture = true;
    }
    Ok(())
}

fn resolve(
    model: &Model,
    collision: Option<&RobotCollision>,
    capsule_names: &[String],
    capsules: &[CapsuleRef],
    actuated: &[usize],
    limits: &[strata_model::JointLimits],
    ps: &crate::spec::PrimitiveSpec,
) -> Result<Resolved, ControlError> {
    let name = &ps.name;
    let frame = |f: &str| -> Result<(FrameId, BodyId), ControlError> {
        let id = model
            .frame_id(f)
            .ok_or_else(|| ControlError::UnknownFrame {
                primitive: name.clone(),
                name: f.to_string(),
            })?;
        let body = model.frames[id.0]
            .body
            .ok_or_else(|| ControlError::OutOfRange {
                primitive: name.clone(),
                field: "frame",
                reason: format!("frame '{f}' is fixed to the world"),
            })?;
        Ok((id, body))
    };
    let dofs = |joints: &[String]| -> Result<Vec<usize>, ControlError> {
        if joints.is_empty() {
            return Ok(actuated.to_vec());
        }
        joints
            .iter()
            .map(|j| match model.dof_index(j) {
                Some(d) if actuated.contains(&d) => Ok(d),
                _ => Err(ControlError::UnknownJoint {
                    primitive: name.clone(),
                    name: j.clone(),
                }),
            })
            .collect()
    };
    let check3 = |x: &[f64; 3], field| {
        if finite(x) {
            Ok(())
        } else {
            Err(ControlError::NonFinite {
                primitive: name.clone(),
                field,
            })
        }
    };
    let need_collision = || {
        collision.ok_or_else(|| ControlError::NoCollisionModel {
            primitive: name.clone(),
        })
    };
    let capsule_index = |c: &str| {
        capsule_names
            .iter()
            .position(|n| n == c)
            .ok_or_else(|| ControlError::UnknownGeometry {
                primitive: name.clone(),
                name: c.to_string(),
            })
    };
    let no_rows = |axes: &[bool]| -> Result<(), ControlError> {
        if axes.iter().any(|a| *a) {
            Ok(())
        } else {
            Err(ControlError::OutOfRange {
                primitive: name.clone(),
                field: "axes",
                reason: "no axis selected".into(),
            })
        }
    };
    Ok(match &ps.kind {
        PrimitiveKind::Position {
            frame: f,
            offset,
            axes,
        } => {
            check3(offset, "offset")?;
            no_rows(axes)?;
            let (frame, body) = frame(f)?;
            let (sel, n) = normalize_rows(&[axes[0], axes[1], axes[2], false, false, false]);
            Resolved::Frame {
                frame,
                body,
                offset: Vec3(*offset),
                sel,
                n,
            }
        }
        PrimitiveKind::Orientation { frame: f, axes } => {
            no_rows(axes)?;
            let (frame, body) = frame(f)?;
            let (sel, n) = normalize_rows(&[false, false, false, axes[0], axes[1], axes[2]]);
            Resolved::Frame {
                frame,
                body,
                offset: Vec3::ZERO,
                sel,
                n,
            }
        }
        PrimitiveKind::Pose {
            frame: f,
            offset,
            axes,
        } => {
            check3(offset, "offset")?;
            no_rows(axes)?;
            let (frame, body) = frame(f)?;
            let (sel, n) = normalize_rows(axes);
            Resolved::Frame {
                frame,
                body,
                offset: Vec3(*offset),
                sel,
                n,
            }
        }
        PrimitiveKind::CenterOfMass { axes } => {
            no_rows(axes)?;
            let (sel, n) = normalize_rows(&[axes[0], axes[1], axes[2], false, false, false]);
            Resolved::Com { sel, n }
        }
        PrimitiveKind::JointPosture { joints } => Resolved::JointPosture {
            dofs: dofs(joints)?,
        },
        PrimitiveKind::EffortPosture { joints } => Resolved::EffortPosture {
            dofs: dofs(joints)?,
        },
        PrimitiveKind::SymmetryPosture { pairs } => {
            let mut out = Vec::new();
            for pr in pairs {
                let l = dofs(std::slice::from_ref(&pr.left))?[0];
                let r = dofs(std::slice::from_ref(&pr.right))?[0];
                if !pr.sign.is_finite() {
                    return Err(ControlError::NonFinite {
                        primitive: name.clone(),
                        field: "sign",
                    });
                }
                out.push((l, r, pr.sign));
            }
            Resolved::Symmetry { pairs: out }
        }
        PrimitiveKind::JointLimits { joints } => {
            let mut rows = Vec::new();
            for d in dofs(joints)? {
                let l = limits[d];
                if l.lower.is_finite() {
                    rows.push(LimitRow {
                        dof: d,
                        side: 1.0,
                        limit: l.lower,
                        state: ConstraintRow::new(),
                    });
                }
                if l.upper.is_finite() {
                    rows.push(LimitRow {
                        dof: d,
                        side: -1.0,
                        limit: l.upper,
                        state: ConstraintRow::new(),
                    });
                }
            }
            Resolved::JointLimits { rows }
        }
        PrimitiveKind::Obstacles { capsules: names } => {
            need_collision()?;
            let idx: Vec<usize> = if names.is_empty() {
                (0..capsules.len()).collect()
            } else {
                names
                    .iter()
                    .map(|c| capsule_index(c))
                    .collect::<Result<_, _>>()?
            };
            let rows = vec![ConstraintRow::new(); idx.len() * MAX_OBSTACLES];
            Resolved::Obstacles {
                capsules: idx,
                rows,
            }
        }
        PrimitiveKind::SelfCollision { pairs } => {
            let c = need_collision()?;
            let list: Vec<[String; 2]> = if pairs.is_empty() {
                c.self_collision_pairs.clone()
            } else {
                pairs.clone()
            };
            let mut out = Vec::new();
            for [a, b] in &list {
                out.push((capsule_index(a)?, capsule_index(b)?));
            }
            let rows = vec![ConstraintRow::new(); out.len()];
            Resolved::SelfCollision { pairs: out, rows }
        }
        PrimitiveKind::Foot { sole, friction } => {
            let c = need_collision()?;
            let s = c.sole(sole).ok_or_else(|| ControlError::UnknownGeometry {
                primitive: name.clone(),
                name: sole.clone(),
            })?;
            if !friction.is_finite() || *friction <= 0.0 {
                return Err(ControlError::OutOfRange {
                    primitive: name.clone(),
                    field: "friction",
                    reason: "must be > 0".into(),
                });
            }
            let (fid, body) = frame(&s.link)?;
            let x = model.frames[fid.0].body_from_frame;
            let n_body = x.rotation.mul_vec(&Vec3(s.normal));
            Resolved::Foot {
                frame: fid,
                body,
                offset: x.act_point(&Vec3(s.center)),
                sole_from_body: sole_rotation(&n_body, &x.rotation).transpose(),
                half: s.half_extents,
                friction: *friction,
            }
        }
        PrimitiveKind::PointContact {
            frame: f,
            offset,
            friction,
        } => {
            check3(offset, "offset")?;
            if !friction.is_finite() || *friction <= 0.0 {
                return Err(ControlError::OutOfRange {
                    primitive: name.clone(),
                    field: "friction",
                    reason: "must be > 0".into(),
                });
            }
            let (fid, body) = frame(f)?;
            let x = model.frames[fid.0].body_from_frame;
            Resolved::Point {
                frame: fid,
                body,
                offset: x.act_point(&Vec3(*offset)),
                friction: *friction,
            }
        }
    })
}

/// A rotation `body_from_sole` whose z axis is the sole normal (in the body)
/// and whose x axis follows the link frame's x as closely as possible.
fn sole_rotation(n: &Vec3, body_from_link: &Mat3) -> Mat3 {
    let z = n.scale(1.0 / n.norm());
    let lx = body_from_link.col(0);
    let mut x = lx - z.scale(lx.dot(&z));
    if x.norm() < 1e-9 {
        x = Vec3::new(0.0, 1.0, 0.0).cross(&z);
    }
    let x = x.scale(1.0 / x.norm());
    let y = z.cross(&x);
    Mat3([
        [x.x(), y.x(), z.x()],
        [x.y(), y.y(), z.y()],
        [x.z(), y.z(), z.z()],
    ])
}
