//! The controller's base estimate against the simulator's true base
//! (`--estimate-base` on the in-process simulator, issue 18): the errors
//! the view plots.

use strata_model::spatial::{Mat3, Vec3};
use strata_schemas::{BaseEstimateMsg, BaseTruthMsg};

/// How far an estimated base is from the true one, at the same stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseError {
    /// `|log(R_true^T R_est)|` (rad): the angle of the rotation from the
    /// true base orientation to the estimated one.
    pub orientation: f64,
    /// `z_est - z_true` (m): the base height's error.
    pub height: f64,
    /// `|v_est - v_true|` (m/s): the base linear velocity's error, both in
    /// their base frame (`v[0..3]`), as `estimated_base.rs` measures it.
    pub linear_velocity: f64,
}

/// The rotation of a base pose `q[0..7]` (its quaternion `x y z w`,
/// normalised; `None` when it has no direction or is not finite).
fn rotation(pose: &[f64; 7]) -> Option<Mat3> {
    let q = [pose[3], pose[4], pose[5], pose[6]];
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n.is_finite() && n > 1e-9).then(|| Mat3::from_quaternion(&q.map(|x| x / n)))
}

fn linear(twist: &[f64; 6]) -> Vec3 {
    Vec3::new(twist[0], twist[1], twist[2])
}

impl BaseError {
    /// The error of `estimate` against `truth`; `None` when either
    /// orientation is degenerate.
    pub fn of(estimate: &BaseEstimateMsg, truth: &BaseTruthMsg) -> Option<BaseError> {
        let r_est = rotation(&estimate.base_pose)?;
        let r_true = rotation(&truth.base_pose)?;
        Some(BaseError {
            orientation: r_true.tr_mul_mat(&r_est).log().norm(),
            height: estimate.base_pose[2] - truth.base_pose[2],
            linear_velocity: (linear(&estimate.base_twist) - linear(&truth.base_twist)).norm(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose_about_x(angle: f64, z: f64) -> [f64; 7] {
        let (s, c) = (0.5 * angle).sin_cos();
        [0.1, -0.2, z, s, 0.0, 0.0, c]
    }

    #[test]
    fn a_known_tilt_height_and_velocity_offset_is_measured_exactly() {
        let truth = BaseTruthMsg {
            stamp: 1.0,
            base_pose: pose_about_x(0.1, 0.8),
            base_twist: [0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
        let estimate = BaseEstimateMsg {
            stamp: 1.0,
            base_pose: pose_about_x(0.1 + 0.02, 0.803),
            base_twist: [0.1, 0.03, -0.04, 1.0, 0.0, 0.0],
            ..BaseEstimateMsg::default()
        };
        let e = BaseError::of(&estimate, &truth).unwrap();
        assert!((e.orientation - 0.02).abs() < 1e-12, "{e:?}");
        assert!((e.height - 0.003).abs() < 1e-12, "{e:?}");
        assert!((e.linear_velocity - 0.05).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn a_quaternion_and_its_negation_are_no_orientation_error() {
        let truth = BaseTruthMsg {
            base_pose: pose_about_x(0.3, 0.8),
            ..BaseTruthMsg::default()
        };
        let mut estimate = BaseEstimateMsg {
            base_pose: truth.base_pose,
            ..BaseEstimateMsg::default()
        };
        estimate.base_pose[3..].iter_mut().for_each(|x| *x *= -2.0);
        let e = BaseError::of(&estimate, &truth).unwrap();
        assert!(e.orientation < 1e-7, "{e:?}");
        estimate.base_pose[3..].fill(0.0);
        assert_eq!(BaseError::of(&estimate, &truth), None);
    }
}
