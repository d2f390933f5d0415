//! The immutable kinematic tree: bodies, joints, frames, limits.

use crate::spatial::{Inertia, Motion, Se3, Vec3};

/// Index of a moving body (a link that is the child of a moving joint, or the
/// floating base). Bodies are ordered so that `parent[i] < i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BodyId(pub usize);

/// Index of a frame. Every URDF link is a frame, in URDF declaration order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FrameId(pub usize);

/// The motion a joint allows between its parent body and its own body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// Six-DoF free-flyer (the floating base): `q = [p, quat xyzw]` (nq 7),
    /// `v = [v_base, w_base]` in the base frame (nv 6).
    Free,
    /// Rotation about a unit axis of the joint frame (URDF revolute and continuous).
    Revolute {
        /// Unit axis in the joint frame.
        axis: Vec3,
    },
    /// Translation along a unit axis of the joint frame.
    Prismatic {
        /// Unit axis in the joint frame.
        axis: Vec3,
    },
}

impl JointKind {
    /// Number of velocity coordinates of this joint.
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Free => 6,
            _ => 1,
        }
    }
    /// Number of configuration coordinates of this joint.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Free => 7,
            _ => 1,
        }
    }
    /// The motion subspace column of a 1-DoF joint, in the joint frame.
    #[inline(always)]
    pub(crate) fn axis_motion(&self) -> Motion {
        match *self {
            JointKind::Revolute { axis } => Motion::new(Vec3::ZERO, axis),
            JointKind::Prismatic { axis } => Motion::new(axis, Vec3::ZERO),
            JointKind::Free => Motion::ZERO,
        }
    }
}

/// A URDF `<mimic>` coupling that the model honours: this joint's position is
/// `multiplier * q[master] + offset` and it has no degree of freedom of its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mimic {
    /// The multiplier.
    pub multiplier: f64,
    /// The offset (rad or m).
    pub offset: f64,
}

/// Position, velocity and effort limits of a 1-DoF joint (from URDF `<limit>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad or m); `-inf` for continuous joints.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` for continuous joints.
    pub upper: f64,
    /// Maximum effort (N m or N). The URDF must give it for every moving
    /// joint (`ModelError::NoEffortLimit`); `+inf` only for a mimic joint
    /// without one.
    pub effort: f64,
    /// Maximum velocity (rad/s or m/s); `+inf` when the URDF gives none.
    pub velocity: f64,
}

impl JointLimits {
    /// No limits at all.
    pub const NONE: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        effort: f64::INFINITY,
        velocity: f64::INFINITY,
    };
}

/// A moving body and the joint that connects it to its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// The URDF link name of this body.
    pub name: String,
    /// The joint's name (`"root_joint"` for the floating base).
    pub joint_name: String,
    /// Parent body, `None` when attached to the world.
    pub parent: Option<BodyId>,
    /// The joint.
    pub kind: JointKind,
    /// Placement of the joint frame (at zero joint position) in the parent
    /// body frame (or the world frame for a root body).
    pub parent_from_joint: Se3,
    /// Inertia of this body and of every link rigidly attached to it,
    /// expressed in the body frame.
    pub inertia: Inertia,
    /// First index of this joint in `q`.
    pub idx_q: usize,
    /// First index of this joint in `v`.
    pub idx_v: usize,
    /// Set when this joint follows another (`idx_q`, `idx_v` are then the master's).
    pub mimic: Option<Mimic>,
    /// Viscous damping (URDF `<dynamics damping>`), N m s/rad or N s/m.
    pub damping: f64,
    /// Coulomb friction (URDF `<dynamics friction>`), N m or N.
    pub friction: f64,
    /// For a 1-DoF joint whose axis is a coordinate axis: its index and
    /// sign, so that kinematics can skip the general axis-angle product.
    pub(crate) aligned: Option<(usize, f64)>,
}

/// An addressable frame rigidly attached to a body (or to the world).
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// The URDF link name.
    pub name: String,
    /// The body carrying the frame, `None` for the world.
    pub body: Option<BodyId>,
    /// Placement of the frame in its body's frame.
    pub body_from_frame: Se3,
}

/// The immutable kinematic and dynamic description of a robot.
///
/// Built once (from URDF with [`crate::ModelBuilder`]) and shared read-only by
/// every algorithm; all mutable state lives in [`crate::Data`].
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The URDF robot name.
    pub name: String,
    /// Moving bodies, `parent[i] < i`.
    pub bodies: Vec<Body>,
    /// Every URDF link as a frame, in URDF declaration order.
    pub frames: Vec<Frame>,
    /// Number of configuration coordinates.
    pub nq: usize,
    /// Number of velocity coordinates (degrees of freedom).
    pub nv: usize,
    /// Name of each velocity coordinate: `base_x .. base_rz` for a floating
    /// base, then joint names.
    pub dof_names: Vec<String>,
    /// Limits of each body's joint (parallel to `bodies`, kept apart so
    /// that `Body` stays small in the hot loops).
    pub limits: Vec<JointLimits>,
    /// Gravity acceleration in the world frame (default `[0, 0, -9.81]`).
    pub gravity: Vec3,
    /// Ancestors of each velocity coordinate in the DoF-level tree
    /// (`lambda(k)`, `lambda(lambda(k))`, ...; nearest first), stored flat:
    /// those of `k` are `dof_ancestors[dof_ancestors_start[k]..dof_ancestors_start[k + 1]]`.
    /// The sparse factorization of `A` only touches these entries. A model
    /// with honoured mimic joints uses a chain (dense factorization).
    pub(crate) dof_ancestors: Vec<usize>,
    pub(crate) dof_ancestors_start: Vec<usize>,
    /// One past the last descendant of each DoF (descendants are contiguous
    /// in depth-first order): `k`'s subtree is `k..dof_subtree_end[k]`.
    pub(crate) dof_subtree_end: Vec<usize>,
    /// Motion axes: one per 1-DoF body and six for the free-flyer. Axis `k`
    /// belongs to `axis_body[k]`, drives velocity coordinate `axis_dof[k]`
    /// with factor `axis_scale[k]` (the mimic multiplier, 1 otherwise).
    pub(crate) axis_body: Vec<usize>,
    pub(crate) axis_dof: Vec<usize>,
    pub(crate) axis_scale: Vec<f64>,
    /// First motion axis of each body.
    pub(crate) body_axis: Vec<usize>,
    /// Whether any joint is a honoured mimic joint.
    pub(crate) has_mimic: bool,
}

impl Model {
    /// Whether the model has a floating base.
    pub fn is_floating(&self) -> bool {
        self.bodies
            .first()
            .is_some_and(|b| b.kind == JointKind::Free)
    }
    /// Number of actuated velocity coordinates (`nv - 6` for a floating base).
    pub fn n_actuated(&self) -> usize {
        if self.is_floating() {
            self.nv - 6
        } else {
            self.nv
        }
    }
    /// Number of moving bodies.
    pub fn n_bodies(&self) -> usize {
        self.bodies.len()
    }
    /// Looks up a frame by URDF link name.
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frames.iter().position(|f| f.name == name).map(FrameId)
    }
    /// Looks up a frame, or an error naming it.
    pub fn frame(&self, name: &str) -> Result<FrameId, crate::ModelError> {
        self.frame_id(name)
            .ok_or_else(|| crate::ModelError::UnknownFrame {
                name: name.to_string(),
            })
    }
    /// Looks up a body by the name of its joint.
    pub fn joint_body(&self, joint: &str) -> Option<BodyId> {
        self.bodies
            .iter()
            .position(|b| b.joint_name == joint)
            .map(BodyId)
    }
    /// The velocity index of a (non-base) degree of freedom by joint name.
    pub fn dof_index(&self, joint: &str) -> Option<usize> {
        self.dof_names.iter().position(|n| n == joint)
    }
    /// Position, velocity and effort limits of each velocity coordinate
    /// (unbounded for the floating base).
    pub fn dof_limits(&self) -> Vec<JointLimits> {
        let mut out = vec![JointLimits::NONE; self.nv];
        for (b, lim) in self.bodies.iter().zip(&self.limits) {
            if b.mimic.is_none() && b.kind != JointKind::Free {
                out[b.idx_v] = *lim;
            }
        }
        out
    }
    /// Total mass of the moving bodies (kg). For a fixed base, links welded
    /// to the world are not included.
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }
    /// Ancestors of velocity coordinate `k` in the DoF tree, nearest first:
    /// the columns where row `k` of `A` (and of its factor) can be non-zero
    /// left of the diagonal.
    #[inline(always)]
    pub fn dof_ancestors(&self, k: usize) -> &[usize] {
        &self.dof_ancestors[self.dof_ancestors_start[k]..self.dof_ancestors_start[k + 1]]
    }
    /// Limits of the joint of body `b` (unbounded for the free-flyer).
    pub fn body_limits(&self, b: BodyId) -> JointLimits {
        self.limits[b.0]
    }
    /// The neutral configuration: zero joints, identity base orientation
    /// at the origin.
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        if self.is_floating() {
            q[6] = 1.0;
        }
        q
    }
}
