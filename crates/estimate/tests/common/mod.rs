//! What the estimator tests (and the bench) share: JVRC-1 standing in the
//! simulator, its sensors as hardware would report them, and error statistics.
// Each test file uses part of what is here.
#![allow(dead_code)]

use strata_estimate::{Estimate, Estimator, ImuReading, Sample, Settings, Start};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Model, RobotCollision};
use strata_sim::{SimConfig, Simulator, StandingController, StandingGains, World};

/// The noise, biases and delay of the hardware-like tests: encoders at
/// 0.1 mrad, gyroscope 2 mrad/s with a 0.01 rad/s bias (0.57 deg/s),
/// accelerometer 0.05 m/s^2 with a 0.02 m/s^2 bias, foot forces 2 N; the
/// base pose and twist the simulator reports are never given to the estimator.
pub fn hardware_like() -> SimConfig {
    let mut c = SimConfig {
        seed: 7,
        ..SimConfig::default()
    };
    c.noise.joint_position = 1e-4;
    c.noise.joint_velocity = 5e-3;
    c.noise.gyroscope = 2e-3;
    c.noise.accelerometer = 0.05;
    c.noise.gyroscope_bias = [0.01, -0.008, 0.006];
    c.noise.accelerometer_bias = [0.02, -0.015, 0.01];
    c.wrench_noise.force = 2.0;
    c
}

/// Cycles [`Rig::new`] runs before an estimator may start.
pub const SETTLE_STEPS: usize = 100;

/// JVRC-1 standing under the simulator's standing controller, with the
/// estimator reading its sensors. The controller sees the simulator's
/// measurements (base included); the estimator only what hardware gives.
pub struct Rig {
    pub model: Model,
    pub collision: RobotCollision,
    pub sim: Simulator,
    pub ctrl: StandingController,
    /// A second controller holding `q_alt`: torques blended between the two
    /// are those of a controller holding the blended posture (the standing
    /// controller's torque is affine in its reference).
    pub alt: Option<StandingController>,
    pub q0: Vec<f64>,
    tau: Vec<f64>,
    tau_alt: Vec<f64>,
    pub hw: Hardware,
}

impl Rig {
    pub fn new(config: SimConfig) -> Self {
        let (model, collision) = strata_testkit::jvrc1();
        let mut sim = Simulator::new(&model, &collision, World::default(), config).unwrap();
        let q0 = sim
            .stand(&collision.standing_configuration(&model).unwrap())
            .unwrap();
        let ctrl =
            StandingController::new(&model, &collision, &q0, StandingGains::default()).unwrap();
        let n = sim.n_actuated();
        let hw = Hardware::new(&collision);
        let mut rig = Rig {
            model,
            collision,
            sim,
            ctrl,
            alt: None,
            q0,
            tau: vec![0.0; n],
            tau_alt: vec![0.0; n],
            hw,
        };
        // Loads the soles (the simulator starts with no contact force).
        for _ in 0..SETTLE_STEPS {
            rig.cycle(0.0);
        }
        rig
    }

    /// One control cycle; `blend` in `[0, 1]` moves the held posture from
    /// `q0` towards the alternative controller's.
    pub fn cycle(&mut self, blend: f64) {
        let s = self.sim.sensors();
        self.ctrl.compute(&self.model, &s.q, &s.v, &mut self.tau);
        if let Some(alt) = &mut self.alt {
            alt.compute(&self.model, &s.q, &s.v, &mut self.tau_alt);
            for (t, a) in self.tau.iter_mut().zip(&self.tau_alt) {
                *t += blend * (a - *t);
            }
        }
        self.sim.step(&self.tau).unwrap();
    }

    /// An estimator on this robot and its state, started on the ground
    /// from the current sensors (heading and `x y` given from the truth, as
    /// an operator places a robot).
    pub fn estimator(&mut self, settings: Settings) -> (Estimator, strata_estimate::EstimatorData) {
        let est = Estimator::new(&self.model, &self.collision, settings).unwrap();
        let mut data = est.data();
        let truth = self.sim.ground_truth();
        let start = Start::OnGround {
            ground_height: 0.0,
            xy: [truth.q[0], truth.q[1]],
            yaw: yaw(&quat(&truth.q)),
        };
        let s = self.hw.read(self.sim.sensors(), true);
        est.start(&mut data, &s, start).unwrap();
        (est, data)
    }
}

/// The simulator's sensors as hardware reports them: joints, IMU (no
/// orientation), and each sole's force and moment in the sole link's axes
/// (the simulator's `feet_local`, as a sensor fixed to the foot measures it).
pub struct Hardware {
    feet: Vec<[f64; 3]>,
    torques: Vec<[f64; 3]>,
}

impl Hardware {
    pub fn new(collision: &RobotCollision) -> Self {
        Hardware {
            feet: vec![[0.0; 3]; collision.soles.len()],
            torques: vec![[0.0; 3]; collision.soles.len()],
        }
    }

    /// A sample of `s` (with joint velocities when `rates`).
    pub fn read<'a>(&'a mut self, s: &'a strata_sim::Sensors, rates: bool) -> Sample<'a> {
        let feet = self.feet.iter_mut().zip(self.torques.iter_mut());
        for ((f, t), w) in feet.zip(&s.feet_local) {
            (*f, *t) = (w.force, w.torque);
        }
        Sample {
            stamp: s.time,
            joint_positions: &s.q[7..],
            joint_velocities: rates.then(|| &s.v[6..]),
            imu: Some(ImuReading {
                stamp: s.time,
                orientation: None,
                angular_velocity: s.imu.angular_velocity,
                linear_acceleration: s.imu.linear_acceleration,
            }),
            foot_forces: &self.feet,
            foot_torques: Some(&self.torques),
        }
    }
}

pub fn quat(q: &[f64]) -> [f64; 4] {
    [q[3], q[4], q[5], q[6]]
}

/// Heading of a base orientation: the angle of its `x` axis about world `z`.
pub fn yaw(q: &[f64; 4]) -> f64 {
    let r = Mat3::from_quaternion(q);
    r.0[1][0].atan2(r.0[0][0])
}

/// Errors of an estimate against the truth `(q, v)`: orientation (rad),
/// position (m, each axis), base-frame linear velocity (m/s).
pub struct Errors {
    pub orientation: f64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
}

pub fn errors(e: &Estimate, q: &[f64], v: &[f64]) -> Errors {
    let r_true = Mat3::from_quaternion(&quat(q));
    let r_est = Mat3::from_quaternion(&quat(&e.base_pose));
    Errors {
        orientation: r_true.tr_mul_mat(&r_est).log().norm(),
        position: [0, 1, 2].map(|k| e.base_pose[k] - q[k]),
        velocity: [0, 1, 2].map(|k| e.base_twist[k] - v[k]),
    }
}

/// Root mean square and maximum of each error over a run.
#[derive(Default)]
pub struct Stats {
    n: f64,
    orientation_sq: f64,
    height_sq: f64,
    velocity_sq: f64,
    pub max_orientation: f64,
    pub max_height: f64,
    pub max_velocity: f64,
}

impl Stats {
    pub fn add(&mut self, e: &Errors) {
        let v = (e.velocity[0].powi(2) + e.velocity[1].powi(2) + e.velocity[2].powi(2)).sqrt();
        self.n += 1.0;
        self.orientation_sq += e.orientation.powi(2);
        self.height_sq += e.position[2].powi(2);
        self.velocity_sq += v * v;
        self.max_orientation = self.max_orientation.max(e.orientation);
        self.max_height = self.max_height.max(e.position[2].abs());
        self.max_velocity = self.max_velocity.max(v);
    }
    /// Adds the samples of `o`.
    pub fn merge(&mut self, o: &Stats) {
        self.n += o.n;
        self.orientation_sq += o.orientation_sq;
        self.height_sq += o.height_sq;
        self.velocity_sq += o.velocity_sq;
        self.max_orientation = self.max_orientation.max(o.max_orientation);
        self.max_height = self.max_height.max(o.max_height);
        self.max_velocity = self.max_velocity.max(o.max_velocity);
    }
    /// How many samples were added.
    pub fn samples(&self) -> f64 {
        self.n
    }
    /// RMS orientation error (deg).
    pub fn orientation_deg(&self) -> f64 {
        (self.orientation_sq / self.n).sqrt().to_degrees()
    }
    /// RMS height error (m).
    pub fn height(&self) -> f64 {
        (self.height_sq / self.n).sqrt()
    }
    /// RMS norm of the linear velocity error (m/s).
    pub fn velocity(&self) -> f64 {
        (self.velocity_sq / self.n).sqrt()
    }
    pub fn report(&self, what: &str) -> String {
        format!(
            "{what}: orientation RMS {:.3} deg (max {:.3}), height RMS {:.2} mm (max {:.2}), velocity RMS {:.2} cm/s (max {:.2})",
            self.orientation_deg(),
            self.max_orientation.to_degrees(),
            1e3 * self.height(),
            1e3 * self.max_height,
            1e2 * self.velocity(),
            1e2 * self.max_velocity,
        )
    }
}

/// Runs `steps` cycles, updating the estimator after each and adding the
/// errors against the truth (of the same instant: these runs have no
/// sensor delay) to `stats` once `t >= from`.
pub fn run(
    rig: &mut Rig,
    est: &Estimator,
    data: &mut strata_estimate::EstimatorData,
    steps: usize,
    from: f64,
    blend: impl Fn(f64) -> f64,
    stats: &mut Stats,
) {
    for _ in 0..steps {
        rig.cycle(blend(rig.sim.time()));
        let s = rig.hw.read(rig.sim.sensors(), true);
        est.update(data, &s).unwrap();
        let truth = rig.sim.ground_truth();
        if truth.time >= from {
            stats.add(&errors(data.estimate(), &truth.q, &truth.v));
        }
    }
}

/// A unit rotation about `axis` by `angle` as a quaternion `x y z w`.
pub fn axis_angle(axis: [f64; 3], angle: f64) -> [f64; 4] {
    Mat3::from_axis_angle(&Vec3(axis), angle).to_quaternion()
}
