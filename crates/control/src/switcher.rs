//! Swapping one hierarchy for another between cycles without a torque step.

use crate::error::CycleError;
use crate::hierarchy::Controller;

/// Runs the current hierarchy and, after [`Switcher::switch_to`], the next
/// one beside it, mixing their torques with a smooth weight that goes from 0
/// to 1 over `blend_time`; then the next one becomes current and the old one
/// waits in [`Switcher::take_retired`] to be dropped off the real-time loop.
/// Nothing here allocates: controllers are moved in and out whole.
#[derive(Debug)]
pub struct Switcher {
    current: Controller,
    next: Option<Controller>,
    retired: Option<Controller>,
    alpha: f64,
    blend_time: f64,
    torque: Vec<f64>,
}

impl Switcher {
    /// Starts with `controller`; switches blend over `blend_time` seconds.
    pub fn new(controller: Controller, blend_time: f64) -> Self {
        let na = controller.model().n_actuated();
        Switcher {
            current: controller,
            next: None,
            retired: None,
            alpha: 0.0,
            blend_time: blend_time.max(0.0),
            torque: vec![0.0; na],
        }
    }
    /// The hierarchy in control (the old one until a blend completes).
    pub fn current(&self) -> &Controller {
        &self.current
    }
    /// Mutable access to the current hierarchy (goals, gains).
    pub fn current_mut(&mut self) -> &mut Controller {
        &mut self.current
    }
    /// The hierarchy blending in, if any.
    pub fn next(&self) -> Option<&Controller> {
        self.next.as_ref()
    }
    /// Whether a blend is in progress.
    pub fn switching(&self) -> bool {
        self.next.is_some()
    }
    /// Starts blending toward `next` (it must be built for the same model).
    /// Returns a controller to drop off the loop: a blend-in that was still
    /// in progress is abandoned (its torques were only partly applied; the
    /// blend restarts from the current hierarchy).
    pub fn switch_to(&mut self, next: Controller) -> Option<Controller> {
        self.alpha = 0.0;
        self.next.replace(next)
    }
    /// A controller that finished blending out, to be dropped off the loop.
    pub fn take_retired(&mut self) -> Option<Controller> {
        self.retired.take()
    }
    /// One cycle: the current hierarchy's torques, mixed with the next one's
    /// while a blend is in progress. Allocation-free.
    pub fn update(&mut self, q: &[f64], v: &[f64], dt: f64) -> Result<&[f64], CycleError> {
        let out = self.current.update(q, v, dt)?;
        self.torque.copy_from_slice(&out.torque);
        if let Some(next) = &mut self.next {
            let rate = if self.blend_time > 0.0 {
                dt / self.blend_time
            } else {
                1.0
            };
            self.alpha = (self.alpha + rate).min(1.0);
            let a = self.alpha;
            let w = a * a * (3.0 - 2.0 * a);
            let t_next = &next.update(q, v, dt)?.torque;
            for (t, n) in self.torque.iter_mut().zip(t_next) {
                *t = (1.0 - w) * *t + w * n;
            }
            if self.alpha >= 1.0
                && let Some(next) = self.next.take()
            {
                let old = core::mem::replace(&mut self.current, next);
                self.retired = Some(old);
            }
        }
        Ok(&self.torque)
    }
}
