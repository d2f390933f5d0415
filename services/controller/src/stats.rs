//! The loop measuring itself: compute time, period jitter, deadline misses,
//! goal latency. Histograms are allocated once; recording is a bin
//! increment.

use std::fmt;

use strata_schemas::TelemetryMsg;

/// Bins of 1 microsecond; the last bin also counts everything longer.
const BINS: usize = 5001;

/// A histogram of durations in 1 us bins up to 5 ms.
#[derive(Clone, Debug)]
pub(crate) struct Histogram {
    bins: Box<[u32]>,
    count: u64,
    max_ns: u64,
}

impl Histogram {
    pub(crate) fn new() -> Self {
        Histogram {
            bins: vec![0; BINS].into_boxed_slice(),
            count: 0,
            max_ns: 0,
        }
    }

    pub(crate) fn record(&mut self, ns: u64) {
        let bin = ((ns / 1000) as usize).min(BINS - 1);
        self.bins[bin] = self.bins[bin].saturating_add(1);
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// The `p`-quantile (0..1) in ns: the upper edge of its bin.
    pub(crate) fn quantile(&self, p: f64) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let rank = ((self.count as f64) * p).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (i, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return ((i as u64 + 1) * 1000).min(self.max_ns.max(1000));
            }
        }
        self.max_ns
    }
}

/// The loop's statistics since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoopStats {
    /// Controller time (s) of the latest cycle.
    pub stamp: f64,
    /// Control rate (Hz).
    pub rate: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Median cycle compute time (ns).
    pub compute_median_ns: u64,
    /// 99th percentile compute time (ns).
    pub compute_p99_ns: u64,
    /// Longest compute time (ns).
    pub compute_max_ns: u64,
    /// 99th percentile of the period error (ns; real-time pacing only).
    pub jitter_p99_ns: u64,
    /// Cycles whose compute time exceeded the period.
    pub deadline_misses: u64,
    /// Inputs refused because a queue to the loop was full.
    pub dropped_inputs: u64,
    /// Outputs dropped because a queue from the loop was full.
    pub dropped_outputs: u64,
    /// 99th percentile from a goal's put (its Zenoh timestamp when the client
    /// sets one, else its arrival) to the first torques computed with it (ns).
    pub goal_latency_p99_ns: u64,
    /// Goals applied.
    pub goals_applied: u64,
    /// Whether the controller commands torques.
    pub commanding: bool,
}

impl LoopStats {
    /// The telemetry message.
    pub fn to_msg(&self) -> TelemetryMsg {
        TelemetryMsg {
            stamp: self.stamp,
            rate: self.rate,
            cycles: self.cycles,
            compute_median_ns: self.compute_median_ns,
            compute_p99_ns: self.compute_p99_ns,
            compute_max_ns: self.compute_max_ns,
            jitter_p99_ns: self.jitter_p99_ns,
            deadline_misses: self.deadline_misses,
            dropped_inputs: self.dropped_inputs,
            dropped_outputs: self.dropped_outputs,
            goal_latency_p99_ns: self.goal_latency_p99_ns,
            commanding: self.commanding,
        }
    }
}

impl fmt::Display for LoopStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let us = |ns: u64| ns as f64 / 1000.0;
        write!(
            f,
            "{} cycles at {} Hz ({:.3} s): compute median {:.1} us, p99 {:.1} us, max {:.1} us; \
             jitter p99 {:.1} us; {} deadline misses; dropped {} inputs, {} outputs; \
             goal latency p99 {:.1} us over {} goals",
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
            us(self.goal_latency_p99_ns),
            self.goals_applied,
        )
    }
}

/// What [`crate::ControllerHandle::shutdown`] returns: the final statistics
/// and how the loop ended.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopReport {
    /// The statistics at the end.
    pub stats: LoopStats,
    /// Whether the torques were ramped to the hold before stopping (false
    /// when the loop had already stopped, e.g. after a failure).
    pub ramped: bool,
}

impl fmt::Display for LoopReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "controller stopped{}: {}",
            if self.ramped {
                " (torques ramped to the damping hold)"
            } else {
                ""
            },
            self.stats
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_read_the_upper_edge_of_their_bin() {
        let mut h = Histogram::new();
        for us in 1..=100u64 {
            h.record(us * 1000 - 500);
        }
        assert_eq!(h.quantile(0.5), 50_000);
        assert_eq!(h.quantile(0.99), 99_000);
        assert_eq!(Histogram::new().quantile(0.5), 0);
    }
}
