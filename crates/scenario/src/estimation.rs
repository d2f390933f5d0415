//! `--estimate-base` ([`crate::ScenarioOptions::estimate_base`]): the
//! controller balances on a base estimated by `strata-estimate` from what
//! hardware would measure, not on the simulator's truth.
//!
//! The simulator has hardware's sensors (`SimConfig::with_hardware_sensors`:
//! noise, biases, a 2-step delay, seeded); each cycle the estimator takes
//! the joints, the base IMU and each sole's force in the sole's axes
//! (`Sensors::feet_local`), with `strata-estimate`'s closed-loop settings
//! (`Settings::closed_loop`, the same as `strata controller --estimate-base`).
//! The controller gets `q = [estimated base pose, measured joints]` and
//! `v = [estimated base twist, measured joint rates]`. A cycle without a
//! new accepted sample (before the estimate starts, a sample whose stamp
//! does not advance, a refused one) holds the last torques and does not run
//! the controller, as the service's loop does.
//!
//! The estimate starts standing on the simulated ground, at the true
//! horizontal position and heading (as an operator places the robot), once
//! the soles carry weight. Its errors are taken against the truth of the
//! sensors' instant (`Simulator::measured_truth`: they are late): orientation (angle of
//! `R_true^T R_est`), position (horizontal, vertical) and base linear
//! velocity (base frame).

use strata_estimate::{Estimator, EstimatorData, ImuReading, Sample, Settings, Start};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Model, RobotCollision};
use strata_sim::Sensors;

use crate::error::ScenarioError;

/// The targets (issue 18): orientation error RMS (deg).
pub(crate) const ORIENTATION_RMS_DEG: f64 = 0.5;
/// Largest base height error (m).
pub(crate) const HEIGHT_MAX: f64 = 0.005;
/// Base linear velocity error RMS (m/s).
pub(crate) const VELOCITY_RMS: f64 = 0.02;

/// Errors of the estimate against the truth over the samples so far.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Errors {
    /// Samples compared.
    pub samples: usize,
    orientation_sq: f64,
    velocity_sq: f64,
    /// Largest `|z_est - z_true|` (m).
    pub height_max: f64,
    /// Horizontal position error of the last sample (m).
    pub horizontal: f64,
    /// Vertical position error of the last sample (m, absolute).
    pub vertical: f64,
    /// Largest horizontal position error (m).
    pub horizontal_max: f64,
}

impl Errors {
    /// RMS of the orientation error (deg); NaN without samples.
    pub fn orientation_rms_deg(&self) -> f64 {
        (self.orientation_sq / self.samples as f64)
            .sqrt()
            .to_degrees()
    }

    /// RMS of the norm of the base linear velocity error (m/s); NaN without samples.
    pub fn velocity_rms(&self) -> f64 {
        (self.velocity_sq / self.samples as f64).sqrt()
    }

    fn add(&mut self, truth: &Truth, pose: &[f64; 7], twist: &[f64; 6]) {
        let rotation = |p: &[f64; 7]| Mat3::from_quaternion(&[p[3], p[4], p[5], p[6]]);
        let angle = rotation(&truth.pose)
            .tr_mul_mat(&rotation(pose))
            .log()
            .norm();
        let dv = Vec3::new(twist[0], twist[1], twist[2]) - Vec3(truth.linear_velocity);
        let dp = Vec3::new(
            pose[0] - truth.pose[0],
            pose[1] - truth.pose[1],
            pose[2] - truth.pose[2],
        );
        self.samples += 1;
        self.orientation_sq += angle * angle;
        self.velocity_sq += dv.norm().powi(2);
        self.horizontal = dp.x().hypot(dp.y());
        self.vertical = dp.z().abs();
        self.horizontal_max = self.horizontal_max.max(self.horizontal);
        self.height_max = self.height_max.max(self.vertical);
    }
}

/// The simulator's base at one instant.
#[derive(Clone, Copy, Debug)]
struct Truth {
    time: f64,
    /// `q[0..7]`.
    pose: [f64; 7],
    /// `v[0..3]` (base frame).
    linear_velocity: [f64; 3],
}

/// The estimator in the rig, the state it gives the controller, and its
/// errors against the truth.
pub(crate) struct Estimation {
    estimator: Estimator,
    data: EstimatorData,
    started: bool,
    start: Start,
    /// Each sole's force in its axes, as the sample takes them.
    feet: Vec<[f64; 3]>,
    /// Each sole's moment about its centre in the same axes.
    torques: Vec<[f64; 3]>,
    /// The state the controller runs on (nq, nv).
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub errors: Errors,
    /// Accepted samples with a degraded-mode fault (a stale IMU, a
    /// saturated foot sensor).
    pub degraded: usize,
    /// Samples the estimator refused.
    pub refused: usize,
    /// Cycles that held the last torques for want of a new estimate.
    pub held: usize,
}

impl Estimation {
    /// The estimator for `model` on the soles of `collision`, to start on
    /// ground at height `ground` from the base `truth` (nq: its `x y` and
    /// heading).
    pub fn new(
        model: &Model,
        collision: &RobotCollision,
        ground: f64,
        truth: &[f64],
    ) -> Result<Self, ScenarioError> {
        let estimator = Estimator::new(model, collision, Settings::closed_loop(model))?;
        let r = Mat3::from_quaternion(&[truth[3], truth[4], truth[5], truth[6]]);
        let start = Start::OnGround {
            ground_height: ground,
            xy: [truth[0], truth[1]],
            yaw: r.0[1][0].atan2(r.0[0][0]),
        };
        Ok(Estimation {
            data: estimator.data(),
            feet: vec![[0.0; 3]; estimator.feet()],
            torques: vec![[0.0; 3]; estimator.feet()],
            estimator,
            started: false,
            start,
            q: vec![0.0; model.nq],
            v: vec![0.0; model.nv],
            errors: Errors::default(),
            degraded: 0,
            refused: 0,
            held: 0,
        })
    }

    /// Takes the measurements `sensors` and the simulator's truth of their
    /// instant (`Simulator::measured_truth`); true when a new estimate is
    /// in [`Estimation::q`] and [`Estimation::v`] for the controller, false
    /// when the cycle is to hold its last torques.
    pub fn update(&mut self, sensors: &Sensors, truth: &Sensors) -> bool {
        let fresh = !self.started || sensors.time > self.data.estimate().stamp;
        let accepted = fresh && self.estimate(sensors);
        if !accepted {
            self.held += 1;
            return false;
        }
        let e = self.data.estimate();
        self.q[..7].copy_from_slice(&e.base_pose);
        self.q[7..].copy_from_slice(&sensors.q[7..]);
        self.v[..6].copy_from_slice(&e.base_twist);
        self.v[6..].copy_from_slice(&sensors.v[6..]);
        let truth = Truth {
            time: truth.time,
            pose: truth.q[..7].try_into().unwrap_or([0.0; 7]),
            linear_velocity: truth.base_linear_velocity(),
        };
        if (truth.time - e.stamp).abs() < 1e-9 {
            self.errors.add(&truth, &e.base_pose, &e.base_twist);
        }
        true
    }

    /// Starts or updates the estimator from `sensors`; whether it accepted them.
    fn estimate(&mut self, sensors: &Sensors) -> bool {
        let feet = self.feet.iter_mut().zip(self.torques.iter_mut());
        for ((f, t), w) in feet.zip(&sensors.feet_local) {
            (*f, *t) = (w.force, w.torque);
        }
        let sample = Sample {
            stamp: sensors.time,
            joint_positions: &sensors.q[7..],
            joint_velocities: Some(&sensors.v[6..]),
            imu: Some(ImuReading {
                stamp: sensors.time,
                orientation: None,
                angular_velocity: sensors.imu.angular_velocity,
                linear_acceleration: sensors.imu.linear_acceleration,
            }),
            foot_forces: &self.feet,
            foot_torques: Some(&self.torques),
        };
        if !self.started {
            // Until the soles carry weight there is nothing to stand on.
            self.started = self
                .estimator
                .start(&mut self.data, &sample, self.start)
                .is_ok();
            return self.started;
        }
        match self.estimator.update(&mut self.data, &sample) {
            Ok(faults) => {
                self.degraded += usize::from(!faults.is_empty());
                true
            }
            Err(_) => {
                self.refused += 1;
                false
            }
        }
    }
}
