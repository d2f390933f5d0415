//! Force-torque sensors: which bodies each one carries, and the wrench of
//! the external forces on them.

use strata_model::spatial::Vec3;

use super::{Against, MAX_PUSHES, Simulator};
use crate::error::SimError;
use crate::sensors::SensorWrench;
use strata_model::ForceSensor;

/// The force sensors as placed on the plant.
#[derive(Clone, Debug, Default)]
pub(super) struct ForceSensors {
    names: Vec<String>,
    /// Body of each sensor and its frame's origin in that body.
    mounts: Vec<(usize, Vec3)>,
    /// `distal[s * nb + b]`: body `b` is sensor `s`'s body or a descendant.
    distal: Vec<bool>,
    nb: usize,
}

impl ForceSensors {
    fn carries(&self, sensor: usize, body: usize) -> bool {
        self.distal[sensor * self.nb + body]
    }
}

impl Simulator {
    /// Mounts force-torque sensors (replacing any before) and sizes their
    /// measurements ([`crate::Sensors::wrenches`], in this order). Each
    /// measures, from the next step on, the wrench of the external forces
    /// on the body its frame is fixed to and on that body's descendants:
    /// pushes, and contacts with the ground, the obstacles and the robot's
    /// other links (a contact between two carried links is internal and
    /// cancels). The weight and inertia of the carried links are not in it.
    /// Resets the sensor history, as [`Simulator::set_state`] does.
    pub fn set_force_sensors(&mut self, sensors: &[ForceSensor]) -> Result<(), SimError> {
        let nb = self.model.bodies.len();
        let mut placed = ForceSensors {
            nb,
            ..ForceSensors::default()
        };
        for s in sensors {
            let unknown = || SimError::UnknownLink {
                name: format!("{} (force sensor {})", s.frame, s.name),
            };
            let f = self.model.frame_id(&s.frame).ok_or_else(unknown)?;
            let frame = &self.model.frames[f.0];
            let body = frame.body.ok_or_else(unknown)?.0;
            let origin = frame.body_from_frame.act_point(&Vec3::ZERO);
            placed.names.push(s.name.clone());
            placed.mounts.push((body, origin));
            // Bodies are ordered parent first: one forward pass marks the subtree.
            let start = placed.distal.len();
            placed.distal.resize(start + nb, false);
            for b in 0..nb {
                let carried = b == body
                    || self.model.bodies[b]
                        .parent
                        .is_some_and(|p| placed.distal[start + p.0]);
                placed.distal[start + b] = carried;
            }
        }
        let n = placed.names.len();
        self.force_sensors = placed;
        self.truth.wrenches = vec![SensorWrench::default(); n];
        for slot in self.ring.iter_mut().chain(&mut self.measured) {
            slot.wrenches = vec![SensorWrench::default(); n];
        }
        let (q, v) = (self.q.clone(), self.v.clone());
        self.set_state(&q, &v)
    }

    /// Names of the force sensors, in the order of [`crate::Sensors::wrenches`].
    pub fn force_sensor_names(&self) -> &[String] {
        &self.force_sensors.names
    }

    /// Index of a force sensor in [`crate::Sensors::wrenches`].
    pub fn force_sensor_index(&self, name: &str) -> Option<usize> {
        self.force_sensors.names.iter().position(|n| n == name)
    }

    /// The true wrench of every force sensor over the step that starts at
    /// time `t`: the pushes acting then and the contact forces just solved,
    /// at the configuration of the step's start (where the contacts and the
    /// pushes were evaluated).
    pub(super) fn measure_wrenches(&mut self, t: f64) {
        let eps = 1e-6 * self.config.dt;
        for (s, &(body, origin)) in self.force_sensors.mounts.iter().enumerate() {
            let point = self.data.world_from_body[body].act_point(&origin);
            let (mut force, mut torque) = (Vec3::ZERO, Vec3::ZERO);
            let mut add = |at: Vec3, f: Vec3, m: Vec3| {
                force += f;
                torque += (at - point).cross(&f) + m;
            };
            for p in &self.pushes[..MAX_PUSHES] {
                if p.active
                    && t + eps >= p.start
                    && t + eps < p.end
                    && self.force_sensors.carries(s, p.body)
                {
                    let at = self.data.world_from_body[p.body].act_point(&p.local_point);
                    add(at, p.force, p.torque);
                }
            }
            for c in &self.contacts {
                let f = Vec3(c.force);
                let on_other = match c.against {
                    Against::Capsule(j) => self
                        .capsules
                        .iter()
                        .find(|k| k.index == j)
                        .is_some_and(|k| self.force_sensors.carries(s, k.body)),
                    _ => false,
                };
                let on_this = self.force_sensors.carries(s, c.body.0);
                if on_this && !on_other {
                    add(Vec3(c.point), f, Vec3::ZERO);
                } else if on_other && !on_this {
                    add(Vec3(c.point), -f, Vec3::ZERO);
                }
            }
            self.truth.wrenches[s] = SensorWrench {
                force: force.0,
                torque: torque.0,
                point: point.0,
            };
        }
    }
}
