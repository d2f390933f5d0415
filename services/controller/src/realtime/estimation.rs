//! The floating base estimated in the loop (`--estimate-base`, issue 18):
//! a hardware-shaped state (joints, the base IMU, a force per sole) gets
//! its `q[..7]` and `v[..6]` from `strata-estimate` before the cycle uses
//! it. With the in-process simulator, the loop reads the simulator's
//! sensors as hardware would report them (joints, IMU, each sole's force
//! in the sole's axes; the simulator's own noise, bias and delay) and
//! never its base: the simulator's base stays the ground truth to compare
//! with ([`crate::realtime::RtLoop::ground_truth`]), and goes in the
//! telemetry beside the estimate (`BaseEstimateMsg::truth`): the
//! simulator's base at the instant the state read was measured
//! (`Simulator::measured_truth`, the sensors being late).
//!
//! - The estimator's settings are `strata-estimate`'s closed-loop preset
//!   (`Settings::closed_loop`), the same as `strata scenario --estimate-base`.
//! - The estimate starts at the first state, standing on level ground at
//!   height 0, at the origin, heading 0 (`Start::OnGround`).
//! - A degraded sample (a stale IMU, a saturated foot sensor) is estimated
//!   without the faulty sensor; a refused one (a stamp that does not
//!   increase, a non-finite value) gives no state to the cycle, so the loop
//!   holds its last torques and, past the state watchdog, commands damping.
//!   Each fault is reported as an `estimation` event when it begins.
//!
//! Allocation-free after construction.

use strata_estimate::{
    Estimate, Estimator, EstimatorData, Fault, Faults, ImuReading, Sample, Settings, Start,
};
use strata_model::{Model, RobotCollision};
use strata_schemas::{BaseEstimateMsg, BaseTruthMsg, MAX_SOLES};
use strata_sim::Simulator;

use super::messages::StateSample;
use crate::error::ControllerError;

/// Two stamps within this (s) are the same instant's: both are
/// `steps * dt`, computed alike.
const SAME_INSTANT: f64 = 1e-9;

/// Kinds of fault tracked for reporting when they begin: the IMU, each
/// sole's sensor, refused samples.
const TRACKED: usize = 2 + strata_estimate::MAX_FEET;

/// The estimator and its state in the loop.
pub(crate) struct BaseEstimation {
    estimator: Estimator,
    data: EstimatorData,
    started: bool,
    /// Which tracked faults held at the last sample.
    active: [bool; TRACKED],
    /// In-process: the simulator's true base at the instant of the last
    /// state read ([`Simulator::measured_truth`]).
    truth: Option<BaseTruthMsg>,
}

impl BaseEstimation {
    /// The estimator for `model` standing on the soles of `collision`.
    pub fn new(model: &Model, collision: &RobotCollision) -> Result<Self, ControllerError> {
        let estimator = Estimator::new(model, collision, Settings::closed_loop(model))
            .map_err(|e| ControllerError::Estimator(e.to_string()))?;
        Ok(BaseEstimation {
            data: estimator.data(),
            estimator,
            started: false,
            active: [false; TRACKED],
            truth: None,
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
                truth: self
                    .truth
                    .filter(|t| (t.stamp - e.stamp).abs() <= SAME_INSTANT),
            }
        })
    }

    /// Writes into `state` what hardware would measure of the simulator's
    /// sensors: the joints, the IMU, each sole's force and moment in its
    /// own axes ([`strata_sim::Sensors::feet_local`], as a sensor fixed to
    /// the foot measures it); keeps the simulator's true base of this step.
    pub fn read_sim(&mut self, sim: &Simulator, state: &mut StateSample) {
        let truth = sim.measured_truth();
        let mut base = BaseTruthMsg {
            stamp: truth.time,
            ..BaseTruthMsg::default()
        };
        base.base_pose.copy_from_slice(&truth.q[..7]);
        base.base_twist.copy_from_slice(&truth.v[..6]);
        self.truth = Some(base);
        let sensors = sim.sensors();
        state.set_joints(sensors.time, &sensors.q[7..], Some(&sensors.v[6..]));
        state.imu = Some(ImuReading {
            stamp: sensors.time,
            orientation: None,
            angular_velocity: sensors.imu.angular_velocity,
            linear_acceleration: sensors.imu.linear_acceleration,
        });
        let feet = state.feet.iter_mut().zip(state.foot_torques.iter_mut());
        for ((f, t), w) in feet.zip(&sensors.feet_local) {
            (*f, *t) = (w.force, w.torque);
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
            foot_torques: Some(&state.foot_torques[..feet]),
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
