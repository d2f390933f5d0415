//! The robot protocol: `strata/<robot>/state` from the robot (a hardware
//! driver or the simulator), `strata/<robot>/command` back from the
//! controller. See the crate docs for the contract a driver implements.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::bounded::{MAX_CONTACTS, MAX_DOFS};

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
    /// Generalized coordinates (`nq` values; at most 129, `MAX_DOFS + 1`).
    #[serde(deserialize_with = "crate::bounded::vec::<{ MAX_DOFS + 1 }, _, _>")]
    #[schemars(length(max = MAX_DOFS + 1))]
    pub q: Vec<f64>,
    /// Generalized velocities (`nv` values; at most 128, `MAX_DOFS`).
    #[serde(deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>")]
    #[schemars(length(max = MAX_DOFS))]
    pub v: Vec<f64>,
    /// Measured contact wrenches, if the robot has force sensors (at most
    /// 16, `MAX_CONTACTS`).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::bounded::vec::<MAX_CONTACTS, _, _>"
    )]
    #[schemars(length(max = MAX_CONTACTS))]
    pub contact_forces: Vec<ContactForceMsg>,
    /// The name of each velocity coordinate (`base_x .. base_rz`, then
    /// joints); when present, the controller checks it against its model.
    /// At most 128 (`MAX_DOFS`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_DOFS, _, _>"
    )]
    #[schemars(length(max = MAX_DOFS))]
    pub dof_names: Option<Vec<String>>,
}

/// A measured contact wrench.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactForceMsg {
    /// The contact: a sole of the collision model (`left_foot`), or a
    /// force sensor of the robot folder's `sensors.json` (`right_wrist`).
    pub name: String,
    /// Wrench of the environment on the robot, world axes; force then
    /// torque (N, N m). A sole's torque is about its centre, a force
    /// sensor's about the origin of its frame.
    pub wrench: [f64; 6],
    /// When it was measured (s, robot clock), if not at the state's
    /// `stamp`: a sensor sampled on its own clock. A force sensor's
    /// reading older than the controller's limit (20 ms) is stale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<f64>,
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
    /// base; empty in `damping` mode. At most 128 (`MAX_DOFS`).
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>"
    )]
    #[schemars(length(max = MAX_DOFS))]
    pub tau: Vec<f64>,
    /// The joint of each torque, when present (at most 128, `MAX_DOFS`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::bounded::option_vec::<MAX_DOFS, _, _>"
    )]
    #[schemars(length(max = MAX_DOFS))]
    pub dof_names: Option<Vec<String>>,
}
