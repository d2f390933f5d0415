//! `strata/<robot>/primitives/<p>/goal`: what a primitive should reach.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use strata_control::Goal;

use crate::error::{WireError, check_finite, code};

/// Tolerance on the norm of an orientation quaternion: within it the
/// quaternion is normalised, beyond it refused.
pub const QUATERNION_TOLERANCE: f64 = 1e-3;

/// A goal for one primitive; absent fields leave the current value.
///
/// `{"position":[0.3,-0.2,1.0]}` moves a point task; add
/// `"orientation":[x,y,z,w]` for a pose. Spatial vectors (`velocity`,
/// `acceleration`, `force`, `measured_force`) have 6 values, linear x y z
/// then angular x y z (world axes), or 3 values for the linear part alone
/// (the angular part is then zero). An orientation task's rows are the
/// angular ones: give it 6 values.
///
/// Which fields a primitive accepts depends on its kind (the `writable`
/// list of its entry in the `primitives` listing); the controller refuses
/// the others with `not_applicable`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GoalMsg {
    /// Desired position (m, world): a frame point or the centre of mass.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// Desired orientation, quaternion `[x, y, z, w]`; normalised when its
    /// norm is within 1e-3 of 1, refused otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
    /// Desired velocity (m/s, rad/s): 3 or 6 values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub velocity: Option<Vec<f64>>,
    /// Feed-forward acceleration (m/s^2, rad/s^2): 3 or 6 values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub acceleration: Option<Vec<f64>>,
    /// Desired force of the force-controlled rows of a hybrid law (N, N m):
    /// 3 or 6 values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub force: Option<Vec<f64>>,
    /// Measured interaction force at the task point for the impedance law
    /// (N, N m): 3 or 6 values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub measured_force: Option<Vec<f64>>,
    /// Joint posture: optimal joint values (rad or m), one per joint of the
    /// posture primitive, inside the joint limits.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posture: Option<Vec<f64>>,
    /// Part of a teleoperation stream: the controller's watchdog holds the
    /// primitive at its current state when the stream stops. One-shot goals
    /// (`false`, the default) stay until replaced.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub continuous: bool,
}

impl GoalMsg {
    /// Validates and converts: every number finite, spatial vectors of 3 or
    /// 6 values, a unit quaternion (normalised). Errors name the field path
    /// (`velocity[4]`, `orientation`). `continuous` is for the controller's
    /// watchdog and has no counterpart in [`Goal`].
    pub fn to_goal(&self) -> Result<Goal, WireError> {
        let position = match &self.position {
            Some(p) => {
                check_finite("position", p)?;
                Some(*p)
            }
            None => None,
        };
        let orientation = match &self.orientation {
            Some(q) => Some(unit_quaternion(q).map_err(|e| e.within("orientation"))?),
            None => None,
        };
        let posture = match &self.posture {
            Some(p) => {
                check_finite("posture", p)?;
                Some(p.clone())
            }
            None => None,
        };
        Ok(Goal {
            position,
            orientation,
            velocity: spatial("velocity", self.velocity.as_deref())?,
            acceleration: spatial("acceleration", self.acceleration.as_deref())?,
            force: spatial("force", self.force.as_deref())?,
            measured_force: spatial("measured_force", self.measured_force.as_deref())?,
            posture,
        })
    }
}

impl From<&Goal> for GoalMsg {
    /// The wire form of a goal (spatial vectors with all 6 values).
    fn from(g: &Goal) -> Self {
        GoalMsg {
            position: g.position,
            orientation: g.orientation,
            velocity: g.velocity.map(Vec::from),
            acceleration: g.acceleration.map(Vec::from),
            force: g.force.map(Vec::from),
            measured_force: g.measured_force.map(Vec::from),
            posture: g.posture.clone(),
            continuous: false,
        }
    }
}

/// A quaternion of norm `1 +- QUATERNION_TOLERANCE`, normalised; paths are
/// relative to the quaternion.
pub(crate) fn unit_quaternion(q: &[f64; 4]) -> Result<[f64; 4], WireError> {
    check_finite("", q)?;
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > QUATERNION_TOLERANCE {
        return Err(WireError::new(
            code::NON_UNIT_QUATERNION,
            "",
            format!(
                "quaternion [x, y, z, w] has norm {n}, expected 1 (within {QUATERNION_TOLERANCE})"
            ),
        ));
    }
    Ok(q.map(|x| x / n))
}

/// A 3-vector (linear part) or 6-vector (linear then angular) as 6 values.
fn spatial(field: &str, values: Option<&[f64]>) -> Result<Option<[f64; 6]>, WireError> {
    let Some(v) = values else { return Ok(None) };
    check_finite(field, v)?;
    let mut out = [0.0; 6];
    match v.len() {
        3 | 6 => out[..v.len()].copy_from_slice(v),
        n => {
            return Err(WireError::new(
                code::WRONG_LENGTH,
                field,
                format!("{n} values, expected 3 (linear) or 6 (linear then angular)"),
            ));
        }
    }
    Ok(Some(out))
}
