//! The estimator's tuning: gains, noise levels, contact thresholds, fault limits.

use strata_model::Model;

use crate::error::BuildError;

/// Every tunable of the estimator, with defaults for a 1 kHz humanoid such
/// as JVRC-1 ([`Settings::default`]). SI units; symbols as in the crate docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// `k_g` (1/s): gain of the tilt correction from the gravity direction
    /// the accelerometer measures. The tilt follows the accelerometer with
    /// a time constant `1 / k_g`; lower rejects more of the base's own
    /// accelerations.
    pub tilt_gain: f64,
    /// `k_h` (1/s): gain of the heading (yaw) correction from the soles in
    /// contact, whose world orientation is held from their touchdown.
    pub heading_gain: f64,
    /// `k_b` (1/s): gyroscope bias integrator, `db/dt = -k_b e`. About an
    /// axis corrected with gain `k` the orientation error obeys
    /// `theta'' + k theta' + k k_b theta = 0`: natural frequency
    /// `sqrt(k k_b)`, damping `sqrt(k / k_b) / 2` (the defaults `k = 3`,
    /// `k_b = 0.75`: 1.5 rad/s, critically damped).
    pub bias_gain: f64,
    /// Without a stance sole to take the base's own acceleration out of
    /// the specific force (see `compensation_smoothing`), the accelerometer
    /// corrects the tilt only while `|f|` is within this fraction of `|g|`:
    /// a base accelerating hard (a push, an impact) does not tilt the
    /// estimate.
    pub gravity_band: f64,
    /// Time constant (s) of the low-pass through which the specific force
    /// and the stance legs' base velocity pass before the base's own
    /// acceleration, `dv_b/dt + omega x v_b`, is taken out of the former
    /// to measure the up direction. Longer smooths the differenced joint
    /// rates' noise in the tilt residual; the orientation itself is not
    /// delayed by it beyond `1 / k_g`.
    pub compensation_smoothing: f64,
    /// `sigma_a` (m/s^2): standard deviation of the world acceleration
    /// `R f + g` the filter integrates (accelerometer noise plus `|g|` times
    /// the tilt error), per axis and sample.
    pub acceleration_noise: f64,
    /// `sigma_c` (m/sqrt(s)): random walk of a sole in contact (slip,
    /// ground compliance), per axis.
    pub foot_drift: f64,
    /// `sigma_p` (m): error of the sole position from leg kinematics
    /// (encoder noise, link flexibility), per axis.
    pub kinematic_position_noise: f64,
    /// `sigma_v` (m/s): error of the base velocity from the legs of
    /// stationary soles, with measured joint velocities.
    pub kinematic_velocity_noise: f64,
    /// `sigma_v` (m/s) when joint velocities are not given and are the
    /// difference of successive joint positions (noisier).
    pub differentiated_velocity_noise: f64,
    /// A sole makes contact when its normal force exceeds this fraction of
    /// the robot's weight `m |g|`.
    pub contact_on: f64,
    /// A sole in contact breaks it when its normal force falls below this
    /// fraction of the weight; below `contact_on` (the hysteresis).
    pub contact_off: f64,
    /// A sole in contact is flat, and its leg used, while its centre of
    /// pressure (from the foot moments, when given) lies within this
    /// fraction of the sole's half lengths of its centre; beyond, the foot
    /// is taken to roll on an edge or to be landing.
    pub edge_margin: f64,
    /// The foot sensors' range (N, each axis): a reading at or beyond it in
    /// any axis is saturated ([`crate::Fault::FootSaturated`]). `None`: no check.
    pub force_range: Option<f64>,
    /// The IMU is stale ([`crate::Fault::ImuStale`]) once its newest
    /// reading is this much older (s) than the sample.
    pub imu_timeout: f64,
    /// `R_bi`: orientation of the IMU in the base frame, quaternion `x y z w`
    /// (the IMU is at the base origin; see the crate's limits).
    pub base_from_imu: [f64; 4],
    /// Standard deviation (m) of the base position given at the start.
    pub initial_position_std: f64,
    /// Standard deviation (m/s) of the base velocity at the start (at rest).
    pub initial_velocity_std: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tilt_gain: 3.0,
            heading_gain: 3.0,
            bias_gain: 0.75,
            gravity_band: 0.05,
            compensation_smoothing: 0.03,
            acceleration_noise: 0.3,
            foot_drift: 1e-4,
            kinematic_position_noise: 3e-3,
            kinematic_velocity_noise: 0.03,
            differentiated_velocity_noise: 0.1,
            contact_on: 0.1,
            contact_off: 0.05,
            edge_margin: 0.85,
            force_range: None,
            imu_timeout: 0.02,
            base_from_imu: [0.0, 0.0, 0.0, 1.0],
            initial_position_std: 1e-3,
            initial_velocity_std: 1e-2,
        }
    }
}

impl Settings {
    /// The settings of an estimate that a whole-body controller balances
    /// `model` on (`strata controller --estimate-base`, `strata scenario
    /// --estimate-base`): the defaults but for
    ///
    /// - `k_g` ([`Settings::tilt_gain`]) 1/s: the tilt follows the
    ///   accelerometer with a 1 s time constant, not 1/3 s. Measured on the
    ///   push scenario's push under 14 noise seeds (`strata-controller`'s
    ///   `tests/estimated_base.rs`): with 3, two seeds fell and the largest
    ///   orientation error was about 1 degree; with 1, none fell and it
    ///   stayed under 0.6 degree;
    /// - `sigma_v` with differenced joint rates
    ///   ([`Settings::differentiated_velocity_noise`]) 0.01 m/s, not 0.1:
    ///   with the default, JVRC-1 in MuJoCo without joint rates
    ///   (`mujoco_driver.py --hardware-like --no-joint-rates`) fell 1.3 s
    ///   after the push (the velocity trusted to the accelerometer lagged
    ///   the sway); with 0.01 it survives it as with measured rates, and
    ///   with 1e-4 rad encoder noise too;
    /// - [`Settings::force_range`] 5 times the weight `m |g|` (a reading
    ///   beyond it in any axis is saturated).
    pub fn closed_loop(model: &Model) -> Settings {
        let weight = model.total_mass() * model.gravity.norm();
        Settings {
            tilt_gain: 1.0,
            differentiated_velocity_noise: 0.01,
            force_range: Some(5.0 * weight),
            ..Settings::default()
        }
    }

    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), BuildError> {
        let bad = |field: &'static str, reason: &'static str| {
            Err(BuildError::InvalidSetting { field, reason })
        };
        for (field, x) in [
            ("tilt_gain", self.tilt_gain),
            ("heading_gain", self.heading_gain),
            ("bias_gain", self.bias_gain),
            ("foot_drift", self.foot_drift),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return bad(field, "must be finite and non-negative");
            }
        }
        for (field, x) in [
            ("gravity_band", self.gravity_band),
            ("compensation_smoothing", self.compensation_smoothing),
            ("acceleration_noise", self.acceleration_noise),
            ("kinematic_position_noise", self.kinematic_position_noise),
            ("kinematic_velocity_noise", self.kinematic_velocity_noise),
            (
                "differentiated_velocity_noise",
                self.differentiated_velocity_noise,
            ),
            ("imu_timeout", self.imu_timeout),
            ("initial_position_std", self.initial_position_std),
            ("initial_velocity_std", self.initial_velocity_std),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return bad(field, "must be finite and positive");
            }
        }
        if !(self.contact_off.is_finite()
            && self.contact_off > 0.0
            && self.contact_on.is_finite()
            && self.contact_on > self.contact_off)
        {
            return bad(
                "contact_on",
                "must exceed contact_off, which must be positive",
            );
        }
        if !(self.edge_margin.is_finite() && self.edge_margin > 0.0 && self.edge_margin <= 1.0) {
            return bad("edge_margin", "must be in (0, 1]");
        }
        if self
            .force_range
            .is_some_and(|r| !(r.is_finite() && r > 0.0))
        {
            return bad("force_range", "must be finite and positive");
        }
        let q = self.base_from_imu;
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(n.is_finite() && (n - 1.0).abs() < 1e-6) {
            return bad("base_from_imu", "must be a unit quaternion");
        }
        Ok(())
    }
}
