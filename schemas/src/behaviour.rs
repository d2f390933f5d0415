//! A behaviour as data: the composition that `robots/<robot>/behaviours/*.json`
//! hold, the HTTP supervisor accepts and `strata/<robot>/behaviour` answers.

use std::fmt;

use schemars::JsonSchema;
use serde::de::{IgnoredAny, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use crate::bounded::{
    BoundedVec, MAX_CAPSULE_PAIRS, MAX_CAPSULES, MAX_DOFS, MAX_LEVELS, MAX_MIRROR_PAIRS,
    MAX_OBSTACLES, MAX_PRIMITIVES, TOO_MANY_OPENING,
};
use crate::error::{deserialize_tagged, error_below};
use crate::{GainsMsg, GoalMsg};

/// Declares a wire enum internally tagged by `type` (`{"type": "sphere",
/// ...}`) and deserialized through [`deserialize_tagged`], which keeps the
/// path of the errors below the tag. One list of variants and fields makes
/// both the enum and the externally tagged form that `deserialize_tagged`
/// reads, so that their fields and serde defaults cannot drift apart. A
/// field takes doc comments, then at most one `#[serde(...)]`, then at most
/// one `#[schemars(...)]`; the externally tagged form takes the serde one.
macro_rules! tagged_enum {
    (
        $(#[$attr:meta])*
        pub enum $name:ident {
            $(
                $(#[doc = $variant_doc:literal])*
                $variant:ident {
                    $(
                        $(#[doc = $field_doc:literal])*
                        $(#[serde($($serde:tt)*)])?
                        $(#[schemars($($schemars:tt)*)])?
                        $field:ident: $ty:ty,
                    )*
                },
            )*
        }
    ) => {
        $(#[$attr])*
        #[derive(Serialize, JsonSchema)]
        #[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
        pub enum $name {
            $(
                $(#[doc = $variant_doc])*
                $variant {
                    $(
                        $(#[doc = $field_doc])*
                        $(#[serde($($serde)*)])?
                        $(#[schemars($($schemars)*)])?
                        $field: $ty,
                    )*
                },
            )*
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                /// The externally tagged form: `{"sphere": {...}}`.
                #[derive(Deserialize)]
                #[serde(rename_all = "snake_case", deny_unknown_fields)]
                enum External {
                    $($variant { $($(#[serde($($serde)*)])? $field: $ty,)* },)*
                }
                deserialize_tagged(deserializer, |de| {
                    Ok(match External::deserialize(de)? {
                        $(External::$variant { $($field),* } => $name::$variant { $($field),* },)*
                    })
                })
            }
        }
    };
}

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
    /// constraint, balance, task, posture. At most 32 (`MAX_LEVELS`) levels
    /// and 64 (`MAX_PRIMITIVES`) primitives in all, counted while parsing.
    #[serde(deserialize_with = "levels")]
    #[schemars(length(max = MAX_LEVELS))]
    pub levels: Vec<LevelMsg>,
    /// Options of the hierarchy; absent fields take the controller's defaults.
    #[serde(default)]
    pub options: OptionsMsg,
    /// World obstacles for the obstacle constraints (at most
    /// 8, `MAX_OBSTACLES`).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::bounded::vec::<MAX_OBSTACLES, _, _>"
    )]
    #[schemars(length(max = MAX_OBSTACLES))]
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
    /// Primitives stacked at this level (at least one, at most
    /// 64, `MAX_PRIMITIVES`).
    #[serde(deserialize_with = "crate::bounded::vec::<MAX_PRIMITIVES, _, _>")]
    #[schemars(length(max = MAX_PRIMITIVES))]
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
    /// The force sensor whose measured wrench the task's law reads: a name
    /// in the robot folder's `sensors.json` (`right_wrist`). Only for a
    /// frame's position, orientation or pose task under the `impedance`
    /// or `hybrid` law. Without it such a law reads the `measured_force`
    /// of its goals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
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

tagged_enum! {
    /// What a primitive controls, tagged by `type` (the kinds of
    /// `strata_control::PrimitiveKind`). Frames are URDF link names; joints are
    /// model DoF names; capsules and soles are names of the robot's collision
    /// model. Axes are world axes.
    #[derive(Clone, Debug, PartialEq)]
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
            /// Joints; default every actuated joint; at most 128 (`MAX_DOFS`).
            #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>")]
            #[schemars(length(max = MAX_DOFS))]
            joints: Vec<String>,
        },
        /// Effort-minimizing posture: least gravity torques (posture).
        EffortPosture {
            /// Joints; default every actuated revolute joint; at most 128 (`MAX_DOFS`).
            #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>")]
            #[schemars(length(max = MAX_DOFS))]
            joints: Vec<String>,
        },
        /// Symmetry posture (posture).
        SymmetryPosture {
            /// Mirror pairs; at most 64 (`MAX_MIRROR_PAIRS`).
            #[serde(deserialize_with = "crate::bounded::vec::<MAX_MIRROR_PAIRS, _, _>")]
            #[schemars(length(max = MAX_MIRROR_PAIRS))]
            pairs: Vec<MirrorPairMsg>,
        },
        /// Joint-limit avoidance (constraint).
        JointLimits {
            /// Joints; default every actuated joint with finite limits; at most 128 (`MAX_DOFS`).
            #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>")]
            #[schemars(length(max = MAX_DOFS))]
            joints: Vec<String>,
        },
        /// Near-body obstacle avoidance against the world obstacles (constraint).
        Obstacles {
            /// Robot capsules; default all; at most 64 (`MAX_CAPSULES`).
            #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_CAPSULES, _, _>")]
            #[schemars(length(max = MAX_CAPSULES))]
            capsules: Vec<String>,
        },
        /// Self-collision avoidance (constraint).
        SelfCollision {
            /// Capsule pairs; default the collision model's pair list; at most 2016 (`MAX_CAPSULE_PAIRS`).
            #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_CAPSULE_PAIRS, _, _>")]
            #[schemars(length(max = MAX_CAPSULE_PAIRS))]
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
}

/// Options of the hierarchy; absent fields take `strata_control::Options::default()`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OptionsMsg {
    /// Normalised eigenvalue below which a direction is damped (default 0.05).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub discard_threshold: Option<f64>,
    /// Margin below which a primitive is infeasible (default 0.05).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub feasibility_threshold: Option<f64>,
    /// Feasible again above `feasibility_threshold * (1 + feasibility_hysteresis)` (default 0.5).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub feasibility_hysteresis: Option<f64>,
    /// Time over which primitives and constraint rows blend in and out (s, default 0.05).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub blend_time: Option<f64>,
    /// Saturate torques at the URDF effort limits: always on; `false` is
    /// refused (`invalid_value`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturate_torques: Option<bool>,
}

fn identity_quaternion() -> [f64; 4] {
    [0.0, 0.0, 0.0, 1.0]
}

tagged_enum! {
    /// A world obstacle, tagged by `type`; world coordinates (m).
    #[derive(Clone, Debug, PartialEq)]
    pub enum ShapeMsg {
        /// `{"type":"sphere","center":[0.5,0,1],"radius":0.1}`
        Sphere {
            /// Centre.
            center: [f64; 3],
            /// Radius, >= 0.
            #[schemars(range(min = 0))]
            radius: f64,
            /// Linear velocity (m/s, world) of its centre: how fast
            /// it moves now, for the constraint's distance rate; absent is
            /// at rest. Only on the `obstacles` key: a behaviour's
            /// obstacles are fixed.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            velocity: Option<[f64; 3]>,
            /// Angular velocity (rad/s, world axes) about its centre:
            /// how fast it turns now; absent does not turn. Only on the
            /// `obstacles` key.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            angular_velocity: Option<[f64; 3]>,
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
            /// Linear velocity (m/s, world) of its midpoint: how fast
            /// it moves now, for the constraint's distance rate; absent is
            /// at rest. Only on the `obstacles` key: a behaviour's
            /// obstacles are fixed.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            velocity: Option<[f64; 3]>,
            /// Angular velocity (rad/s, world axes) about its midpoint:
            /// how fast it turns now; absent does not turn. Only on the
            /// `obstacles` key.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            angular_velocity: Option<[f64; 3]>,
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
            /// Linear velocity (m/s, world) of its centre: how fast
            /// it moves now, for the constraint's distance rate; absent is
            /// at rest. Only on the `obstacles` key: a behaviour's
            /// obstacles are fixed.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            velocity: Option<[f64; 3]>,
            /// Angular velocity (rad/s, world axes) about its centre:
            /// how fast it turns now; absent does not turn. Only on the
            /// `obstacles` key.
            #[serde(default, skip_serializing_if = "Option::is_none")]
            angular_velocity: Option<[f64; 3]>,
        },
    }
}

/// The `strata/<robot>/obstacles` payload: a list of at most
/// 8 (`MAX_OBSTACLES`) shapes, refused at the first one beyond while parsing.
pub type ObstaclesMsg = BoundedVec<ShapeMsg, MAX_OBSTACLES>;

/// A behaviour's levels: at most 32 (`MAX_LEVELS`), and at most
/// 64 (`MAX_PRIMITIVES`) primitives in all, refused at the first level that
/// goes beyond (so does a level).
fn levels<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<LevelMsg>, D::Error> {
    struct Levels;
    impl<'de> Visitor<'de> for Levels {
        type Value = Vec<LevelMsg>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "an array of at most {MAX_LEVELS} levels")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<LevelMsg>, A::Error> {
            let mut out = Vec::new();
            let mut primitives = 0;
            while out.len() < MAX_LEVELS {
                let Some(level) = seq.next_element::<LevelMsg>()? else {
                    return Ok(out);
                };
                primitives += level.primitives.len();
                if primitives > MAX_PRIMITIVES {
                    let message = format!(
                        "{TOO_MANY_OPENING}: a behaviour holds at most {MAX_PRIMITIVES} primitives, all levels together"
                    );
                    return Err(error_below(
                        &format!("[{}].primitives", out.len()),
                        &message,
                    ));
                }
                out.push(level);
            }
            match seq.next_element::<IgnoredAny>()? {
                Some(_) => Err(serde::de::Error::custom(format!(
                    "{TOO_MANY_OPENING}: a behaviour holds at most {MAX_LEVELS} levels"
                ))),
                None => Ok(out),
            }
        }
    }
    deserializer.deserialize_seq(Levels)
}

impl BehaviourSpec {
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
}
