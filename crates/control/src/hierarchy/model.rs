//! The `Model` half of a hierarchy: what [`super::build`] makes once from a
//! [`crate::HierarchySpec`] and the cycle only reads (as Pinocchio's
//! `Model`).

use std::sync::Arc;

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{BodyId, FrameId, JointLimits, Model};

use super::MAX_OBSTACLES;
use crate::spec::{Category, Options};

/// What a hierarchy is built from once, and never changes: the robot, the
/// options, the levels in solve order, each primitive's resolved frames,
/// DoFs and rows, the robot's capsules, the actuated DoFs and their limits.
#[derive(Clone, Debug)]
pub(crate) struct HierarchyModel {
    /// The robot's kinematics and inertias.
    pub(crate) robot: Arc<Model>,
    /// The solver options.
    pub(crate) options: Options,
    /// The levels in solve order (a constraint level with joint limits split
    /// in two, see [`Level::sub`]).
    pub(crate) levels: Vec<Level>,
    /// What each primitive controls, resolved against the robot (indexed as
    /// [`super::HierarchyData::primitives`]).
    pub(crate) resolved: Vec<Resolved>,
    /// The robot's collision capsules, in their bodies.
    pub(crate) capsules: Vec<CapsuleRef>,
    /// The actuated DoFs (velocity indices), in torque order.
    pub(crate) actuated: Vec<usize>,
    /// Effort limit of each actuated DoF (N m or N), in torque order.
    pub(crate) effort: Vec<f64>,
    /// Position limits of every DoF (velocity index).
    pub(crate) limits: Vec<JointLimits>,
}

/// One priority level, as solved.
#[derive(Clone, Debug)]
pub(crate) struct Level {
    /// Its name in the spec.
    pub(crate) name: String,
    /// Its category.
    pub(crate) category: Category,
    /// Its primitives (indices), in spec order.
    pub(crate) primitives: Vec<usize>,
    /// Most rows it has in one cycle (capped, see [`super::build`]).
    pub(crate) max_rows: usize,
    /// The second half of a specified level split in two (a constraint
    /// level's distance rows after its joint limits): not listed by
    /// [`crate::Controller::levels`].
    pub(crate) sub: bool,
}

/// One side of a joint's position limit.
#[derive(Clone, Debug)]
pub(crate) struct LimitRow {
    /// The DoF (velocity index).
    pub(crate) dof: usize,
    /// +1: the lower limit (distance `q - lower`); -1: the upper limit (`upper - q`).
    pub(crate) side: f64,
    /// The limit's position (rad or m).
    pub(crate) limit: f64,
}

/// A collision capsule of the robot, in its body's frame.
#[derive(Clone, Debug)]
pub(crate) struct CapsuleRef {
    /// The body it is fixed to.
    pub(crate) body: BodyId,
    /// First end of its segment (body frame).
    pub(crate) a: Vec3,
    /// Second end of its segment (body frame).
    pub(crate) b: Vec3,
    /// Its radius (m).
    pub(crate) radius: f64,
}

/// What a primitive controls, resolved against the robot.
#[derive(Clone, Debug)]
pub(crate) enum Resolved {
    /// Position / orientation / pose of a frame point. `sel[..n]` lists the
    /// controlled rows (0-2 linear, 3-5 angular).
    Frame {
        /// The frame.
        frame: FrameId,
        /// Its body.
        body: BodyId,
        /// The controlled point in the frame.
        offset: Vec3,
        /// The controlled rows.
        sel: [usize; 6],
        /// How many of `sel` are used.
        n: usize,
    },
    /// The centre of mass, rows `sel[..n]` of `x, y, z`.
    Com {
        /// The controlled rows.
        sel: [usize; 6],
        /// How many of `sel` are used.
        n: usize,
    },
    /// A joint-space posture over these DoFs.
    JointPosture {
        /// The DoFs (velocity indices).
        dofs: Vec<usize>,
    },
    /// The gravity-effort posture over these DoFs.
    EffortPosture {
        /// The DoFs (velocity indices).
        dofs: Vec<usize>,
    },
    /// Symmetry of joint pairs `q_l = s q_r`.
    Symmetry {
        /// `(l, r, s)` per pair (velocity indices).
        pairs: Vec<(usize, usize, f64)>,
    },
    /// Joint-limit rows, one per finite limit side.
    JointLimits {
        /// The limit sides.
        rows: Vec<LimitRow>,
    },
    /// Obstacle rows: [`MAX_OBSTACLES`] per capsule.
    Obstacles {
        /// The capsules (indices into [`HierarchyModel::capsules`]).
        capsules: Vec<usize>,
    },
    /// Self-collision rows, one per capsule pair.
    SelfCollision {
        /// The capsule pairs.
        pairs: Vec<(usize, usize)>,
    },
    /// A foot (sole) support: six rows.
    Foot {
        /// The sole's link frame.
        frame: FrameId,
        /// Its body.
        body: BodyId,
        /// The sole's centre in the body.
        offset: Vec3,
        /// The sole frame's rotation from the body.
        sole_from_body: Mat3,
        /// The sole's half extents (x, y) (m).
        half: [f64; 2],
        /// Friction coefficient.
        friction: f64,
    },
    /// A point support: three rows.
    Point {
        /// The contact's frame.
        frame: FrameId,
        /// Its body.
        body: BodyId,
        /// The contact point in the body.
        offset: Vec3,
        /// Friction coefficient.
        friction: f64,
    },
}

impl Resolved {
    /// Number of rows the primitive can have at most.
    pub(crate) fn max_rows(&self) -> usize {
        match self {
            Resolved::Frame { n, .. } | Resolved::Com { n, .. } => *n,
            Resolved::Foot { .. } => 6,
            Resolved::Point { .. } => 3,
            _ => self.constraint_rows(),
        }
    }
    /// Number of constraint rows (distance-type rows with a state).
    pub(crate) fn constraint_rows(&self) -> usize {
        match self {
            Resolved::JointLimits { rows } => rows.len(),
            Resolved::Obstacles { capsules } => capsules.len() * MAX_OBSTACLES,
            Resolved::SelfCollision { pairs } => pairs.len(),
            _ => 0,
        }
    }
}
