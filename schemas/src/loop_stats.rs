//! `strata/<robot>/telemetry`: the control loop measuring itself.

use std::fmt;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The control loop's statistics since it started, published about ten
/// times a second. Times in nanoseconds; percentiles from a histogram of 1
/// microsecond bins (values past its last bin read as that bin).
///
/// `{"stamp":12.5,"cycles":12500,"rate":1000,"compute_median_ns":41000,...}`
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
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
    /// Median latency from a goal's put to the first torques computed with
    /// it (as `goal_latency_p99_ns`).
    #[serde(default)]
    pub goal_latency_median_ns: u64,
    /// 99th percentile latency from a goal's put to the first torques computed with it: from the
    /// sample's Zenoh timestamp when the client sets one (same host clock), else from its arrival.
    pub goal_latency_p99_ns: u64,
    /// Goals applied by the loop.
    pub goals_applied: u64,
    /// Goals, gains and policy-action goals applied by the loop.
    #[serde(default)]
    pub inputs_applied: u64,
    /// Goals and gains replaced by a newer value for the same primitive
    /// before the loop took them (latest-value slots: the newest wins).
    #[serde(default)]
    pub inputs_coalesced: u64,
    /// Inputs refused at the boundary (malformed, too large, out of range,
    /// unknown primitive, a full queue).
    #[serde(default)]
    pub inputs_rejected: u64,
    /// The largest `|tau_i| / effort_i` of every torque commanded so far:
    /// at most 1, since torques are saturated at the actuators' limits.
    #[serde(default)]
    pub max_torque_fraction: f64,
    /// Commanded torques that were not finite (the loop never sends one:
    /// it is replaced by 0 and counted here; 0 in a healthy run).
    #[serde(default)]
    pub non_finite_torques: u64,
    /// Whether the controller commands torques (`false`: damping, holding, stopped).
    pub commanding: bool,
    /// The floating base as the controller estimates it (`--estimate-base`),
    /// when it does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate: Option<BaseEstimateMsg>,
}

/// Most soles a base estimate reports contact for.
pub const MAX_SOLES: usize = 4;

/// The controller's estimate of the floating base from the robot's joints,
/// IMU and foot forces (`strata-estimate`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BaseEstimateMsg {
    /// The state it is for (s, robot clock).
    pub stamp: f64,
    /// `q[0..7]`: base position (m, world) and orientation (quaternion `x y z w`).
    pub base_pose: [f64; 7],
    /// `v[0..6]`: base linear then angular velocity (base frame).
    pub base_twist: [f64; 6],
    /// Standard deviation of each position coordinate (m).
    pub position_std: f64,
    /// Standard deviation of each linear velocity coordinate (m/s).
    pub linear_velocity_std: f64,
    /// Angle between measured and estimated gravity (rad): the
    /// orientation's confidence; absent while no gravity measurement is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tilt_residual: Option<f64>,
    /// The estimated gyroscope bias (rad/s, base frame).
    pub gyro_bias: [f64; 3],
    /// Whether each sole (collision model order; the robot's first ones of
    /// 4, `MAX_SOLES`) is in contact.
    pub contacts: [bool; MAX_SOLES],
    /// The true base at `stamp`, to compare the estimate with: known only
    /// when the robot is the controller's in-process simulator (`strata
    /// controller --estimate-base` without `--backend external`), absent
    /// for a real robot or an external simulator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<BaseTruthMsg>,
}

/// The in-process simulator's own floating base: the ground truth of a
/// [`BaseEstimateMsg`]. The estimate is of a sensor state that is late by
/// the simulator's sensor delay (2 steps with hardware-like sensors); this
/// is the simulator's base when that state was measured, so `stamp` equals
/// the estimate's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BaseTruthMsg {
    /// Simulator time (s) of this base.
    pub stamp: f64,
    /// `q[0..7]`: base position (m, world) and orientation (quaternion `x y z w`).
    pub base_pose: [f64; 7],
    /// `v[0..6]`: base linear then angular velocity (base frame).
    pub base_twist: [f64; 6],
}

/// One line for people: `12500 cycles at 1000 Hz (12.500 s): compute median ...`.
impl fmt::Display for TelemetryMsg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let us = |ns: u64| ns as f64 / 1000.0;
        write!(
            f,
            "{} cycles at {} Hz ({:.3} s): compute median {:.1} us, p99 {:.1} us, max {:.1} us; \
             jitter p99 {:.1} us; {} deadline misses; dropped {} inputs, {} outputs; \
             goal latency median {:.1} us, p99 {:.1} us over {} goals; inputs {} applied, {} coalesced, {} rejected; \
             torques at most {:.3} of their limits, {} non-finite",
            self.cycles,
            self.rate,
            self.stamp,
            us(self.compute_median_ns),
            us(self.compute_p99_ns),
            us(self.compute_max_ns),
            us(self.jitter_p99_ns),
            self.deadline_misses,
            self.dropped_inputs,
            self.dropped_outputs,
            us(self.goal_latency_median_ns),
            us(self.goal_latency_p99_ns),
            self.goals_applied,
            self.inputs_applied,
            self.inputs_coalesced,
            self.inputs_rejected,
            self.max_torque_fraction,
            self.non_finite_torques,
        )
    }
}
