//! The scripted scenarios, one module each, and what they share: a run of
//! the closed loop that fills the common figures and the plot panels.

pub(crate) mod drill;
pub(crate) mod effective_inertia;
pub(crate) mod impedance;
pub(crate) mod joint_limits;
pub(crate) mod obstacle;
pub(crate) mod push;
pub(crate) mod reach;
pub(crate) mod self_collision;
pub(crate) mod stand;
pub(crate) mod wall;

use strata_control::PrimitiveKind;
use strata_schemas::BehaviourSpec;
use strata_sim::{SimConfig, World};

use crate::error::ScenarioError;
use crate::estimation::{self, Estimation};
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
    /// The robot of `options` standing under `behaviour` in `world`; an
    /// [`ScenarioError::Unsupported`] when the robot has no such behaviour.
    pub fn new(
        name: &str,
        options: &ScenarioOptions,
        behaviour: &str,
        world: World,
    ) -> Result<Run, ScenarioError> {
        Run::edited(name, options, behaviour, world, |_| {})
    }

    /// [`Run::new`] with the behaviour as `edit` leaves it.
    pub fn edited(
        name: &str,
        options: &ScenarioOptions,
        behaviour: &str,
        world: World,
        edit: impl FnOnce(&mut BehaviourSpec),
    ) -> Result<Run, ScenarioError> {
        Run::configured(name, options, behaviour, world, edit, |_| {})
    }

    /// [`Run::edited`] in a simulator configured as `configure` leaves the
    /// default (sensor noise, delay).
    pub fn configured(
        name: &str,
        options: &ScenarioOptions,
        behaviour: &str,
        world: World,
        edit: impl FnOnce(&mut BehaviourSpec),
        configure: impl FnOnce(&mut SimConfig),
    ) -> Result<Run, ScenarioError> {
        let dir = options.robots_dir.join(&options.robot);
        if dir.is_dir() && !strata_behaviours::behaviour_path(&dir, behaviour).is_file() {
            return Err(unsupported(
                name,
                options,
                format!("the behaviour behaviours/{behaviour}.json"),
            ));
        }
        Ok(Run {
            rig: Rig::new(options, name, behaviour, world, edit, configure)?,
            summary: ScenarioSummary::new(name),
            panels: Vec::new(),
            length: options.length,
            cycles: 0,
        })
    }

    /// The error of a robot that lacks `missing` for this scenario.
    pub fn unsupported(&self, missing: impl Into<String>) -> ScenarioError {
        unsupported(&self.summary.scenario, self.rig.robot_options(), missing)
    }

    /// The hand primitive to move ([`crate::Dimensions::hand`]).
    pub fn hand(&self) -> Result<String, ScenarioError> {
        self.rig
            .dims
            .hand
            .clone()
            .ok_or_else(|| self.unsupported("a hand task (right_hand, hand or left_hand) in reach"))
    }

    /// The torso link ([`crate::Dimensions::torso`]).
    pub fn torso(&self) -> Result<String, ScenarioError> {
        self.rig
            .dims
            .torso
            .clone()
            .ok_or_else(|| self.unsupported("a torso orientation task in stand"))
    }

    /// The arm length ([`crate::Dimensions::arm_length`]) and the shoulder link.
    pub fn arm(&self) -> Result<(f64, String), ScenarioError> {
        let d = &self.rig.dims;
        d.arm_length
            .zip(d.shoulder.clone())
            .ok_or_else(|| self.unsupported("an arm chain from the hand's frame"))
    }

    /// The capsules the behaviour's obstacle constraint guards (the
    /// reaching arm's, hand first).
    pub fn guarded_capsules(&self) -> Result<Vec<String>, ScenarioError> {
        self.rig
            .controller
            .primitives()
            .iter()
            .find_map(|p| match &p.kind {
                PrimitiveKind::Obstacles { capsules } if !capsules.is_empty() => {
                    Some(capsules.clone())
                }
                _ => None,
            })
            .ok_or_else(|| self.unsupported("an obstacle constraint listing the arm's capsules"))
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

    /// Fills the figures every scenario shares (the robot's dimensions
    /// among them) and the common checks (did not fall, joint limits held;
    /// on a floating base, feet did not slip and soles did not sink).
    pub fn finish(mut self) -> (ScenarioSummary, Vec<Panel>) {
        let r = &self.rig;
        let s = &mut self.summary;
        s.fell = r.fell;
        s.sim_seconds = r.time();
        s.real_time_factor = r.real_time_factor();
        s.max_joint_limit_violation = Some(r.max_violation);
        s.max_foot_slip = r.max_slip;
        let d = &r.dims;
        s.figure("robot", &r.robot_options().robot);
        s.figure("arm_length", d.arm_length);
        s.figure("hip_height", d.hip_height);
        s.figure("foot_size", d.foot_size);
        s.figure("weight", d.weight);
        s.figure("torso_link", &d.torso);
        s.figure("hand", &d.hand);
        s.figure("shoulder", &d.shoulder);
        s.figure("max_com_excursion", r.max_com_excursion);
        if let Some((median, p99)) = r.cycle_time() {
            s.figure("control_cycle_median_us", median);
            s.figure("control_cycle_p99_us", p99);
        }
        let names = &r.robot.model.dof_names;
        s.figure(
            "worst_joint",
            r.worst_dof.and_then(|k| names.get(k)).cloned(),
        );
        let (Some(z0), Some(z)) = (r.z0, r.base_height()) else {
            s.figure("max_sink", None::<f64>);
            s.check("did not fall", !r.fell, "fixed base".into());
            s.check(
                "joint limits held",
                r.max_violation <= 0.0,
                format!("largest violation {:+.2e} rad", r.max_violation),
            );
            return (self.summary, self.panels);
        };
        s.figure("max_sink", r.max_sink);
        s.check(
            "did not fall",
            !r.fell,
            format!("base height {z:.3} m (start {z0:.3} m)"),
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
        s.check(
            "soles did not sink",
            r.max_sink < MAX_SINK,
            format!(
                "deepest sole corner {:.3} mm below the ground",
                1e3 * r.max_sink
            ),
        );
        if let Some(e) = &r.estimation {
            estimation_figures(s, e);
        }
        (self.summary, self.panels)
    }
}

/// `--estimate-base`: the estimate's errors against the truth over the
/// whole run, and the checks of issue 18's targets (orientation RMS,
/// largest height error, base linear velocity RMS).
fn estimation_figures(s: &mut ScenarioSummary, e: &Estimation) {
    let errors = &e.errors;
    let (orientation, height, velocity) = (
        errors.orientation_rms_deg(),
        errors.height_max,
        errors.velocity_rms(),
    );
    let compared = errors.samples > 0;
    s.figure("estimate_samples", errors.samples);
    s.figure("estimate_orientation_rms_deg", orientation);
    s.figure("estimate_height_max_error", height);
    s.figure("estimate_velocity_rms_error", velocity);
    s.figure("estimate_horizontal_max_error", errors.horizontal_max);
    s.figure("estimate_degraded_samples", e.degraded);
    s.figure("estimate_refused_samples", e.refused);
    s.figure("estimate_held_cycles", e.held);
    s.check(
        "estimated orientation within 0.5 deg RMS",
        compared && orientation < estimation::ORIENTATION_RMS_DEG,
        format!("{orientation:.3} deg RMS over {} samples", errors.samples),
    );
    s.check(
        "estimated base height within 5 mm",
        compared && height < estimation::HEIGHT_MAX,
        format!("largest error {:.2} mm", 1e3 * height),
    );
    s.check(
        "estimated base velocity within 2 cm/s RMS",
        compared && velocity < estimation::VELOCITY_RMS,
        format!("{:.2} cm/s RMS", 1e2 * velocity),
    );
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

/// Deepest a sole corner may go below the ground (m).
pub(crate) const MAX_SINK: f64 = 0.001;

/// The error of robot `options.robot` lacking `missing` for `scenario`.
fn unsupported(
    scenario: &str,
    options: &ScenarioOptions,
    missing: impl Into<String>,
) -> ScenarioError {
    ScenarioError::Unsupported {
        scenario: scenario.to_string(),
        robot: options.robot.clone(),
        missing: missing.into(),
    }
}
