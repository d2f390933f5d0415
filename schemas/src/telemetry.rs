//! What the controller publishes and answers about its primitives:
//! readouts, Jacobians, effective masses and the primitive listing.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::behaviour::{CategoryMsg, KindMsg, LawMsg};
use crate::error::{WireError, code};
use crate::{GainsMsg, GoalMsg, ShapeMsg};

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
    /// linear then angular; N, N m). A task that reads a force sensor: the
    /// filtered measured wrench of the environment on the robot, its
    /// torque about the task's controlled point.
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

/// The `strata/<robot>/body` reply: where the robot and its world are, for
/// a view of them (the operator console draws it). Link frames and
/// collision capsules are placed by forward kinematics from the latest
/// robot state the loop used (published at the publish rate).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BodyMsg {
    /// The stamp of that robot state (s, robot clock).
    pub stamp: f64,
    /// Every moving body's frame, in the model's order (a parent before
    /// its children).
    pub links: Vec<LinkMsg>,
    /// Every capsule (and sphere) of the robot's collision model (none
    /// without one).
    pub capsules: Vec<CapsuleMsg>,
    /// The world obstacles the controller avoids now: the behaviour's, or
    /// the last list put on `obstacles`.
    pub obstacles: Vec<ShapeMsg>,
}

/// One link frame of a [`BodyMsg`], world axes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinkMsg {
    /// The URDF link.
    pub name: String,
    /// Its parent link (none for the root).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// Origin (m).
    pub position: [f64; 3],
    /// Orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

/// One collision capsule of a [`BodyMsg`]: the points within `radius` of
/// the segment `a`-`b`, world coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CapsuleMsg {
    /// Its name in the collision model.
    pub name: String,
    /// The link it is attached to.
    pub link: String,
    /// Segment start (m).
    pub a: [f64; 3],
    /// Segment end (m).
    pub b: [f64; 3],
    /// Radius (m).
    pub radius: f64,
}
