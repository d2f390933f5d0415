//! The scripted scenarios, one module each, and what they share: a run of
//! the closed loop that fills the common figures and the plot panels.

pub(crate) mod effective_inertia;
pub(crate) mod joint_limits;
pub(crate) mod obstacle;
pub(crate) mod push;
pub(crate) mod reach;
pub(crate) mod self_collision;
pub(crate) mod wall;

use strata_sim::World;

use crate::error::ScenarioError;
use crate::options::{Length, ScenarioOptions};
use crate::plot::Panel;
use crate::rig::Rig;
use crate::summary::ScenarioSummary;

/// What a scenario's `run` gives: its summary and its plot panels.
pub(crate) type Outcome = Result<(ScenarioSummary, Vec<Panel>), ScenarioError>;

/// Plot samples are taken every this many control cycles.
pub(crate) const PLOT_EVERY: u64 = 10;

/// A scenario in progress: the loop, its summary and its plot.
pub(crate) struct Run {
    pub rig: Rig,
    pub summary: ScenarioSummary,
    pub panels: Vec<Panel>,
    pub length: Length,
    cycles: u64,
}

impl Run {
    pub fn new(
        name: &str,
        options: &ScenarioOptions,
        behaviour: &str,
        world: World,
    ) -> Result<Run, ScenarioError> {
        Ok(Run {
            rig: Rig::new(options, behaviour, world)?,
            summary: ScenarioSummary::new(name),
            panels: Vec::new(),
            length: options.length,
            cycles: 0,
        })
    }

    /// `full` seconds, or `short` seconds for a short run.
    pub fn seconds(&self, full: f64, short: f64) -> f64 {
        match self.length {
            Length::Full => full,
            Length::Short => short,
        }
    }

    /// Runs until `t`; `each` runs before every cycle, `plot` after every
    /// [`PLOT_EVERY`] cycles with the panels to append to.
    pub fn until(
        &mut self,
        t: f64,
        mut each: impl FnMut(&mut Rig) -> Result<(), ScenarioError>,
        mut plot: impl FnMut(&Rig, &mut [Panel]),
    ) -> Result<(), ScenarioError> {
        while self.rig.time() + 0.5 * self.rig.sim.config().dt < t {
            each(&mut self.rig)?;
            self.rig.step()?;
            self.cycles += 1;
            if self.cycles.is_multiple_of(PLOT_EVERY) {
                plot(&self.rig, &mut self.panels);
            }
        }
        Ok(())
    }

    /// Runs until `t` with nothing to do between cycles; `plot` as in
    /// [`Run::until`].
    pub fn watch(
        &mut self,
        t: f64,
        plot: impl FnMut(&Rig, &mut [Panel]),
    ) -> Result<(), ScenarioError> {
        self.until(t, |_| Ok(()), plot)
    }

    /// Fills the figures every scenario shares and the common checks (did
    /// not fall, joint limits held, feet did not slip).
    pub fn finish(mut self) -> (ScenarioSummary, Vec<Panel>) {
        let r = &self.rig;
        let s = &mut self.summary;
        s.fell = r.fell;
        s.sim_seconds = r.time();
        s.real_time_factor = r.real_time_factor();
        s.max_joint_limit_violation = Some(r.max_violation);
        s.max_foot_slip = r.max_slip;
        s.figure("max_com_excursion", r.max_com_excursion);
        let names = &r.robot.model.dof_names;
        s.figure(
            "worst_joint",
            r.worst_dof.and_then(|k| names.get(k)).cloned(),
        );
        s.check(
            "did not fall",
            !r.fell,
            format!("base height {:.3} m (start {:.3} m)", r.sim.q()[2], r.z0),
        );
        s.check(
            "joint limits held",
            r.max_violation <= 0.0,
            format!("largest violation {:+.2e} rad", r.max_violation),
        );
        s.check(
            "feet did not slip",
            r.max_slip < MAX_SLIP,
            format!("largest sole displacement {:.2} mm", 1e3 * r.max_slip),
        );
        (self.summary, self.panels)
    }
}

/// How far the clearance may dip below the safety distance (m).
pub(crate) const CLEARANCE_TOLERANCE: f64 = 0.01;

/// Records the smallest clearance and the safety distance in `s`, and
/// checks (as `name`) that the clearance stayed within
/// [`CLEARANCE_TOLERANCE`] of the safety distance.
pub(crate) fn check_clearance(
    s: &mut ScenarioSummary,
    name: &str,
    min_clearance: f64,
    safety: f64,
) {
    s.min_clearance = Some(min_clearance);
    s.safety_distance = Some(safety);
    s.check(
        name,
        min_clearance >= safety - CLEARANCE_TOLERANCE,
        format!(
            "min clearance {:.1} mm vs safety distance {:.1} mm",
            1e3 * min_clearance,
            1e3 * safety
        ),
    );
}

/// Largest sole displacement (m) a scenario tolerates.
pub(crate) const MAX_SLIP: f64 = 0.005;
