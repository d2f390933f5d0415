//! `strata/<robot>/actions`: the supervisor's policy actions (issue 14).
//!
//! A query whose payload is an [`ActionMsg`]; the controller validates
//! every goal against the active behaviour, queues them together on its
//! reserved lane (which a flood of `primitives/<p>/goal` puts cannot fill)
//! and replies with the same message, or with an [`crate::ErrorMsg`] and
//! nothing applied.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::GoalMsg;

/// Most goals one action carries (a `halt` of every task of a behaviour).
pub const MAX_ACTION_GOALS: usize = 64;

/// Goals that a policy sends at once: `halt` (every task at its read-out)
/// or `retreat` (one primitive back to its last feasible goal).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActionMsg {
    /// The policy that sent it, for the events (`halt`, `retreat`).
    pub policy: String,
    /// The goals, by primitive; at most [`MAX_ACTION_GOALS`] (more are
    /// refused while parsing, before they are stored).
    #[serde(deserialize_with = "crate::bounded::vec::<MAX_ACTION_GOALS, _, _>")]
    #[schemars(length(max = MAX_ACTION_GOALS))]
    pub goals: Vec<ActionGoal>,
}

/// One goal of an [`ActionMsg`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ActionGoal {
    /// The primitive of the active behaviour.
    pub primitive: String,
    /// Its goal, as on `primitives/<p>/goal`.
    pub goal: GoalMsg,
}
