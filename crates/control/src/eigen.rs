//! Eigen-decomposition of small symmetric matrices by cyclic Jacobi
//! rotations: allocation-free, accurate to machine precision, and fast at the
//! sizes of task-space inverse inertias (1 to 12 rows).

/// Largest matrix size the solver accepts.
pub const MAX_DIM: usize = 24;

/// Eigen-decomposes the symmetric `n x n` matrix `a` (row-major, upper
/// triangle read, destroyed). Writes eigenvalues (ascending) into
/// `values[..n]` and the matching unit eigenvectors as columns of `vectors`
/// (row-major, `vectors[i * n + k]` is component `i` of vector `k`).
pub fn symmetric_eigen(n: usize, a: &mut [f64], values: &mut [f64], vectors: &mut [f64]) {
    debug_assert!(n <= MAX_DIM && a.len() >= n * n && vectors.len() >= n * n && values.len() >= n);
    for i in 0..n {
        for j in 0..n {
            vectors[i * n + j] = if i == j { 1.0 } else { 0.0 };
        }
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
        }
    }
    let scale: f64 = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    for _sweep in 0..30 {
        let mut off = 0.0;
        for i in 0..n {
            for j in i + 1..n {
                off += a[i * n + j] * a[i * n + j];
            }
        }
        if off.sqrt() <= 1e-15 * scale {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[p * n + q];
                if apq.abs() <= 1e-300 {
                    continue;
                }
                let app = a[p * n + p];
                let aqq = a[q * n + q];
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[k * n + p];
                    let akq = a[k * n + q];
                    a[k * n + p] = c * akp - s * akq;
                    a[k * n + q] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[p * n + k];
                    let aqk = a[q * n + k];
                    a[p * n + k] = c * apk - s * aqk;
                    a[q * n + k] = s * apk + c * aqk;
                }
                for k in 0..n {
                    let vkp = vectors[k * n + p];
                    let vkq = vectors[k * n + q];
                    vectors[k * n + p] = c * vkp - s * vkq;
                    vectors[k * n + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    for i in 0..n {
        values[i] = a[i * n + i];
    }
    // Sort ascending (insertion sort, n is small), permuting vector columns.
    for i in 1..n {
        let mut j = i;
        while j > 0 && values[j - 1] > values[j] {
            values.swap(j - 1, j);
            for k in 0..n {
                vectors.swap(k * n + j - 1, k * n + j);
            }
            j -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_reconstructs_a_random_symmetric_matrix() {
        let n = 7;
        let mut m = vec![0.0; n * n];
        let mut seed = 1u64;
        for i in 0..n {
            for j in i..n {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let x = ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                m[i * n + j] = x;
                m[j * n + i] = x;
            }
        }
        let orig = m.clone();
        let (mut vals, mut vecs) = (vec![0.0; n], vec![0.0; n * n]);
        symmetric_eigen(n, &mut m, &mut vals, &mut vecs);
        for i in 0..n {
            for j in 0..n {
                let r: f64 = (0..n).map(|k| vecs[i * n + k] * vals[k] * vecs[j * n + k]).sum();
                assert!((r - orig[i * n + j]).abs() < 1e-12);
            }
        }
        assert!(vals.windows(2).all(|w| w[0] <= w[1]));
    }
}
