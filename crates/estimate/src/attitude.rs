//! Orientation: an explicit complementary filter on SO(3) with gyroscope
//! bias (Mahony, Hamel and Pflimlin, IEEE TAC 2008, Eq. 32), its vector
//! measurements the gravity direction and the stance soles' heading.

use strata_model::spatial::{Mat3, Vec3};

use crate::error::MAX_FEET;
use crate::legs::SoleKinematics;
use crate::settings::Settings;

const UP: Vec3 = Vec3::new(0.0, 0.0, 1.0);

/// `R_wb`, `b` and the soles' held orientations.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Attitude {
    /// `R_wb`: the base's axes in the world.
    pub(crate) rotation: Mat3,
    /// `b`: gyroscope bias (rad/s, base frame).
    pub(crate) bias: Vec3,
    /// `R_{w,i}`: each sole's world orientation, set at its touchdown as
    /// `R_wb R_{b,i}` and held while it stays in contact.
    anchors: [Mat3; MAX_FEET],
}

/// One step's corrections, as the filter used them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Step {
    /// `omega_m - b`: the bias-corrected angular velocity (rad/s, base frame).
    pub(crate) angular_velocity: Vec3,
    /// Angle between the measured and the estimated up direction (rad),
    /// `None` when no gravity direction was used.
    pub(crate) tilt_residual: Option<f64>,
}

impl Attitude {
    pub(crate) fn new(rotation: Mat3) -> Self {
        Attitude {
            rotation,
            bias: Vec3::ZERO,
            anchors: [Mat3::IDENTITY; MAX_FEET],
        }
    }

    /// Holds sole `i`'s world orientation from now: `R_{w,i} = R_wb R_{b,i}`.
    pub(crate) fn anchor(&mut self, i: usize, sole: &SoleKinematics) {
        self.anchors[i] = self.rotation.mul_mat(&sole.rotation);
    }

    /// `R_wb` measured by stance sole `i`: `R_{w,i} R_{b,i}^T`.
    fn measured_by_sole(&self, i: usize, sole: &SoleKinematics) -> Mat3 {
        self.anchors[i].mul_mat_tr(&sole.rotation)
    }

    /// One filter step over `dt` with the gyroscope `omega` (base frame,
    /// bias included), the measured up direction `u_m` (unit, base frame;
    /// `None` when the accelerometer is not trusted) and the stance soles
    /// (`(i, kinematics)`, each anchored).
    ///
    /// With `z_b = R^T e_z` the estimated up direction in the base frame,
    /// the corrections are
    /// `e_g = u_m x z_b` (tilt) and `e_h = mean_i ((theta_i . z_b) z_b)`,
    /// `theta_i = log(R^T R_{w,i} R_{b,i}^T)` (heading: the rotation about
    /// the vertical that brings the estimate onto sole `i`'s), and
    /// `e = k_g e_g + k_h e_h`,
    /// `R <- R exp(dt (omega - b + e))`, `b <- b - dt k_b e`.
    pub(crate) fn step<'a>(
        &mut self,
        settings: &Settings,
        dt: f64,
        omega: Vec3,
        up: Option<Vec3>,
        stance: impl Iterator<Item = (usize, &'a SoleKinematics)>,
    ) -> Step {
        let z_b = self.rotation.tr_mul_vec(&UP);
        let (mut e, mut tilt_residual) = (Vec3::ZERO, None);
        if let Some(u) = up {
            let e_g = u.cross(&z_b);
            tilt_residual = Some(e_g.norm().atan2(u.dot(&z_b)));
            e += e_g.scale(settings.tilt_gain);
        }
        let (mut e_h, mut n) = (Vec3::ZERO, 0.0);
        for (i, sole) in stance {
            let theta = self
                .rotation
                .tr_mul_mat(&self.measured_by_sole(i, sole))
                .log();
            e_h += z_b.scale(theta.dot(&z_b));
            n += 1.0;
        }
        if n > 0.0 {
            e += e_h.scale(settings.heading_gain / n);
        }
        let rate = omega - self.bias;
        self.bias -= e.scale(dt * settings.bias_gain);
        self.rotate(&(rate + e).scale(dt));
        Step {
            angular_velocity: rate,
            tilt_residual,
        }
    }

    /// The orientation from stance sole `i` alone (no IMU):
    /// `R_wb = R_{w,i} R_{b,i}^T`, and the angular velocity that keeps the
    /// sole still, `omega = -omega_{b,i}`.
    pub(crate) fn follow_legs(&mut self, i: usize, sole: &SoleKinematics) -> Vec3 {
        self.rotation = self.measured_by_sole(i, sole);
        -sole.angular_velocity
    }

    /// `R <- R exp([phi]x)`, re-orthonormalized through the quaternion.
    fn rotate(&mut self, phi: &Vec3) {
        let r = self.rotation.mul_mat(&Mat3::exp(phi));
        self.rotation = Mat3::from_quaternion(&r.to_quaternion());
    }
}

/// `R_wb` with up direction `u` (unit, base frame: `R_wb u = e_z`) and
/// heading `yaw` (the angle of the base `x` axis about world `z`).
pub(crate) fn from_up_and_yaw(u: &Vec3, yaw: f64) -> Mat3 {
    // shortest_arc_from_z takes e_z to u; its transpose takes u to e_z.
    let tilt = Mat3::from_quaternion(&strata_model::spatial::shortest_arc_from_z(u)).transpose();
    let yaw0 = tilt.0[1][0].atan2(tilt.0[0][0]);
    Mat3::from_axis_angle(&UP, yaw - yaw0).mul_mat(&tilt)
}
