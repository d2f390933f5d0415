//! `strata/<robot>/telemetry`: the control loop measuring itself.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The control loop's statistics since it started, published about ten
/// times a second. Times in nanoseconds; percentiles from a histogram of 1
/// microsecond bins (values past its last bin read as that bin).
///
/// `{"stamp":12.5,"cycles":12500,"rate":1000,"compute_median_ns":41000,...}`
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TelemetryMsg {
    /// Controller time (s): the stamp of the latest robot state.
    pub stamp: f64,
    /// Control rate (Hz).
    pub rate: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Median compute time of a cycle (read state to torques written).
    pub compute_median_ns: u64,
    /// 99th percentile compute time.
    pub compute_p99_ns: u64,
    /// Longest compute time.
    pub compute_max_ns: u64,
    /// 99th percentile of `|actual period - nominal period|` (real-time pacing only; 0 otherwise).
    pub jitter_p99_ns: u64,
    /// Cycles whose compute time exceeded the period.
    pub deadline_misses: u64,
    /// Inputs (goals, gains, behaviours, obstacles, reads, robot states) refused because a queue was full.
    pub dropped_inputs: u64,
    /// Outputs (primitive states, events, commands) dropped because a queue was full.
    pub dropped_outputs: u64,
    /// 99th percentile latency from a goal's put to the first torques computed with it: from the
    /// sample's Zenoh timestamp when the client sets one (same host clock), else from its arrival.
    pub goal_latency_p99_ns: u64,
    /// Whether the controller commands torques (`false`: damping, holding, stopped).
    pub commanding: bool,
}
