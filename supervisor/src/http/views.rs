//! The HTTP-only bodies (the wire types are `strata-schemas`'), and markers
//! that name the wire types' JSON Schemas in the OpenAPI document.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use strata_schemas::{GainsMsg, GoalMsg, PrimitiveInfo, PrimitiveStateMsg, TelemetryMsg};
use utoipa::openapi::{ObjectBuilder, RefOr, Schema};
use utoipa::{PartialSchema, ToSchema};

use crate::reaction::ReactionStats;

/// A robot, as `GET /v1/robots` lists it.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct RobotSummary {
    /// Robot id (its folder in `robots/`).
    pub id: String,
    /// Whether its controller's liveliness token is present.
    pub alive: bool,
    /// Whether the supervisor has its model (and so can validate behaviours).
    pub model: bool,
    /// The active behaviour's name.
    pub active_behaviour: Option<String>,
    /// The names in its behaviour library.
    pub behaviours: Vec<String>,
    /// The latest controller time seen (s).
    pub stamp: f64,
    /// Infeasibility-policy reaction times.
    pub policy_reaction: ReactionStatsView,
    /// The latest loop telemetry its controller published (none yet: `null`).
    #[schema(value_type = Option<TelemetrySchema>)]
    pub telemetry: Option<TelemetryMsg>,
}

/// [`ReactionStats`] as served.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
pub struct ReactionStatsView {
    /// Reactions so far.
    pub count: u64,
    /// The latest (ms).
    pub last_ms: Option<f64>,
    /// The slowest (ms).
    pub max_ms: Option<f64>,
    /// Counts per bucket: `<= 0.1, <= 0.5, <= 1, <= 2, <= 5, <= 10, > 10` ms.
    pub histogram: Vec<u64>,
}

impl From<ReactionStats> for ReactionStatsView {
    fn from(s: ReactionStats) -> Self {
        ReactionStatsView {
            count: s.count,
            last_ms: s.last_ms,
            max_ms: s.max_ms,
            histogram: s.histogram.to_vec(),
        }
    }
}

/// One primitive of `GET /v1/robots/{robot}/primitives`: the controller's
/// listing entry and the latest state it published.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct PrimitiveView {
    /// The listing entry.
    #[schema(value_type = PrimitiveInfoSchema)]
    pub info: PrimitiveInfo,
    /// Its latest state publication (none yet: `null`).
    #[schema(value_type = Option<PrimitiveStateSchema>)]
    pub state: Option<PrimitiveStateMsg>,
    /// The goal in force: the position, orientation and posture the
    /// controller tracks (`info.goal`: given, sent, or held where the robot
    /// was at the activation's first cycle), with the other fields
    /// (velocity, acceleration, force) of the active behaviour's goal for
    /// the primitive merged with every goal sent on its `goal` key since
    /// the activation (by any client) and every goal of a policy.
    #[schema(value_type = GoalSchema)]
    pub goal_in_force: GoalMsg,
    /// The margin below which it is infeasible: the active behaviour's
    /// `options.feasibility_threshold`, or the controller's default.
    pub threshold: f64,
}

/// `PATCH /v1/robots/{robot}/primitives/{name}`: a goal, gains, or both.
#[derive(Clone, Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PrimitivePatch {
    /// Put on the primitive's `goal` key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<GoalSchema>)]
    pub goal: Option<GoalMsg>,
    /// Put on the primitive's `gains` key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<GainsSchema>)]
    pub gains: Option<GainsMsg>,
}

/// `PUT /v1/robots/{robot}/behaviour` by name (or send a whole composition).
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ActivateByName {
    /// A behaviour of the robot's library.
    pub name: String,
}

/// `GET /healthz`.
#[derive(Clone, Debug, Serialize, Deserialize, ToSchema)]
pub struct Health {
    /// `ok`.
    pub status: String,
}

macro_rules! wire_schema {
    ($marker:ident, $name:literal) => {
        #[doc = concat!("The JSON Schema `", $name, "` of `strata-schemas`.")]
        pub struct $marker;
        impl PartialSchema for $marker {
            fn schema() -> RefOr<Schema> {
                ObjectBuilder::new().into()
            }
        }
        impl ToSchema for $marker {
            fn name() -> Cow<'static, str> {
                Cow::Borrowed($name)
            }
        }
    };
}

wire_schema!(BehaviourSchema, "BehaviourSpec");
wire_schema!(BodySchema, "BodyMsg");
wire_schema!(EventSchema, "EventMsg");
wire_schema!(GoalSchema, "GoalMsg");
wire_schema!(GainsSchema, "GainsMsg");
wire_schema!(PrimitiveInfoSchema, "PrimitiveInfo");
wire_schema!(PrimitiveStateSchema, "PrimitiveStateMsg");
wire_schema!(TelemetrySchema, "TelemetryMsg");
