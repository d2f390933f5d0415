//! Force sensing in the loop: the robot's force sensors (its folder's
//! `sensors.json`) as the loop indexes them, their readings in a
//! [`StateSample`], and the tasks of a hierarchy bound to them.
//!
//! - A robot state carries a force sensor's reading as a `contact_forces`
//!   entry named after the sensor (`right_wrist`): the wrench of the
//!   environment on the robot in world axes (or the sensor's, rotated to
//!   world by the last cycle's kinematics), its torque about the origin of
//!   the sensor's frame, measured at the entry's `stamp` (the state's when
//!   absent). The in-process simulator measures the same at every step.
//! - A task whose behaviour names a `sensor` reads it through a
//!   [`ForceBinding`] (`strata_control::force`): each cycle, before the
//!   hierarchy's update, the reading is filtered (30 Hz first-order
//!   low-pass on the sensor's stamps), its torque moved to the task's
//!   controlled point, and written as the goal's measured force. A state
//!   without the reading, a reading over 20 ms older than its state, a
//!   non-finite one or one older than the last used is a fault: the task
//!   holds where it is under the PD law, the fault is reported once as a
//!   `sensor` event, and a later goal with a `force` re-arms the law.
//! - The torque is moved from the sensor frame's origin as placed by the
//!   last cycle's kinematics: one cycle of motion, below a millimetre.
//!
//! Nothing here allocates in the loop: readings are fixed-size and
//! bindings are built with their hierarchy, off the loop.

use strata_behaviours::BehaviourSpecExt;
use strata_control::{Controller, ForceBinding, SensorFault, WrenchFilterSettings, WrenchReading};
use strata_model::spatial::Vec3;
use strata_model::{FrameId, Model, RobotSensors};
use strata_schemas::{BehaviourSpec, ContactForceMsg, WireError, WrenchAxes};

use super::messages::StateSample;
use crate::error::ControllerError;

/// Most force sensors a robot may have (fixed buffers of the loop). A
/// robot folder naming more is refused at load
/// ([`ControllerError::TooManySensors`]).
pub const MAX_FORCE_SENSORS: usize = 8;

/// One force sensor's reading, fixed size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WrenchSample {
    /// When it was measured (s, robot clock).
    pub stamp: f64,
    /// Force then torque of the environment on the robot (N, N m), the
    /// torque about the sensor frame's origin.
    pub wrench: [f64; 6],
    /// Whether `wrench` is in the sensor frame's axes (else world axes).
    pub local: bool,
}

/// The robot's force sensors: names and frames, in `sensors.json` order.
#[derive(Clone, Debug, Default)]
pub(crate) struct SensorTable {
    sensors: RobotSensors,
    frames: Vec<FrameId>,
}

impl SensorTable {
    /// The sensors of `sensors.json`, their frames found in `model`.
    pub fn new(model: &Model, sensors: RobotSensors) -> Result<Self, ControllerError> {
        if sensors.force_sensors.len() > MAX_FORCE_SENSORS {
            return Err(ControllerError::TooManySensors {
                count: sensors.force_sensors.len(),
                max: MAX_FORCE_SENSORS,
            });
        }
        let frames = sensors
            .force_sensors
            .iter()
            .map(|s| {
                model
                    .frame_id(&s.frame)
                    .ok_or_else(|| ControllerError::UnknownSensorFrame {
                        sensor: s.name.clone(),
                        frame: s.frame.clone(),
                    })
            })
            .collect::<Result<_, _>>()?;
        Ok(SensorTable { sensors, frames })
    }

    /// Sensor `i`'s name.
    fn name(&self, i: usize) -> &str {
        &self.sensors.force_sensors[i].name
    }

    /// Puts into `sample` the readings of the robot's sensors found in a
    /// state's `contact_forces` (by name; other entries, the soles, are not
    /// the loop's); a sensor without an entry has no reading.
    pub fn read(&self, sample: &mut StateSample, stamp: f64, forces: &[ContactForceMsg]) {
        for (i, slot) in sample.wrenches.iter_mut().enumerate() {
            *slot = (i < self.frames.len())
                .then(|| forces.iter().find(|c| c.name == self.name(i)))
                .flatten()
                .map(|c| WrenchSample {
                    stamp: c.stamp.unwrap_or(stamp),
                    wrench: c.wrench,
                    local: c.axes == WrenchAxes::Sensor,
                });
        }
    }

    /// The readings of `sample` as a state's `contact_forces`.
    pub fn contact_forces(&self, sample: &StateSample) -> Vec<ContactForceMsg> {
        (0..self.frames.len())
            .filter_map(|i| {
                sample.wrenches[i].map(|w| ContactForceMsg {
                    axes: if w.local {
                        WrenchAxes::Sensor
                    } else {
                        WrenchAxes::World
                    },
                    name: self.name(i).to_string(),
                    wrench: w.wrench,
                    stamp: (w.stamp != sample.stamp).then_some(w.stamp),
                })
            })
            .collect()
    }

    /// The bindings of the primitives of `spec` that name a sensor, to
    /// `controller` built from it.
    pub fn bindings(
        &self,
        spec: &BehaviourSpec,
        controller: &Controller,
    ) -> Result<Vec<Bound>, WireError> {
        strata_behaviours::sensor_uses(spec, &self.sensors)?
            .into_iter()
            .map(|u| {
                let binding = ForceBinding::new(
                    controller,
                    &u.primitive,
                    self.name(u.sensor),
                    WrenchFilterSettings::default(),
                )
                .map_err(|e| spec.locate(&e))?;
                let index = controller
                    .primitives()
                    .iter()
                    .position(|p| p.name == u.primitive)
                    .unwrap_or_default();
                Ok(Bound {
                    binding,
                    index,
                    sensor: u.sensor,
                    frame: self.frames[u.sensor],
                })
            })
            .collect()
    }
}

/// A task of a hierarchy bound to a force sensor.
#[derive(Clone, Debug)]
pub(crate) struct Bound {
    binding: ForceBinding,
    /// The primitive's index in the hierarchy.
    pub index: usize,
    /// The sensor's index in the [`SensorTable`].
    sensor: usize,
    /// The sensor's frame.
    frame: FrameId,
}

impl Bound {
    /// Feeds this cycle's reading (from `state`, at its stamp) to the task
    /// of `controller`; the fault on the cycle it falls back.
    pub fn sense(
        &mut self,
        controller: &mut Controller,
        state: &StateSample,
    ) -> Option<SensorFault> {
        let sensor = controller.data().world_from_frame[self.frame.0];
        let reading = state.wrenches[self.sensor].map(|w| {
            let [fx, fy, fz, mx, my, mz] = w.wrench;
            let (mut f, mut m) = (Vec3::new(fx, fy, fz), Vec3::new(mx, my, mz));
            if w.local {
                (f, m) = (sensor.rotation.mul_vec(&f), sensor.rotation.mul_vec(&m));
            }
            let ([fx, fy, fz], [mx, my, mz]) = (f.0, m.0);
            WrenchReading {
                stamp: w.stamp,
                wrench: [fx, fy, fz, mx, my, mz],
                point: sensor.translation.0,
            }
        });
        // The goal is the binding's own, of the hierarchy's kind: never refused.
        self.binding
            .apply(controller, state.stamp, reading.as_ref())
            .ok()
            .flatten()
    }

    /// A goal with a force arrived: the law that fell back is restored.
    pub fn rearm(&mut self, controller: &mut Controller) {
        if self.binding.fault().is_some() {
            let _ = self.binding.rearm(controller);
        }
    }

    /// The filtered wrench the task read last (environment on robot, at its
    /// controlled point).
    pub fn measured(&self) -> [f64; 6] {
        self.binding.measured()
    }
}
