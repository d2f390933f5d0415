//! Goals: validated and written between cycles ([`apply_goal`]), and held
//! at the first cycle's state where none was given
//! ([`hold_current_goals`]). Writes a primitive's goal fields only.

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{JointLimits, Model};

use super::tolerances::QUATERNION_NORM_TOLERANCE;
use super::validate::finite;
use super::{HierarchyData, HierarchyModel, Primitive, Resolved};
use crate::bounds::Bounds;
use crate::error::ControlError;
use crate::spec::Goal;

/// Validates `goal` for primitive `p`: fields of its kind, finite, within
/// the joint limits and the robot's caps (`bounds`).
fn check_goal(
    model: &Model,
    limits: &[JointLimits],
    bounds: &Bounds,
    p: &Primitive,
    resolved: &Resolved,
    goal: &Goal,
) -> Result<(), ControlError> {
    let name = &p.name;
    let nf = |field| ControlError::NonFinite {
        primitive: name.clone(),
        field,
    };
    let na = |field| ControlError::NotApplicable {
        primitive: name.clone(),
        kind: p.kind.name(),
        field,
    };
    let is_task = matches!(resolved, Resolved::Frame { .. } | Resolved::Com { .. });
    let has_orientation = p.kind.takes_orientation_goal();
    let has_position = p.kind.takes_position_goal();
    if let Some(x) = &goal.position {
        if !has_position {
            return Err(na("position"));
        }
        if !finite(x) {
            return Err(nf("position"));
        }
    }
    if let Some(x) = &goal.orientation {
        if !has_orientation {
            return Err(na("orientation"));
        }
        if !finite(x) {
            return Err(nf("orientation"));
        }
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (n - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(ControlError::OutOfRange {
                primitive: name.clone(),
                field: "orientation",
                reason: format!("quaternion norm {n} is not 1"),
            });
        }
    }
    for (field, x) in [
        ("velocity", &goal.velocity),
        ("acceleration", &goal.acceleration),
        ("force", &goal.force),
        ("measured_force", &goal.measured_force),
    ] {
        if let Some(x) = x {
            if !is_task {
                return Err(na(field));
            }
            if !finite(x) {
                return Err(nf(field));
            }
        }
    }
    bounds.goal(name, goal)?;
    if let Some(x) = &goal.posture {
        let Resolved::JointPosture { dofs } = resolved else {
            return Err(na("posture"));
        };
        if x.len() != dofs.len() {
            return Err(ControlError::WrongSize {
                primitive: name.clone(),
                field: "posture",
                got: x.len(),
                expected: dofs.len(),
            });
        }
        if !finite(x) {
            return Err(nf("posture"));
        }
        for (k, (&dof, &val)) in dofs.iter().zip(x).enumerate() {
            let l = limits[dof];
            if val.abs() > bounds.posture && !(l.lower.is_finite() && l.upper.is_finite()) {
                return Err(ControlError::OutOfRange {
                    primitive: name.clone(),
                    field: "posture",
                    reason: format!(
                        "value {k} ({}) = {val} is beyond the bound {} for a joint without position limits",
                        model.dof_names[dof], bounds.posture
                    ),
                });
            }
            if val < l.lower || val > l.upper {
                return Err(ControlError::OutOfRange {
                    primitive: name.clone(),
                    field: "posture",
                    reason: format!(
                        "value {k} ({}) = {val} is outside [{}, {}]",
                        model.dof_names[dof], l.lower, l.upper
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Validates `goal` for primitive `p` (unknown fields for its kind are
/// errors, magnitudes beyond `bounds` too) and writes it into `p`'s goals;
/// nothing is written when any field is invalid.
pub(crate) fn apply_goal(
    model: &Model,
    limits: &[JointLimits],
    bounds: &Bounds,
    p: &mut Primitive,
    resolved: &Resolved,
    goal: &Goal,
) -> Result<(), ControlError> {
    check_goal(model, limits, bounds, p, resolved, goal)?;
    if let Some(x) = goal.position {
        p.goal_position = Vec3(x);
        p.has_goal_position = true;
    }
    if let Some(x) = goal.orientation {
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        p.goal_orientation = Mat3::from_quaternion(&[x[0] / n, x[1] / n, x[2] / n, x[3] / n]);
        p.has_goal_orientation = true;
    }
    if let Some(x) = goal.velocity {
        p.goal_velocity = x;
    }
    if let Some(x) = goal.acceleration {
        p.goal_acceleration = x;
    }
    if let Some(x) = goal.force {
        p.goal_force = x;
    }
    if let Some(x) = goal.measured_force {
        p.measured_force = x;
    }
    if let Some(x) = &goal.posture {
        p.goal_posture.copy_from_slice(x);
        p.has_goal_posture = true;
    }
    Ok(())
}
/// Goals left unset hold the state of the first cycle: reads the first
/// cycle's frame placements and centre of mass (`dynamics`, after
/// `update_dynamics`) and `q`; writes the unset goals.
pub(crate) fn hold_current_goals(model: &HierarchyModel, data: &mut HierarchyData) {
    let d = &data.dynamics;
    for (p, resolved) in data.primitives.iter_mut().zip(&model.resolved) {
        match resolved {
            Resolved::Frame { frame, offset, .. } => {
                let o = d.world_from_frame[frame.0];
                if !p.has_goal_position {
                    p.goal_position = o.act_point(offset);
                    p.has_goal_position = true;
                }
                if !p.has_goal_orientation {
                    p.goal_orientation = o.rotation;
                    p.has_goal_orientation = true;
                }
            }
            Resolved::Com { .. } if !p.has_goal_position => {
                p.goal_position = d.com;
                p.has_goal_position = true;
            }
            Resolved::JointPosture { dofs } if !p.has_goal_posture => {
                for (k, &dof) in dofs.iter().enumerate() {
                    p.goal_posture[k] = data.q[dof + 1 - usize::from(!model.robot.is_floating())];
                }
                p.has_goal_posture = true;
            }
            _ => {}
        }
    }
}
