//! The fuzzer's seeded generator: `strata_model::SplitMix64` (same numbers
//! on every platform), with the few draws the mutators need.

use strata_model::SplitMix64;

/// A seeded generator.
#[derive(Clone, Debug)]
pub(crate) struct Rng(SplitMix64);

impl Rng {
    /// The generator of case `case` of a run seeded `seed`: each case draws
    /// from its own stream, so a case replays from `(seed, case)` alone.
    pub(crate) fn for_case(seed: u64, case: u64) -> Rng {
        let mut mix = SplitMix64(seed ^ case.wrapping_mul(0xD1B5_4A32_D192_ED03));
        Rng(SplitMix64(mix.next_u64()))
    }

    /// Uniform in `0..n` (`n > 0`).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n as u64) as usize
    }

    /// True with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.0.uniform() < p
    }

    /// Uniform in `[lo, hi)`.
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }

    /// One element of a non-empty slice.
    pub(crate) fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}
