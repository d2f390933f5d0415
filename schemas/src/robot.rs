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
///
/// **Hardware-shaped**: a driver that does not know the floating base
/// (a real humanoid) sends the joints alone, `q` of `nq - 7` and `v` of
/// `nv - 6` values or none (positions only, differenced), with the `imu`
/// and a sensor-axes wrench per sole in `contact_forces`; a controller
/// run with `--estimate-base` estimates the base from them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RobotStateMsg {
    /// Robot time (s): monotonic, from the robot's clock.
    pub stamp: f64,
    /// Generalized coordinates (`nq` values, or the `nq - 7` joints of a
    /// hardware-shaped state; at most 129, `MAX_DOFS + 1`).
    #[serde(deserialize_with = "crate::bounded::vec::<{ MAX_DOFS + 1 }, _, _>")]
    #[schemars(length(max = MAX_DOFS + 1))]
    pub q: Vec<f64>,
    /// Generalized velocities (`nv` values, or the `nv - 6` joint rates of
    /// a hardware-shaped state, or none there; at most 128, `MAX_DOFS`).
    #[serde(default, deserialize_with = "crate::bounded::vec::<MAX_DOFS, _, _>")]
    #[schemars(length(max = MAX_DOFS))]
    pub v: Vec<f64>,
    /// The inertial measurement unit on the base, at the base link's origin
    /// and in its axes. Needed by a hardware-shaped state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu: Option<ImuMsg>,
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

/// An IMU reading.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ImuMsg {
    /// When it was measured (s, robot clock), if not at the state's `stamp`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stamp: Option<f64>,
    /// The unit's own orientation estimate (quaternion `x y z w`, unit), if
    /// it gives one: only its gravity direction is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
    /// Angular velocity (rad/s), bias included.
    pub angular_velocity: [f64; 3],
    /// Specific force (m/s^2): acceleration minus gravity, `+9.81` up at rest.
    pub linear_acceleration: [f64; 3],
}

/// The axes a measured wrench is given in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum WrenchAxes {
    /// World axes (what a simulator knows).
    #[default]
    World,
    /// The sensor's own axes: a sole's link frame, a force sensor's frame
    /// (what a force-torque sensor measures).
    Sensor,
}

impl WrenchAxes {
    fn is_world(&self) -> bool {
        *self == WrenchAxes::World
    }
}

/// A measured contact wrench.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactForceMsg {
    /// The contact: a sole of the collision model (`left_foot`), or a
    /// force sensor of the robot folder's `sensors.json` (`right_wrist`).
    pub name: String,
    /// Wrench of the environment on the robot, force then torque (N, N m),
    /// in `axes`. A sole's torque is about its centre, a force sensor's
    /// about the origin of its frame.
    pub wrench: [f64; 6],
    /// The axes of `wrench` (default `world`).
    #[serde(default, skip_serializing_if = "WrenchAxes::is_world")]
    pub axes: WrenchAxes,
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
