//! The robot protocol: `strata/<robot>/state` from the robot (a hardware
//! driver or the simulator), `strata/<robot>/command` back from the
//! controller. See the crate docs for the contract a driver implements.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use strata_model::Model;

use crate::error::{WireError, check_finite, code};
use crate::goal::QUATERNION_TOLERANCE;

/// `strata/<robot>/state`: the robot's measured state at `stamp`.
///
/// `q = [p_base (3), quat_base (4, x y z w), joints]` and `v = [v_base (3),
/// w_base (3), joint rates]` for a floating base (the base twist in the base
/// frame), joints alone for a fixed base; joints in the model's DoF order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotStateMsg {
    /// Robot time (s): monotonic, from the robot's clock.
    pub stamp: f64,
    /// Generalized coordinates (`nq` values).
    pub q: Vec<f64>,
    /// Generalized velocities (`nv` values).
    pub v: Vec<f64>,
    /// Measured contact wrenches, if the robot has force sensors.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contact_forces: Vec<ContactForceMsg>,
    /// The name of each velocity coordinate (`base_x .. base_rz`, then
    /// joints); when present, the controller checks it against its model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof_names: Option<Vec<String>>,
}

/// A measured contact wrench.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactForceMsg {
    /// The contact: a sole of the collision model (`left_foot`) or a link.
    pub name: String,
    /// Wrench of the environment on the robot, world axes, at the contact
    /// point (sole centre); force then torque (N, N m).
    pub wrench: [f64; 6],
}

impl RobotStateMsg {
    /// Checks the state against `model`: sizes `nq` and `nv`, finite
    /// values, a unit base quaternion (within 1e-3), a non-negative stamp,
    /// DoF names when given. Errors name the field (`q`, `v[7]`, `dof_names[3]`).
    pub fn validate(&self, model: &Model) -> Result<(), WireError> {
        if !self.stamp.is_finite() || self.stamp < 0.0 {
            return Err(WireError::new(
                code::OUT_OF_RANGE,
                "stamp",
                "must be finite and >= 0",
            ));
        }
        check_len("q", self.q.len(), model.nq)?;
        check_len("v", self.v.len(), model.nv)?;
        check_finite("q", &self.q)?;
        check_finite("v", &self.v)?;
        if model.is_floating() {
            let n = self.q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
            if (n - 1.0).abs() > QUATERNION_TOLERANCE {
                return Err(WireError::new(
                    code::NON_UNIT_QUATERNION,
                    "q",
                    format!("base quaternion q[3..7] has norm {n}, expected 1"),
                ));
            }
        }
        for (i, c) in self.contact_forces.iter().enumerate() {
            check_finite(&format!("contact_forces[{i}].wrench"), &c.wrench)?;
        }
        if let Some(names) = &self.dof_names {
            check_names(names, &model.dof_names)?;
        }
        Ok(())
    }
}

/// What the robot does with a command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// Apply `tau` to the actuated joints.
    Torque,
    /// Safe hold: ignore `tau` and damp every joint with the driver's own
    /// damping. Sent when the controller has no valid torques (no or bad
    /// robot state, a failed cycle, shutdown).
    Damping,
}

/// `strata/<robot>/command`: torques computed from the state of `stamp`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CommandMsg {
    /// The stamp of the robot state these torques answer (s, robot clock).
    pub stamp: f64,
    /// What to do.
    pub mode: CommandMode,
    /// Actuated joint torques (N m, N), in the model's DoF order after the
    /// base; empty in `damping` mode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tau: Vec<f64>,
    /// The joint of each torque, when present.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof_names: Option<Vec<String>>,
}

impl CommandMsg {
    /// Checks the command against `model`: in `torque` mode one finite
    /// torque per actuated joint; DoF names, when given, the actuated ones.
    pub fn validate(&self, model: &Model) -> Result<(), WireError> {
        if !self.stamp.is_finite() {
            return Err(WireError::new(
                code::NON_FINITE,
                "stamp",
                "value is not finite",
            ));
        }
        if self.mode == CommandMode::Torque {
            check_len("tau", self.tau.len(), model.n_actuated())?;
            check_finite("tau", &self.tau)?;
        }
        if let Some(names) = &self.dof_names {
            check_names(names, &model.dof_names[model.nv - model.n_actuated()..])?;
        }
        Ok(())
    }
}

fn check_len(field: &str, got: usize, expected: usize) -> Result<(), WireError> {
    if got != expected {
        return Err(WireError::new(
            code::WRONG_LENGTH,
            field,
            format!("{got} values, expected {expected}"),
        ));
    }
    Ok(())
}

fn check_names(names: &[String], expected: &[String]) -> Result<(), WireError> {
    check_len("dof_names", names.len(), expected.len())?;
    match names.iter().zip(expected).position(|(a, b)| a != b) {
        None => Ok(()),
        Some(i) => Err(WireError::new(
            code::INVALID_VALUE,
            format!("dof_names[{i}]"),
            format!("'{}' where the model has '{}'", names[i], expected[i]),
        )),
    }
}
