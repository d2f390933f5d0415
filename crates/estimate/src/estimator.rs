//! The estimator: [`Estimator`] (built once) and [`EstimatorData`] (the state
//! and scratch each sample writes), and the cycle that joins the parts.

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Model, RobotCollision};

use crate::attitude::{self, Attitude};
use crate::error::{BuildError, Fault, Faults, Input, MAX_FEET};
use crate::legs::{Legs, SoleFrame, SoleKinematics};
use crate::sample::{Estimate, ImuReading, OrientationSource, Sample, Start};
use crate::settings::Settings;
use crate::translation::Translation;

/// `sigma_a` while the IMU is stale: no acceleration is integrated, and a
/// process noise of `|g|` lets the velocity follow the legs within a few samples.
const STALE_ACCELERATION_NOISE: f64 = 9.81;

/// What the estimator knows of the robot, built once and never changed:
/// the model, its soles, the settings. See the [crate docs](crate).
#[derive(Clone, Debug)]
pub struct Estimator {
    model: Model,
    settings: Settings,
    soles: [SoleFrame; MAX_FEET],
    feet: usize,
    /// `m |g|` (N).
    weight: f64,
    /// `g` (m/s^2, world).
    gravity: Vec3,
    /// `R_bi`.
    base_from_imu: Mat3,
}

/// Everything a sample writes: the filters' state, the contact flags and
/// the leg kinematics' scratch. Made by [`Estimator::data`], the only
/// allocation; [`Estimator::start`] and [`Estimator::update`] allocate nothing.
#[derive(Clone, Debug)]
pub struct EstimatorData {
    legs: Legs,
    /// Each sole relative to the base at the last sample.
    kin: [SoleKinematics; MAX_FEET],
    /// `dq_j` of the last sample (given or differenced).
    rates: Vec<f64>,
    /// `q_j` of the last sample, for differencing.
    joints: Vec<f64>,
    started: bool,
    stamp: f64,
    contact: [bool; MAX_FEET],
    saturated: [bool; MAX_FEET],
    /// `o_i`: each sole's centre of pressure at the last sample, from its
    /// centre (m, link frame); zero without moments.
    pressure: [Vec3; MAX_FEET],
    /// The soles whose legs the filters use: in contact, their sensor not
    /// saturated, and flat (the centre of pressure inside the sole by
    /// [`Settings::edge_margin`]).
    stance: [bool; MAX_FEET],
    /// The newest IMU reading (`None` before the first).
    imu: Option<ImuReading>,
    /// The low-passed signals of the up direction's compensation.
    compensation: Compensation,
    attitude: Attitude,
    translation: Translation,
    estimate: Estimate,
}

/// The compensated up direction of a sample.
enum Up {
    /// Measured (base frame).
    Measured(Vec3),
    /// Made, but the legs and the IMU disagree: no up direction is used.
    Refused,
    /// Not made (no stance sole, an IMU orientation, a restart): the plain
    /// specific force is used instead.
    Unavailable,
}

/// The base's own acceleration, taken out of the specific force before it
/// is read as the up direction. With `v_b = -(omega x r_i + J_i dq_j)` the
/// base velocity (base frame) that keeps the stance soles still,
/// `R_wb f_m = d(R_wb v_b)/dt + |g| e_z`: the specific force less the
/// base's world acceleration is gravity's, whatever the base does, exact
/// while the stance soles stand still. Both `R_wb f_m` and `R_wb v_b`
/// (world axes, with the estimate's `R_wb`, so that the base's own turning
/// does not smear them) pass through one first-order low-pass of time
/// constant [`Settings::compensation_smoothing`], and the measurement is
/// `u_m = R_wb^T (LP(R_wb f_m) - d LP(R_wb v_b)/dt) / |g|`, linear in the
/// sensors' noise. An error `delta` of the estimate's `R_wb` rotates both
/// signals alike, so `u_m` is the true `z_b` to first order, which is what
/// the tilt correction needs. The filters restart whenever the anchored
/// stance soles change or the IMU is stale; the measurement is used from
/// the second sample on.
#[derive(Clone, Copy, Debug, Default)]
struct Compensation {
    /// `LP(R_wb v_b)` (m/s, world).
    velocity: Vec3,
    /// `LP(R_wb f_m)` (m/s^2, world).
    force: Vec3,
    /// The anchored stance soles the filters are of.
    stance: [bool; MAX_FEET],
    /// Whether the filters hold a previous sample.
    primed: bool,
}

impl Compensation {
    /// The next sample `(R_wb v_b, R_wb f_m)` of the stance soles `stance`
    /// over `dt` with low-pass weight `alpha`; the measured up direction
    /// (world axes, about unit) once primed on these soles.
    fn step(
        &mut self,
        stance: [bool; MAX_FEET],
        velocity: Vec3,
        force: Vec3,
        dt: f64,
        alpha: f64,
        g: f64,
    ) -> Option<Vec3> {
        if !self.primed || stance != self.stance {
            *self = Compensation {
                velocity,
                force,
                stance,
                primed: true,
            };
            return None;
        }
        let previous = self.velocity;
        self.velocity += (velocity - self.velocity).scale(alpha);
        self.force += (force - self.force).scale(alpha);
        Some((self.force - (self.velocity - previous).scale(1.0 / dt)).scale(1.0 / g))
    }
}

impl EstimatorData {
    /// The estimate of the last accepted sample (or of the start).
    pub fn estimate(&self) -> &Estimate {
        &self.estimate
    }

    /// The joint rates of the last accepted sample (or of the start): the
    /// sample's own, or, when it gave none, the difference of its joint
    /// positions and the previous sample's over their stamps (unfiltered).
    pub fn joint_rates(&self) -> &[f64] {
        &self.rates
    }
}

impl Estimator {
    /// An estimator for `model` (floating base) standing on the soles of
    /// `collision` (sole centres, normals and links), tuned by `settings`.
    pub fn new(
        model: &Model,
        collision: &RobotCollision,
        settings: Settings,
    ) -> Result<Estimator, BuildError> {
        if !model.is_floating() {
            return Err(BuildError::FixedBase);
        }
        settings.validate()?;
        let (soles, feet) = SoleFrame::all(model, collision)?;
        Ok(Estimator {
            model: model.clone(),
            settings,
            soles,
            feet,
            weight: model.total_mass() * model.gravity.norm(),
            gravity: model.gravity,
            base_from_imu: Mat3::from_quaternion(&settings.base_from_imu),
        })
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }
    /// Number of soles (the length of [`Sample::foot_forces`]).
    pub fn feet(&self) -> usize {
        self.feet
    }
    /// Number of joint positions (`nq - 7`) of a sample.
    pub fn n_joint_positions(&self) -> usize {
        self.model.nq - 7
    }
    /// Number of joint velocities (`nv - 6`) of a sample.
    pub fn n_joint_velocities(&self) -> usize {
        self.model.nv - 6
    }

    /// A state for this estimator, not started. Allocates its buffers.
    pub fn data(&self) -> EstimatorData {
        let unit = Estimate {
            stamp: 0.0,
            base_pose: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            base_twist: [0.0; 6],
            position_std: 0.0,
            linear_velocity_std: 0.0,
            tilt_residual: None,
            gyro_bias: [0.0; 3],
            contacts: [false; MAX_FEET],
            stance: [false; MAX_FEET],
            orientation_source: OrientationSource::Held,
        };
        EstimatorData {
            legs: Legs::new(&self.model),
            kin: [SoleKinematics::default(); MAX_FEET],
            rates: vec![0.0; self.n_joint_velocities()],
            joints: vec![0.0; self.n_joint_positions()],
            started: false,
            stamp: 0.0,
            contact: [false; MAX_FEET],
            saturated: [false; MAX_FEET],
            pressure: [Vec3::ZERO; MAX_FEET],
            stance: [false; MAX_FEET],
            imu: None,
            compensation: Compensation::default(),
            attitude: Attitude::new(Mat3::IDENTITY),
            translation: Translation::new(self.feet, Vec3::ZERO, &[], 0.0, 0.0, 0.0),
            estimate: unit,
        }
    }

    /// (Re)starts estimation from `sample` at `start`, at rest: the
    /// contact flags from the foot forces (`f_n > contact_on`), the soles in
    /// contact anchored, the gyroscope bias its reading (at rest it reads
    /// nothing else but its noise), zero without an IMU reading. On an
    /// error nothing changes.
    pub fn start(&self, d: &mut EstimatorData, s: &Sample, start: Start) -> Result<(), Fault> {
        self.check(s)?;
        d.joints.copy_from_slice(s.joint_positions);
        match s.joint_velocities {
            Some(v) => d.rates.copy_from_slice(v),
            None => d.rates.fill(0.0),
        }
        self.legs(d);
        let mut contact = [false; MAX_FEET];
        for (i, c) in contact.iter_mut().enumerate().take(self.feet) {
            *c = self
                .normal_force(s, i)
                .is_some_and(|f| f > self.settings.contact_on * self.weight);
        }
        let (rotation, p) = self.start_pose(d, start, &contact)?;
        d.contact = contact;
        d.stance = contact;
        d.pressure = [Vec3::ZERO; MAX_FEET];
        d.saturated = [false; MAX_FEET];
        d.imu = s.imu;
        d.compensation = Compensation::default();
        d.attitude = Attitude::new(rotation);
        if let Some(r) = &s.imu {
            // At rest, the gyroscope reads its bias (and its noise).
            d.attitude.bias = self.gyro(r);
        }
        let mut offsets = [Vec3::ZERO; MAX_FEET];
        for i in 0..self.feet {
            d.attitude.anchor(i, &d.kin[i]);
            offsets[i] = rotation.mul_vec(&d.kin[i].position);
        }
        let st = &self.settings;
        d.translation = Translation::new(
            self.feet,
            p,
            &offsets[..self.feet],
            st.initial_position_std.powi(2),
            st.initial_velocity_std.powi(2),
            st.kinematic_position_noise.powi(2),
        );
        d.started = true;
        d.stamp = s.stamp;
        let omega = s.imu.map_or(Vec3::ZERO, |r| self.gyro(&r));
        self.publish(d, s.stamp, omega, None, OrientationSource::Imu);
        Ok(())
    }

    /// `R_wb` and `p` of a start.
    fn start_pose(
        &self,
        d: &EstimatorData,
        start: Start,
        contact: &[bool; MAX_FEET],
    ) -> Result<(Mat3, Vec3), Fault> {
        match start {
            Start::Pose(pose) => {
                let q = [pose[3], pose[4], pose[5], pose[6]];
                if !pose.iter().all(|x| x.is_finite()) || !is_unit(&q) {
                    return Err(Fault::Invalid {
                        input: Input::StartPose,
                    });
                }
                let p = Vec3::new(pose[0], pose[1], pose[2]);
                Ok((Mat3::from_quaternion(&normalized(&q)), p))
            }
            Start::OnGround {
                ground_height,
                xy,
                yaw,
            } => {
                // Flat soles on flat ground: each sole's normal is the up
                // direction, `u = R_{b,i} n_i`, exact to the encoders' noise.
                let mut up = Vec3::ZERO;
                for i in (0..self.feet).filter(|&i| contact[i]) {
                    up += d.kin[i].rotation.mul_vec(&self.soles[i].normal);
                }
                if up.norm() == 0.0 {
                    return Err(Fault::NoContactAtStart);
                }
                let rotation = attitude::from_up_and_yaw(&up.scale(1.0 / up.norm()), yaw);
                let (mut z, mut n) = (0.0, 0.0);
                for i in (0..self.feet).filter(|&i| contact[i]) {
                    z += ground_height - rotation.mul_vec(&d.kin[i].position).z();
                    n += 1.0;
                }
                Ok((rotation, Vec3::new(xy[0], xy[1], z / n)))
            }
        }
    }

    /// One sample: leg kinematics, contacts, orientation, then position and
    /// velocity; the estimate is in [`EstimatorData::estimate`]. Returns the
    /// degraded-mode faults of the sample, or the fault that refused it (the
    /// estimate then unchanged). See [`Fault`] for each safe behaviour.
    pub fn update(&self, d: &mut EstimatorData, s: &Sample) -> Result<Faults, Fault> {
        self.check(s)?;
        if !d.started {
            return Err(Fault::NotStarted);
        }
        // Both finite (checked above).
        if s.stamp <= d.stamp {
            return Err(Fault::StampNotIncreasing {
                previous: d.stamp,
                stamp: s.stamp,
            });
        }
        let dt = s.stamp - d.stamp;
        let mut faults = Faults::default();
        let sigma_v = self.joint_rates(d, s, dt);
        self.legs(d);
        let touchdown = self.contacts(d, s, &mut faults);
        let imu = self.fresh_imu(d, s, &mut faults);
        let measured_rates = s.joint_velocities.is_some();
        let (omega, tilt, source) = self.orient(d, imu.as_ref(), dt, &touchdown, measured_rates);
        self.translate(d, imu.as_ref(), dt, &touchdown, omega, sigma_v);
        d.stamp = s.stamp;
        self.publish(d, s.stamp, omega, tilt, source);
        Ok(faults)
    }

    /// Refuses samples of the wrong size or with values that are not finite.
    fn check(&self, s: &Sample) -> Result<(), Fault> {
        let size = |input, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(Fault::WrongSize {
                    input,
                    got,
                    expected,
                })
            }
        };
        size(
            Input::JointPositions,
            s.joint_positions.len(),
            self.n_joint_positions(),
        )?;
        if let Some(v) = s.joint_velocities {
            size(Input::JointVelocities, v.len(), self.n_joint_velocities())?;
        }
        size(Input::FootForces, s.foot_forces.len(), self.feet)?;
        if let Some(t) = s.foot_torques {
            size(Input::FootTorques, t.len(), self.feet)?;
        }
        let finite = |xs: &[f64]| xs.iter().all(|x| x.is_finite());
        let invalid = |input| Err(Fault::Invalid { input });
        if !s.stamp.is_finite() {
            return invalid(Input::Stamp);
        }
        if !finite(s.joint_positions) {
            return invalid(Input::JointPositions);
        }
        if s.joint_velocities.is_some_and(|v| !finite(v)) {
            return invalid(Input::JointVelocities);
        }
        if let Some(r) = &s.imu {
            let ok = r.stamp.is_finite()
                && finite(&r.angular_velocity)
                && finite(&r.linear_acceleration)
                && r.orientation.is_none_or(|q| finite(&q) && is_unit(&q));
            if !ok {
                return invalid(Input::Imu);
            }
        }
        Ok(())
    }

    /// Joint rates into `d.rates`, given or `(q_j - q_j_prev) / dt`; the
    /// kinematic velocity noise that goes with them.
    fn joint_rates(&self, d: &mut EstimatorData, s: &Sample, dt: f64) -> f64 {
        let sigma_v = match s.joint_velocities {
            Some(v) => {
                d.rates.copy_from_slice(v);
                self.settings.kinematic_velocity_noise
            }
            None => {
                for ((r, q), q0) in d.rates.iter_mut().zip(s.joint_positions).zip(&d.joints) {
                    *r = (q - q0) / dt;
                }
                self.settings.differentiated_velocity_noise
            }
        };
        d.joints.copy_from_slice(s.joint_positions);
        sigma_v
    }

    /// Leg kinematics of `d.joints`, `d.rates` into `d.kin`.
    fn legs(&self, d: &mut EstimatorData) {
        let n = self.feet;
        d.legs.compute(
            &self.model,
            &self.soles[..n],
            &d.joints,
            &d.rates,
            &mut d.kin[..n],
        );
    }

    /// `f_n = f . n` of sole `i` (N), `None` when saturated or not finite.
    fn normal_force(&self, s: &Sample, i: usize) -> Option<f64> {
        let f = s.foot_forces[i];
        let saturated = self
            .settings
            .force_range
            .is_some_and(|r| f.iter().any(|x| x.abs() >= r));
        if saturated || !f.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(Vec3(f).dot(&self.soles[i].normal))
    }

    /// `o_i = (n x tau_i) / (n . f_i)`: sole `i`'s centre of pressure
    /// from its centre, in the sole's plane (moments about the centre, with
    /// `f_n = n . f_i` its normal force); zero without a finite moment or a
    /// positive normal force. The moment about the sole's normal
    /// (friction's) does not move it.
    fn pressure(&self, s: &Sample, i: usize, f_n: f64) -> Vec3 {
        match s.foot_torques.map(|t| Vec3(t[i])) {
            Some(tau) if f_n > 0.0 && tau.0.iter().all(|x| x.is_finite()) => {
                self.soles[i].normal.cross(&tau).scale(1.0 / f_n)
            }
            _ => Vec3::ZERO,
        }
    }

    /// `v_b = -(omega x r + dr/dt)` at sole `i`'s centre of pressure: the
    /// base velocity (base frame) that keeps that point still.
    fn stance_velocity(&self, d: &EstimatorData, i: usize, omega: &Vec3) -> Vec3 {
        let (r, r_dot) = d.kin[i].point(&d.pressure[i]);
        -(omega.cross(&r) + r_dot)
    }

    /// Contact flags with hysteresis: a sole makes contact when
    /// `f_n > contact_on m |g|` and breaks it when `f_n < contact_off m |g|`;
    /// a saturated sole keeps its flag. A sole in contact is in stance
    /// (its leg used) while its sensor is not saturated and it is flat: a
    /// foot whose centre of pressure reaches its edge is rolling or
    /// landing, and the point the legs would hold still is moving. Returns
    /// the soles that (re)start stance: touchdowns, soles back flat, and
    /// soles whose sensor recovers.
    fn contacts(&self, d: &mut EstimatorData, s: &Sample, faults: &mut Faults) -> [bool; MAX_FEET] {
        let (on, off) = (
            self.settings.contact_on * self.weight,
            self.settings.contact_off * self.weight,
        );
        let mut restart = [false; MAX_FEET];
        for i in 0..self.feet {
            let Some(f_n) = self.normal_force(s, i) else {
                d.saturated[i] = true;
                d.stance[i] = false;
                faults.push(Fault::FootSaturated { foot: i });
                continue;
            };
            d.pressure[i] = self.pressure(s, i, f_n);
            let was = d.contact[i];
            let now = if was { f_n >= off } else { f_n > on };
            let stance = now && self.soles[i].holds(&d.pressure[i], self.settings.edge_margin);
            restart[i] = stance && !d.stance[i];
            d.contact[i] = now;
            d.stance[i] = stance;
            d.saturated[i] = false;
        }
        restart
    }

    /// The IMU reading to use, the newest one, unless it is older than
    /// `imu_timeout` (then `None` and [`Fault::ImuStale`]).
    fn fresh_imu(
        &self,
        d: &mut EstimatorData,
        s: &Sample,
        faults: &mut Faults,
    ) -> Option<ImuReading> {
        if let Some(r) = s.imu
            && d.imu.is_none_or(|old| r.stamp > old.stamp)
        {
            d.imu = Some(r);
        }
        let (imu_stamp, age) = match d.imu {
            Some(r) => (r.stamp, s.stamp - r.stamp),
            None => (f64::NAN, f64::INFINITY),
        };
        if age > self.settings.imu_timeout {
            faults.push(Fault::ImuStale { imu_stamp, age });
            return None;
        }
        d.imu
    }

    /// `R_bi omega_m`: the gyroscope in the base frame.
    fn gyro(&self, r: &ImuReading) -> Vec3 {
        self.base_from_imu.mul_vec(&Vec3(r.angular_velocity))
    }

    /// `u_m`: the measured up direction in the base frame, from the IMU's
    /// orientation if it gives one, else `f / |f|` from the accelerometer,
    /// `None` when `||f| - |g|| > gravity_band |g|`.
    fn measured_up(&self, r: &ImuReading) -> Option<Vec3> {
        if let Some(q) = r.orientation {
            let world_from_imu = Mat3::from_quaternion(&normalized(&q));
            let up = world_from_imu.tr_mul_vec(&Vec3::new(0.0, 0.0, 1.0));
            return Some(self.base_from_imu.mul_vec(&up));
        }
        let f = self.base_from_imu.mul_vec(&Vec3(r.linear_acceleration));
        let (norm, g) = (f.norm(), self.gravity.norm());
        let trusted = (norm - g).abs() <= self.settings.gravity_band * g;
        (norm > 0.0 && trusted).then(|| f.scale(1.0 / norm))
    }

    /// `v_b`: the base velocity (base frame) that keeps the centres of
    /// pressure of the anchored stance soles (in stance, not restarting)
    /// still, their mean, and which soles they are; `None` without one.
    fn legs_velocity(
        &self,
        d: &EstimatorData,
        restart: &[bool; MAX_FEET],
        omega: &Vec3,
    ) -> Option<([bool; MAX_FEET], Vec3)> {
        let mut stance = [false; MAX_FEET];
        let (mut v_b, mut n) = (Vec3::ZERO, 0.0);
        for i in (0..self.feet).filter(|&i| d.stance[i] && !restart[i]) {
            stance[i] = true;
            v_b += self.stance_velocity(d, i, omega);
            n += 1.0;
        }
        (n > 0.0).then(|| (stance, v_b.scale(1.0 / n)))
    }

    /// The up direction from the specific force with the base's own
    /// acceleration taken out ([`Compensation`]), given the legs' base
    /// velocity (`None` without a stance sole); restarts the compensation
    /// when it cannot be made. Refused when its magnitude is off `1` by
    /// more than [`Settings::gravity_band`]: the legs and the IMU disagree
    /// (a foot moves that was taken to stand).
    fn compensated_up(
        &self,
        c: &mut Compensation,
        rotation: &Mat3,
        r: &ImuReading,
        legs: Option<([bool; MAX_FEET], Vec3)>,
        dt: f64,
    ) -> Up {
        let Some((stance, v_b)) = legs.filter(|_| r.orientation.is_none()) else {
            c.primed = false;
            return Up::Unavailable;
        };
        let f = self.base_from_imu.mul_vec(&Vec3(r.linear_acceleration));
        let alpha = dt / (self.settings.compensation_smoothing + dt);
        let (v, f) = (rotation.mul_vec(&v_b), rotation.mul_vec(&f));
        match c.step(stance, v, f, dt, alpha, self.gravity.norm()) {
            None => Up::Unavailable,
            Some(u) if (u.norm() - 1.0).abs() <= self.settings.gravity_band => {
                Up::Measured(rotation.tr_mul_vec(&u))
            }
            Some(_) => Up::Refused,
        }
    }

    /// Orientation step (see [`Fault::ImuStale`] for the fallback), then
    /// the soles that restart contact anchored. Returns the angular
    /// velocity (base frame), the tilt residual and the source. The up
    /// direction is compensated for the base's acceleration
    /// ([`Compensation`]) only with `measured_rates`: differenced joint
    /// positions are too noisy to difference once more.
    fn orient(
        &self,
        d: &mut EstimatorData,
        imu: Option<&ImuReading>,
        dt: f64,
        restart: &[bool; MAX_FEET],
        measured_rates: bool,
    ) -> (Vec3, Option<f64>, OrientationSource) {
        let compensated = match imu {
            Some(r) if measured_rates => {
                let omega = self.gyro(r) - d.attitude.bias;
                let legs = self.legs_velocity(d, restart, &omega);
                let rotation = d.attitude.rotation;
                self.compensated_up(&mut d.compensation, &rotation, r, legs, dt)
            }
            _ => {
                d.compensation.primed = false;
                Up::Unavailable
            }
        };
        let (stance, kin) = (&d.stance, &d.kin);
        let anchored = |i: &usize| stance[*i] && !restart[*i];
        let out = match imu {
            Some(r) => {
                let up = match compensated {
                    Up::Measured(u) => Some(u),
                    Up::Refused => None,
                    Up::Unavailable => self.measured_up(r),
                };
                let stance = (0..self.feet).filter(anchored).map(|i| (i, &kin[i]));
                let step = d
                    .attitude
                    .step(&self.settings, dt, self.gyro(r), up, stance);
                (
                    step.angular_velocity,
                    step.tilt_residual,
                    OrientationSource::Imu,
                )
            }
            None => match (0..self.feet).find(anchored) {
                Some(i) => (
                    d.attitude.follow_legs(i, &kin[i]),
                    None,
                    OrientationSource::Legs,
                ),
                None => (Vec3::ZERO, None, OrientationSource::Held),
            },
        };
        for i in (0..self.feet).filter(|&i| restart[i]) {
            d.attitude.anchor(i, &d.kin[i]);
        }
        out
    }

    /// Position and velocity: prediction with `a = R_wb R_bi f_m + g`
    /// (nothing while the IMU is stale), restarts, then per stance sole
    /// (in contact, not saturated) the position `R_wb r_i` and the velocity
    /// `-R_wb (omega x r_i + dr_i/dt)`.
    fn translate(
        &self,
        d: &mut EstimatorData,
        imu: Option<&ImuReading>,
        dt: f64,
        restart: &[bool; MAX_FEET],
        omega: Vec3,
        sigma_v: f64,
    ) {
        let st = &self.settings;
        let r = d.attitude.rotation;
        let (a, sigma_a) = match imu {
            Some(m) => {
                let f = self.base_from_imu.mul_vec(&Vec3(m.linear_acceleration));
                (r.mul_vec(&f) + self.gravity, st.acceleration_noise)
            }
            None => (Vec3::ZERO, STALE_ACCELERATION_NOISE),
        };
        let stance = d.stance;
        d.translation
            .predict(dt, a, sigma_a, st.foot_drift, &stance[..self.feet]);
        let var_p = st.kinematic_position_noise.powi(2);
        for i in (0..self.feet).filter(|&i| stance[i]) {
            let offset = r.mul_vec(&d.kin[i].position);
            if restart[i] {
                d.translation.touchdown(i, &offset, var_p);
            }
            d.translation.correct_position(i, &offset, var_p);
            let y = r.mul_vec(&self.stance_velocity(d, i, &omega));
            d.translation.correct_velocity(&y, sigma_v * sigma_v);
        }
    }

    /// Writes `d.estimate`.
    fn publish(
        &self,
        d: &mut EstimatorData,
        stamp: f64,
        omega: Vec3,
        tilt_residual: Option<f64>,
        orientation_source: OrientationSource,
    ) {
        let r = d.attitude.rotation;
        let (p, v) = (
            d.translation.position(),
            r.tr_mul_vec(&d.translation.velocity()),
        );
        let q = r.to_quaternion();
        let (var_p, var_v) = d.translation.variances();
        d.estimate = Estimate {
            stamp,
            base_pose: [p.0[0], p.0[1], p.0[2], q[0], q[1], q[2], q[3]],
            base_twist: [v.0[0], v.0[1], v.0[2], omega.0[0], omega.0[1], omega.0[2]],
            position_std: var_p.max(0.0).sqrt(),
            linear_velocity_std: var_v.max(0.0).sqrt(),
            tilt_residual,
            gyro_bias: d.attitude.bias.0,
            contacts: d.contact,
            stance: d.stance,
            orientation_source,
        };
    }
}

/// Whether `q`'s norm is within 10 % of one.
fn is_unit(q: &[f64; 4]) -> bool {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    (n - 1.0).abs() <= 0.1
}

/// `q / |q|`.
fn normalized(q: &[f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / n)
}
