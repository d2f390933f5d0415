//! Eigen-decomposition of small symmetric matrices: Householder reduction to
//! tridiagonal form, then the implicit-shift QL iteration (Golub & Van Loan
//! §8.3), with cyclic Jacobi rotations as a reference. Allocation-free and
//! accurate to machine precision at the sizes of task-space inverse inertias
//! (1 to 24 rows).

/// Largest matrix size the solver accepts.
pub const MAX_DIM: usize = 24;

/// Eigen-decomposes the symmetric `n x n` matrix `a` (row-major, upper
/// triangle read, destroyed). Writes eigenvalues (ascending) into
/// `values[..n]` and the matching unit eigenvectors as columns of `vectors`
/// (row-major, `vectors[i * n + k]` is component `i` of vector `k`).
pub fn symmetric_eigen(n: usize, a: &mut [f64], values: &mut [f64], vectors: &mut [f64]) {
    debug_assert!(n <= MAX_DIM && a.len() >= n * n && vectors.len() >= n * n && values.len() >= n);
    if n == 0 {
        return;
    }
    for i in 0..n {
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
        }
    }
    let mut off = [0.0f64; MAX_DIM];
    tridiagonalize(n, a, values, &mut off);
    // `a` now holds the accumulated orthogonal transform Q (row-major); the
    // QL rotations combine its columns, so they run on Q^T, whose rows are
    // contiguous.
    transpose(n, a, vectors);
    let converged = tridiagonal_ql(n, values, &mut off, vectors);
    transpose(n, vectors, a);
    if !converged {
        // No convergence (never seen in practice): fall back to Jacobi on
        // the original matrix, which `a` no longer holds; rebuild it.
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += a[i * n + k] * values[k] * a[j * n + k];
                }
                vectors[i * n + j] = s;
            }
        }
        a[..n * n].copy_from_slice(&vectors[..n * n]);
        return jacobi_eigen(n, a, values, vectors);
    }
    vectors[..n * n].copy_from_slice(&a[..n * n]);
    sort_ascending(n, values, vectors);
}

/// Householder reduction of the symmetric `a` to tridiagonal form:
/// `d` the diagonal, `e[1..n]` the sub-diagonal; `a` is replaced by the
/// orthogonal `Q` with `A = Q T Q^T` (Numerical-Recipes-style `tred2`).
fn tridiagonalize(n: usize, a: &mut [f64], d: &mut [f64], e: &mut [f64; MAX_DIM]) {
    for i in (1..n).rev() {
        let l = i - 1;
        let mut h = 0.0;
        if l > 0 {
            let scale: f64 = (0..=l).map(|k| a[i * n + k].abs()).sum();
            if scale == 0.0 {
                e[i] = a[i * n + l];
            } else {
                for k in 0..=l {
                    a[i * n + k] /= scale;
                    h += a[i * n + k] * a[i * n + k];
                }
                let f = a[i * n + l];
                let g = if f >= 0.0 { -h.sqrt() } else { h.sqrt() };
                e[i] = scale * g;
                h -= f * g;
                a[i * n + l] = f - g;
                let mut f = 0.0;
                for j in 0..=l {
                    a[j * n + i] = a[i * n + j] / h;
                    let mut g = 0.0;
                    for k in 0..=j {
                        g += a[j * n + k] * a[i * n + k];
                    }
                    for k in j + 1..=l {
                        g += a[k * n + j] * a[i * n + k];
                    }
                    e[j] = g / h;
                    f += e[j] * a[i * n + j];
                }
                let hh = f / (h + h);
                for j in 0..=l {
                    let f = a[i * n + j];
                    let g = e[j] - hh * f;
                    e[j] = g;
                    for k in 0..=j {
                        a[j * n + k] -= f * e[k] + g * a[i * n + k];
                    }
                }
            }
        } else {
            e[i] = a[i * n + l];
        }
        d[i] = h;
    }
    d[0] = 0.0;
    e[0] = 0.0;
    for i in 0..n {
        if d[i] != 0.0 {
            // g_j = sum_k a_ik a_kj, then a_kj -= g_j a_ki (j, k < i), by rows.
            let mut g = [0.0f64; MAX_DIM];
            for k in 0..i {
                let aik = a[i * n + k];
                for (gj, akj) in g[..i].iter_mut().zip(&a[k * n..k * n + i]) {
                    *gj += aik * akj;
                }
            }
            for k in 0..i {
                let aki = a[k * n + i];
                for (akj, gj) in a[k * n..k * n + i].iter_mut().zip(&g[..i]) {
                    *akj -= gj * aki;
                }
            }
        }
        d[i] = a[i * n + i];
        a[i * n + i] = 1.0;
        for j in 0..i {
            a[j * n + i] = 0.0;
            a[i * n + j] = 0.0;
        }
    }
}

/// `out = a^T` for `n x n` row-major matrices.
fn transpose(n: usize, a: &[f64], out: &mut [f64]) {
    for i in 0..n {
        for j in 0..n {
            out[j * n + i] = a[i * n + j];
        }
    }
}

/// Implicit-shift QL on the tridiagonal `(d, e)`, accumulating rotations
/// into `zt` (row-major, rows are eigenvectors). False if it does not
/// converge in 60 iterations per eigenvalue.
fn tridiagonal_ql(n: usize, d: &mut [f64], e: &mut [f64; MAX_DIM], zt: &mut [f64]) -> bool {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    for l in 0..n {
        let mut iter = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            if iter > 60 {
                return false;
            }
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = hypot(g, 1.0);
            g = d[m] - d[l] + e[l] / (g + if g >= 0.0 { r.abs() } else { -r.abs() });
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut i = m;
            let mut underflow = false;
            while i > l {
                i -= 1;
                let f = s * e[i];
                let b = c * e[i];
                r = hypot(f, g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    underflow = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                let (zi, zi1) = zt[i * n..(i + 2) * n].split_at_mut(n);
                for (x, y) in zi.iter_mut().zip(zi1.iter_mut()) {
                    let f = *y;
                    *y = s * *x + c * f;
                    *x = c * *x - s * f;
                }
            }
            if underflow {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    true
}

/// `sqrt(a^2 + b^2)` without libm's slow path; exact enough for the
/// magnitudes of inverse inertias (falls back to `hypot` near overflow).
#[inline(always)]
fn hypot(a: f64, b: f64) -> f64 {
    if a.abs() < 1e150 && b.abs() < 1e150 {
        (a * a + b * b).sqrt()
    } else {
        a.hypot(b)
    }
}

fn sort_ascending(n: usize, values: &mut [f64], vectors: &mut [f64]) {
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

/// Cyclic Jacobi eigen-decomposition (same contract as [`symmetric_eigen`],
/// but of any size: it keeps no fixed-size buffer): slower, kept as the
/// fallback, as the reference in tests and for the simulator's set-up of
/// matrices larger than [`MAX_DIM`] (the standing controller's joint-space
/// inertia).
pub fn jacobi_eigen(n: usize, a: &mut [f64], values: &mut [f64], vectors: &mut [f64]) {
    debug_assert!(a.len() >= n * n && vectors.len() >= n * n && values.len() >= n);
    for i in 0..n {
        for j in 0..n {
            vectors[i * n + j] = if i == j { 1.0 } else { 0.0 };
        }
        for j in 0..i {
            a[i * n + j] = a[j * n + i];
        }
    }
    let scale: f64 = (0..n)
        .map(|i| a[i * n + i].abs())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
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
                    rotate_pair(a, k * n + p, k * n + q, c, s);
                }
                for k in 0..n {
                    rotate_pair(a, p * n + k, q * n + k, c, s);
                }
                for k in 0..n {
                    rotate_pair(vectors, k * n + p, k * n + q, c, s);
                }
            }
        }
    }
    for i in 0..n {
        values[i] = a[i * n + i];
    }
    sort_ascending(n, values, vectors);
}

/// `(x_p, x_q) <- (c x_p - s x_q, s x_p + c x_q)` for the entries `ip`, `iq`
/// of `m`: one plane (Givens) rotation of a pair of entries.
#[inline(always)]
fn rotate_pair(m: &mut [f64], ip: usize, iq: usize, c: f64, s: f64) {
    let (xp, xq) = (m[ip], m[iq]);
    m[ip] = c * xp - s * xq;
    m[iq] = s * xp + c * xq;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_symmetric(n: usize, seed: &mut u64) -> Vec<f64> {
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in i..n {
                *seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let x = ((*seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                m[i * n + j] = x;
                m[j * n + i] = x;
            }
        }
        m
    }

    #[test]
    fn tridiagonal_ql_reconstructs_random_symmetric_matrices_and_agrees_with_jacobi() {
        let mut seed = 7u64;
        for n in [1usize, 2, 3, 6, 9, 12, 24] {
            for _ in 0..5 {
                let orig = random_symmetric(n, &mut seed);
                let (mut a, mut vals, mut vecs) = (orig.clone(), vec![0.0; n], vec![0.0; n * n]);
                symmetric_eigen(n, &mut a, &mut vals, &mut vecs);
                for i in 0..n {
                    for j in 0..n {
                        let r: f64 = (0..n)
                            .map(|k| vecs[i * n + k] * vals[k] * vecs[j * n + k])
                            .sum();
                        assert!((r - orig[i * n + j]).abs() < 1e-12, "n {n}: reconstruction");
                        let o: f64 = (0..n).map(|k| vecs[k * n + i] * vecs[k * n + j]).sum();
                        assert!(
                            (o - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12,
                            "n {n}: orthonormal"
                        );
                    }
                }
                let (mut b, mut jv, mut jw) = (orig.clone(), vec![0.0; n], vec![0.0; n * n]);
                jacobi_eigen(n, &mut b, &mut jv, &mut jw);
                for k in 0..n {
                    assert!((vals[k] - jv[k]).abs() < 1e-12, "n {n}: eigenvalue {k}");
                }
            }
        }
        // Repeated eigenvalues (the identity, a rank-one matrix).
        let n = 6;
        let mut id = vec![0.0; n * n];
        for i in 0..n {
            id[i * n + i] = 2.0;
        }
        let (mut vals, mut vecs) = (vec![0.0; n], vec![0.0; n * n]);
        symmetric_eigen(n, &mut id, &mut vals, &mut vecs);
        assert!(vals.iter().all(|v| (v - 2.0).abs() < 1e-14));
    }

    #[test]
    fn jacobi_reconstructs_a_random_symmetric_matrix() {
        let n = 7;
        let mut m = vec![0.0; n * n];
        let mut seed = 1u64;
        for i in 0..n {
            for j in i..n {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let x = ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                m[i * n + j] = x;
                m[j * n + i] = x;
            }
        }
        let orig = m.clone();
        let (mut vals, mut vecs) = (vec![0.0; n], vec![0.0; n * n]);
        jacobi_eigen(n, &mut m, &mut vals, &mut vecs);
        for i in 0..n {
            for j in 0..n {
                let r: f64 = (0..n)
                    .map(|k| vecs[i * n + k] * vals[k] * vecs[j * n + k])
                    .sum();
                assert!((r - orig[i * n + j]).abs() < 1e-12);
            }
        }
        assert!(vals.windows(2).all(|w| w[0] <= w[1]));
    }
}
