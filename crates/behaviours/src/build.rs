//! A behaviour into a running controller: the one conversion from a
//! [`BehaviourSpec`] to a [`Controller`] with its world obstacles.

use std::sync::Arc;

use strata_control::Controller;
use strata_model::{Model, RobotCollision};
use strata_schemas::{BehaviourSpec, WireError};

use crate::behaviour::BehaviourSpecExt;
use crate::error::wire_error;

/// Builds the controller of `behaviour` on a robot: the composition's own
/// rules ([`BehaviourSpecExt::to_spec`]), its obstacles
/// ([`BehaviourSpecExt::obstacles`]), `Controller::new` on the model (frame,
/// joint and geometry names, posture limits, row counts; its refusals
/// located by [`BehaviourSpecExt::locate`]), then the obstacles set. Every
/// error carries the JSON path of the field at fault.
pub fn build_controller(
    model: &Arc<Model>,
    collision: Option<&RobotCollision>,
    behaviour: &BehaviourSpec,
) -> Result<Controller, WireError> {
    let hierarchy = behaviour.to_spec()?;
    let obstacles = behaviour.obstacles()?;
    let mut controller =
        Controller::new(model.clone(), collision, &hierarchy).map_err(|e| behaviour.locate(&e))?;
    controller
        .set_obstacles(&obstacles, &[])
        .map_err(|e| wire_error(&e).within("obstacles"))?;
    Ok(controller)
}
