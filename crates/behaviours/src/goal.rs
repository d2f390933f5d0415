//! Goals: [`GoalMsg`] into the controller's [`Goal`] and back.

use strata_control::Goal;
use strata_schemas::check::{check_finite, unit_quaternion};
use strata_schemas::{GoalMsg, WireError, code};

/// [`GoalMsg`] into a [`Goal`].
pub trait GoalMsgExt {
    /// Validates and converts: every number finite, spatial vectors of 3 or
    /// 6 values, a unit quaternion (normalised). Errors name the field path
    /// (`velocity[4]`, `orientation`). `continuous` is for the controller's
    /// watchdog and has no counterpart in [`Goal`].
    fn to_goal(&self) -> Result<Goal, WireError>;
}

impl GoalMsgExt for GoalMsg {
    fn to_goal(&self) -> Result<Goal, WireError> {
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

/// The wire form of a goal (spatial vectors with all 6 values).
pub fn goal_msg(g: &Goal) -> GoalMsg {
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
