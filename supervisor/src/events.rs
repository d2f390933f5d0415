//! The events the supervisor streams (`GET /v1/events`): the controllers'
//! own (`strata/<robot>/events`), controller up/down from liveliness, its
//! policy actions, behaviour activations, and its own faults.

use serde::{Deserialize, Serialize};
use strata_schemas::EventMsg;
use utoipa::ToSchema;

/// Why a behaviour became active.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ActivationSource {
    /// A client's `PUT /v1/robots/{robot}/behaviour`.
    Request,
    /// The `switch` policy.
    Policy,
    /// Re-applied to a controller that came back.
    Reapplied,
    /// Read from a running controller when the supervisor found it.
    Adopted,
}

/// An event of the supervisor's own, tagged by `type` like [`EventMsg`]
/// (whose tags it does not reuse).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum SupervisorEvent {
    /// A behaviour became active on the controller.
    Behaviour {
        /// Its name.
        behaviour: String,
        /// Why.
        source: ActivationSource,
    },
    /// Something of the supervisor's own failed and it went on: handling
    /// one input of the ingest loop panicked (the input was dropped).
    Fault {
        /// What failed.
        detail: String,
    },
}

/// Any event of the stream.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AnyEvent {
    /// A wire event.
    Wire(EventMsg),
    /// A supervisor event.
    Supervisor(SupervisorEvent),
}

impl AnyEvent {
    /// Its `type` tag (the SSE event name).
    pub fn kind(&self) -> &'static str {
        match self {
            AnyEvent::Supervisor(SupervisorEvent::Behaviour { .. }) => "behaviour",
            AnyEvent::Supervisor(SupervisorEvent::Fault { .. }) => "fault",
            AnyEvent::Wire(e) => match e {
                EventMsg::Feasibility { .. } => "feasibility",
                EventMsg::Activation { .. } => "activation",
                EventMsg::RejectedInput { .. } => "rejected_input",
                EventMsg::Watchdog { .. } => "watchdog",
                EventMsg::DeadlineMiss { .. } => "deadline_miss",
                EventMsg::Controller { .. } => "controller",
                EventMsg::Recording { .. } => "recording",
                EventMsg::Sensor { .. } => "sensor",
                EventMsg::Estimation { .. } => "estimation",
                EventMsg::Policy { .. } => "policy",
            },
        }
    }
}

/// One event of one robot: the `data` of an SSE message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotEvent {
    /// Its place in the supervisor's event log: ids increase by one an
    /// event, from the supervisor's start time in microseconds since the
    /// Unix epoch (so a later run's ids are above an earlier one's). It is
    /// the SSE `id`, not part of `data`.
    #[serde(skip)]
    pub id: u64,
    /// The robot.
    pub robot: String,
    /// The event.
    pub event: AnyEvent,
}
