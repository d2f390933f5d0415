//! # strata-scenario
//!
//! Scripted scenarios of the paper's behaviours on a simulated robot
//! (JVRC-1 by default, or any robot folder, such as one `strata-import`
//! wrote): the `strata-control` hierarchy of one of its behaviours
//! (`robots/<robot>/behaviours/*.json`) in closed loop with `strata-sim`
//! (floating or fixed base, PGS contacts), headless, synchronous and faster
//! than real time. Each run returns a [`ScenarioSummary`] (JSON via serde, text via
//! `Display`) and, given an output folder, writes `<scenario>.json` and a
//! PNG plot `<scenario>.png` beside it.
//!
//! | scenario | behaviour | what it shows |
//! |---|---|---|
//! | `stand` | `stand` | standing still, then a push of 10 % of the weight at the torso: sink, slip, recovery (an arm: held still, no push) |
//! | `reach` | `reach` | a hand step of 10 % of the arm length, then two more targets: error, settling time, feasibility at rest |
//! | `joint_limits` | `reach` | paper Fig. 7: a target out of reach; limits hold, the flag drops, feasible directions converge |
//! | `obstacle` | `reach` | paper Fig. 8: a sphere approaches the forearm while the hand tracks a circle |
//! | `wall` | `reach_beyond_wall` | paper Fig. 10: a target behind a wall; clearance, hand error, balance |
//! | `push` | `stand` | a push of 13 % of the weight on the torso; recovery without a step |
//! | `self_collision` | `reach` | both hands commanded across each other; capsule distances |
//! | `effective_inertia` | `reach` | paper Fig. 5: the hand's `Lambda` and `Lambda*` along a reach |
//! | `impedance` | `reach`, hand under the impedance law | Eq. 10-11: a 10 N push on the hand held at stiffness K; deflection against F/K (from the wrist force sensor), return after release, balance |
//! | `drill` | `drill` | paper Sec. II-A, Eq. 13: the tool presses a wall with 20 N (hybrid, from the wrist force sensor) while its tip follows a 4 cm square; delivered force against goal, tangential error, slip |
//!
//! ## Sized to the robot
//! Targets, obstacles and pushes come from the robot's [`Dimensions`]: its
//! arm length `L` (distances written for JVRC-1 are scaled by
//! `L /` [`JVRC1_ARM_LENGTH`], so JVRC-1 keeps its numbers), its weight
//! (pushes), its torso link (the pushed link) and its hand primitive
//! (`right_hand`, else `hand`, else `left_hand`). A scenario that needs
//! what the robot lacks (a behaviour file, feet, a second hand) is a
//! [`ScenarioError::Unsupported`] naming the scenario, the robot and what
//! is missing.
//!
//! ## The loop
//! One control cycle per simulator step (1 ms): the controller reads the
//! simulated sensors (`Simulator::sensors`) and its torques drive the next
//! step. The robot starts at rest on the ground in the collision file's
//! standing posture (`Simulator::stand`; a fixed base at rest in it); unset
//! task goals hold the first cycle's state. Obstacles of a behaviour are also rigid bodies of the
//! simulated world.
//!
//! ## Common figures
//! `fell` (base below half its start height, or a non-foot geometry on the
//! ground; never for a fixed base), `max_joint_limit_violation` (over the
//! joints the behaviour's joint-limit constraint guards), `max_foot_slip`,
//! `max_sink` (deepest sole corner below the ground; null for a fixed
//! base), `max_com_excursion`, `sim_seconds`, and `real_time_factor`,
//! `control_cycle_median_us` and `control_cycle_p99_us` (`Controller::update`
//! alone; wall clock, not reproducible) are measured in every scenario, and the robot's
//! dimensions are written as `arm_length`, `hip_height`, `foot_size`,
//! `weight`, `torso_link`, `hand` and `shoulder`; every scenario also checks
//! that the robot did not fall and the limits held, and on a floating base
//! that the feet did not slip (< 5 mm) and the soles did not sink (< 1 mm).
//!
//! ## On the estimated base (`--estimate-base`, issue 18)
//! With [`ScenarioOptions::estimate_base`] the simulator has hardware's
//! sensors (noise, biases, a 2-step delay; seeded) and the controller runs
//! on the base `strata-estimate` makes of the joints, the base IMU and the
//! soles' forces in their own axes (its closed-loop settings, as `strata
//! controller --estimate-base`), not on the simulator's. Every measurement
//! above stays on the truth (the hand's error is the true hand's). The
//! summary adds `estimate_samples`, `estimate_orientation_rms_deg`,
//! `estimate_height_max_error` (m), `estimate_velocity_rms_error` (m/s, base
//! linear velocity), `estimate_horizontal_max_error` (m),
//! `estimate_degraded_samples`, `estimate_refused_samples` and
//! `estimate_held_cycles` (cycles without a new estimate, which hold the
//! last torques), with the checks of the targets: orientation
//! within 0.5 deg RMS, height within 5 mm, velocity within 2 cm/s RMS.
//! `stand` and `push` add the drift over the standing before the push
//! (`estimate_drift_after` s; `estimate_drift_horizontal`,
//! `estimate_drift_vertical` at its end, `estimate_max_drift_horizontal`,
//! `estimate_max_drift_vertical` until then); `stand`'s standing lasts
//! [`ScenarioOptions::stand_duration`] (`--duration`) when given. A fixed
//! base has nothing to estimate: [`ScenarioError::Unsupported`].
//!
//! ## Per-sample hook
//! [`ScenarioOptions::recorder`] receives a [`Sample`] every cycle: time,
//! `q`, task goals and positions, constraint distances and activity, obstacles, planned and measured support
//! forces, and the effective masses `Lambda`, `Lambda*` of the operational
//! tasks.
//!
//! ## Cycle tap
//! [`ScenarioOptions::tap`] receives the controller's side of the run (a
//! [`CycleTap`]): the behaviour it was built from, then every cycle the
//! inputs it took ([`ScenarioInput`], in their wire form: goals and
//! obstacles go through the same conversion as on the service's keys), the
//! state it ran on and the controller after the cycle. `strata scenario
//! --record` writes it to an MCAP file that `strata replay` replays.
//!
//! ## Limits
//! - `self_collision` needs both hands and capsules named as JVRC-1's
//!   (`right_hand`, `left_forearm`, ...); `wall` needs a
//!   `reach_beyond_wall` behaviour; `push` needs feet; `impedance` and
//!   `drill` need a `right_wrist` force sensor (`sensors.json`), and
//!   `drill` JVRC-1's right arm and a `drill` behaviour with a `tool` task.
//! - `drill` switches its tool task's law at contact and at the withdrawal
//!   (`Controller::set_law`), and a sensor's fallback switches a hybrid task
//!   to PD; the cycle tap carries goals (measured forces among them) and
//!   obstacles, not laws, so a recorded `drill` does not replay bit for bit
//!   past its contact.
//! - Text in the plot needs a TrueType font found at run time; without one
//!   the plot is drawn without text.
#![warn(missing_docs)]

mod dimensions;
mod error;
mod estimation;
mod options;
mod plot;
mod record;
mod rig;
mod robot;
mod scenarios;
mod summary;
mod tap;

use std::path::Path;

pub use dimensions::{Dimensions, HAND_PRIMITIVES, JVRC1_ARM_LENGTH};
pub use error::ScenarioError;
pub use options::{Length, ScenarioOptions, SharedRecorder, SharedTap};
pub use record::{
    ConstraintSample, EffectiveMassSample, Recorder, Sample, SupportSample, TaskSample,
};
pub use robot::{ROBOT, Robot};
pub use summary::{Check, ScenarioSummary};
pub use tap::{CycleTap, ScenarioInput, TapCycle, TapStart};

use plot::Panel;

type Script = fn(&ScenarioOptions) -> Result<(ScenarioSummary, Vec<Panel>), ScenarioError>;

const SCENARIOS: [(&str, Script); 10] = [
    ("stand", scenarios::stand::run),
    ("reach", scenarios::reach::run),
    ("joint_limits", scenarios::joint_limits::run),
    ("obstacle", scenarios::obstacle::run),
    ("wall", scenarios::wall::run),
    ("push", scenarios::push::run),
    ("self_collision", scenarios::self_collision::run),
    ("effective_inertia", scenarios::effective_inertia::run),
    ("impedance", scenarios::impedance::run),
    ("drill", scenarios::drill::run),
];

const NAMES: [&str; 10] = [
    "stand",
    "reach",
    "joint_limits",
    "obstacle",
    "wall",
    "push",
    "self_collision",
    "effective_inertia",
    "impedance",
    "drill",
];

/// The scenario names, in the order of the table above.
pub fn list() -> &'static [&'static str] {
    &NAMES
}

/// Runs scenario `name`. With [`ScenarioOptions::output_dir`] set, writes
/// `<name>.json` (the summary) and `<name>.png` (the plot) there.
pub fn run(name: &str, options: &ScenarioOptions) -> Result<ScenarioSummary, ScenarioError> {
    let script = SCENARIOS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| *s)
        .ok_or_else(|| ScenarioError::UnknownScenario {
            name: name.to_string(),
            known: NAMES.join(", "),
        })?;
    let (mut summary, panels) = script(options)?;
    if let Some(dir) = &options.output_dir {
        write_outputs(dir, &mut summary, &panels, options.font.as_deref())?;
    }
    Ok(summary)
}

fn write_outputs(
    dir: &Path,
    summary: &mut ScenarioSummary,
    panels: &[Panel],
    font: Option<&Path>,
) -> Result<(), ScenarioError> {
    let output = |path: &Path, message: String| ScenarioError::Output {
        path: path.to_path_buf(),
        message,
    };
    std::fs::create_dir_all(dir).map_err(|e| output(dir, e.to_string()))?;
    let png = dir.join(format!("{}.png", summary.scenario));
    let title = format!("strata scenario {}", summary.scenario);
    plot::write(&png, &title, panels, font).map_err(|m| output(&png, m))?;
    summary.plot = Some(png.display().to_string());
    let json = dir.join(format!("{}.json", summary.scenario));
    let text = serde_json::to_string_pretty(summary).map_err(|e| output(&json, e.to_string()))?;
    std::fs::write(&json, text + "\n").map_err(|e| output(&json, e.to_string()))?;
    Ok(())
}
