//! A hierarchy built off the loop, with what the loop needs besides it:
//! names to address its primitives without allocating, how to hold each
//! task where it is (the goal watchdog), the goal-stream bookkeeping, and
//! the tasks bound to force sensors.

use std::sync::Arc;

use strata_control::{
    Controller, Goal, MAX_OBSTACLES, PrimitiveKind, SensorFault, Shape, Switched,
};
use strata_model::FrameId;
use strata_model::spatial::Vec3;

use super::messages::{HeldGoal, NO_SEQ, StateSample};
use super::sensing::Bound;
use super::slots::Slots;

/// How a primitive holds its current position.
#[derive(Clone, Copy, Debug)]
enum Hold {
    /// Nothing to hold (supports, constraints, postures).
    None,
    /// A frame point and/or orientation.
    Frame {
        frame: FrameId,
        offset: Vec3,
        position: bool,
        orientation: bool,
    },
    /// The centre of mass.
    Com,
}

/// A hierarchy ready to be swapped in.
#[derive(Debug)]
pub struct Built {
    pub(crate) generation: u64,
    pub(crate) controller: Controller,
    pub(crate) names: Vec<String>,
    holds: Vec<Hold>,
    /// A `continuous` goal stream is live for the primitive.
    pub(crate) continuous: Vec<bool>,
    /// Loop time of its last goal (s).
    pub(crate) last_goal: Vec<f64>,
    /// Its primitives' latest-value goal and gains slots, shared with the host.
    pub(crate) slots: Arc<Slots>,
    /// The host's number of the behaviour input that brought it
    /// ([`NO_SEQ`] for the first behaviour).
    pub(crate) seq: u64,
    /// Whether the host has been told the goals of its first cycle.
    pub(crate) announced: bool,
    /// Its tasks that read a force sensor.
    sensing: Vec<Bound>,
}

impl Switched for Built {
    fn controller(&self) -> &Controller {
        &self.controller
    }
    fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }
}

impl Built {
    /// Wraps `controller` (off the loop), its tasks bound to force sensors
    /// by `sensing`. Its obstacle buffers are grown to `MAX_OBSTACLES`
    /// here, so that obstacle updates in the loop never allocate; its
    /// obstacles are then empty. Its slots are new and empty.
    pub(crate) fn new(generation: u64, mut controller: Controller, sensing: Vec<Bound>) -> Self {
        let full = [Shape::Sphere {
            center: Vec3::ZERO,
            radius: 0.0,
        }; MAX_OBSTACLES];
        let _ = controller.set_obstacles(&full, &[]);
        let _ = controller.set_obstacles(&[], &[]);
        let model = controller.model();
        let holds = controller
            .primitives()
            .iter()
            .map(|p| match &p.kind {
                PrimitiveKind::Position { frame, offset, .. } => {
                    frame_hold(model, frame, *offset, true, false)
                }
                PrimitiveKind::Orientation { frame, .. } => {
                    frame_hold(model, frame, [0.0; 3], false, true)
                }
                PrimitiveKind::Pose { frame, offset, .. } => {
                    frame_hold(model, frame, *offset, true, true)
                }
                PrimitiveKind::CenterOfMass { .. } => Hold::Com,
                _ => Hold::None,
            })
            .collect();
        let n = controller.primitives().len();
        Built {
            generation,
            names: controller
                .primitives()
                .iter()
                .map(|p| p.name.clone())
                .collect(),
            controller,
            holds,
            continuous: vec![false; n],
            last_goal: vec![0.0; n],
            slots: Arc::new(Slots::new(n)),
            seq: NO_SEQ,
            announced: false,
            sensing,
        }
    }

    /// Feeds this cycle's force readings of `state` to the tasks bound to
    /// sensors, before the update; calls `fault` with the primitive's
    /// index, the fault and the goal it now holds, for each task that falls
    /// back this cycle. Allocation-free.
    pub(crate) fn sense(
        &mut self,
        state: &StateSample,
        mut fault: impl FnMut(usize, SensorFault, Option<HeldGoal>),
    ) {
        for bound in &mut self.sensing {
            if let Some(f) = bound.sense(&mut self.controller, state) {
                let held =
                    HeldGoal::of(&self.controller.primitives()[bound.index]).map(|h| HeldGoal {
                        force: Some([0.0; 6]),
                        ..h
                    });
                fault(bound.index, f, held);
            }
        }
    }

    /// A goal with a force for primitive `index` arrived: if it reads a
    /// sensor and fell back, its law is restored.
    pub(crate) fn rearm(&mut self, index: usize) {
        for bound in self.sensing.iter_mut().filter(|b| b.index == index) {
            bound.rearm(&mut self.controller);
        }
    }

    /// The filtered wrench primitive `index` reads, if it reads a sensor.
    pub(crate) fn measured(&self, index: usize) -> Option<[f64; 6]> {
        self.sensing
            .iter()
            .find(|b| b.index == index)
            .map(Bound::measured)
    }

    /// Holds primitive `index` at its position and orientation of the last
    /// cycle, at rest. Allocation-free; false when it has nothing to hold.
    pub(crate) fn hold(&mut self, index: usize) -> bool {
        let d = self.controller.data();
        let goal = match self.holds[index] {
            Hold::None => return false,
            Hold::Frame {
                frame,
                offset,
                position,
                orientation,
            } => {
                let o = d.world_from_frame[frame.0];
                Goal {
                    position: position.then(|| o.act_point(&offset).0),
                    orientation: orientation.then(|| o.rotation.to_quaternion()),
                    velocity: Some([0.0; 6]),
                    ..Goal::default()
                }
            }
            Hold::Com => Goal {
                position: Some(d.com.0),
                velocity: Some([0.0; 6]),
                ..Goal::default()
            },
        };
        self.controller.set_goal(&self.names[index], &goal).is_ok()
    }
}

fn frame_hold(
    model: &strata_model::Model,
    frame: &str,
    offset: [f64; 3],
    position: bool,
    orientation: bool,
) -> Hold {
    match model.frame_id(frame) {
        Some(frame) => Hold::Frame {
            frame,
            offset: Vec3(offset),
            position,
            orientation,
        },
        None => Hold::None,
    }
}
