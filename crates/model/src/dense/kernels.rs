//! The vector kernels of the controller's projections and Gram matrices and
//! of the small factorizations of [`super::ldlt`]: dot products and paired
//! `axpy` updates over short rows (tens of entries). One home, so that a
//! factorization gives the same bits wherever it runs.
//!
//! On x86-64 processors with AVX2, detected at run time, the same loops run
//! compiled for 256-bit registers (fewer instructions). The accumulators are
//! explicit and no operation is fused or reassociated, so both versions give
//! the same bits.

/// `a . b` over the common length.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        return unsafe { avx2::dot(a, b) };
    }
    portable::dot(a, b)
}

/// [`dot`] inlined, without the run-time dispatch: for the rows of a few
/// entries of the small factorizations, where a call costs more than the
/// wider registers save.
#[inline(always)]
pub fn short_dot(a: &[f64], b: &[f64]) -> f64 {
    portable::dot(a, b)
}

/// Four dot products of `a` with the first `a.len()` entries of each
/// `b[r]` at once (`a` is loaded once for the four).
#[inline]
pub fn dot4(a: &[f64], b: [&[f64]; 4]) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        return unsafe { avx2::dot4(a, b) };
    }
    portable::dot4(a, b)
}

/// `x -= c a` and `y -= c b` in one pass (a whitened vector and its
/// joint-space image move together); all four slices have one length.
#[inline]
pub fn sub_scaled_pair(x: &mut [f64], y: &mut [f64], c: f64, a: &[f64], b: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        return unsafe { avx2::sub_scaled_pair(x, y, c, a, b) };
    }
    portable::sub_scaled_pair(x, y, c, a, b)
}

/// The loops compiled with AVX2 enabled.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    #[target_feature(enable = "avx2")]
    pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
        super::portable::dot(a, b)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn dot4(a: &[f64], b: [&[f64]; 4]) -> [f64; 4] {
        super::portable::dot4(a, b)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn sub_scaled_pair(x: &mut [f64], y: &mut [f64], c: f64, a: &[f64], b: &[f64]) {
        super::portable::sub_scaled_pair(x, y, c, a, b)
    }
}

/// The loops, for any target (inlined into the AVX2 versions).
mod portable {
    /// Dot product with eight independent accumulators (the sequential sum
    /// of an iterator cannot be vectorised).
    #[inline(always)]
    pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
        let n = a.len().min(b.len());
        let (a, b) = (&a[..n], &b[..n]);
        let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
        let tail: f64 = ca
            .remainder()
            .iter()
            .zip(cb.remainder())
            .map(|(x, y)| x * y)
            .sum();
        let mut acc = [0.0f64; 8];
        for (x, y) in ca.zip(cb) {
            for k in 0..8 {
                acc[k] += x[k] * y[k];
            }
        }
        ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
    }

    /// Four dot products of `a` with the first `a.len()` entries of each `b[r]`
    /// at once (`a` is loaded once for the four; the kernel of the Gram matrices).
    #[inline(always)]
    pub(super) fn dot4(a: &[f64], b: [&[f64]; 4]) -> [f64; 4] {
        let n = a.len();
        let mut s = [[0.0f64; 2]; 4];
        let chunks = a
            .chunks_exact(2)
            .zip(b[0][..n].chunks_exact(2))
            .zip(b[1][..n].chunks_exact(2))
            .zip(b[2][..n].chunks_exact(2))
            .zip(b[3][..n].chunks_exact(2));
        for ((((x, y0), y1), y2), y3) in chunks {
            for (s, y) in s.iter_mut().zip([y0, y1, y2, y3]) {
                s[0] += x[0] * y[0];
                s[1] += x[1] * y[1];
            }
        }
        if n % 2 == 1 {
            for r in 0..4 {
                s[r][0] += a[n - 1] * b[r][n - 1];
            }
        }
        [
            s[0][0] + s[0][1],
            s[1][0] + s[1][1],
            s[2][0] + s[2][1],
            s[3][0] + s[3][1],
        ]
    }

    /// `x -= c a` and `y -= c b` in one pass (a whitened vector and its
    /// joint-space image move together); all four slices have one length.
    #[inline(always)]
    pub(super) fn sub_scaled_pair(x: &mut [f64], y: &mut [f64], c: f64, a: &[f64], b: &[f64]) {
        let n = x.len();
        let (y, a, b) = (&mut y[..n], &a[..n], &b[..n]);
        for j in 0..n {
            x[j] -= c * a[j];
            y[j] -= c * b[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows of every length up to a few chunks of eight, with entries whose
    /// products round differently in another summation order.
    fn rows(n: usize, seed: f64) -> Vec<f64> {
        (0..n)
            .map(|i| ((i as f64 + seed) * 0.7310585786).sin() * 10f64.powi((i % 7) as i32 - 3))
            .collect()
    }

    #[test]
    fn dispatched_kernels_give_the_bits_of_the_portable_loops() {
        for n in 0..40 {
            let (a, b0, b1, b2, b3) = (
                rows(n, 0.1),
                rows(n, 1.3),
                rows(n, 2.9),
                rows(n, 4.2),
                rows(n, 5.7),
            );
            assert_eq!(dot(&a, &b0).to_bits(), portable::dot(&a, &b0).to_bits());
            assert_eq!(
                short_dot(&a, &b0).to_bits(),
                portable::dot(&a, &b0).to_bits()
            );
            let b = [&b0[..], &b1[..], &b2[..], &b3[..]];
            assert_eq!(
                dot4(&a, b).map(f64::to_bits),
                portable::dot4(&a, b).map(f64::to_bits)
            );
            let (mut x, mut y) = (b2.clone(), b3.clone());
            let (mut xp, mut yp) = (b2.clone(), b3.clone());
            sub_scaled_pair(&mut x, &mut y, 0.37, &a, &b1);
            portable::sub_scaled_pair(&mut xp, &mut yp, 0.37, &a, &b1);
            assert_eq!(x, xp);
            assert_eq!(y, yp);
        }
    }

    #[test]
    fn dot_and_dot4_agree_with_the_sum_of_products() {
        for n in [0, 1, 7, 8, 9, 17, 33] {
            let (a, b) = (rows(n, 0.4), rows(n, 3.1));
            let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let tol = 1e-12 * a.iter().zip(&b).map(|(x, y)| (x * y).abs()).sum::<f64>();
            assert!((dot(&a, &b) - want).abs() <= tol);
            let four = dot4(&a, [&b[..], &b[..], &a[..], &b[..]]);
            assert!((four[0] - want).abs() <= tol);
            assert_eq!(four[0].to_bits(), four[1].to_bits());
            assert_eq!(four[0].to_bits(), four[3].to_bits());
        }
    }

    #[test]
    fn dot_stops_at_the_shorter_row() {
        let (a, b) = (rows(12, 0.2), rows(20, 1.1));
        assert_eq!(dot(&a, &b).to_bits(), dot(&a, &b[..12]).to_bits());
    }
}
