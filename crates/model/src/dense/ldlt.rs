//! Small dense symmetric factorizations without pivoting (row-major,
//! `n x n`): `LDL^T` of a quasi-definite matrix, the inertia of a symmetric
//! matrix (how many eigenvalues lie below a shift), the smallest eigenvalue
//! of a positive-definite matrix by inverse iteration, and a weighted solve
//! of a positive semi-definite system. The controller's level solves, its
//! feasibility monitor and its support-force KKT system use them.
//! Allocation-free.

use super::kernels::short_dot as dot;
use super::solve;

/// The smallest pivot magnitude an `LDL^T` keeps: smaller pivots are
/// replaced (by [`ldlt_factor`] with `-LDLT_PIVOT_REPLACEMENT`, by
/// [`negative_pivots`] with `-PIVOT_FLOOR`) so that nothing divides by zero.
pub const PIVOT_FLOOR: f64 = 1e-300;

/// The pivot [`ldlt_factor`] uses in place of one below [`PIVOT_FLOOR`]
/// (negated: the rows it solves are the Schur complement's, negative
/// definite).
pub const LDLT_PIVOT_REPLACEMENT: f64 = 1e-12;

/// [`smallest_eigenvalue`] restarts from the all-ones vector when the warm
/// start's norm is at most this (or not finite).
pub const WARM_START_MIN_NORM: f64 = 1e-12;

/// Pivots of [`weighted_semidefinite_solve`] at most this fraction of the
/// largest diagonal entry mark a dependent row.
pub const SEMIDEFINITE_PIVOT_TOLERANCE: f64 = 1e-10;

/// Steps of inverse iteration in [`smallest_eigenvalue`].
const INVERSE_ITERATIONS: usize = 3;

/// Largest size [`smallest_eigenvalue`] iterates on (its vector's length).
pub const MAX_INVERSE_ITERATION_DIM: usize = 6;

/// In-place `LDL^T` solve of a symmetric quasi-definite matrix (a positive
/// definite block, then the negative definite Schur block): stable without
/// pivoting. `b` becomes `A^-1 b`; `a` holds the factor of [`ldlt_factor`]
/// afterwards. `scratch` holds at least `n` values.
pub fn ldlt_solve(a: &mut [f64], n: usize, b: &mut [f64], scratch: &mut [f64]) {
    ldlt_factor(a, n, scratch);
    ldlt_apply(a, n, b);
}

/// `A = L D L^T` in place (unit `L` below the diagonal, `D` on it), without
/// pivoting; a pivot below [`PIVOT_FLOOR`] in magnitude becomes
/// `-LDLT_PIVOT_REPLACEMENT`. `scratch` holds `n` entries.
pub fn ldlt_factor(a: &mut [f64], n: usize, scratch: &mut [f64]) {
    let t = &mut scratch[..n];
    for j in 0..n {
        let (top, bottom) = a[..n * n].split_at_mut((j + 1) * n);
        let (above, row_j) = top.split_at_mut(j * n);
        // t_k = L_jk d_k, so that row i's update is L_i . t.
        for (k, tk) in t[..j].iter_mut().enumerate() {
            *tk = row_j[k] * above[k * n + k];
        }
        let mut dj = row_j[j] - dot(&row_j[..j], &t[..j]);
        if dj.abs() < PIVOT_FLOOR {
            dj = -LDLT_PIVOT_REPLACEMENT;
        }
        row_j[j] = dj;
        for row_i in bottom.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - dot(&row_i[..j], &t[..j])) / dj;
        }
    }
}

/// Solves `L D L^T x = b` in place with the factor of [`ldlt_factor`].
pub fn ldlt_apply(a: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        b[i] -= dot(&a[i * n..i * n + i], &b[..i]);
    }
    for i in 0..n {
        b[i] /= a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s;
    }
}

/// Smallest eigenvalue of the symmetric positive-definite `a` (its Cholesky
/// factor `l`, from [`super::cholesky_in_place`]) by three steps of inverse
/// iteration from `x` (updated in place; restarted from all ones when its
/// norm is below [`WARM_START_MIN_NORM`]), as the Rayleigh quotient, which
/// never falls below the true value. Iterates on the first
/// [`MAX_INVERSE_ITERATION_DIM`] rows.
pub fn smallest_eigenvalue(
    a: &[f64],
    l: &[f64],
    n: usize,
    x: &mut [f64; MAX_INVERSE_ITERATION_DIM],
) -> f64 {
    let n6 = n.min(MAX_INVERSE_ITERATION_DIM);
    let mut norm = x[..n6].iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= WARM_START_MIN_NORM || !norm.is_finite() {
        x[..n6].fill(1.0);
        norm = (n6 as f64).sqrt();
    }
    for v in x[..n6].iter_mut() {
        *v /= norm;
    }
    for _ in 0..INVERSE_ITERATIONS {
        solve(l, n6, &mut x[..n6]);
        let norm = x[..n6].iter().map(|v| v * v).sum::<f64>().sqrt();
        for v in x[..n6].iter_mut() {
            *v /= norm;
        }
    }
    let mut rq = 0.0;
    for i in 0..n6 {
        let mut ax = 0.0;
        for j in 0..n6 {
            ax += a[i * n + j] * x[j];
        }
        rq += x[i] * ax;
    }
    rq
}

/// The inertia of a symmetric matrix below a shift: the number of
/// eigenvalues of `a` below `shift`, as the negative pivots of an `LDL^T` of
/// `a - shift I` (Sylvester's law of inertia; a pivot below [`PIVOT_FLOOR`]
/// counts as negative). `scratch` holds at least `n^2` values.
pub fn negative_pivots(a: &[f64], n: usize, shift: f64, scratch: &mut [f64]) -> usize {
    let l = &mut scratch[..n * n];
    l.copy_from_slice(&a[..n * n]);
    let mut negative = 0;
    for j in 0..n {
        let mut d = l[j * n + j] - shift;
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k] * l[k * n + k];
        }
        if d.abs() < PIVOT_FLOOR {
            d = -PIVOT_FLOOR;
        }
        l[j * n + j] = d;
        if d < 0.0 {
            negative += 1;
        }
        for i in j + 1..n {
            let mut s = l[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k] * l[k * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    negative
}

/// `x = L^-T W L^-1 b` for a symmetric positive semi-definite `A = L L^T`
/// (Cholesky in place) and the diagonal weights `W = diag(w)`: with `w = 1`
/// the solve of `A x = b`. Pivots at most [`SEMIDEFINITE_PIVOT_TOLERANCE`]
/// of the largest diagonal entry are treated as dependent rows (their
/// unknowns are set to zero).
pub fn weighted_semidefinite_solve(a: &mut [f64], n: usize, b: &mut [f64], w: &[f64]) {
    let scale = (0..n)
        .map(|i| a[i * n + i])
        .fold(0.0, f64::max)
        .max(PIVOT_FLOOR);
    for j in 0..n {
        let (top, bottom) = a[..n * n].split_at_mut((j + 1) * n);
        let row_j = &mut top[j * n..];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if d <= SEMIDEFINITE_PIVOT_TOLERANCE * scale {
            row_j[j] = 0.0;
            for row_i in bottom.chunks_exact_mut(n) {
                row_i[j] = 0.0;
            }
            continue;
        }
        let d = d.sqrt();
        row_j[j] = d;
        let lj = &row_j[..j];
        for row_i in bottom.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - dot(&row_i[..j], lj)) / d;
        }
    }
    for i in 0..n {
        let l = &a[i * n..i * n + i + 1];
        if l[i] == 0.0 {
            b[i] = 0.0;
            continue;
        }
        b[i] = (b[i] - dot(&l[..i], &b[..i])) / l[i];
    }
    for (x, wi) in b[..n].iter_mut().zip(w) {
        *x *= wi;
    }
    for i in (0..n).rev() {
        if a[i * n + i] == 0.0 {
            b[i] = 0.0;
            continue;
        }
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[k * n + i] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::super::cholesky_in_place;
    use super::*;

    fn mul(a: &[f64], n: usize, x: &[f64]) -> Vec<f64> {
        (0..n)
            .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
            .collect()
    }

    /// A quasi-definite KKT matrix `[H B^T; B 0]` with `H` positive
    /// definite (3 x 3) and one constraint row.
    const KKT: [f64; 16] = [
        4.0, 1.0, 0.5, 1.0, //
        1.0, 3.0, 0.2, -1.0, //
        0.5, 0.2, 2.0, 0.5, //
        1.0, -1.0, 0.5, 0.0,
    ];

    #[test]
    fn ldlt_solves_a_quasi_definite_system_against_its_product() {
        let x = [0.3, -1.2, 2.0, 0.7];
        let mut b = mul(&KKT, 4, &x);
        let mut a = KKT;
        let mut scratch = [0.0; 4];
        ldlt_solve(&mut a, 4, &mut b, &mut scratch);
        for (got, want) in b.iter().zip(x) {
            assert!((got - want).abs() < 1e-13, "{got} vs {want}");
        }
    }

    #[test]
    fn ldlt_factor_once_applies_to_several_right_hand_sides() {
        let mut a = KKT;
        let mut scratch = [0.0; 4];
        ldlt_factor(&mut a, 4, &mut scratch);
        for x in [[1.0, 0.0, 0.0, 0.0], [-0.5, 2.0, 1.5, -3.0]] {
            let mut b = mul(&KKT, 4, &x);
            ldlt_apply(&a, 4, &mut b);
            for (got, want) in b.iter().zip(x) {
                assert!((got - want).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn negative_pivots_count_the_eigenvalues_below_the_shift() {
        // diag(0.1, 1, 2, 5) rotated by a Givens rotation in the (0, 3) plane.
        let (c, s) = (0.8f64, 0.6f64);
        let mut a = [0.0; 16];
        a[0] = c * c * 0.1 + s * s * 5.0;
        a[3] = c * s * (0.1 - 5.0);
        a[12] = a[3];
        a[15] = s * s * 0.1 + c * c * 5.0;
        a[5] = 1.0;
        a[10] = 2.0;
        let mut scratch = [0.0; 16];
        for (shift, below) in [(0.05, 0), (0.5, 1), (1.5, 2), (3.0, 3), (6.0, 4)] {
            assert_eq!(negative_pivots(&a, 4, shift, &mut scratch), below);
        }
        // The KKT matrix has one negative eigenvalue (its one constraint).
        assert_eq!(negative_pivots(&KKT, 4, 0.0, &mut scratch), 1);
    }

    #[test]
    fn smallest_eigenvalue_finds_the_least_eigenvalue_from_a_poor_start() {
        // Eigenvalues about 0.1, 1 and 3: three steps converge well.
        let a = [3.0, 0.2, 0.0, 0.2, 1.0, 0.05, 0.0, 0.05, 0.1];
        let mut l = a;
        assert!(cholesky_in_place(&mut l, 3));
        let mut x = [0.0; MAX_INVERSE_ITERATION_DIM];
        let lambda = smallest_eigenvalue(&a, &l, 3, &mut x);
        // The smallest root of the characteristic polynomial, by bisection.
        let det = |t: f64| {
            let m = [
                a[0] - t,
                a[1],
                a[2],
                a[3],
                a[4] - t,
                a[5],
                a[6],
                a[7],
                a[8] - t,
            ];
            m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
                + m[2] * (m[3] * m[7] - m[4] * m[6])
        };
        let (mut lo, mut hi) = (0.0, 0.25);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if det(lo) * det(mid) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        assert!(
            lambda >= lo - 1e-12,
            "the Rayleigh quotient is an upper bound"
        );
        assert!((lambda - lo).abs() < 1e-6, "{lambda} vs {lo}");
    }

    #[test]
    fn weighted_semidefinite_solve_drops_dependent_rows_and_weights_the_rest() {
        // Rows 0 and 1 equal: the second is dependent.
        let a0 = [2.0, 2.0, 0.0, 2.0, 2.0, 0.0, 0.0, 0.0, 3.0];
        let mut a = a0;
        let mut b = [4.0, 4.0, 6.0];
        weighted_semidefinite_solve(&mut a, 3, &mut b, &[1.0, 1.0, 1.0]);
        assert_eq!(b[1], 0.0);
        let ax = mul(&a0, 3, &b);
        for (got, want) in ax.iter().zip([4.0, 4.0, 6.0]) {
            assert!((got - want).abs() < 1e-12);
        }
        // A zero weight removes that direction from the solution.
        let mut a = [4.0, 0.0, 0.0, 1.0];
        let mut b = [8.0, 3.0];
        weighted_semidefinite_solve(&mut a, 2, &mut b, &[0.0, 0.5]);
        assert_eq!(b, [0.0, 1.5]);
    }
}
