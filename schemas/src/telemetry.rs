//! What the controller publishes and answers about its primitives:
//! readouts, Jacobians, effective masses and the primitive listing.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use strata_control::{Category, Law, Primitive, PrimitiveKind, PrimitiveState};

use crate::behaviour::{CategoryMsg, KindMsg, LawMsg};
use crate::error::{WireError, code};
use crate::{GainsMsg, GoalMsg};

/// `strata/<robot>/primitives/<p>/state`: one primitive's readouts of a cycle.
///
/// Vectors hold one value per row controlled this cycle (`rows`; none while
/// the primitive is blended out), in the row order of its kind (the
/// labels of its `jacobian`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveStateMsg {
    /// Primitive name.
    pub name: String,
    /// Kind: the `type` of its kind in the behaviour (`position`, `foot`, ...).
    pub kind: String,
    /// Controller time of the cycle: the stamp of the robot state it used (s).
    pub stamp: f64,
    /// Rows controlled this cycle.
    pub rows: usize,
    /// Tasks: the operating coordinates of the rows (m; angular rows read
    /// 0, their error is in `error`). Supports: the contact point (world).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub position: Vec<f64>,
    /// Tasks and supports: row velocities `J v` (m/s, rad/s).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub velocity: Vec<f64>,
    /// Tasks: the task force it commands, `Lambda* F*` per row (N, N m).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub force: Vec<f64>,
    /// Constraints: the smallest distance to the limit or obstacle (m, rad);
    /// absent when there is none (no obstacle in the world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<f64>,
    /// Supports: the contact wrench (world axes, at the contact point,
    /// linear then angular; N, N m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrench: Option<[f64; 6]>,
    /// Constraints: any row active; others: enabled.
    pub active: bool,
    /// Blend weight in [0, 1].
    pub activation: f64,
    /// Feasible (with hysteresis).
    pub feasible: bool,
    /// Feasibility margin: smallest prioritized over largest unprioritized
    /// inverse-inertia eigenvalue (1 free, 0 singular); supports: smallest
    /// normalised slack of unilaterality, friction and centre of pressure.
    pub margin: f64,
    /// Directions discarded as infeasible.
    pub discarded: usize,
    /// Task error norm (m, rad; joint-space rad for postures).
    pub error: f64,
}

impl PrimitiveStateMsg {
    /// The readouts of `state`, a primitive of `kind`, at `stamp`.
    pub fn from_state(
        name: &str,
        kind: &PrimitiveKind,
        state: &PrimitiveState,
        stamp: f64,
    ) -> Self {
        let n = state.rows.min(6);
        let mut msg = PrimitiveStateMsg {
            name: name.to_string(),
            kind: kind.name().to_string(),
            stamp,
            rows: state.rows,
            position: Vec::new(),
            velocity: Vec::new(),
            force: Vec::new(),
            distance: None,
            wrench: None,
            active: state.active,
            activation: state.activation,
            feasible: state.feasible,
            margin: state.margin,
            discarded: state.discarded,
            error: state.error,
        };
        match kind.category() {
            Category::Task | Category::Balance => {
                msg.position = state.x[..n].to_vec();
                msg.velocity = state.xdot[..n].to_vec();
                msg.force = state.force[..n].to_vec();
            }
            Category::Support => {
                if n > 0 {
                    msg.position = state.x[..3].to_vec();
                }
                msg.velocity = state.xdot[..n].to_vec();
                msg.wrench = Some(state.wrench);
            }
            Category::Constraint => msg.distance = Some(state.x[0]).filter(|d| d.is_finite()),
            Category::Posture => {}
        }
        msg
    }
}

/// Labels of the rows of a kind whose rows are fixed: `x`, `y`, `z` (linear,
/// world axes) and `rx`, `ry`, `rz` (angular). `None` for postures (one row
/// per joint of the model) and constraints (rows come and go).
pub fn row_labels(kind: &PrimitiveKind) -> Option<Vec<String>> {
    const ALL: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];
    let pick = |axes: &[bool], first: usize| {
        Some(
            axes.iter()
                .enumerate()
                .filter(|(_, on)| **on)
                .map(|(i, _)| ALL[first + i].to_string())
                .collect(),
        )
    };
    match kind {
        PrimitiveKind::Position { axes, .. } | PrimitiveKind::CenterOfMass { axes } => {
            pick(axes, 0)
        }
        PrimitiveKind::Orientation { axes, .. } => pick(axes, 3),
        PrimitiveKind::Pose { axes, .. } => pick(axes, 0),
        PrimitiveKind::Foot { .. } => pick(&[true; 6], 0),
        PrimitiveKind::PointContact { .. } => pick(&[true; 3], 0),
        _ => None,
    }
}

/// Checks a matrix of `rows` rows of `cols` finite values.
fn check_matrix(field: &str, m: &[Vec<f64>], rows: usize, cols: usize) -> Result<(), WireError> {
    if m.len() != rows {
        return Err(WireError::new(
            code::WRONG_LENGTH,
            field,
            format!("{} rows, expected {rows}", m.len()),
        ));
    }
    for (i, row) in m.iter().enumerate() {
        let path = format!("{field}[{i}]");
        if row.len() != cols {
            return Err(WireError::new(
                code::WRONG_LENGTH,
                path,
                format!("{} columns, expected {cols}", row.len()),
            ));
        }
        crate::error::check_finite(&path, row)?;
    }
    Ok(())
}

/// `strata/<robot>/primitives/<p>/jacobian`: the primitive's Jacobian `J`
/// and its prioritized Jacobian `J*_{k|prev}` (Eq. 4, 5, 25), world-aligned
/// at the task point, linear rows first, one column per degree of freedom.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JacobianMsg {
    /// Primitive name.
    pub primitive: String,
    /// Controller time of the cycle (s).
    pub stamp: f64,
    /// One name per column: `base_x .. base_rz` for a floating base, then joints.
    pub dof_names: Vec<String>,
    /// One label per row.
    pub rows: Vec<String>,
    /// `J`, row-major: `rows` rows of `dof_names` values.
    pub jacobian: Vec<Vec<f64>>,
    /// `J*_{k|prev}`, row-major, same shape.
    pub prioritized_jacobian: Vec<Vec<f64>>,
}

impl JacobianMsg {
    /// Checks the shapes against `rows` and `dof_names`, and finiteness.
    pub fn validate(&self) -> Result<(), WireError> {
        let (r, c) = (self.rows.len(), self.dof_names.len());
        check_matrix("jacobian", &self.jacobian, r, c)?;
        check_matrix("prioritized_jacobian", &self.prioritized_jacobian, r, c)
    }
}

/// `strata/<robot>/primitives/<p>/effective_mass`: the task inertia
/// `Lambda = (J A^-1 J^T)^-1` and the prioritized `Lambda*_{k|prev}` (Eq. 7),
/// square over the primitive's rows (kg, kg m^2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EffectiveMassMsg {
    /// Primitive name.
    pub primitive: String,
    /// Controller time of the cycle (s).
    pub stamp: f64,
    /// One label per row (and column).
    pub rows: Vec<String>,
    /// `Lambda`, row-major.
    pub lambda: Vec<Vec<f64>>,
    /// `Lambda*_{k|prev}`, row-major (a pseudo-inverse: singular directions are 0).
    pub prioritized_lambda: Vec<Vec<f64>>,
}

impl EffectiveMassMsg {
    /// Checks that both matrices are square over `rows`, and finiteness.
    pub fn validate(&self) -> Result<(), WireError> {
        let n = self.rows.len();
        check_matrix("lambda", &self.lambda, n, n)?;
        check_matrix("prioritized_lambda", &self.prioritized_lambda, n, n)
    }
}

/// One entry of the `strata/<robot>/primitives` listing (the reply is a
/// JSON array of these, in level order).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveInfo {
    /// Primitive name.
    pub name: String,
    /// What it controls.
    pub kind: KindMsg,
    /// Index of its level, 0 the highest priority.
    pub level: usize,
    /// Name of its level.
    pub level_name: String,
    /// Category of its level.
    pub category: CategoryMsg,
    /// Its control law.
    pub law: LawMsg,
    /// Whether it is enabled.
    pub enabled: bool,
    /// Its current gains.
    pub gains: GainsMsg,
    /// Its current goal (the fields its kind has: position, orientation, posture).
    pub goal: GoalMsg,
    /// What can be read: fields of its `state` that carry data for this
    /// kind, and the queries `jacobian` and `effective_mass`.
    pub readable: Vec<String>,
    /// What can be written: `goal.<field>` on its `goal` key, `gains.<field>`
    /// on its `gains` key.
    pub writable: Vec<String>,
}

impl PrimitiveInfo {
    /// The listing entry of a built primitive whose level has `level_name`
    /// and `category`.
    pub fn new(p: &Primitive, level_name: &str, category: Category) -> Self {
        let goal = GoalMsg {
            position: has_position(&p.kind).then(|| p.goal_position()),
            orientation: has_orientation(&p.kind).then(|| p.goal_orientation()),
            posture: matches!(p.kind, PrimitiveKind::JointPosture { .. })
                .then(|| p.goal_posture().to_vec()),
            ..GoalMsg::default()
        };
        let mut readable: Vec<&str> = vec![
            "active",
            "activation",
            "feasible",
            "margin",
            "discarded",
            "rows",
        ];
        let mut writable: Vec<&str> = Vec::new();
        match p.kind.category() {
            Category::Task | Category::Balance => {
                readable.extend(["position", "velocity", "force", "error"]);
                writable.extend(goal.position.map(|_| "goal.position"));
                writable.extend(goal.orientation.map(|_| "goal.orientation"));
                writable.extend([
                    "goal.velocity",
                    "goal.acceleration",
                    "goal.force",
                    "goal.measured_force",
                ]);
                writable.extend(["gains.stiffness", "gains.damping", "gains.max_velocity"]);
                writable.extend(["gains.max_angular_velocity", "gains.max_force"]);
                match p.law {
                    Law::Impedance => writable.push("gains.inertia"),
                    Law::Hybrid { .. } => writable.push("gains.force_gain"),
                    Law::Pd => {}
                }
            }
            Category::Posture => {
                readable.push("error");
                writable.extend(goal.posture.as_ref().map(|_| "goal.posture"));
                writable.extend(["gains.stiffness", "gains.damping", "gains.max_velocity"]);
            }
            Category::Constraint => {
                readable.push("distance");
                writable.extend(["gains.stiffness", "gains.damping", "gains.safety_distance"]);
                writable.extend(["gains.activation_distance", "gains.hysteresis"]);
            }
            Category::Support => readable.extend(["position", "velocity", "wrench"]),
        }
        if matches!(p.kind.category(), Category::Task | Category::Support) {
            readable.extend(["jacobian", "effective_mass"]);
        }
        PrimitiveInfo {
            name: p.name.clone(),
            kind: KindMsg::from(&p.kind),
            level: p.level,
            level_name: level_name.to_string(),
            category: category.into(),
            law: p.law.into(),
            enabled: p.enabled(),
            gains: GainsMsg::from(&p.gains),
            goal,
            readable: readable.into_iter().map(String::from).collect(),
            writable: writable.into_iter().map(String::from).collect(),
        }
    }
}

fn has_position(kind: &PrimitiveKind) -> bool {
    matches!(
        kind,
        PrimitiveKind::Position { .. }
            | PrimitiveKind::Pose { .. }
            | PrimitiveKind::CenterOfMass { .. }
    )
}

fn has_orientation(kind: &PrimitiveKind) -> bool {
    matches!(
        kind,
        PrimitiveKind::Orientation { .. } | PrimitiveKind::Pose { .. }
    )
}
