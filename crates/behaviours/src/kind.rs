//! Primitive kinds, level categories and control laws between the wire
//! ([`KindMsg`], [`CategoryMsg`], [`LawMsg`]) and `strata-control`
//! ([`PrimitiveKind`], [`Category`], [`Law`]).

use strata_control::{Category, Law, MirrorPair, PrimitiveKind};
use strata_schemas::check::check_finite;
use strata_schemas::{CategoryMsg, KindMsg, LawMsg, MirrorPairMsg, WireError, code};

/// [`KindMsg`] into a [`PrimitiveKind`].
pub trait KindMsgExt {
    /// Validates and converts: names non-empty, offsets finite, some axis
    /// selected, friction positive, mirror signs +-1. Paths are relative to
    /// the kind (`axes`, `pairs[1].sign`). Names are checked against the
    /// model by the controller.
    fn to_kind(&self) -> Result<PrimitiveKind, WireError>;
}

impl KindMsgExt for KindMsg {
    fn to_kind(&self) -> Result<PrimitiveKind, WireError> {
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
}

/// The path (relative to the kind) of a joint, capsule or sole name, for
/// locating the controller's `Unknown*` errors.
pub(crate) fn name_path(kind: &KindMsg, target: &str) -> String {
    let find = |field: &str, list: &[String]| {
        list.iter()
            .position(|s| s == target)
            .map_or_else(|| field.to_string(), |i| format!("{field}[{i}]"))
    };
    match kind {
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

/// The wire form of a primitive kind.
pub fn kind_msg(k: &PrimitiveKind) -> KindMsg {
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

/// The control category of a level's wire category.
pub fn to_category(c: CategoryMsg) -> Category {
    match c {
        CategoryMsg::Support => Category::Support,
        CategoryMsg::Constraint => Category::Constraint,
        CategoryMsg::Balance => Category::Balance,
        CategoryMsg::Task => Category::Task,
        CategoryMsg::Posture => Category::Posture,
    }
}

/// The wire form of a level category.
pub fn category_msg(c: Category) -> CategoryMsg {
    match c {
        Category::Support => CategoryMsg::Support,
        Category::Constraint => CategoryMsg::Constraint,
        Category::Balance => CategoryMsg::Balance,
        Category::Task => CategoryMsg::Task,
        Category::Posture => CategoryMsg::Posture,
    }
}

/// The control law of its wire form.
pub fn to_law(l: LawMsg) -> Law {
    match l {
        LawMsg::Pd => Law::Pd,
        LawMsg::Impedance => Law::Impedance,
        LawMsg::Hybrid { force_axes } => Law::Hybrid { force_axes },
    }
}

/// The wire form of a control law.
pub fn law_msg(l: Law) -> LawMsg {
    match l {
        Law::Pd => LawMsg::Pd,
        Law::Impedance => LawMsg::Impedance,
        Law::Hybrid { force_axes } => LawMsg::Hybrid { force_axes },
    }
}
