//! Policy reaction times (issue #6): from the receipt of the feasibility
//! event to the action taking effect, per robot, as `GET /v1/robots` serves
//! them: for `halt` and `retreat` the controller's reply accepting the
//! goals (issue 14: they go as one `actions` query; a refused or
//! unanswered one is not a reaction), for `switch` the spec sent, for
//! `notify` its decision.
//! Kept apart from [`crate::policy`], which decides, so that the robots'
//! state can hold the statistics without importing the policies.

/// Upper bounds (ms) of the reaction-time histogram's buckets; the last
/// bucket counts everything slower.
pub const REACTION_BUCKETS_MS: [f64; 6] = [0.1, 0.5, 1.0, 2.0, 5.0, 10.0];

/// Policy reaction times: from the receipt of the feasibility event to the
/// action taking effect (see the module docs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReactionStats {
    /// Reactions so far.
    pub count: u64,
    /// The latest (ms).
    pub last_ms: Option<f64>,
    /// The slowest (ms).
    pub max_ms: Option<f64>,
    /// Counts per bucket: `<= 0.1, <= 0.5, <= 1, <= 2, <= 5, <= 10, > 10` ms.
    pub histogram: [u64; 7],
}

impl ReactionStats {
    /// Records one reaction.
    pub fn record(&mut self, seconds: f64) {
        let ms = seconds * 1e3;
        self.count += 1;
        self.last_ms = Some(ms);
        self.max_ms = Some(self.max_ms.map_or(ms, |m| m.max(ms)));
        let bucket = REACTION_BUCKETS_MS
            .iter()
            .position(|b| ms <= *b)
            .unwrap_or(REACTION_BUCKETS_MS.len());
        self.histogram[bucket] += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaction_times_fill_the_histogram() {
        let mut s = ReactionStats::default();
        s.record(0.00005);
        s.record(0.003);
        s.record(0.02);
        assert_eq!(s.count, 3);
        assert_eq!(s.histogram, [1, 0, 0, 0, 1, 0, 1]);
        assert_eq!(s.max_ms, Some(20.0));
    }
}
