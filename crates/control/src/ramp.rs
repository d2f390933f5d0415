//! The one smooth transition of the crate: a weight ramped linearly between
//! 0 and 1 over a blend time and read through a smoothstep, so that what it
//! mixes in or out starts and ends with zero slope and no torque steps.

/// The cubic smoothstep `3 x^2 - 2 x^3` of `x` in [0, 1]: 0 at 0, 1 at 1,
/// zero slope at both ends, largest slope 1.5 at `x = 1/2`.
#[inline]
pub fn smoothstep(x: f64) -> f64 {
    x * x * (3.0 - 2.0 * x)
}

/// A linear ramp `alpha` in [0, 1] moving toward 1 (`target` on) or 0
/// (`target` off) at `1 / blend_time` per second, and its smooth weight
/// `w = smoothstep(alpha)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Where the ramp is going: on (1) or off (0).
    pub target: bool,
    /// The linear ramp in [0, 1].
    pub alpha: f64,
}

impl Ramp {
    /// A settled ramp: at 1 when `on`, at 0 otherwise.
    pub fn new(on: bool) -> Self {
        Ramp {
            target: on,
            alpha: if on { 1.0 } else { 0.0 },
        }
    }
    /// A ramp at 0 going on.
    pub fn rising() -> Self {
        Ramp {
            target: true,
            alpha: 0.0,
        }
    }
    /// Moves `alpha` by `dt / blend_time` toward the target, clamped to
    /// [0, 1]; a `blend_time` that is not positive moves it all the way.
    pub fn step(&mut self, dt: f64, blend_time: f64) {
        let rate = if blend_time > 0.0 {
            dt / blend_time
        } else {
            1.0
        };
        if self.target {
            self.alpha = (self.alpha + rate).min(1.0);
        } else {
            self.alpha = (self.alpha - rate).max(0.0);
        }
    }
    /// The smooth weight `w = smoothstep(alpha)`.
    pub fn weight(&self) -> f64 {
        smoothstep(self.alpha)
    }
    /// Whether the ramp has reached 1.
    pub fn is_on(&self) -> bool {
        self.alpha >= 1.0
    }
    /// Whether what it weights still counts: not yet at 0, or going on.
    pub fn live(&self) -> bool {
        self.alpha > 0.0 || self.target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothstep_runs_from_zero_to_one_with_flat_ends() {
        assert_eq!(smoothstep(0.0), 0.0);
        assert_eq!(smoothstep(1.0), 1.0);
        assert_eq!(smoothstep(0.5), 0.5);
        let h = 1e-6;
        assert!(smoothstep(h) / h < 1e-5);
        assert!((1.0 - smoothstep(1.0 - h)) / h < 1e-5);
    }

    #[test]
    fn a_ramp_reaches_its_target_in_blend_time_and_stays() {
        let mut r = Ramp::rising();
        for _ in 0..10 {
            assert!(!r.is_on());
            r.step(0.01, 0.1);
        }
        assert!((r.alpha - 1.0).abs() < 1e-12);
        r.step(0.01, 0.1);
        assert!(r.is_on() && r.weight() == 1.0);
        r.target = false;
        r.step(0.01, 0.0);
        assert_eq!(r.alpha, 0.0);
        assert!(!r.live());
    }
}
