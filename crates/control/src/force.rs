//! Measured wrenches for the force and impedance laws: a primitive bound
//! to a named force sensor, its reading low-pass filtered, its age
//! checked, and a fallback to holding position when the sensor is missing
//! or stale.
//!
//! The pieces, smallest first:
//! - [`WrenchReading`]: one sample as a robot state carries it (the
//!   `contact_forces` of `strata-schemas`' robot state, or the simulator's
//!   sensors): the wrench of the environment on the robot in world axes,
//!   force then moment, reduced to a known point, with the stamp of the
//!   measurement.
//! - [`WrenchFilter`]: a first-order low-pass on the six components with a
//!   cut-off `f_c` ([`WrenchFilterSettings::cutoff`], default
//!   [`DEFAULT_CUTOFF`] = 30 Hz), discretized exactly for a reading held
//!   between stamps: `y += (1 - exp(-2 pi f_c dt)) (x - y)`, `dt` the
//!   difference of the stamps (not of the loop's clock), so a step input
//!   follows `1 - exp(-2 pi f_c t)` at every sample. A reading older than
//!   [`WrenchFilterSettings::max_age`] (default [`DEFAULT_MAX_AGE`] = 20
//!   ms) on the loop's clock, absent, not finite or older than the last
//!   one used is a [`SensorFault`].
//! - [`ForceBinding`]: a primitive of a [`Controller`] and the sensor it
//!   reads. Each cycle, before [`Controller::update`], [`ForceBinding::apply`]
//!   filters the reading, moves its moment to the task's controlled point
//!   and writes it as the goal's `measured_force`: as read for the
//!   impedance law (`f_int` of Eq. 10-11, the environment's force on the
//!   robot), its opposite for the hybrid law (`f_m` of Eq. 13 is the force
//!   the task applies, in the sense of its goal force, so that
//!   `f_d + k_f (f_d - f_m)` corrects toward the goal). The law is the
//!   task's of that cycle: a caller may switch it with
//!   [`Controller::set_law`] (to hybrid at contact). On a fault it falls
//!   back once: the task's goal is
//!   frozen at its current position and orientation, its force goal and
//!   measured force are zeroed, and a hybrid task is switched to the PD law
//!   (its force rows then hold position too); the fault is returned so the
//!   caller reports it as an event. It stays there until
//!   [`ForceBinding::rearm`]: pressing again after a sensor came back is a
//!   decision for the caller, not the loop.
//!
//! ## The delay, honestly
//! The filtered wrench lags the force by the measurement's age (transport
//! and sensor delay: the loop's time minus the reading's stamp) plus the
//! filter's group delay at low frequency, `1 / (2 pi f_c)` (5.3 ms at 30
//! Hz). [`WrenchFilter::delay`] reports the sum. The hybrid force loop
//! `f+ = f_d + k_f (f_d - f_m)` stays stable with this lag for the
//! `force_gain < 0.5` the bounds allow (its loop gain is below 1 at every
//! frequency); the impedance law only adds `f_int` as a feed-forward.
//!
//! ## Real time
//! Nothing here allocates after construction: [`ForceBinding::apply`] and
//! [`ForceBinding::rearm`] write goals through [`Controller::set_goal`]
//! with fixed-size values. Errors are `Copy` ([`SensorFault`]).
//!
//! ## Limits
//! - One sensor per primitive; a primitive touched by several sensors
//!   needs their sum, made by the caller.
//! - The reading's moment is moved to the controlled point of the task's
//!   frame (its offset included) with the filtered force; a sensor far
//!   from the task point amplifies the force's noise into the moment.

use strata_model::spatial::{Mat3, Vec3};
use thiserror::Error;

use crate::error::ControlError;
use crate::hierarchy::Controller;
use crate::spec::{Goal, Law, PrimitiveKind};

/// Default cut-off of the wrench low-pass (Hz).
pub const DEFAULT_CUTOFF: f64 = 30.0;

/// Default largest age of a reading (s): 20 cycles at 1 kHz.
pub const DEFAULT_MAX_AGE: f64 = 0.02;

/// How a measured wrench is conditioned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchFilterSettings {
    /// Cut-off frequency of the first-order low-pass (Hz, > 0).
    pub cutoff: f64,
    /// A reading older than this on the loop's clock is stale (s, > 0).
    pub max_age: f64,
}

impl Default for WrenchFilterSettings {
    fn default() -> Self {
        WrenchFilterSettings {
            cutoff: DEFAULT_CUTOFF,
            max_age: DEFAULT_MAX_AGE,
        }
    }
}

/// One force-sensor sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchReading {
    /// When it was measured (s, the robot's clock, the loop's time base).
    pub stamp: f64,
    /// Wrench of the environment on the robot: force (N) then moment about
    /// `point` (N m), world axes.
    pub wrench: [f64; 6],
    /// The point the moment is taken about (m, world): the sensor frame's
    /// origin, or a sole's centre.
    pub point: [f64; 3],
}

/// Why a measured wrench cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum SensorFault {
    /// The robot state has no reading from the sensor.
    #[error("no reading from the force sensor")]
    Missing,
    /// The last reading is too old.
    #[error("force sensor reading {age:.4} s old (at most {max_age:.4} s)")]
    Stale {
        /// Its age on the loop's clock (s).
        age: f64,
        /// The largest age allowed (s).
        max_age: f64,
    },
    /// The reading has a NaN or infinite value.
    #[error("force sensor reading not finite")]
    NonFinite,
    /// The reading is older than one already used (its clock went back).
    #[error("force sensor stamp {stamp} is older than the last one used ({last})")]
    OutOfOrder {
        /// The reading's stamp (s).
        stamp: f64,
        /// The last stamp used (s).
        last: f64,
    },
}

/// A first-order low-pass on a wrench, with stale detection (see the
/// [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchFilter {
    settings: WrenchFilterSettings,
    value: [f64; 6],
    point: [f64; 3],
    /// Stamp of the last reading used; NaN before the first.
    last_stamp: f64,
    /// Age of the last reading at the last update (s).
    age: f64,
}

impl WrenchFilter {
    /// A filter with no reading yet; an [`ControlError::OutOfRange`] for a
    /// cut-off or an age that is not finite and positive.
    pub fn new(settings: WrenchFilterSettings) -> Result<Self, ControlError> {
        for (field, x) in [("cutoff", settings.cutoff), ("max_age", settings.max_age)] {
            if !(x.is_finite() && x > 0.0) {
                return Err(ControlError::OutOfRange {
                    primitive: "force sensor".into(),
                    field,
                    reason: "must be finite and positive".into(),
                });
            }
        }
        Ok(WrenchFilter {
            settings,
            value: [0.0; 6],
            point: [0.0; 3],
            last_stamp: f64::NAN,
            age: 0.0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> WrenchFilterSettings {
        self.settings
    }

    /// Takes the reading of the loop's time `now`. A new stamp moves the
    /// filter on by the time since the last one (the first reading sets
    /// it); the same stamp again leaves it. Returns the filtered wrench, or
    /// the fault (the filter then keeps its value and last stamp).
    pub fn update(
        &mut self,
        now: f64,
        reading: Option<&WrenchReading>,
    ) -> Result<[f64; 6], SensorFault> {
        let r = reading.ok_or(SensorFault::Missing)?;
        if !(r.stamp.is_finite() && r.wrench.iter().chain(&r.point).all(|x| x.is_finite())) {
            return Err(SensorFault::NonFinite);
        }
        let age = now - r.stamp;
        if age > self.settings.max_age {
            return Err(SensorFault::Stale {
                age,
                max_age: self.settings.max_age,
            });
        }
        if r.stamp < self.last_stamp {
            return Err(SensorFault::OutOfOrder {
                stamp: r.stamp,
                last: self.last_stamp,
            });
        }
        if self.last_stamp.is_nan() {
            self.value = r.wrench;
        } else if r.stamp > self.last_stamp {
            let dt = r.stamp - self.last_stamp;
            let alpha = 1.0 - (-core::f64::consts::TAU * self.settings.cutoff * dt).exp();
            for (y, x) in self.value.iter_mut().zip(&r.wrench) {
                *y += alpha * (x - *y);
            }
        }
        self.point = r.point;
        self.last_stamp = r.stamp;
        self.age = age.max(0.0);
        Ok(self.value)
    }

    /// The filtered wrench (zero before the first reading).
    pub fn value(&self) -> [f64; 6] {
        self.value
    }

    /// The point of the last reading's moment (m, world).
    pub fn point(&self) -> [f64; 3] {
        self.point
    }

    /// How late the filtered wrench is (s): the last reading's age plus the
    /// filter's group delay `1 / (2 pi f_c)`.
    pub fn delay(&self) -> f64 {
        self.age + 1.0 / (core::f64::consts::TAU * self.settings.cutoff)
    }

    /// Forgets every reading.
    pub fn reset(&mut self) {
        self.value = [0.0; 6];
        self.last_stamp = f64::NAN;
        self.age = 0.0;
    }
}

/// A task of a [`Controller`] bound to the force sensor it reads (see the
/// [module docs](self)).
#[derive(Clone, Debug)]
pub struct ForceBinding {
    primitive: String,
    sensor: String,
    filter: WrenchFilter,
    /// The task's law when it fell back (as built before any fault),
    /// restored by [`ForceBinding::rearm`].
    law: Law,
    /// The task's frame and controlled point in it.
    frame: strata_model::FrameId,
    offset: Vec3,
    fault: Option<SensorFault>,
    /// The wrench last written, before the hybrid law's change of sign.
    measured: [f64; 6],
}

impl ForceBinding {
    /// Binds task `primitive` of `controller` (a position, orientation or
    /// pose task of a frame) to sensor `sensor`.
    pub fn new(
        controller: &Controller,
        primitive: &str,
        sensor: &str,
        settings: WrenchFilterSettings,
    ) -> Result<Self, ControlError> {
        let p = controller
            .primitive(primitive)
            .ok_or_else(|| ControlError::UnknownPrimitive {
                name: primitive.to_string(),
            })?;
        let (frame, offset) = match &p.kind {
            PrimitiveKind::Position { frame, offset, .. }
            | PrimitiveKind::Pose { frame, offset, .. } => (frame, Vec3(*offset)),
            PrimitiveKind::Orientation { frame, .. } => (frame, Vec3::ZERO),
            _ => {
                return Err(ControlError::OutOfRange {
                    primitive: primitive.to_string(),
                    field: "sensor",
                    reason:
                        "only a frame's position, orientation or pose task reads a force sensor"
                            .into(),
                });
            }
        };
        let frame_id =
            controller
                .model()
                .frame_id(frame)
                .ok_or_else(|| ControlError::UnknownFrame {
                    primitive: primitive.to_string(),
                    name: frame.clone(),
                })?;
        Ok(ForceBinding {
            primitive: primitive.to_string(),
            sensor: sensor.to_string(),
            filter: WrenchFilter::new(settings)?,
            law: p.law,
            frame: frame_id,
            offset,
            fault: None,
            measured: [0.0; 6],
        })
    }

    /// The primitive's name.
    pub fn primitive(&self) -> &str {
        &self.primitive
    }

    /// The sensor's name, as the robot state names its reading.
    pub fn sensor(&self) -> &str {
        &self.sensor
    }

    /// The filter (its value, delay and settings).
    pub fn filter(&self) -> &WrenchFilter {
        &self.filter
    }

    /// The filtered wrench of the environment on the robot that the last
    /// [`ForceBinding::apply`] wrote (force, then the moment about the
    /// task's controlled point; world axes); zero after a fault.
    pub fn measured(&self) -> [f64; 6] {
        self.measured
    }

    /// The fault the binding fell back on, while it holds.
    pub fn fault(&self) -> Option<SensorFault> {
        self.fault
    }

    /// Takes this cycle's reading of the sensor (`None` when the robot state
    /// has none) at the loop's time `now`, before [`Controller::update`].
    /// Writes the filtered wrench, its moment moved to the task's
    /// controlled point at the last cycle's configuration, as the task's
    /// `measured_force`. Returns `Some(fault)` on the cycle it falls back to
    /// holding position (then reports nothing until [`ForceBinding::rearm`]);
    /// an error only if the controller refuses the goal.
    pub fn apply(
        &mut self,
        controller: &mut Controller,
        now: f64,
        reading: Option<&WrenchReading>,
    ) -> Result<Option<SensorFault>, ControlError> {
        if self.fault.is_some() {
            return Ok(None);
        }
        match self.filter.update(now, reading) {
            Ok(w) => {
                let (force, moment) = (Vec3::new(w[0], w[1], w[2]), Vec3::new(w[3], w[4], w[5]));
                let (point, _) = self.controlled_pose(controller);
                let moment = moment + (Vec3(self.filter.point()) - point).cross(&force);
                let [fx, fy, fz] = force.0;
                let [mx, my, mz] = moment.0;
                self.measured = [fx, fy, fz, mx, my, mz];
                // The reading is the environment's wrench on the robot: the
                // impedance law's `f_int`. The hybrid law's `f_m` is the force
                // the task applies, in the sense of its goal force: the opposite.
                let law = controller.primitive(&self.primitive).map(|p| p.law);
                let sign = if matches!(law, Some(Law::Hybrid { .. })) {
                    -1.0
                } else {
                    1.0
                };
                let [fx, fy, fz] = force.scale(sign).0;
                let [mx, my, mz] = moment.scale(sign).0;
                let goal = Goal {
                    measured_force: Some([fx, fy, fz, mx, my, mz]),
                    ..Goal::default()
                };
                controller.set_goal(&self.primitive, &goal)?;
                Ok(None)
            }
            Err(fault) => {
                self.measured = [0.0; 6];
                self.hold(controller)?;
                self.fault = Some(fault);
                Ok(Some(fault))
            }
        }
    }

    /// Freezes the task where it is: goal position and orientation at the
    /// current state, no goal velocity, acceleration, force or measured
    /// force, and the PD law for a hybrid task.
    fn hold(&mut self, controller: &mut Controller) -> Result<(), ControlError> {
        if let Some(law) = controller.primitive(&self.primitive).map(|p| p.law) {
            self.law = law;
        }
        if matches!(self.law, Law::Hybrid { .. }) {
            controller.set_law(&self.primitive, Law::Pd)?;
        }
        let (point, rotation) = self.controlled_pose(controller);
        let goal = Goal {
            position: Some(point.0),
            orientation: Some(rotation.to_quaternion()),
            velocity: Some([0.0; 6]),
            acceleration: Some([0.0; 6]),
            force: Some([0.0; 6]),
            measured_force: Some([0.0; 6]),
            posture: None,
        };
        let kind = controller.primitive(&self.primitive).map(|p| &p.kind);
        let goal = match kind {
            Some(PrimitiveKind::Position { .. }) => Goal {
                orientation: None,
                ..goal
            },
            Some(PrimitiveKind::Orientation { .. }) => Goal {
                position: None,
                ..goal
            },
            _ => goal,
        };
        controller.set_goal(&self.primitive, &goal)
    }

    /// Leaves the fallback: the task's law before the fault is restored and the
    /// filter starts afresh from the next reading. The goal stays where
    /// the fallback froze it until the caller sets another.
    pub fn rearm(&mut self, controller: &mut Controller) -> Result<(), ControlError> {
        if self.fault.take().is_some() {
            controller.set_law(&self.primitive, self.law)?;
        }
        self.filter.reset();
        Ok(())
    }

    /// The task's controlled point (m, world) and frame orientation at the
    /// controller's last cycle.
    fn controlled_pose(&self, controller: &Controller) -> (Vec3, Mat3) {
        let x = controller.data().world_from_frame[self.frame.0];
        (x.act_point(&self.offset), x.rotation)
    }
}
