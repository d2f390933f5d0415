//! What a caller builds a hierarchy from: levels of primitives with their
//! kinds, control laws, gains and goals (paper Fig. 1 and Fig. 2).

/// The category of a priority level (paper Eq. 2 and Eq. 20), in the order
/// the hierarchy requires them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Category {
    /// Support contacts (feet): the base of the hierarchy for a floating robot.
    Support,
    /// Non-contact constraints: joint limits, obstacles, self-collision.
    Constraint,
    /// The optional balance level (Eq. 20), usually the centre of mass.
    Balance,
    /// Operational tasks: hands, head, hip, torso.
    Task,
    /// Postures: the residual redundancy.
    Posture,
}

impl Category {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Category::Support => "support",
            Category::Constraint => "constraint",
            Category::Balance => "balance",
            Category::Task => "task",
            Category::Posture => "posture",
        }
    }
}

/// A mirror pair for the symmetry posture: `q_left = sign * q_right`.
#[derive(Clone, Debug, PartialEq)]
pub struct MirrorPair {
    /// Left joint name.
    pub left: String,
    /// Right joint name.
    pub right: String,
    /// `+1` or `-1`.
    pub sign: f64,
}

/// What a primitive controls.
#[derive(Clone, Debug, PartialEq)]
pub enum PrimitiveKind {
    /// Position of a point of a frame (`offset` in the frame), world axes;
    /// `axes` selects x, y, z (hip height is `[false, false, true]`).
    Position {
        /// URDF link name.
        frame: String,
        /// Point in the frame (m).
        offset: [f64; 3],
        /// Controlled world axes.
        axes: [bool; 3],
    },
    /// Orientation of a frame, as a rotation vector error in world axes.
    Orientation {
        /// URDF link name.
        frame: String,
        /// Controlled world rotation axes.
        axes: [bool; 3],
    },
    /// Position and orientation of a frame: rows linear x y z, angular x y z.
    Pose {
        /// URDF link name.
        frame: String,
        /// Point in the frame (m).
        offset: [f64; 3],
        /// Controlled rows.
        axes: [bool; 6],
    },
    /// The centre of mass (world axes).
    CenterOfMass {
        /// Controlled world axes (`[true, true, false]` for balance over the feet).
        axes: [bool; 3],
    },
    /// Joint-space posture toward optimal joint values (the goal's `posture`).
    JointPosture {
        /// Joints; empty means every actuated joint.
        joints: Vec<String>,
    },
    /// Effort-minimizing posture: descends `1/2 sum g_j(q)^2` over the
    /// selected revolute joints (gravity torques).
    EffortPosture {
        /// Joints; empty means every actuated revolute joint.
        joints: Vec<String>,
    },
    /// Symmetry posture: drives mirror joints toward `q_left = sign q_right`.
    SymmetryPosture {
        /// The mirror pairs.
        pairs: Vec<MirrorPair>,
    },
    /// Joint-limit avoidance (Eq. 15-16): one row per joint side inside its zone.
    JointLimits {
        /// Joints; empty means every actuated joint with finite limits.
        joints: Vec<String>,
    },
    /// Near-body obstacle avoidance (Eq. 14, 17) between the robot's capsules
    /// and the world obstacles set on the controller.
    Obstacles {
        /// Robot capsule names; empty means all of them.
        capsules: Vec<String>,
    },
    /// Self-collision avoidance between pairs of the robot's capsules.
    SelfCollision {
        /// Capsule pairs; empty means the collision model's pair list.
        pairs: Vec<[String; 2]>,
    },
    /// A rigid 6D foot contact at a sole of the collision model.
    Foot {
        /// Sole name in the collision model (`left_foot`, `right_foot`).
        sole: String,
        /// Coulomb friction coefficient for the feasibility check.
        friction: f64,
    },
    /// A point contact (3D) at a point of a frame.
    PointContact {
        /// URDF link name.
        frame: String,
        /// Point in the frame (m).
        offset: [f64; 3],
        /// Coulomb friction coefficient.
        friction: f64,
    },
}

impl PrimitiveKind {
    /// The category of levels this kind belongs in (tasks may also sit in a
    /// balance level).
    pub fn category(&self) -> Category {
        match self {
            PrimitiveKind::Position { .. }
            | PrimitiveKind::Orientation { .. }
            | PrimitiveKind::Pose { .. }
            | PrimitiveKind::CenterOfMass { .. } => Category::Task,
            PrimitiveKind::JointPosture { .. }
            | PrimitiveKind::EffortPosture { .. }
            | PrimitiveKind::SymmetryPosture { .. } => Category::Posture,
            PrimitiveKind::JointLimits { .. }
            | PrimitiveKind::Obstacles { .. }
            | PrimitiveKind::SelfCollision { .. } => Category::Constraint,
            PrimitiveKind::Foot { .. } | PrimitiveKind::PointContact { .. } => Category::Support,
        }
    }
    /// Whether its goal has a position: a frame point or the CoM.
    pub fn takes_position_goal(&self) -> bool {
        matches!(
            self,
            PrimitiveKind::Position { .. }
                | PrimitiveKind::Pose { .. }
                | PrimitiveKind::CenterOfMass { .. }
        )
    }
    /// Whether its goal has an orientation.
    pub fn takes_orientation_goal(&self) -> bool {
        matches!(
            self,
            PrimitiveKind::Orientation { .. } | PrimitiveKind::Pose { .. }
        )
    }
    /// Whether its goal has a posture (joint values).
    pub fn takes_posture_goal(&self) -> bool {
        matches!(self, PrimitiveKind::JointPosture { .. })
    }
    /// A short snake_case name of the kind.
    pub fn name(&self) -> &'static str {
        match self {
            PrimitiveKind::Position { .. } => "position",
            PrimitiveKind::Orientation { .. } => "orientation",
            PrimitiveKind::Pose { .. } => "pose",
            PrimitiveKind::CenterOfMass { .. } => "center_of_mass",
            PrimitiveKind::JointPosture { .. } => "joint_posture",
            PrimitiveKind::EffortPosture { .. } => "effort_posture",
            PrimitiveKind::SymmetryPosture { .. } => "symmetry_posture",
            PrimitiveKind::JointLimits { .. } => "joint_limits",
            PrimitiveKind::Obstacles { .. } => "obstacles",
            PrimitiveKind::SelfCollision { .. } => "self_collision",
            PrimitiveKind::Foot { .. } => "foot",
            PrimitiveKind::PointContact { .. } => "point_contact",
        }
    }
}

/// The task control law that turns goal and state into a desired task
/// acceleration `F*`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// PD with velocity saturation (Fig. 2): `F* = a_d + K_d (sat(K_p/K_d e) + v_d - xdot)`.
    Pd,
    /// Impedance (Eq. 11): `F* = a_d + M^-1 (D (v_d - xdot) + K e + f_int)`.
    Impedance,
    /// Hybrid position/force (Eq. 13): rows outside `force_axes` follow the
    /// PD law (`Omega_m`); rows in `force_axes` (`Omega_f`) command the task
    /// force `f_d + k_f (f_d - f_m)` (goal force, `force_gain`, measured
    /// force) and carry no motion law. The motion rows are solved for what
    /// the force rows leave, and lower levels cannot move along either.
    Hybrid {
        /// Force-controlled rows (same row order as the task).
        force_axes: [bool; 6],
    },
}

/// Gains and limits of a primitive. Arrays are per task row in the task's
/// row order (linear x y z then angular x y z); postures and constraints use
/// the first entry. Every row's stiffness and damping must give a stable
/// discrete loop at the controller's period ([`crate::bounds`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Stiffness `K_p` (1/s^2, or N/m for impedance).
    pub stiffness: [f64; 6],
    /// Damping `K_d` (1/s, or N s/m for impedance).
    pub damping: [f64; 6],
    /// Desired apparent inertia `M_des` of the impedance law (kg).
    pub inertia: [f64; 6],
    /// Maximum linear velocity the PD law commands (m/s; rad/s for postures).
    pub max_velocity: f64,
    /// Maximum angular velocity the PD law commands (rad/s).
    pub max_angular_velocity: f64,
    /// Maximum task force `|Lambda* F*|` (N), at most the robot's force
    /// cap ([`crate::Bounds::force`]); infinity (the default) is that cap,
    /// which the controller writes in its place.
    pub max_force: f64,
    /// Gain of the force loop in hybrid control (dimensionless, below 0.5:
    /// see [`crate::bounds`]).
    pub force_gain: f64,
    /// Constraints: the distance to keep (m, or rad for joint limits).
    pub safety_distance: f64,
    /// Constraints: the distance below which the constraint activates.
    pub activation_distance: f64,
    /// Constraints: release only beyond `activation_distance * (1 + hysteresis)`
    /// unless the lower levels pull away.
    pub hysteresis: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            stiffness: [100.0; 6],
            damping: [20.0; 6],
            inertia: [1.0; 6],
            max_velocity: 1.0,
            max_angular_velocity: 2.0,
            max_force: f64::INFINITY,
            force_gain: 0.0,
            safety_distance: 0.05,
            activation_distance: 0.15,
            hysteresis: 0.2,
        }
    }
}

/// A goal; `None` leaves the current value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Goal {
    /// Desired position (m): frame point or CoM.
    pub position: Option<[f64; 3]>,
    /// Desired orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: Option<[f64; 4]>,
    /// Desired velocity, per task row (linear then angular).
    pub velocity: Option<[f64; 6]>,
    /// Feed-forward acceleration, per task row.
    pub acceleration: Option<[f64; 6]>,
    /// Desired force (hybrid) per task row.
    pub force: Option<[f64; 6]>,
    /// Measured interaction force `f_int` at the task point: the force the
    /// environment applies to the robot, world axes (impedance, Eq. 10-11:
    /// it is compensated in the torques and enters the impedance law).
    pub measured_force: Option<[f64; 6]>,
    /// Posture: optimal joint values, one per posture joint.
    pub posture: Option<Vec<f64>>,
}

/// One priority level: a stack of primitives of one category (Eq. 6, 18, 19).
#[derive(Clone, Debug, PartialEq)]
pub struct LevelSpec {
    /// Level name.
    pub name: String,
    /// Category.
    pub category: Category,
    /// Primitives stacked at this level.
    pub primitives: Vec<PrimitiveSpec>,
}

/// One control primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct PrimitiveSpec {
    /// Unique name (`right_hand`, `com`, ...).
    pub name: String,
    /// What it controls.
    pub kind: PrimitiveKind,
    /// Its control law (tasks).
    pub law: Law,
    /// Gains.
    pub gains: Gains,
    /// Initial goal; unset task goals default to the current state at the
    /// first cycle (the primitive holds where it is).
    pub goal: Goal,
    /// Whether it starts active (blended in over the blend time when switched).
    pub enabled: bool,
}

impl PrimitiveSpec {
    /// A primitive with default gains, PD law, no goal, enabled.
    pub fn new(name: impl Into<String>, kind: PrimitiveKind) -> Self {
        PrimitiveSpec {
            name: name.into(),
            kind,
            law: Law::Pd,
            gains: Gains::default(),
            goal: Goal::default(),
            enabled: true,
        }
    }
    /// Sets the gains.
    pub fn with_gains(mut self, gains: Gains) -> Self {
        self.gains = gains;
        self
    }
    /// Sets the goal.
    pub fn with_goal(mut self, goal: Goal) -> Self {
        self.goal = goal;
        self
    }
    /// Sets the law.
    pub fn with_law(mut self, law: Law) -> Self {
        self.law = law;
        self
    }
}

/// Options of the hierarchy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Directions of a level whose normalised eigenvalue of the prioritized
    /// inverse inertia (the fraction of their unprioritized mobility left)
    /// falls below `discard_threshold` are damped: their gain fades as
    /// `lambda / threshold^2` toward zero, and lower levels regain them.
    pub discard_threshold: f64,
    /// A primitive is infeasible when its margin falls below this (by
    /// default where its directions start to be damped).
    pub feasibility_threshold: f64,
    /// It is feasible again above `feasibility_threshold * (1 + feasibility_hysteresis)`.
    pub feasibility_hysteresis: f64,
    /// Time over which a primitive or constraint row blends in or out (s).
    pub blend_time: f64,
    /// Saturate torques at the URDF effort limits.
    pub saturate_torques: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            discard_threshold: 0.15,
            feasibility_threshold: 0.15,
            feasibility_hysteresis: 0.5,
            blend_time: 0.05,
            saturate_torques: true,
        }
    }
}

/// A whole hierarchy.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct HierarchySpec {
    /// Levels, highest priority first.
    pub levels: Vec<LevelSpec>,
    /// Options.
    pub options: Options,
}
