//! Validation of a behaviour before anything is sent: a trial build of its
//! controller on the robot model (`strata_behaviours::build_controller`: the
//! composition's own rules, its obstacles, and `strata_control::Controller::new`,
//! which checks frame, joint and geometry names, posture limits and row
//! counts), and the fallbacks it names. Every failure carries the JSON path
//! of the field.

use std::sync::Arc;

use strata_behaviours::build_controller;
use strata_model::{Model, RobotCollision, robot};
use strata_schemas::{BehaviourSpec, WireError, code};

use crate::error::SupervisorError;

/// A robot's model, as its controller loads it (`strata_model::robot`):
/// floating base, collision model from `collision.json` beside the URDF or
/// the URDF's own elements.
#[derive(Clone, Debug)]
pub(crate) struct RobotModel {
    model: Arc<Model>,
    collision: Option<RobotCollision>,
}

impl RobotModel {
    /// Loads `<dir>/<robot>.urdf`. A robot without a usable collision model
    /// still validates everything that does not need one.
    pub(crate) fn load(urdf: &std::path::Path) -> Result<Self, SupervisorError> {
        let model = robot::load_model(urdf)?;
        let collision = match robot::load_collision(urdf) {
            Ok(c) => Some(c),
            Err(e) => {
                tracing::warn!(urdf = %urdf.display(), error = %e, "no collision model");
                None
            }
        };
        Ok(RobotModel {
            model: Arc::new(model),
            collision,
        })
    }

    /// Checks `spec` on this robot; `known` says whether a behaviour name is
    /// in the library (for the fallbacks).
    pub(crate) fn check(
        &self,
        spec: &BehaviourSpec,
        known: impl Fn(&str) -> bool,
    ) -> Result<(), WireError> {
        build_controller(&self.model, self.collision.as_ref(), spec)?;
        check_fallbacks(spec, known)
    }
}

/// Every fallback that `spec` names is a known behaviour.
fn check_fallbacks(spec: &BehaviourSpec, known: impl Fn(&str) -> bool) -> Result<(), WireError> {
    let unknown = |f: &str, path: String| {
        Err(WireError::new(
            code::INVALID_VALUE,
            path,
            format!("the fallback behaviour '{f}' is not in the library"),
        ))
    };
    if let Some(f) = &spec.fallback
        && !known(f)
    {
        return unknown(f, "fallback".into());
    }
    for (li, level) in spec.levels.iter().enumerate() {
        for (pi, p) in level.primitives.iter().enumerate() {
            if let Some(f) = &p.fallback
                && !known(f)
            {
                return unknown(f, format!("levels[{li}].primitives[{pi}].fallback"));
            }
        }
    }
    Ok(())
}
