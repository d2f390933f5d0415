//! Configuration space: integration and difference on the manifold
//! (the free-flyer lives on SE(3), every other joint on R).

use crate::model::{JointKind, Model};
use crate::spatial::{Mat3, Motion, Se3, Vec3};

fn free_placement(q: &[f64]) -> Se3 {
    let mut quat = [q[3], q[4], q[5], q[6]];
    let n = (quat.iter().map(|x| x * x).sum::<f64>()).sqrt();
    for x in &mut quat {
        *x /= n;
    }
    Se3::new(Mat3::from_quaternion(&quat), Vec3::new(q[0], q[1], q[2]))
}

fn write_free(out: &mut [f64], m: &Se3) {
    out[..3].copy_from_slice(&m.translation.0);
    out[3..7].copy_from_slice(&m.rotation.to_quaternion());
}

/// `q_out = q (+) v`: moves `q` along the velocity `v` for unit time.
///
/// The free-flyer is integrated on SE(3) with the base twist in the base
/// frame, `M_out = M exp(v_base)` (as Pinocchio's `integrate`); other joints
/// add. `q`, `q_out`: nq; `v`: nv.
pub fn integrate(model: &Model, q: &[f64], v: &[f64], q_out: &mut [f64]) {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    assert_eq!(v.len(), model.nv, "v has the wrong size");
    assert_eq!(q_out.len(), model.nq, "q_out has the wrong size");
    for b in model.bodies.iter().filter(|b| b.mimic.is_none()) {
        let (iq, iv) = (b.idx_q, b.idx_v);
        match b.kind {
            JointKind::Free => {
                let m = free_placement(&q[iq..iq + 7]);
                let t = Motion::new(
                    Vec3::new(v[iv], v[iv + 1], v[iv + 2]),
                    Vec3::new(v[iv + 3], v[iv + 4], v[iv + 5]),
                );
                write_free(&mut q_out[iq..iq + 7], &m.compose(&Se3::exp(&t)));
            }
            _ => q_out[iq] = q[iq] + v[iv],
        }
    }
}

/// `v = q1 (-) q0`: the velocity that [`integrate`] maps `q0` to `q1` with.
pub fn difference(model: &Model, q0: &[f64], q1: &[f64], v_out: &mut [f64]) {
    assert_eq!(q0.len(), model.nq, "q0 has the wrong size");
    assert_eq!(q1.len(), model.nq, "q1 has the wrong size");
    assert_eq!(v_out.len(), model.nv, "v_out has the wrong size");
    for b in model.bodies.iter().filter(|b| b.mimic.is_none()) {
        let (iq, iv) = (b.idx_q, b.idx_v);
        match b.kind {
            JointKind::Free => {
                let m0 = free_placement(&q0[iq..iq + 7]);
                let m1 = free_placement(&q1[iq..iq + 7]);
                let t = m0.inverse().compose(&m1).log();
                v_out[iv..iv + 3].copy_from_slice(&t.linear.0);
                v_out[iv + 3..iv + 6].copy_from_slice(&t.angular.0);
            }
            _ => v_out[iv] = q1[iq] - q0[iq],
        }
    }
}

/// Normalizes the base quaternion of `q` in place.
pub fn normalize(model: &Model, q: &mut [f64]) {
    if let Some(b) = model.bodies.first().filter(|b| b.kind == JointKind::Free) {
        let s = &mut q[b.idx_q + 3..b.idx_q + 7];
        let n = s.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 0.0 {
            for x in s.iter_mut() {
                *x /= n;
            }
        }
    }
}

/// A random configuration: joints uniform within their limits (within
/// `[-pi, pi]` where unbounded), base position uniform in `[-1, 1]^3` and a
/// uniformly random orientation. `uniform` returns numbers in `[0, 1)`.
pub fn random_configuration(model: &Model, uniform: &mut impl FnMut() -> f64) -> Vec<f64> {
    let mut q = model.neutral();
    for (b, lim) in model.bodies.iter().zip(&model.limits) {
        if b.mimic.is_some() {
            continue;
        }
        match b.kind {
            JointKind::Free => {
                for k in 0..3 {
                    q[b.idx_q + k] = 2.0 * uniform() - 1.0;
                }
                // Shoemake's uniform random rotation.
                let (u1, u2, u3) = (uniform(), uniform(), uniform());
                let tau = core::f64::consts::TAU;
                let (a, c) = ((1.0 - u1).sqrt(), u1.sqrt());
                q[b.idx_q + 3] = a * (tau * u2).sin();
                q[b.idx_q + 4] = a * (tau * u2).cos();
                q[b.idx_q + 5] = c * (tau * u3).sin();
                q[b.idx_q + 6] = c * (tau * u3).cos();
            }
            _ => {
                let pi = core::f64::consts::PI;
                let lo = if lim.lower.is_finite() {
                    lim.lower
                } else {
                    -pi
                };
                let hi = if lim.upper.is_finite() { lim.upper } else { pi };
                q[b.idx_q] = lo + (hi - lo) * uniform();
            }
        }
    }
    q
}

/// A small deterministic generator (SplitMix64) for tests, benchmarks and
/// seeded simulation noise: no dependency, same numbers on every platform.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}
