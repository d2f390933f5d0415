//! The robot protocol checked against the robot's [`Model`]: sizes, DoF
//! names and the base quaternion of [`RobotStateMsg`] and [`CommandMsg`].

use strata_model::Model;
use strata_schemas::check::check_finite;
use strata_schemas::{
    CommandMode, CommandMsg, QUATERNION_TOLERANCE, RobotStateMsg, WireError, code,
};

/// A robot-protocol message checked against the model it is meant for.
pub trait ModelCheck {
    /// Checks the message against `model`; errors name the field.
    ///
    /// A [`RobotStateMsg`]: sizes `nq` and `nv`, finite values, a unit base
    /// quaternion (within 1e-3), a non-negative stamp, DoF names when given
    /// (`q`, `v[7]`, `dof_names[3]`); a hardware-shaped one
    /// ([`StateShape`]): `nv - 6` joint rates or none, and a finite `imu`
    /// with a unit orientation when given. A [`CommandMsg`]: in `torque` mode one
    /// finite torque per actuated joint; DoF names, when given, the actuated ones.
    fn validate(&self, model: &Model) -> Result<(), WireError>;
}

impl ModelCheck for RobotStateMsg {
    fn validate(&self, model: &Model) -> Result<(), WireError> {
        if !self.stamp.is_finite() || self.stamp < 0.0 {
            return Err(WireError::new(
                code::OUT_OF_RANGE,
                "stamp",
                "must be finite and >= 0",
            ));
        }
        if self.is_hardware_shaped(model) {
            validate_hardware_shaped(self, model)?;
            return validate_common(self, model);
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
        validate_common(self, model)
    }
}

/// The two shapes of a robot state.
pub trait StateShape {
    /// Whether the state gives the joints alone, without the floating
    /// base (`nq - 7` positions): a hardware-shaped state, whose base the
    /// controller estimates.
    fn is_hardware_shaped(&self, model: &Model) -> bool;
}

impl StateShape for RobotStateMsg {
    fn is_hardware_shaped(&self, model: &Model) -> bool {
        model.is_floating() && self.q.len() + 7 == model.nq
    }
}

/// A hardware-shaped state's own part: joints, joint rates (or none), and
/// a finite IMU reading.
fn validate_hardware_shaped(state: &RobotStateMsg, model: &Model) -> Result<(), WireError> {
    check_finite("q", &state.q)?;
    if !state.v.is_empty() {
        check_len("v", state.v.len(), model.nv - 6)?;
        check_finite("v", &state.v)?;
    }
    let Some(imu) = &state.imu else {
        return Err(WireError::new(
            code::MISSING_FIELD,
            "imu",
            "a state without the floating base (joints only) needs the base's IMU",
        ));
    };
    check_finite("imu.angular_velocity", &imu.angular_velocity)?;
    check_finite("imu.linear_acceleration", &imu.linear_acceleration)?;
    if let Some(stamp) = imu.stamp
        && !stamp.is_finite()
    {
        return Err(WireError::new(
            code::NON_FINITE,
            "imu.stamp",
            "value is not finite",
        ));
    }
    if let Some(o) = &imu.orientation {
        check_finite("imu.orientation", o)?;
        let n = o.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > QUATERNION_TOLERANCE {
            return Err(WireError::new(
                code::NON_UNIT_QUATERNION,
                "imu.orientation",
                format!("norm {n}, expected 1"),
            ));
        }
    }
    Ok(())
}

/// What both shapes of a state check alike: finite wrenches, and the DoF
/// names when given.
fn validate_common(state: &RobotStateMsg, model: &Model) -> Result<(), WireError> {
    for (i, c) in state.contact_forces.iter().enumerate() {
        check_finite(&format!("contact_forces[{i}].wrench"), &c.wrench)?;
    }
    if let Some(names) = &state.dof_names {
        check_names(names, &model.dof_names)?;
    }
    Ok(())
}

impl ModelCheck for CommandMsg {
    fn validate(&self, model: &Model) -> Result<(), WireError> {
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

/// A length check: `got` values where `expected` belong.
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

/// DoF names, equal to the model's `expected` ones.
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
