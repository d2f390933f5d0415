//! `strata/<robot>/events`: what happened, one JSON object per sample,
//! tagged by `type`.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::behaviour::Policy;
use crate::error::WireError;

/// Which watchdog tripped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Watchdog {
    /// No robot state within the timeout: the controller commands `damping`.
    RobotState,
    /// A `continuous` goal stream went silent: the primitive holds where it is.
    GoalStream,
}

/// Whether the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControllerStatus {
    /// Running its cycle and commanding torques.
    Up,
    /// Stopped, or holding safely (damping) after a failure.
    Down,
}

/// An event. Every event has `stamp`: controller time, the stamp of the
/// robot state of the cycle that saw it (s).
///
/// `{"type":"feasibility","primitive":"right_hand","feasible":false,"margin":0.012,"stamp":12.5}`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventMsg {
    /// A primitive's feasibility flag flipped.
    Feasibility {
        /// Primitive name.
        primitive: String,
        /// The new flag.
        feasible: bool,
        /// Its margin at the flip.
        margin: f64,
        /// Controller time (s).
        stamp: f64,
    },
    /// A constraint became active (a row entered its zone) or released.
    Activation {
        /// Primitive name.
        primitive: String,
        /// The new state.
        active: bool,
        /// Controller time (s).
        stamp: f64,
    },
    /// Input on a key was refused; it never reached the cycle.
    RejectedInput {
        /// The key it arrived on.
        key: String,
        /// The stable error code.
        code: String,
        /// JSON path of the offending field; empty for the whole payload.
        path: String,
        /// What is wrong.
        reason: String,
        /// How many refused inputs this event stands for: the controller
        /// publishes the first refusal of a key and code at once and the
        /// ones after it in the same interval as one event carrying their
        /// count (`key`, `path` and `reason` of the last); absent means 1.
        #[serde(default = "one", skip_serializing_if = "is_one")]
        count: u64,
        /// Controller time (s).
        stamp: f64,
    },
    /// A watchdog tripped.
    Watchdog {
        /// Which one.
        tripped: Watchdog,
        /// The primitive whose goal stream stopped (`goal_stream`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        primitive: Option<String>,
        /// Time since the last message (s).
        silence: f64,
        /// Controller time (s).
        stamp: f64,
    },
    /// The force sensor a primitive reads gave no usable reading (missing
    /// from the robot state, stale, not finite, or older than the last
    /// one): the primitive holds where it is under the PD law until a goal
    /// with a `force` re-arms it. Reported once per fault.
    Sensor {
        /// The primitive.
        primitive: String,
        /// The sensor (a name of `sensors.json`).
        sensor: String,
        /// What was wrong.
        reason: String,
        /// Controller time (s).
        stamp: f64,
    },
    /// The base estimator (`--estimate-base`) met a fault: a stale IMU or
    /// a saturated foot sensor (the estimate goes on without it), or a
    /// state refused (a stamp that does not increase, a value out of
    /// range: no torques from it, and damping once states stay refused
    /// past the state watchdog). Reported when the fault begins.
    Estimation {
        /// What, and what the estimator does about it.
        reason: String,
        /// Controller time (s).
        stamp: f64,
    },
    /// A cycle finished after its deadline.
    DeadlineMiss {
        /// Cycle number since the controller started.
        cycle: u64,
        /// How late (ns).
        overrun_ns: u64,
        /// Controller time (s).
        stamp: f64,
    },
    /// The controller came up or went down.
    Controller {
        /// Its status.
        status: ControllerStatus,
        /// Why, when it went down.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reason: Option<String>,
        /// Controller time (s).
        stamp: f64,
    },
    /// The recording (`--record`) stopped: the file could not be written,
    /// or the recording could not keep up. The control loop goes on.
    Recording {
        /// Why.
        reason: String,
        /// Controller time (s).
        stamp: f64,
    },
    /// The supervisor applied an infeasibility policy.
    Policy {
        /// The behaviour.
        behaviour: String,
        /// The primitive that became infeasible.
        primitive: String,
        /// What was done.
        action: Policy,
        /// Details (the goal restored, the fallback switched to).
        detail: String,
        /// Stamp of the feasibility event that triggered it (s).
        stamp: f64,
    },
}

impl EventMsg {
    /// The event for input refused on `key`.
    pub fn rejected(key: &str, err: &WireError, stamp: f64) -> Self {
        EventMsg::RejectedInput {
            key: key.to_string(),
            code: err.code.to_string(),
            path: err.path.clone(),
            reason: err.message.clone(),
            count: 1,
            stamp,
        }
    }
}

fn one() -> u64 {
    1
}

fn is_one(n: &u64) -> bool {
    *n == 1
}
