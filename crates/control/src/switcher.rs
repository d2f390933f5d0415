//! Swapping one hierarchy for another between cycles without a torque step.

use crate::error::CycleError;
use crate::hierarchy::Controller;
use crate::ramp::Ramp;

/// What a [`Switcher`] swaps: a [`Controller`], or a caller's type that owns
/// one beside its own bookkeeping (names, goal streams), so that the caller
/// keeps mutable access to both hierarchies while they blend.
pub trait Switched {
    /// The hierarchy.
    fn controller(&self) -> &Controller;
    /// The hierarchy, mutably (goals, gains, obstacles).
    fn controller_mut(&mut self) -> &mut Controller;
}

impl Switched for Controller {
    fn controller(&self) -> &Controller {
        self
    }
    fn controller_mut(&mut self) -> &mut Controller {
        self
    }
}

impl<T: Switched> Switched for Box<T> {
    fn controller(&self) -> &Controller {
        (**self).controller()
    }
    fn controller_mut(&mut self) -> &mut Controller {
        (**self).controller_mut()
    }
}

/// Runs the current hierarchy and, after [`Switcher::switch_to`], the next
/// one beside it, mixing their torques `Gamma = (1 - w) Gamma_current + w
/// Gamma_next` with a weight `w` that goes smoothly from 0 to 1 over
/// `blend_time` (a [`Ramp`]); then the next one becomes current and the old
/// one waits in [`Switcher::take_retired`] to be dropped off the real-time
/// loop. Nothing here allocates: hierarchies are moved in and out whole.
#[derive(Debug)]
pub struct Switcher<H: Switched = Controller> {
    current: H,
    next: Option<H>,
    retired: Option<H>,
    ramp: Ramp,
    blend_time: f64,
    torque: Vec<f64>,
}

impl<H: Switched> Switcher<H> {
    /// Starts with `hierarchy`; switches blend over `blend_time` seconds
    /// (at once when it is not positive).
    pub fn new(hierarchy: H, blend_time: f64) -> Self {
        let na = hierarchy.controller().model().n_actuated();
        Switcher {
            current: hierarchy,
            next: None,
            retired: None,
            ramp: Ramp::rising(),
            blend_time: blend_time.max(0.0),
            torque: vec![0.0; na],
        }
    }
    /// The hierarchy in control (the old one until a blend completes).
    pub fn current(&self) -> &H {
        &self.current
    }
    /// Mutable access to the current hierarchy (goals, gains).
    pub fn current_mut(&mut self) -> &mut H {
        &mut self.current
    }
    /// The hierarchy blending in, if any.
    pub fn next(&self) -> Option<&H> {
        self.next.as_ref()
    }
    /// Mutable access to the hierarchy blending in, if any: its goals must
    /// reach it while it blends.
    pub fn next_mut(&mut self) -> Option<&mut H> {
        self.next.as_mut()
    }
    /// The hierarchy that new inputs address: the one blending in, or the
    /// current one.
    pub fn target(&self) -> &H {
        self.next.as_ref().unwrap_or(&self.current)
    }
    /// Mutable access to [`Switcher::target`].
    pub fn target_mut(&mut self) -> &mut H {
        self.next.as_mut().unwrap_or(&mut self.current)
    }
    /// The current hierarchy, then the one blending in, if any.
    pub fn hierarchies(&self) -> impl Iterator<Item = &H> {
        core::iter::once(&self.current).chain(self.next.as_ref())
    }
    /// Whether a blend is in progress.
    pub fn switching(&self) -> bool {
        self.next.is_some()
    }
    /// The last cycle's blended torques `Gamma` (actuated joints).
    pub fn torque(&self) -> &[f64] {
        &self.torque
    }
    /// Starts blending toward `next` (it must be built for the same model).
    /// Returns a hierarchy to drop off the loop: a blend-in that was still
    /// in progress is abandoned (its torques were only partly applied; the
    /// blend restarts from the current hierarchy).
    pub fn switch_to(&mut self, next: H) -> Option<H> {
        self.ramp = Ramp::rising();
        self.next.replace(next)
    }
    /// A hierarchy that finished blending out, to be dropped off the loop.
    pub fn take_retired(&mut self) -> Option<H> {
        self.retired.take()
    }
    /// One cycle: the current hierarchy's torques, mixed with the next one's
    /// while a blend is in progress. Allocation-free.
    pub fn update(&mut self, q: &[f64], v: &[f64], dt: f64) -> Result<&[f64], CycleError> {
        let out = self.current.controller_mut().update(q, v, dt)?;
        self.torque.copy_from_slice(&out.torque);
        if let Some(next) = &mut self.next {
            self.ramp.step(dt, self.blend_time);
            let w = self.ramp.weight();
            let t_next = &next.controller_mut().update(q, v, dt)?.torque;
            for (t, n) in self.torque.iter_mut().zip(t_next) {
                *t = (1.0 - w) * *t + w * n;
            }
            if self.ramp.is_on()
                && let Some(next) = self.next.take()
            {
                let old = core::mem::replace(&mut self.current, next);
                self.retired = Some(old);
            }
        }
        Ok(&self.torque)
    }
}
