//! The floating base estimated in the loop (`--estimate-base`, issue 18):
//! a hardware-shaped state (joints, the base IMU, a force per sole) gets
//! its `q[..7]` and `v[..6]` from `strata-estimate` before the cycle uses
//! it. With the in-process simulator, the loop reads the simulator's
//! sensors as hardware would report them (joints, IMU, each sole's force
//! in the sole's axes; the simulator's own noise, bias and delay) and
//! never its base: the simulator's base stays the ground truth to compare
//! with ([`crate::realtime::RtLoop::ground_truth`]), and goes in the
//! telemetry beside the estimate (`BaseEstimateMsg::truth`), paired with the
//! estimate's stamp through the last `sensor_delay_steps + 1` true bases.
//!
//! - The estimate starts at the first state, standing on level ground at
//!   height 0, at the origin, heading 0 (`Start::OnGround`).
//! - A degraded sample (a stale IMU, a saturated foot sensor) is estimated
//!   without the faulty sensor; a refused one (a stamp that does not
//!   increase, a non-finite value) gives no state to the cycle, so the loop
//!   holds its last torques and, past the state watchdog, commands damping.
//!   Each fault is reported as an `estimation` event when it begins.
//!
//! Allocation-free after construction.

use std::sync::Arc;

use strata_estimate::{
    Estimate, Estimator, EstimatorData, Fault, Faults, ImuReading, Sample, Settings, Start,
};
use strata_model::spatial::Vec3;
use strata_model::{Data, FrameId, Model, RobotCollision};
use strata_schemas::{BaseEstimateMsg, BaseTruthMsg, MAX_SOLES};
use strata_sim::Simulator;

use super::messages::StateSample;
use crate::error::ControllerError;

/// `k_g` (1/s): the tilt follows the accelerometer with a 1 s time
/// constant, slower than `strata-estimate`'s default (1/3 s): in the
/// closed loop the faster correction let the balance task's own
/// accelerations tilt the estimate, and a push made JVRC-1 fall.
const TILT_GAIN: f64 = 1.0;

/// `sigma_v` (m/s): the legs' base velocity trusted more than
/// `strata-estimate`'s default (0.03): with the default the velocity lagged
/// the robot's sway, and standing JVRC-1 rocked itself over within a
/// second once any sensor noise was present.
const KINEMATIC_VELOCITY_NOISE: f64 = 0.01;

/// `sigma_v` (m/s) with joint positions only (differenced rates): the same,
/// not `strata-estimate`'s default (0.1): with the default, JVRC-1 in
/// MuJoCo without joint rates (`mujoco_driver.py --hardware-like
/// --no-joint-rates`) fell 1.3 s after the push (the velocity trusted to
/// the accelerometer lagged the sway, as above); with 0.01 it survives it
/// as with measured rates, and with 1e-4 rad encoder noise too.
const DIFFERENTIATED_VELOCITY_NOISE: f64 = KINEMATIC_VELOCITY_NOISE;

/// A foot sensor reading beyond this many times the robot's weight (any
/// axis) is saturated.
const FORCE_RANGE: f64 = 5.0;

/// Kinds of fault tracked for reporting when they begin: the IMU, each
/// sole's sensor, refused samples.
const TRACKED: usize = 2 + strata_estimate::MAX_FEET;

/// The estimator and its state in the loop.
pub(crate) struct BaseEstimation {
    model: Arc<Model>,
    estimator: Estimator,
    data: EstimatorData,
    started: bool,
    /// Which tracked faults held at the last sample.
    active: [bool; TRACKED],
    /// In-process: the simulator's sole forces in the soles' axes.
    hardware: Hardware,
    /// In-process: the simulator's true base of the last steps.
    truth: Option<TruthHistory>,
}

/// The in-process simulator's true base over its last `d + 1` steps, `d`
/// its sensor delay (steps): the state read at step `k` was measured at
/// step `k - d`, and its estimate is compared with the base of that step.
struct TruthHistory {
    /// Written in turn; unwritten entries have a NaN stamp.
    ring: Vec<BaseTruthMsg>,
    /// The entry written last.
    head: usize,
}

impl TruthHistory {
    /// Two stamps within this (s) are the same step's: both are
    /// `steps * dt`, computed alike.
    const SAME_STEP: f64 = 1e-9;

    fn new(delay_steps: usize) -> TruthHistory {
        let unwritten = BaseTruthMsg {
            stamp: f64::NAN,
            ..BaseTruthMsg::default()
        };
        TruthHistory {
            ring: vec![unwritten; delay_steps + 1],
            head: 0,
        }
    }

    /// Keeps the base `(q[0..7], v[0..6])` of time `stamp`, over the oldest.
    fn push(&mut self, stamp: f64, q: &[f64], v: &[f64]) {
        self.head = (self.head + 1) % self.ring.len();
        let t = &mut self.ring[self.head];
        t.stamp = stamp;
        t.base_pose.copy_from_slice(&q[..7]);
        t.base_twist.copy_from_slice(&v[..6]);
    }

    /// The base of time `stamp`, when it is one of the last kept.
    fn at(&self, stamp: f64) -> Option<BaseTruthMsg> {
        self.ring
            .iter()
            .find(|t| (t.stamp - stamp).abs() <= Self::SAME_STEP)
            .copied()
    }
}

/// The simulator's sensors as hardware reports them.
struct Hardware {
    data: Data,
    soles: Vec<FrameId>,
}

impl BaseEstimation {
    /// The estimator for `model` standing on the soles of `collision`;
    /// with `truth_delay_steps` (the in-process simulator's sensor delay),
    /// it also keeps the simulator's true base for the telemetry.
    pub fn new(
        model: &Arc<Model>,
        collision: &RobotCollision,
        truth_delay_steps: Option<usize>,
    ) -> Result<Self, ControllerError> {
        let settings = Settings {
            tilt_gain: TILT_GAIN,
            kinematic_velocity_noise: KINEMATIC_VELOCITY_NOISE,
            differentiated_velocity_noise: DIFFERENTIATED_VELOCITY_NOISE,
            force_range: Some(FORCE_RANGE * model.total_mass() * 9.81),
            ..Settings::default()
        };
        let estimator = Estimator::new(model, collision, settings)
            .map_err(|e| ControllerError::Estimator(e.to_string()))?;
        let soles = collision
            .soles
            .iter()
            .filter_map(|s| model.frame_id(&s.link))
            .collect();
        Ok(BaseEstimation {
            model: model.clone(),
            data: estimator.data(),
            estimator,
            started: false,
            active: [false; TRACKED],
            hardware: Hardware {
                data: Data::new(model),
                soles,
            },
            truth: truth_delay_steps.map(TruthHistory::new),
        })
    }

    /// The latest estimate, once started.
    pub fn estimate(&self) -> Option<&Estimate> {
        self.started.then(|| self.data.estimate())
    }

    /// The latest estimate as telemetry, with the simulator's true base at
    /// its stamp when the robot is the in-process simulator.
    pub fn telemetry(&self) -> Option<BaseEstimateMsg> {
        self.estimate().map(|e| {
            let mut contacts = [false; MAX_SOLES];
            for (c, e) in contacts.iter_mut().zip(e.contacts) {
                *c = e;
            }
            BaseEstimateMsg {
                stamp: e.stamp,
                base_pose: e.base_pose,
                base_twist: e.base_twist,
                position_std: e.position_std,
                linear_velocity_std: e.linear_velocity_std,
                tilt_residual: e.tilt_residual,
                gyro_bias: e.gyro_bias,
                contacts,
                truth: self.truth.as_ref().and_then(|h| h.at(e.stamp)),
            }
        })
    }

    /// Writes into `state` what hardware would measure of the simulator's
    /// sensors: the joints, the IMU, each sole's force in its own axes
    /// (rotated by the sole's orientation in the simulator's configuration,
    /// as a sensor fixed to the foot measures it); keeps the simulator's
    /// true base of this step.
    pub fn read_sim(&mut self, sim: &Simulator, state: &mut StateSample) {
        if let Some(h) = &mut self.truth {
            h.push(sim.time(), sim.q(), sim.v());
        }
        let sensors = sim.sensors();
        state.set_joints(sensors.time, &sensors.q[7..], Some(&sensors.v[6..]));
        state.imu = Some(ImuReading {
            stamp: sensors.time,
            orientation: None,
            angular_velocity: sensors.imu.angular_velocity,
            linear_acceleration: sensors.imu.linear_acceleration,
        });
        let h = &mut self.hardware;
        strata_model::frames_forward_kinematics(&self.model, &mut h.data, &sensors.q);
        for ((f, w), sole) in state.feet.iter_mut().zip(&sensors.feet).zip(&h.soles) {
            let r = h.data.world_from_frame[sole.0].rotation;
            *f = r.tr_mul_vec(&Vec3(w.force)).0;
        }
    }

    /// Fills the base of the hardware-shaped `state` from its joints, IMU
    /// and feet; calls `report` with each fault that begins. False when the
    /// sample was refused: the state is not to be used.
    pub fn fill(&mut self, state: &mut StateSample, mut report: impl FnMut(Fault)) -> bool {
        let (nq, nv) = (state.nq, state.nv);
        let feet = self.estimator.feet();
        let sample = Sample {
            stamp: state.stamp,
            joint_positions: &state.q[7..nq],
            joint_velocities: state.rates_given.then_some(&state.v[6..nv]),
            imu: state.imu,
            foot_forces: &state.feet[..feet],
        };
        let result = if self.started {
            self.estimator.update(&mut self.data, &sample)
        } else {
            let start = Start::OnGround {
                ground_height: 0.0,
                xy: [0.0; 2],
                yaw: 0.0,
            };
            let started = self.estimator.start(&mut self.data, &sample, start);
            self.started = started.is_ok();
            started.map(|()| Faults::default())
        };
        let (active, mut now) = (self.active, [false; TRACKED]);
        let mut note = |slot: usize, f: Fault| {
            if !active[slot] {
                report(f);
            }
            now[slot] = true;
        };
        let accepted = match result {
            Ok(faults) => {
                for f in faults.iter() {
                    let slot = match f {
                        Fault::FootSaturated { foot } => 1 + foot.min(TRACKED - 2),
                        _ => 0,
                    };
                    note(slot, f);
                }
                true
            }
            Err(f) => {
                note(TRACKED - 1, f);
                false
            }
        };
        self.active = now;
        if accepted {
            let e = self.data.estimate();
            state.q[..7].copy_from_slice(&e.base_pose);
            state.v[..6].copy_from_slice(&e.base_twist);
            if !state.rates_given {
                // Positions only: the cycle gets the joint rates the
                // estimator differenced, not the zeros `set_joints` left
                // (with zeros the tasks had no joint damping, and JVRC-1
                // in MuJoCo fell to the push).
                state.v[6..nv].copy_from_slice(self.data.joint_rates());
            }
        }
        accepted
    }
}
