//! What the simulated robot measures.

use serde::Serialize;
use strata_model::SplitMix64;
use strata_model::spatial::{Mat3, Vec3};

use crate::config::{SensorNoise, WrenchNoise};

/// An inertial measurement unit on the base body, at its origin, in the base frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Imu {
    /// Angular velocity (rad/s, base frame).
    pub angular_velocity: [f64; 3],
    /// Specific force, what an accelerometer measures: acceleration of the
    /// base origin minus gravity (m/s^2, base frame); `+9.81` up at rest.
    pub linear_acceleration: [f64; 3],
}

/// The wrench the ground and obstacles exert on one foot through its sole.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FootWrench {
    /// Force (N, world axes), averaged over the last step.
    pub force: [f64; 3],
    /// Moment about the sole centre (N m, world axes).
    pub torque: [f64; 3],
    /// Position of the sole centre in the world (m).
    pub center: [f64; 3],
    /// How many sole corners carried force.
    pub active_corners: usize,
}

/// A sole's wrench as a force-torque sensor fixed to the foot measures it:
/// [`FootWrench`]'s force and moment (about the sole centre) in the axes of
/// the sole's link (`R_ws^T f` with `R_ws` the link's world orientation at
/// the configuration the step's contacts were found in, the one that places
/// [`FootWrench::center`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SoleWrench {
    /// Force (N, the sole link's axes): what the ground exerts on the foot.
    pub force: [f64; 3],
    /// Moment about the sole centre (N m, the sole link's axes).
    pub torque: [f64; 3],
}

/// What a force sensor ([`strata_model::ForceSensor`]) measures: the wrench the environment exerts on
/// the links distal to it, as an ideal gravity- and tool-inertia-compensated
/// F/T reading (the weight and the inertial forces of the distal links are
/// not in it, only forces from outside the robot's distal chain).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SensorWrench {
    /// Force (N, world axes), over the last step.
    pub force: [f64; 3],
    /// Moment about the sensor frame's origin (N m, world axes).
    pub torque: [f64; 3],
    /// Position of the sensor frame's origin in the world (m).
    pub point: [f64; 3],
}

/// One set of measurements. `q` and `v` follow the model's conventions
/// (DESIGN.md §3: base pose then joints; base twist in the base frame).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sensors {
    /// Simulated time of the measurement (s).
    pub time: f64,
    /// Configuration (nq): base pose (if floating) and joint positions.
    pub q: Vec<f64>,
    /// Velocity (nv): base twist (if floating) and joint velocities.
    pub v: Vec<f64>,
    /// IMU on the base.
    pub imu: Imu,
    /// One wrench per sole, in the order of the collision description's soles.
    pub feet: Vec<FootWrench>,
    /// The same wrenches in each sole's own axes ([`SoleWrench`]), as a
    /// foot's force-torque sensor reports them; the same measurement as
    /// `feet`, with its noise and delay (the noise drawn once, in world axes).
    pub feet_local: Vec<SoleWrench>,
    /// One wrench per force sensor, in the order of
    /// [`crate::Simulator::set_force_sensors`].
    pub wrenches: Vec<SensorWrench>,
    /// Torques applied to the actuated joints in the last step, after clamping.
    pub tau: Vec<f64>,
    /// How many commanded torques were clamped to their effort limit in the last step.
    pub clamped_torques: usize,
}

impl Sensors {
    pub(crate) fn new(nq: usize, nv: usize, n_act: usize, n_feet: usize) -> Self {
        Sensors {
            time: 0.0,
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            imu: Imu::default(),
            feet: vec![FootWrench::default(); n_feet],
            feet_local: vec![SoleWrench::default(); n_feet],
            wrenches: Vec::new(),
            tau: vec![0.0; n_act],
            clamped_torques: 0,
        }
    }

    /// Copies every value without allocating.
    pub(crate) fn copy_from(&mut self, o: &Sensors) {
        self.time = o.time;
        self.q.copy_from_slice(&o.q);
        self.v.copy_from_slice(&o.v);
        self.imu = o.imu;
        self.feet.copy_from_slice(&o.feet);
        self.feet_local.copy_from_slice(&o.feet_local);
        self.wrenches.copy_from_slice(&o.wrenches);
        self.tau.copy_from_slice(&o.tau);
        self.clamped_torques = o.clamped_torques;
    }

    /// Base position (m, world), for a floating base.
    pub fn base_position(&self) -> [f64; 3] {
        [self.q[0], self.q[1], self.q[2]]
    }
    /// Base orientation, quaternion `x y z w`, for a floating base.
    pub fn base_orientation(&self) -> [f64; 4] {
        [self.q[3], self.q[4], self.q[5], self.q[6]]
    }
    /// Base linear velocity (m/s, base frame), for a floating base.
    pub fn base_linear_velocity(&self) -> [f64; 3] {
        [self.v[0], self.v[1], self.v[2]]
    }
    /// Base angular velocity (rad/s, base frame), for a floating base.
    pub fn base_angular_velocity(&self) -> [f64; 3] {
        [self.v[3], self.v[4], self.v[5]]
    }
    /// Fills [`Sensors::feet_local`] from [`Sensors::feet`]: each sole's
    /// wrench rotated into its axes, `world_from_sole[i]` being `R_ws` of sole `i`.
    pub(crate) fn express_feet_locally(&mut self, world_from_sole: &[Mat3]) {
        for ((local, w), r) in self
            .feet_local
            .iter_mut()
            .zip(&self.feet)
            .zip(world_from_sole)
        {
            local.force = r.tr_mul_vec(&Vec3(w.force)).0;
            local.torque = r.tr_mul_vec(&Vec3(w.torque)).0;
        }
    }

    /// Sum of the foot forces (N, world).
    pub fn total_foot_force(&self) -> [f64; 3] {
        let mut f = [0.0; 3];
        for w in &self.feet {
            for k in 0..3 {
                f[k] += w.force[k];
            }
        }
        f
    }
}

/// Standard normal samples by Box–Muller from a SplitMix64 stream; the second
/// sample of each pair is kept for the next call.
#[derive(Clone, Debug)]
pub(crate) struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    pub(crate) fn new(seed: u64) -> Self {
        Gaussian {
            rng: SplitMix64(seed),
            spare: None,
        }
    }
    pub(crate) fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.rng.uniform();
        let u2 = self.rng.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let th = core::f64::consts::TAU * u2;
        self.spare = Some(r * th.sin());
        r * th.cos()
    }
}

/// Adds noise to `out` (a copy of the ground truth) in place.
pub(crate) fn add_noise(
    out: &mut Sensors,
    noise: &SensorNoise,
    wrench: &WrenchNoise,
    floating: bool,
    g: &mut Gaussian,
) {
    let mut n = |sigma: f64, x: &mut f64| {
        if sigma > 0.0 {
            *x += sigma * g.sample();
        }
    };
    let (q0, v0) = if floating { (7, 6) } else { (0, 0) };
    if floating {
        for k in 0..3 {
            n(noise.base_position, &mut out.q[k]);
            n(noise.base_linear_velocity, &mut out.v[k]);
            n(noise.base_angular_velocity, &mut out.v[3 + k]);
        }
        if noise.base_orientation > 0.0 {
            let mut w = [0.0; 3];
            for x in &mut w {
                n(noise.base_orientation, x);
            }
            let quat = [out.q[3], out.q[4], out.q[5], out.q[6]];
            let r = Mat3::from_quaternion(&quat).mul_mat(&Mat3::exp(&Vec3(w)));
            out.q[3..7].copy_from_slice(&r.to_quaternion());
        }
    }
    for x in &mut out.q[q0..] {
        n(noise.joint_position, x);
    }
    for x in &mut out.v[v0..] {
        n(noise.joint_velocity, x);
    }
    for k in 0..3 {
        n(noise.gyroscope, &mut out.imu.angular_velocity[k]);
        n(noise.accelerometer, &mut out.imu.linear_acceleration[k]);
        out.imu.angular_velocity[k] += noise.gyroscope_bias[k];
        out.imu.linear_acceleration[k] += noise.accelerometer_bias[k];
    }
    for f in &mut out.feet {
        for k in 0..3 {
            n(wrench.force, &mut f.force[k]);
            n(wrench.torque, &mut f.torque[k]);
        }
    }
    for w in &mut out.wrenches {
        for k in 0..3 {
            n(wrench.force, &mut w.force[k]);
            n(wrench.torque, &mut w.torque[k]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_muller_has_unit_variance() {
        let mut g = Gaussian::new(42);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = g.sample();
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
    }
}
