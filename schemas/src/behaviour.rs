//! A behaviour as data: the composition that `robots/<robot>/behaviours/*.json`
//! hold, the HTTP supervisor accepts and `strata/<robot>/behaviour` answers.

use schemars::JsonSchema;
use serde::{Deserialize, Deserializer, Serialize};
use strata_control::{
    Category, ControlError, Gains, HierarchySpec, Law, LevelSpec, MAX_OBSTACLES, MirrorPair,
    Options, PrimitiveKind, PrimitiveSpec, Shape,
};
use strata_model::spatial::{Mat3, Vec3};

use crate::error::{WireError, check_finite, code, deserialize_tagged, join};
use crate::goal::unit_quaternion;
use crate::keys::check_id;
use crate::{GainsMsg, GoalMsg};

/// A behaviour: levels of primitives, highest priority first, with the
/// supervisor's infeasibility policy.
///
/// ```json
/// {"name": "stand", "levels": [
///   {"name": "supports", "category": "support", "primitives": [
///     {"name": "left_foot", "kind": {"type": "foot", "sole": "left_foot", "friction": 0.8}},
///     {"name": "right_foot", "kind": {"type": "foot", "sole": "right_foot", "friction": 0.8}}]},
///   {"name": "balance", "category": "balance", "primitives": [
///     {"name": "com", "kind": {"type": "center_of_mass", "axes": [true, true, false]},
///      "gains": {"stiffness": 100, "damping": 20}}]},
///   {"name": "postures", "category": "posture", "primitives": [
///     {"name": "posture", "kind": {"type": "joint_posture"}}]}]}
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BehaviourSpec {
    /// Behaviour name (`[a-z0-9_]`, 1 to 64 characters).
    pub name: String,
    /// What it does, for a person.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Levels, highest priority first, in category order: support,
    /// constraint, balance, task, posture.
    pub levels: Vec<LevelMsg>,
    /// Options of the hierarchy; absent fields take the controller's defaults.
    #[serde(default)]
    pub options: OptionsMsg,
    /// World obstacles for the obstacle constraints (at most 8).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ShapeMsg>,
    /// What the supervisor does when a primitive becomes infeasible, unless
    /// the primitive says otherwise.
    #[serde(default)]
    pub policy: Policy,
    /// The behaviour to switch to under the `switch` policy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
}

/// One priority level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LevelMsg {
    /// Level name.
    pub name: String,
    /// Its category.
    pub category: CategoryMsg,
    /// Primitives stacked at this level (at least one).
    pub primitives: Vec<PrimitiveMsg>,
}

/// One primitive of a behaviour.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveMsg {
    /// Unique name; it is the `<p>` of its keys.
    pub name: String,
    /// What it controls.
    pub kind: KindMsg,
    /// Control law of a task (default `pd`).
    #[serde(default)]
    pub law: LawMsg,
    /// Gains over the controller's defaults.
    #[serde(default)]
    pub gains: GainsMsg,
    /// Initial goal; an unset task goal holds the state of the first cycle.
    #[serde(default)]
    pub goal: GoalMsg,
    /// Whether it starts enabled (default `true`).
    #[serde(default = "enabled_by_default")]
    pub enabled: bool,
    /// Overrides the behaviour's policy for this primitive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<Policy>,
    /// Overrides the behaviour's fallback for this primitive.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
}

fn enabled_by_default() -> bool {
    true
}

/// The category of a level (paper Eq. 2 and Eq. 20).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CategoryMsg {
    /// Support contacts (feet).
    Support,
    /// Joint limits, obstacles, self-collision.
    Constraint,
    /// The balance level (tasks, usually the centre of mass).
    Balance,
    /// Operational tasks.
    Task,
    /// Postures.
    Posture,
}

impl From<CategoryMsg> for Category {
    fn from(c: CategoryMsg) -> Self {
        match c {
            CategoryMsg::Support => Category::Support,
            CategoryMsg::Constraint => Category::Constraint,
            CategoryMsg::Balance => Category::Balance,
            CategoryMsg::Task => Category::Task,
            CategoryMsg::Posture => Category::Posture,
        }
    }
}

impl From<Category> for CategoryMsg {
    fn from(c: Category) -> Self {
        match c {
            Category::Support => CategoryMsg::Support,
            Category::Constraint => CategoryMsg::Constraint,
            Category::Balance => CategoryMsg::Balance,
            Category::Task => CategoryMsg::Task,
            Category::Posture => CategoryMsg::Posture,
        }
    }
}

/// The task control law: `"pd"`, `"impedance"` or
/// `{"hybrid": {"force_axes": [false, false, true, false, false, false]}}`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum LawMsg {
    /// PD with velocity saturation (Fig. 2).
    #[default]
    Pd,
    /// Impedance (Eq. 11); needs `gains.inertia`.
    Impedance,
    /// Hybrid position/force (Eq. 13).
    Hybrid {
        /// Force-controlled rows (linear x y z, angular x y z); the others
        /// follow the PD law.
        force_axes: [bool; 6],
    },
}

impl From<LawMsg> for Law {
    fn from(l: LawMsg) -> Self {
        match l {
            LawMsg::Pd => Law::Pd,
            LawMsg::Impedance => Law::Impedance,
            LawMsg::Hybrid { force_axes } => Law::Hybrid { force_axes },
        }
    }
}

impl From<Law> for LawMsg {
    fn from(l: Law) -> Self {
        match l {
            Law::Pd => LawMsg::Pd,
            Law::Impedance => LawMsg::Impedance,
            Law::Hybrid { force_axes } => LawMsg::Hybrid { force_axes },
        }
    }
}

/// What the supervisor does when a primitive becomes infeasible.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Policy {
    /// Hold: every task's goal frozen at its current state.
    Halt,
    /// Restore the primitive's last goal under which it was feasible.
    Retreat,
    /// Switch to the fallback behaviour.
    Switch,
    /// Report it (a `policy` event) and change nothing.
    #[default]
    Notify,
}

/// A mirror pair of the symmetry posture: `q_left = sign * q_right`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MirrorPairMsg {
    /// Left joint.
    pub left: String,
    /// Right joint.
    pub right: String,
    /// `1` or `-1`.
    pub sign: f64,
}

fn all3() -> [bool; 3] {
    [true; 3]
}

fn all6() -> [bool; 6] {
    [true; 6]
}

/// What a primitive controls, tagged by `type` (the kinds of
/// `strata_control::PrimitiveKind`). Frames are URDF link names; joints are
/// model DoF names; capsules and soles are names of the robot's collision
/// model. Axes are world axes.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum KindMsg {
    /// Position of a point of a frame (task).
    Position {
        /// Link name.
        frame: String,
        /// The point in the frame (m); default the frame origin.
        #[serde(default)]
        offset: [f64; 3],
        /// Controlled axes x y z; default all.
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    /// Orientation of a frame (task).
    Orientation {
        /// Link name.
        frame: String,
        /// Controlled rotation axes x y z; default all.
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    /// Position and orientation of a frame (task).
    Pose {
        /// Link name.
        frame: String,
        /// The point in the frame (m); default the frame origin.
        #[serde(default)]
        offset: [f64; 3],
        /// Controlled rows: linear x y z, angular x y z; default all.
        #[serde(default = "all6")]
        axes: [bool; 6],
    },
    /// The centre of mass (task; usually in the balance level).
    CenterOfMass {
        /// Controlled axes x y z; default all (`[true, true, false]` for
        /// balance over the feet).
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    /// Joint posture toward the goal's `posture` (posture).
    JointPosture {
        /// Joints; default every actuated joint.
        #[serde(default)]
        joints: Vec<String>,
    },
    /// Effort-minimizing posture: least gravity torques (posture).
    EffortPosture {
        /// Joints; default every actuated revolute joint.
        #[serde(default)]
        joints: Vec<String>,
    },
    /// Symmetry posture (posture).
    SymmetryPosture {
        /// Mirror pairs.
        pairs: Vec<MirrorPairMsg>,
    },
    /// Joint-limit avoidance (constraint).
    JointLimits {
        /// Joints; default every actuated joint with finite limits.
        #[serde(default)]
        joints: Vec<String>,
    },
    /// Near-body obstacle avoidance against the world obstacles (constraint).
    Obstacles {
        /// Robot capsules; default all.
        #[serde(default)]
        capsules: Vec<String>,
    },
    /// Self-collision avoidance (constraint).
    SelfCollision {
        /// Capsule pairs; default the collision model's pair list.
        #[serde(default)]
        pairs: Vec<[String; 2]>,
    },
    /// A rigid 6D foot contact at a sole (support).
    Foot {
        /// Sole name (`left_foot`).
        sole: String,
        /// Coulomb friction coefficient, > 0.
        #[schemars(extend("exclusiveMinimum" = 0))]
        friction: f64,
    },
    /// A point contact (support).
    PointContact {
        /// Link name.
        frame: String,
        /// The point in the frame (m); default the frame origin.
        #[serde(default)]
        offset: [f64; 3],
        /// Coulomb friction coefficient, > 0.
        #[schemars(extend("exclusiveMinimum" = 0))]
        friction: f64,
    },
}

/// [`KindMsg`] externally tagged, for [`deserialize_tagged`]: the same
/// variants, fields and defaults (the compiler checks the first two).
#[derive(Deserialize)]
#[serde(remote = "KindMsg", rename_all = "snake_case", deny_unknown_fields)]
enum KindRepr {
    Position {
        frame: String,
        #[serde(default)]
        offset: [f64; 3],
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    Orientation {
        frame: String,
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    Pose {
        frame: String,
        #[serde(default)]
        offset: [f64; 3],
        #[serde(default = "all6")]
        axes: [bool; 6],
    },
    CenterOfMass {
        #[serde(default = "all3")]
        axes: [bool; 3],
    },
    JointPosture {
        #[serde(default)]
        joints: Vec<String>,
    },
    EffortPosture {
        #[serde(default)]
        joints: Vec<String>,
    },
    SymmetryPosture {
        pairs: Vec<MirrorPairMsg>,
    },
    JointLimits {
        #[serde(default)]
        joints: Vec<String>,
    },
    Obstacles {
        #[serde(default)]
        capsules: Vec<String>,
    },
    SelfCollision {
        #[serde(default)]
        pairs: Vec<[String; 2]>,
    },
    Foot {
        sole: String,
        friction: f64,
    },
    PointContact {
        frame: String,
        #[serde(default)]
        offset: [f64; 3],
        friction: f64,
    },
}

impl<'de> Deserialize<'de> for KindMsg {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserialize_tagged(deserializer, |de| KindRepr::deserialize(de))
    }
}

impl KindMsg {
    /// Validates and converts: names non-empty, offsets finite, some axis
    /// selected, friction positive, mirror signs +-1. Paths are relative to
    /// the kind (`axes`, `pairs[1].sign`). Names are checked against the
    /// model by the controller.
    pub fn to_kind(&self) -> Result<PrimitiveKind, WireError> {
        let name = |field: &str, s: &str| {
            if s.is_empty() {
                Err(WireError::new(
                    code::INVALID_VALUE,
                    field,
                    "must not be empty",
                ))
            } else {
                Ok(s.to_string())
            }
        };
        let names = |field: &str, list: &[String]| -> Result<Vec<String>, WireError> {
            list.iter()
                .enumerate()
                .map(|(i, s)| name(&format!("{field}[{i}]"), s))
                .collect()
        };
        let axes = |a: &[bool]| {
            if a.iter().any(|x| *x) {
                Ok(())
            } else {
                Err(WireError::new(
                    code::INVALID_VALUE,
                    "axes",
                    "no axis selected",
                ))
            }
        };
        let friction = |mu: f64| {
            if mu.is_finite() && mu > 0.0 {
                Ok(mu)
            } else {
                Err(WireError::new(
                    code::OUT_OF_RANGE,
                    "friction",
                    format!("{mu} is out of range: must be > 0"),
                ))
            }
        };
        Ok(match self {
            KindMsg::Position {
                frame,
                offset,
                axes: a,
            } => {
                check_finite("offset", offset)?;
                axes(a)?;
                PrimitiveKind::Position {
                    frame: name("frame", frame)?,
                    offset: *offset,
                    axes: *a,
                }
            }
            KindMsg::Orientation { frame, axes: a } => {
                axes(a)?;
                PrimitiveKind::Orientation {
                    frame: name("frame", frame)?,
                    axes: *a,
                }
            }
            KindMsg::Pose {
                frame,
                offset,
                axes: a,
            } => {
                check_finite("offset", offset)?;
                axes(a)?;
                PrimitiveKind::Pose {
                    frame: name("frame", frame)?,
                    offset: *offset,
                    axes: *a,
                }
            }
            KindMsg::CenterOfMass { axes: a } => {
                axes(a)?;
                PrimitiveKind::CenterOfMass { axes: *a }
            }
            KindMsg::JointPosture { joints } => PrimitiveKind::JointPosture {
                joints: names("joints", joints)?,
            },
            KindMsg::EffortPosture { joints } => PrimitiveKind::EffortPosture {
                joints: names("joints", joints)?,
            },
            KindMsg::SymmetryPosture { pairs } => {
                let mut out = Vec::with_capacity(pairs.len());
                for (i, p) in pairs.iter().enumerate() {
                    let at = format!("pairs[{i}]");
                    if p.sign != 1.0 && p.sign != -1.0 {
                        let msg = format!("{} is not 1 or -1", p.sign);
                        return Err(WireError::new(
                            code::INVALID_VALUE,
                            format!("{at}.sign"),
                            msg,
                        ));
                    }
                    out.push(MirrorPair {
                        left: name(&format!("{at}.left"), &p.left)?,
                        right: name(&format!("{at}.right"), &p.right)?,
                        sign: p.sign,
                    });
                }
                PrimitiveKind::SymmetryPosture { pairs: out }
            }
            KindMsg::JointLimits { joints } => PrimitiveKind::JointLimits {
                joints: names("joints", joints)?,
            },
            KindMsg::Obstacles { capsules } => PrimitiveKind::Obstacles {
                capsules: names("capsules", capsules)?,
            },
            KindMsg::SelfCollision { pairs } => {
                let mut out = Vec::with_capacity(pairs.len());
                for (i, [a, b]) in pairs.iter().enumerate() {
                    out.push([
                        name(&format!("pairs[{i}][0]"), a)?,
                        name(&format!("pairs[{i}][1]"), b)?,
                    ]);
                }
                PrimitiveKind::SelfCollision { pairs: out }
            }
            KindMsg::Foot { sole, friction: mu } => PrimitiveKind::Foot {
                sole: name("sole", sole)?,
                friction: friction(*mu)?,
            },
            KindMsg::PointContact {
                frame,
                offset,
                friction: mu,
            } => {
                check_finite("offset", offset)?;
                PrimitiveKind::PointContact {
                    frame: name("frame", frame)?,
                    offset: *offset,
                    friction: friction(*mu)?,
                }
            }
        })
    }

    /// The path (relative to the kind) of a joint, capsule or sole name, for
    /// locating the controller's `Unknown*` errors.
    fn name_path(&self, target: &str) -> String {
        let find = |field: &str, list: &[String]| {
            list.iter()
                .position(|s| s == target)
                .map_or_else(|| field.to_string(), |i| format!("{field}[{i}]"))
        };
        match self {
            KindMsg::JointPosture { joints }
            | KindMsg::EffortPosture { joints }
            | KindMsg::JointLimits { joints } => find("joints", joints),
            KindMsg::Obstacles { capsules } => find("capsules", capsules),
            KindMsg::SymmetryPosture { pairs } => pairs
                .iter()
                .enumerate()
                .find_map(|(i, p)| {
                    (p.left == target)
                        .then(|| format!("pairs[{i}].left"))
                        .or_else(|| (p.right == target).then(|| format!("pairs[{i}].right")))
                })
                .unwrap_or_else(|| "pairs".into()),
            KindMsg::SelfCollision { pairs } => pairs
                .iter()
                .enumerate()
                .find_map(|(i, p)| {
                    p.iter()
                        .position(|s| s == target)
                        .map(|k| format!("pairs[{i}][{k}]"))
                })
                .unwrap_or_else(|| "pairs".into()),
            KindMsg::Foot { .. } => "sole".into(),
            KindMsg::Position { .. }
            | KindMsg::Orientation { .. }
            | KindMsg::Pose { .. }
            | KindMsg::PointContact { .. } => "frame".into(),
            KindMsg::CenterOfMass { .. } => String::new(),
        }
    }
}

impl From<&PrimitiveKind> for KindMsg {
    fn from(k: &PrimitiveKind) -> Self {
        match k.clone() {
            PrimitiveKind::Position {
                frame,
                offset,
                axes,
            } => KindMsg::Position {
                frame,
                offset,
                axes,
            },
            PrimitiveKind::Orientation { frame, axes } => KindMsg::Orientation { frame, axes },
            PrimitiveKind::Pose {
                frame,
                offset,
                axes,
            } => KindMsg::Pose {
                frame,
                offset,
                axes,
            },
            PrimitiveKind::CenterOfMass { axes } => KindMsg::CenterOfMass { axes },
            PrimitiveKind::JointPosture { joints } => KindMsg::JointPosture { joints },
            PrimitiveKind::EffortPosture { joints } => KindMsg::EffortPosture { joints },
            PrimitiveKind::SymmetryPosture { pairs } => KindMsg::SymmetryPosture {
                pairs: pairs
                    .into_iter()
                    .map(|p| MirrorPairMsg {
                        left: p.left,
                        right: p.right,
                        sign: p.sign,
                    })
                    .collect(),
            },
            PrimitiveKind::JointLimits { joints } => KindMsg::JointLimits { joints },
            PrimitiveKind::Obstacles { capsules } => KindMsg::Obstacles { capsules },
            PrimitiveKind::SelfCollision { pairs } => KindMsg::SelfCollision { pairs },
            PrimitiveKind::Foot { sole, friction } => KindMsg::Foot { sole, friction },
            PrimitiveKind::PointContact {
                frame,
                offset,
                friction,
            } => KindMsg::PointContact {
                frame,
                offset,
                friction,
            },
        }
    }
}

/// Options of the hierarchy; absent fields take `strata_control::Options::default()`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct OptionsMsg {
    /// Normalised eigenvalue below which a direction is damped (default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub discard_threshold: Option<f64>,
    /// Margin below which a primitive is infeasible (default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub feasibility_threshold: Option<f64>,
    /// Feasible again above `feasibility_threshold * (1 + feasibility_hysteresis)` (default 0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub feasibility_hysteresis: Option<f64>,
    /// Time over which primitives and constraint rows blend in and out (s, default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub blend_time: Option<f64>,
    /// Saturate torques at the URDF effort limits (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturate_torques: Option<bool>,
}

impl OptionsMsg {
    /// Validates (finite, >= 0) over the defaults; paths name the field.
    pub fn to_options(&self) -> Result<Options, WireError> {
        let mut o = Options::default();
        for (field, v, out) in [
            (
                "discard_threshold",
                self.discard_threshold,
                &mut o.discard_threshold,
            ),
            (
                "feasibility_threshold",
                self.feasibility_threshold,
                &mut o.feasibility_threshold,
            ),
            (
                "feasibility_hysteresis",
                self.feasibility_hysteresis,
                &mut o.feasibility_hysteresis,
            ),
            ("blend_time", self.blend_time, &mut o.blend_time),
        ] {
            if let Some(x) = v {
                if !x.is_finite() {
                    return Err(WireError::new(
                        code::NON_FINITE,
                        field,
                        "value is not finite",
                    ));
                }
                if x < 0.0 {
                    return Err(WireError::new(
                        code::OUT_OF_RANGE,
                        field,
                        format!("{x} is out of range: must be >= 0"),
                    ));
                }
                *out = x;
            }
        }
        if let Some(s) = self.saturate_torques {
            o.saturate_torques = s;
        }
        Ok(o)
    }
}

fn identity_quaternion() -> [f64; 4] {
    [0.0, 0.0, 0.0, 1.0]
}

/// A world obstacle, tagged by `type`; world coordinates (m).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeMsg {
    /// `{"type":"sphere","center":[0.5,0,1],"radius":0.1}`
    Sphere {
        /// Centre.
        center: [f64; 3],
        /// Radius, >= 0.
        #[schemars(range(min = 0))]
        radius: f64,
    },
    /// The points within `radius` of the segment `a`-`b`.
    Capsule {
        /// Segment start.
        a: [f64; 3],
        /// Segment end.
        b: [f64; 3],
        /// Radius, >= 0.
        #[schemars(range(min = 0))]
        radius: f64,
    },
    /// An oriented box (a wall is a thin box).
    Box {
        /// Centre.
        center: [f64; 3],
        /// Orientation of the box axes, quaternion `[x, y, z, w]`; default identity.
        #[serde(default = "identity_quaternion")]
        orientation: [f64; 4],
        /// Half extents along the box axes, >= 0.
        half_extents: [f64; 3],
    },
}

/// [`ShapeMsg`] externally tagged, for [`deserialize_tagged`].
#[derive(Deserialize)]
#[serde(remote = "ShapeMsg", rename_all = "snake_case", deny_unknown_fields)]
enum ShapeRepr {
    Sphere {
        center: [f64; 3],
        radius: f64,
    },
    Capsule {
        a: [f64; 3],
        b: [f64; 3],
        radius: f64,
    },
    Box {
        center: [f64; 3],
        #[serde(default = "identity_quaternion")]
        orientation: [f64; 4],
        half_extents: [f64; 3],
    },
}

impl<'de> Deserialize<'de> for ShapeMsg {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserialize_tagged(deserializer, |de| ShapeRepr::deserialize(de))
    }
}

impl ShapeMsg {
    /// Validates and converts; paths are relative to the shape.
    pub fn to_shape(&self) -> Result<Shape, WireError> {
        let non_negative = |field: &str, values: &[f64]| {
            check_finite(field, values)?;
            match values.iter().position(|x| *x < 0.0) {
                None => Ok(()),
                Some(i) => {
                    let path = if values.len() == 1 {
                        field.to_string()
                    } else {
                        format!("{field}[{i}]")
                    };
                    Err(WireError::new(code::OUT_OF_RANGE, path, "must be >= 0"))
                }
            }
        };
        Ok(match self {
            ShapeMsg::Sphere { center, radius } => {
                check_finite("center", center)?;
                non_negative("radius", &[*radius])?;
                Shape::Sphere {
                    center: Vec3(*center),
                    radius: *radius,
                }
            }
            ShapeMsg::Capsule { a, b, radius } => {
                check_finite("a", a)?;
                check_finite("b", b)?;
                non_negative("radius", &[*radius])?;
                Shape::Capsule {
                    a: Vec3(*a),
                    b: Vec3(*b),
                    radius: *radius,
                }
            }
            ShapeMsg::Box {
                center,
                orientation,
                half_extents,
            } => {
                check_finite("center", center)?;
                let q = unit_quaternion(orientation).map_err(|e| e.within("orientation"))?;
                non_negative("half_extents", half_extents)?;
                Shape::Box {
                    center: Vec3(*center),
                    rotation: Mat3::from_quaternion(&q),
                    half_extents: Vec3(*half_extents),
                }
            }
        })
    }
}

impl PrimitiveMsg {
    /// Validates and converts one primitive; paths are relative to it.
    pub fn to_primitive_spec(&self) -> Result<PrimitiveSpec, WireError> {
        check_id(&self.name, "name")?;
        let kind = self.kind.to_kind().map_err(|e| e.within("kind"))?;
        let gains = self
            .gains
            .apply_to(&Gains::default())
            .map_err(|e| e.within("gains"))?;
        if self.goal.continuous {
            return Err(WireError::new(
                code::NOT_APPLICABLE,
                "goal.continuous",
                "an initial goal is not part of a stream",
            ));
        }
        let goal = self.goal.to_goal().map_err(|e| e.within("goal"))?;
        if let Some(f) = &self.fallback {
            check_id(f, "fallback")?;
        }
        Ok(PrimitiveSpec {
            name: self.name.clone(),
            kind,
            law: self.law.into(),
            gains,
            goal,
            enabled: self.enabled,
        })
    }
}

impl BehaviourSpec {
    /// Validates the composition and converts it for
    /// `strata_control::Controller::new`. Every error carries the JSON path
    /// of the bad field (`levels[2].primitives[0].gains.stiffness`). What
    /// needs the robot model (frame, joint and geometry names; posture
    /// limits; row counts) is checked by the controller: [`Self::locate`]
    /// gives its errors a path too.
    pub fn to_spec(&self) -> Result<HierarchySpec, WireError> {
        check_id(&self.name, "name")?;
        if let Some(f) = &self.fallback {
            check_id(f, "fallback")?;
            if *f == self.name {
                return Err(WireError::new(
                    code::INVALID_VALUE,
                    "fallback",
                    "a behaviour cannot fall back to itself",
                ));
            }
        }
        if self.policy == Policy::Switch && self.fallback.is_none() {
            return Err(WireError::new(
                code::MISSING_FIELD,
                "fallback",
                "the switch policy needs a fallback behaviour",
            ));
        }
        if self.levels.is_empty() {
            return Err(WireError::new(
                code::EMPTY,
                "levels",
                "a behaviour needs at least one level",
            ));
        }
        let options = self.options.to_options().map_err(|e| e.within("options"))?;
        let mut levels: Vec<LevelSpec> = Vec::with_capacity(self.levels.len());
        for (li, level) in self.levels.iter().enumerate() {
            let lp = format!("levels[{li}]");
            check_id(&level.name, &join(&lp, "name"))?;
            if levels.iter().any(|l| l.name == level.name) {
                let msg = format!("a level named '{}' comes earlier", level.name);
                return Err(WireError::new(code::DUPLICATE_NAME, join(&lp, "name"), msg));
            }
            let category = Category::from(level.category);
            if let Some(prev) = levels.last().filter(|l| l.category > category) {
                let msg = format!(
                    "a {} level cannot come after a {} level",
                    category.name(),
                    prev.category.name()
                );
                return Err(WireError::new(
                    code::LEVEL_ORDER,
                    join(&lp, "category"),
                    msg,
                ));
            }
            if level.primitives.is_empty() {
                return Err(WireError::new(
                    code::EMPTY,
                    join(&lp, "primitives"),
                    "a level needs at least one primitive",
                ));
            }
            let mut primitives = Vec::with_capacity(level.primitives.len());
            for (pi, p) in level.primitives.iter().enumerate() {
                let pp = format!("{lp}.primitives[{pi}]");
                let spec = p.to_primitive_spec().map_err(|e| e.within(&pp))?;
                let taken = levels
                    .iter()
                    .flat_map(|l| &l.primitives)
                    .chain(&primitives)
                    .any(|q| q.name == spec.name);
                if taken {
                    let msg = format!("a primitive named '{}' comes earlier", spec.name);
                    return Err(WireError::new(code::DUPLICATE_NAME, join(&pp, "name"), msg));
                }
                let own = spec.kind.category();
                if !(own == category || (own == Category::Task && category == Category::Balance)) {
                    let msg = format!(
                        "a {} primitive cannot be in a {} level",
                        own.name(),
                        category.name()
                    );
                    return Err(WireError::new(code::WRONG_CATEGORY, join(&pp, "kind"), msg));
                }
                if p.policy == Some(Policy::Switch)
                    && p.fallback.is_none()
                    && self.fallback.is_none()
                {
                    let msg = "the switch policy needs a fallback behaviour";
                    return Err(WireError::new(
                        code::MISSING_FIELD,
                        join(&pp, "fallback"),
                        msg,
                    ));
                }
                primitives.push(spec);
            }
            levels.push(LevelSpec {
                name: level.name.clone(),
                category,
                primitives,
            });
        }
        Ok(HierarchySpec { levels, options })
    }

    /// The world obstacles, validated (at most `strata_control::MAX_OBSTACLES`).
    pub fn obstacles(&self) -> Result<Vec<Shape>, WireError> {
        if self.obstacles.len() > MAX_OBSTACLES {
            let msg = format!(
                "{} obstacles, at most {MAX_OBSTACLES}",
                self.obstacles.len()
            );
            return Err(WireError::new(code::OUT_OF_RANGE, "obstacles", msg));
        }
        self.obstacles
            .iter()
            .enumerate()
            .map(|(i, s)| {
                s.to_shape()
                    .map_err(|e| e.within(&format!("obstacles[{i}]")))
            })
            .collect()
    }

    /// The policy and fallback that apply to a primitive, `None` for an
    /// unknown primitive.
    pub fn policy_for(&self, primitive: &str) -> Option<(Policy, Option<&str>)> {
        let p = self
            .levels
            .iter()
            .flat_map(|l| &l.primitives)
            .find(|p| p.name == primitive)?;
        Some((
            p.policy.unwrap_or(self.policy),
            p.fallback.as_deref().or(self.fallback.as_deref()),
        ))
    }

    /// A refusal of `strata_control::Controller::new` for this behaviour's
    /// [`Self::to_spec`], with the JSON path of the field at fault
    /// (`levels[3].primitives[0].kind.frame`).
    pub fn locate(&self, err: &ControlError) -> WireError {
        let mut out = WireError::from_control(err);
        let primitives: Vec<(String, &PrimitiveMsg)> = self
            .levels
            .iter()
            .enumerate()
            .flat_map(|(li, l)| {
                l.primitives
                    .iter()
                    .enumerate()
                    .map(move |(pi, p)| (format!("levels[{li}].primitives[{pi}]"), p))
            })
            .collect();
        let find = |name: &str| primitives.iter().find(|(_, p)| p.name == name);
        let field = out.path.clone();
        out.path = match err {
            ControlError::LevelOrder { level, .. } => self
                .levels
                .iter()
                .position(|l| l.name == *level)
                .map_or_else(|| "levels".into(), |i| format!("levels[{i}].category")),
            ControlError::Invalid { .. } => "levels".into(),
            ControlError::UnknownPrimitive { .. } => String::new(),
            // The second of the two is the duplicate.
            ControlError::DuplicateName { name } => {
                let second = primitives.iter().filter(|(_, p)| p.name == *name).nth(1);
                second.map_or_else(String::new, |(p, _)| join(p, "name"))
            }
            ControlError::OutOfRange { primitive, .. }
            | ControlError::NonFinite { primitive, .. }
                if primitive == "options" =>
            {
                join("options", &field)
            }
            ControlError::UnknownFrame { primitive, name }
            | ControlError::UnknownJoint { primitive, name }
            | ControlError::UnknownGeometry { primitive, name } => match find(primitive) {
                Some((path, p)) => join(path, &join("kind", &p.kind.name_path(name))),
                None => String::new(),
            },
            ControlError::NoCollisionModel { primitive }
            | ControlError::WrongCategory { primitive, .. } => {
                find(primitive).map_or_else(String::new, |(p, _)| join(p, "kind"))
            }
            ControlError::NonFinite { primitive, .. }
            | ControlError::WrongSize { primitive, .. }
            | ControlError::OutOfRange { primitive, .. }
            | ControlError::NotApplicable { primitive, .. } => match find(primitive) {
                Some((path, _)) => join(path, &join(section(&field), &field)),
                None => String::new(),
            },
        };
        out
    }
}

/// The part of a primitive that a field of a `ControlError` belongs to.
fn section(field: &str) -> &'static str {
    match field {
        "position" | "orientation" | "velocity" | "acceleration" | "force" | "measured_force"
        | "posture" => "goal",
        "frame" | "offset" | "axes" | "friction" | "sign" | "joints" | "capsules" | "pairs"
        | "sole" => "kind",
        _ => "gains",
    }
}
