//! Small dense symmetric positive-definite solves (row-major, `n x n`),
//! shared by the articulated-body root solve, the controller's level solves
//! and the simulator's contact active sets and standing controller.
//! Allocation-free.
//!
//! - [`kernels`]: the dot products and paired `axpy` updates of the
//!   factorizations and of the controller's projections (AVX2 when the
//!   processor has it, same bits either way).
//! - [`ldlt`]: the `LDL^T`, inertia, inverse-iteration and semi-definite
//!   solves (the controller's level solves and feasibility monitor).
//! - [`eigen`]: eigen-decomposition of small symmetric matrices (the
//!   controller's feasibility monitor and filtered solves).

pub mod eigen;
pub mod kernels;
pub mod ldlt;

pub use eigen::{MAX_DIM, jacobi_eigen, symmetric_eigen};
pub use kernels::{dot, dot4, short_dot, sub_scaled_pair};
pub use ldlt::{
    PIVOT_FLOOR, ldlt_apply, ldlt_factor, ldlt_solve, negative_pivots, smallest_eigenvalue,
    weighted_semidefinite_solve,
};

/// In-place Cholesky `A = L L^T`: reads the lower triangle of `a` and
/// overwrites it with `L` (the upper triangle is left alone). False when `A`
/// is not positive definite (a pivot is not finite and positive), with `a`
/// partly overwritten.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    cholesky_lower(a, n, |d| (d > 0.0 && d.is_finite()).then_some(d))
}

/// In-place Cholesky `A = L L^T` of a symmetric positive semi-definite `A`
/// that never fails: as [`cholesky_in_place`] (the same bits wherever that
/// one succeeds), but a pivot below [`PIVOT_FLOOR`] (zero, negative by
/// rounding) or NaN is replaced by [`PIVOT_FLOOR`] instead of refusing, so
/// `L_jj >= 1e-150` and no square root of a negative number enters the
/// factor.
///
/// A dependent row (a sole listed twice, or a contact whose rows repeat
/// another's) is the case this is for, and it is only half handled: its
/// pivot is rounding noise, and the entries below it in `L` are the
/// rounding residuals of the other rows divided by that tiny `L_jj`, so a
/// solve through a dependent row is meaningless (large or zero depending on
/// the noise). Callers that may see dependent rows and need a solution use
/// [`weighted_semidefinite_solve`], which drops them. The simulator's
/// standing controller uses this one: its soles are independent (one per
/// leg), and the floor only keeps its set-up free of NaN.
pub fn cholesky_clamped_in_place(a: &mut [f64], n: usize) {
    cholesky_lower(a, n, |d| Some(d.max(PIVOT_FLOOR)));
}

/// The loops of [`cholesky_in_place`] and [`cholesky_clamped_in_place`]:
/// `pivot` maps each pivot `d = A_jj - L_j. L_j.` to the value whose square
/// root goes on the diagonal, or `None` to stop (the function then returns
/// false).
#[inline(always)]
fn cholesky_lower(a: &mut [f64], n: usize, pivot: impl Fn(f64) -> Option<f64>) -> bool {
    // Row slices instead of indexed loops (no per-element bounds checks);
    // the sums run in the same order as the textbook loops.
    for j in 0..n {
        let (top, bottom) = a[..n * n].split_at_mut((j + 1) * n);
        let row_j = &mut top[j * n..];
        let d = row_j[..j].iter().fold(row_j[j], |d, x| d - x * x);
        let Some(d) = pivot(d) else {
            return false;
        };
        let d = d.sqrt();
        row_j[j] = d;
        let lj = &row_j[..j];
        for row_i in bottom.chunks_exact_mut(n) {
            let s = row_i[..j]
                .iter()
                .zip(lj)
                .fold(row_i[j], |s, (x, y)| s - x * y);
            row_i[j] = s / d;
        }
    }
    true
}

/// `x <- L^-1 x` for the factor of [`cholesky_in_place`].
pub fn forward_substitute(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 0..n {
        let li = &l[i * n..i * n + i + 1];
        let (done, rest) = x.split_at_mut(i);
        let s = li[..i]
            .iter()
            .zip(&*done)
            .fold(rest[0], |s, (a, b)| s - a * b);
        rest[0] = s / li[i];
    }
}

/// `x <- A^-1 x` with the factor of [`cholesky_in_place`].
pub fn solve(l: &[f64], n: usize, x: &mut [f64]) {
    forward_substitute(l, n, x);
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= l[k * n + i] * x[k];
        }
        x[i] = s / l[i * n + i];
    }
}

/// Solves the symmetric positive-definite 6 x 6 system `a x = b` by
/// [`cholesky_in_place`] and [`solve`]; `None` when `a` is not positive
/// definite. The articulated-body root solve and the simulator's sole-wrench
/// split.
pub fn solve6(a: &[[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    let mut l = [0.0; 36];
    for (i, row) in a.iter().enumerate() {
        l[6 * i..6 * i + 6].copy_from_slice(row);
    }
    if !cholesky_in_place(&mut l, 6) {
        return None;
    }
    solve(&l, 6, &mut b);
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_positive_definite_system_and_refuses_an_indefinite_one() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut l = a;
        assert!(cholesky_in_place(&mut l, 3));
        let mut x = [1.0, -2.0, 0.5];
        solve(&l, 3, &mut x);
        for i in 0..3 {
            let ax: f64 = (0..3).map(|j| a[i * 3 + j] * x[j]).sum();
            assert!((ax - [1.0, -2.0, 0.5][i]).abs() < 1e-14);
        }
        let mut bad = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut bad, 2));
    }

    #[test]
    fn clamped_cholesky_matches_cholesky_on_a_definite_matrix_and_floors_a_dependent_pivot() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let (mut l, mut c) = (a, a);
        assert!(cholesky_in_place(&mut l, 3));
        cholesky_clamped_in_place(&mut c, 3);
        assert_eq!(l.map(f64::to_bits), c.map(f64::to_bits));
        // The second row repeats the first: its pivot is exactly zero.
        let mut dependent = [1.0, 1.0, 1.0, 1.0];
        cholesky_clamped_in_place(&mut dependent, 2);
        assert_eq!(dependent[3], PIVOT_FLOOR.sqrt());
        assert!(dependent.iter().all(|x| x.is_finite()));
        // A pivot negative by rounding is floored, not square-rooted.
        let mut indefinite = [1.0, 2.0, 2.0, 1.0];
        cholesky_clamped_in_place(&mut indefinite, 2);
        assert_eq!(indefinite[3], PIVOT_FLOOR.sqrt());
    }

    #[test]
    fn solve6_solves_a_positive_definite_system_and_refuses_an_indefinite_one() {
        let mut a = [[0.0; 6]; 6];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = if i == j {
                    4.0 + i as f64
                } else {
                    0.5 / (1.0 + (i + j) as f64)
                };
            }
        }
        let b = [1.0, -2.0, 0.5, 0.0, 3.0, -1.0];
        let x = solve6(&a, b).unwrap();
        for i in 0..6 {
            let ax: f64 = (0..6).map(|j| a[i][j] * x[j]).sum();
            assert!((ax - b[i]).abs() < 1e-14);
        }
        a[2][2] = -1.0;
        assert!(solve6(&a, b).is_none());
    }
}
