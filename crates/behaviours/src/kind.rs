//! Primitive kinds, level categories and control laws between the wire
//! ([`KindMsg`], [`CategoryMsg`], [`LawMsg`]) and `strata-control`
//! ([`PrimitiveKind`], [`Category`], [`Law`]).

use strata_control::bounds::kind_out_of_bounds;
use strata_control::{Category, Law, MirrorPair, PrimitiveKind};
use strata_schemas::check::check_finite;
use strata_schemas::{CategoryMsg, KindMsg, LawMsg, MirrorPairMsg, WireError, code};

/// [`KindMsg`] into a [`PrimitiveKind`].
pub trait KindMsgExt {
    /// Validates and converts: names non-empty, offsets finite, some axis
    /// selected, friction positive, mirror signs +-1. Paths are relative to
    /// the kind (`axes`, `pairs[1].sign`). Magnitudes beyond
    /// `strata_control::bounds` (an offset farther than `MAX_OFFSET` from
    /// its frame, a friction outside `MIN_FRICTION` to `MAX_FRICTION`) are
    /// `out_of_range`, naming the bound. Names are checked against the
    /// model by the controller.
    fn to_kind(&self) -> Result<PrimitiveKind, WireError>;
}

impl KindMsgExt for KindMsg {
    fn to_kind(&self) -> Result<PrimitiveKind, WireError> {
        let kind = checked_kind(self)?;
        match kind_out_of_bounds(&kind) {
            None => Ok(kind),
            Some((field, why)) => Err(WireError::new(code::OUT_OF_RANGE, field, why)),
        }
    }
}

/// The wire form of a primitive kind.
pub fn kind_msg(k: &PrimitiveKind) -> KindMsg {
    wire_kind(k.clone())
}

/// Declares `checked_kind` (wire to control) and `wire_kind` (control to
/// wire) from one list of the variants, which carry the same fields on
/// both sides. Into the controller, each field goes through its check,
/// given its field name as the path, in the order listed (the order in
/// which errors are found); back to the wire, it goes as it is, or through
/// the function after the `/`.
macro_rules! kind_conversions {
    ($($variant:ident { $($field:ident: $check:ident $(/ $back:ident)?),* })*) => {
        fn checked_kind(kind: &KindMsg) -> Result<PrimitiveKind, WireError> {
            Ok(match kind {
                $(KindMsg::$variant { $($field),* } => PrimitiveKind::$variant {
                    $($field: $check(stringify!($field), $field)?),*
                },)*
            })
        }

        fn wire_kind(kind: PrimitiveKind) -> KindMsg {
            match kind {
                $(PrimitiveKind::$variant { $($field),* } => KindMsg::$variant {
                    $($field: $($back)?($field)),*
                },)*
            }
        }
    };
}

kind_conversions! {
    Position { offset: finite, axes: some_axis, frame: name }
    Orientation { axes: some_axis, frame: name }
    Pose { offset: finite, axes: some_axis, frame: name }
    CenterOfMass { axes: some_axis }
    JointPosture { joints: names }
    EffortPosture { joints: names }
    SymmetryPosture { pairs: mirror_pairs / mirror_pair_msgs }
    JointLimits { joints: names }
    Obstacles { capsules: names }
    SelfCollision { pairs: name_pairs }
    Foot { sole: name, friction: positive }
    PointContact { offset: finite, frame: name, friction: positive }
}

/// A name, which must not be empty.
fn name(field: &str, s: &str) -> Result<String, WireError> {
    if s.is_empty() {
        Err(WireError::new(
            code::INVALID_VALUE,
            field,
            "must not be empty",
        ))
    } else {
        Ok(s.to_string())
    }
}

/// A list of [`name`]s; the path names the bad element.
fn names(field: &str, list: &[String]) -> Result<Vec<String>, WireError> {
    list.iter()
        .enumerate()
        .map(|(i, s)| name(&format!("{field}[{i}]"), s))
        .collect()
}

/// Pairs of [`name`]s (self-collision capsule pairs).
fn name_pairs(field: &str, pairs: &[[String; 2]]) -> Result<Vec<[String; 2]>, WireError> {
    pairs
        .iter()
        .enumerate()
        .map(|(i, [a, b])| {
            Ok([
                name(&format!("{field}[{i}][0]"), a)?,
                name(&format!("{field}[{i}][1]"), b)?,
            ])
        })
        .collect()
}

/// A point in a frame, every coordinate finite.
fn finite(field: &str, offset: &[f64; 3]) -> Result<[f64; 3], WireError> {
    check_finite(field, offset)?;
    Ok(*offset)
}

/// Controlled axes, at least one of them selected.
fn some_axis<const N: usize>(field: &str, axes: &[bool; N]) -> Result<[bool; N], WireError> {
    if axes.iter().any(|x| *x) {
        Ok(*axes)
    } else {
        Err(WireError::new(
            code::INVALID_VALUE,
            field,
            "no axis selected",
        ))
    }
}

/// A coefficient (Coulomb friction) that must be finite and positive.
fn positive(field: &str, mu: &f64) -> Result<f64, WireError> {
    if mu.is_finite() && *mu > 0.0 {
        Ok(*mu)
    } else {
        Err(WireError::new(
            code::OUT_OF_RANGE,
            field,
            format!("{mu} is out of range: must be > 0"),
        ))
    }
}

/// Mirror pairs of a symmetry posture: signs +-1, then both joints named,
/// pair by pair.
fn mirror_pairs(field: &str, pairs: &[MirrorPairMsg]) -> Result<Vec<MirrorPair>, WireError> {
    let mut out = Vec::with_capacity(pairs.len());
    for (i, p) in pairs.iter().enumerate() {
        let at = format!("{field}[{i}]");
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
    Ok(out)
}

/// The wire form of mirror pairs.
fn mirror_pair_msgs(pairs: Vec<MirrorPair>) -> Vec<MirrorPairMsg> {
    pairs
        .into_iter()
        .map(|p| MirrorPairMsg {
            left: p.left,
            right: p.right,
            sign: p.sign,
        })
        .collect()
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
