//! The effective-inertia ellipsoid of an operational task (paper Fig. 5).
//!
//! Convention: the ellipsoid of a 3 x 3 task inertia `Lambda` (kg) is
//! `{x : x^T Lambda^-1 x <= s^2}`, the image of the ball of radius `s` under
//! `Lambda^{1/2}`. Its principal axes are the eigenvectors of `Lambda` and
//! its radii are `s sqrt(lambda_i)`, that is `s / sqrt(mu_i)` with `mu_i` the
//! eigenvalues of the inverse inertia `Lambda^-1 = J A^-1 J^T`. A heavier
//! direction is a longer axis, so the constrained `Lambda*` (never lighter
//! than `Lambda`, see `strata-scenario`'s `effective_inertia`) draws the
//! larger ellipsoid, as in the paper's figure. `s` is [`SCALE`]; radii are
//! capped at [`MAX_RADIUS`] so that a nearly singular direction does not
//! swamp the view. `Lambda*` is a pseudo-inverse: a discarded (infeasible)
//! direction has eigenvalue 0 and draws flat.

use strata_model::dense::symmetric_eigen;
use strata_model::spatial::{Mat3, Vec3};

/// Metres of radius per square root of a kilogram: a 4 kg direction draws
/// a 10 cm radius.
pub const SCALE: f64 = 0.05;

/// Largest radius drawn (m).
pub const MAX_RADIUS: f64 = 1.0;

/// An ellipsoid in its principal axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Eigenvalues of the matrix, ascending (kg), negative ones clamped to 0.
    pub eigenvalues: [f64; 3],
    /// Radii along the principal axes, in the order of `eigenvalues` (m).
    pub radii: [f64; 3],
    /// Rotation of the principal axes in the world, a proper rotation
    /// (determinant +1): column `i` is the axis of `radii[i]`.
    pub rotation: Mat3,
}

impl Ellipsoid {
    /// The ellipsoid of the symmetric 3 x 3 inertia `lambda` (row-major;
    /// the upper triangle is read). `None` when a value is not finite.
    pub fn of_inertia(lambda: &[f64; 9]) -> Option<Ellipsoid> {
        if !lambda.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut a = *lambda;
        let mut values = [0.0_f64; 3];
        let mut vectors = [0.0; 9];
        symmetric_eigen(3, &mut a, &mut values, &mut vectors);
        let values = values.map(|v| v.max(0.0));
        let col = |k: usize| Vec3::new(vectors[k], vectors[3 + k], vectors[6 + k]);
        let (e0, e1) = (col(0), col(1));
        // The third axis from the first two: a right-handed frame whatever
        // sign the solver gave the last eigenvector.
        let e2 = e0.cross(&e1);
        let rotation = Mat3([
            [e0.x(), e1.x(), e2.x()],
            [e0.y(), e1.y(), e2.y()],
            [e0.z(), e1.z(), e2.z()],
        ]);
        Some(Ellipsoid {
            eigenvalues: values,
            radii: values.map(|v| (SCALE * v.sqrt()).min(MAX_RADIUS)),
            rotation,
        })
    }

    /// The rotation as a unit quaternion `[x, y, z, w]`.
    pub fn quaternion(&self) -> [f64; 4] {
        self.rotation.to_quaternion()
    }
}

/// The linear (`x`, `y`, `z`) 3 x 3 block of a square matrix over rows
/// labelled `rows` (row-major, one inner vector per row). `None` when a
/// label is missing or the matrix is not square over `rows`.
pub fn linear_block(rows: &[String], matrix: &[Vec<f64>]) -> Option<[f64; 9]> {
    let n = rows.len();
    if matrix.len() != n || matrix.iter().any(|r| r.len() != n) {
        return None;
    }
    let index = |label: &str| rows.iter().position(|r| r == label);
    let axes = [index("x")?, index("y")?, index("z")?];
    let mut out = [0.0; 9];
    for (i, &r) in axes.iter().enumerate() {
        for (j, &c) in axes.iter().enumerate() {
            out[3 * i + j] = matrix[r][c];
        }
    }
    Some(out)
}

/// The leading 3 x 3 block of a row-major `rows x rows` matrix (the linear
/// rows of a position, pose or centre-of-mass task come first). `None` for
/// fewer than 3 rows or a buffer of the wrong size.
pub fn leading_block(rows: usize, matrix: &[f64]) -> Option<[f64; 9]> {
    if rows < 3 || matrix.len() != rows * rows {
        return None;
    }
    let mut out = [0.0; 9];
    for i in 0..3 {
        out[3 * i..3 * i + 3].copy_from_slice(&matrix[i * rows..i * rows + 3]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rotated_inertia(r: &Mat3, diag: [f64; 3]) -> [f64; 9] {
        let d = Mat3([
            [diag[0], 0.0, 0.0],
            [0.0, diag[1], 0.0],
            [0.0, 0.0, diag[2]],
        ]);
        let m = r.mul_mat(&d).mul_mat_tr(r);
        let mut out = [0.0; 9];
        for i in 0..3 {
            for j in 0..3 {
                out[3 * i + j] = m.0[i][j];
            }
        }
        out
    }

    #[test]
    fn diagonal_inertia_gives_axis_aligned_radii_from_square_roots() {
        let e = Ellipsoid::of_inertia(&rotated_inertia(&Mat3::IDENTITY, [4.0, 1.0, 9.0])).unwrap();
        assert_eq!(e.eigenvalues, [1.0, 4.0, 9.0]);
        for (r, m) in e.radii.iter().zip([1.0_f64, 4.0, 9.0]) {
            assert!((r - SCALE * m.sqrt()).abs() < 1e-12);
        }
        // The smallest radius lies along y, the largest along z.
        assert!(e.rotation.col(0).y().abs() > 1.0 - 1e-9);
        assert!(e.rotation.col(2).z().abs() > 1.0 - 1e-9);
    }

    #[test]
    fn principal_axes_are_the_eigenvectors_of_a_rotated_inertia() {
        let r = Mat3::from_rpy(0.3, -0.7, 1.1);
        let lambda = rotated_inertia(&r, [2.0, 5.0, 11.0]);
        let e = Ellipsoid::of_inertia(&lambda).unwrap();
        for k in 0..3 {
            let axis = e.rotation.col(k);
            let lambda_axis = Mat3([
                [lambda[0], lambda[1], lambda[2]],
                [lambda[3], lambda[4], lambda[5]],
                [lambda[6], lambda[7], lambda[8]],
            ])
            .mul_vec(&axis);
            let expected = axis.scale(e.eigenvalues[k]);
            assert!((lambda_axis - expected).norm() < 1e-9, "axis {k}");
            // Same axis as the generating rotation's column, up to sign.
            assert!(axis.dot(&r.col(k)).abs() > 1.0 - 1e-9);
        }
    }

    #[test]
    fn principal_frame_is_a_proper_rotation_with_unit_quaternion() {
        let lambda = rotated_inertia(&Mat3::from_rpy(-2.0, 0.4, 0.2), [1.0, 3.0, 7.0]);
        let e = Ellipsoid::of_inertia(&lambda).unwrap();
        let m = &e.rotation;
        let det = m.col(0).cross(&m.col(1)).dot(&m.col(2));
        assert!((det - 1.0).abs() < 1e-9);
        let q = e.quaternion();
        let n: f64 = q.iter().map(|x| x * x).sum();
        assert!((n - 1.0).abs() < 1e-9);
        let back = Mat3::from_quaternion(&q);
        for i in 0..3 {
            assert!((back.col(i) - m.col(i)).norm() < 1e-9);
        }
    }

    #[test]
    fn heavier_inertia_draws_larger_ellipsoid_and_radii_are_capped() {
        let light = Ellipsoid::of_inertia(&rotated_inertia(&Mat3::IDENTITY, [1.0; 3])).unwrap();
        let heavy = Ellipsoid::of_inertia(&rotated_inertia(&Mat3::IDENTITY, [4.0; 3])).unwrap();
        assert!(heavy.radii.iter().zip(light.radii).all(|(h, l)| *h > l));
        let huge = Ellipsoid::of_inertia(&rotated_inertia(&Mat3::IDENTITY, [1e9; 3])).unwrap();
        assert_eq!(huge.radii, [MAX_RADIUS; 3]);
    }

    #[test]
    fn singular_direction_of_a_pseudo_inverse_is_flat() {
        let e = Ellipsoid::of_inertia(&rotated_inertia(&Mat3::IDENTITY, [0.0, 2.0, 3.0])).unwrap();
        assert!(e.radii[0].abs() < 1e-9);
        assert!(e.radii[1] > 0.0);
    }

    #[test]
    fn non_finite_inertia_gives_no_ellipsoid() {
        let mut lambda = rotated_inertia(&Mat3::IDENTITY, [1.0; 3]);
        lambda[4] = f64::NAN;
        assert!(Ellipsoid::of_inertia(&lambda).is_none());
    }

    #[test]
    fn linear_block_picks_xyz_rows_by_label() {
        let rows: Vec<String> = ["rx", "x", "y", "z"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let m: Vec<Vec<f64>> = (0..4)
            .map(|i| (0..4).map(|j| (10 * i + j) as f64).collect())
            .collect();
        let b = linear_block(&rows, &m).unwrap();
        assert_eq!(b, [11.0, 12.0, 13.0, 21.0, 22.0, 23.0, 31.0, 32.0, 33.0]);
        assert!(linear_block(&rows[..3], &m[..3]).is_none());
        assert!(linear_block(&rows, &m[..3]).is_none());
    }

    #[test]
    fn leading_block_of_a_pose_task_is_its_linear_part() {
        let m: Vec<f64> = (0..36).map(f64::from).collect();
        let b = leading_block(6, &m).unwrap();
        assert_eq!(b, [0.0, 1.0, 2.0, 6.0, 7.0, 8.0, 12.0, 13.0, 14.0]);
        assert!(leading_block(2, &m[..4]).is_none());
        assert!(leading_block(6, &m[..30]).is_none());
    }
}
