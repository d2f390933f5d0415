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

/// The loop's statistics since it started: exactly what it publishes on
/// `strata/<robot>/telemetry`.
pub type LoopStats = TelemetryMsg;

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
