//! `strata/<robot>/primitives/<p>/goal`: what a primitive should reach.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::bounded::{MAX_DOFS, MAX_SPATIAL};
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
#[serde(default, deny_unknown_fields)]
pub struct GoalMsg {
    /// Desired position (m, world): a frame point or the centre of mass.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// Desired orientation, quaternion `[x, y, z, w]`; normalised when its
    /// norm is within 1e-3 of 1, refused otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
    /// Desired velocity (m/s, rad/s): 3 or 6 values.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_SPATIAL, _, _>"
    )]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub velocity: Option<Vec<f64>>,
    /// Feed-forward acceleration (m/s^2, rad/s^2): 3 or 6 values.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_SPATIAL, _, _>"
    )]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub acceleration: Option<Vec<f64>>,
    /// Desired force of the force-controlled rows of a hybrid law (N, N m):
    /// 3 or 6 values.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_SPATIAL, _, _>"
    )]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub force: Option<Vec<f64>>,
    /// Measured interaction force at the task point for the impedance law
    /// (N, N m): 3 or 6 values.
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_SPATIAL, _, _>"
    )]
    #[schemars(schema_with = "crate::schema::linear_or_spatial")]
    pub measured_force: Option<Vec<f64>>,
    /// Joint posture: optimal joint values (rad or m), one per joint of the
    /// posture primitive, inside the joint limits; at most 128 (`MAX_DOFS`).
    #[serde(
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_DOFS, _, _>"
    )]
    #[schemars(length(max = MAX_DOFS))]
    pub posture: Option<Vec<f64>>,
    /// Part of a teleoperation stream: the controller's watchdog holds the
    /// primitive at its current state when the stream stops. One-shot goals
    /// (`false`, the default) stay until replaced.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub continuous: bool,
}

/// A quaternion of norm `1 +- QUATERNION_TOLERANCE`, normalised; paths are
/// relative to the quaternion.
pub fn unit_quaternion(q: &[f64; 4]) -> Result<[f64; 4], WireError> {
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
