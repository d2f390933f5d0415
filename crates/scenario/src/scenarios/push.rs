//! `push`: a push on the torso link ([`crate::Dimensions::torso`]) while
//! standing under `stand`; the balance task brings the centre of mass back
//! without a step. The push is [`PUSH_FRACTION`] of the robot's weight (80 N
//! on JVRC-1's 612 N) for 0.1 s.

use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;
use crate::rig::Rig;

/// The push (world `+x`) as a fraction of the robot's weight `m g`.
const PUSH_FRACTION: f64 = 0.13;
/// How long the push lasts (s).
pub(crate) const PUSH_DURATION: f64 = 0.1;
/// Recovered: CoM back within this distance of its start (m).
const RECOVERED_WITHIN: f64 = 0.005;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let run = Run::new("push", options, "stand", World::default())?;
    if run.rig.z0.is_none() {
        return Err(run.unsupported("feet to stand on (a floating base)"));
    }
    let recovery = run.seconds(3.4, 1.4);
    recover(run, PUSH_FRACTION, 0.5, recovery)
}

/// Stands until `at`, pushes the torso link forward (world `+x`) with
/// `fraction` of the robot's weight for [`PUSH_DURATION`], and checks that
/// the CoM is back within [`RECOVERED_WITHIN`] of its start `recovery`
/// seconds after the push (what `push` and `stand` share). With
/// `--estimate-base`, the estimate's drift over the standing: its position
/// error at `at` (horizontal, vertical) and the largest until then.
pub(crate) fn recover(mut run: Run, fraction: f64, at: f64, recovery: f64) -> Outcome {
    let link = run.torso()?;
    let force = [fraction * run.rig.dims.weight, 0.0, 0.0];
    run.rig
        .sim
        .schedule_push(&link, force, [0.0; 3], None, at, PUSH_DURATION)?;
    run.panels = vec![
        Panel::new("CoM offset from its start", "m", &["x", "y"]),
        Panel::new("base height change", "m", &["z - z0"]),
        Panel::new(
            "support feasibility margin",
            "-",
            &["left_foot", "right_foot"],
        ),
    ];
    let com0 = run.rig.com0;
    let z0 = run.rig.z0.unwrap_or_default();
    let plot = |rig: &Rig, panels: &mut [Panel]| {
        let t = rig.time();
        let c = rig.com() - com0;
        panels[0].push(t, &[c.x(), c.y()]);
        panels[1].push(t, &[rig.base_height().unwrap_or(z0) - z0]);
        panels[2].push(t, &[rig.margin("left_foot"), rig.margin("right_foot")]);
    };
    run.watch(at, plot)?;
    let before = run.rig.com() - com0;
    let standing_drift = run.rig.max_com_excursion;
    if let Some(e) = &run.rig.estimation {
        let errors = e.errors;
        let s = &mut run.summary;
        s.figure("estimate_drift_after", at);
        s.figure("estimate_drift_horizontal", errors.horizontal);
        s.figure("estimate_drift_vertical", errors.vertical);
        s.figure("estimate_max_drift_horizontal", errors.horizontal_max);
        s.figure("estimate_max_drift_vertical", errors.height_max);
    }
    run.watch(at + PUSH_DURATION + recovery, plot)?;
    let offset = run.rig.com() - com0;
    let final_offset = offset.x().hypot(offset.y());
    let s = &mut run.summary;
    s.final_task_error = Some(final_offset);
    s.figure("push_link", &link);
    s.figure("push_force", force);
    s.figure("push_duration", PUSH_DURATION);
    s.figure("push_impulse", force[0] * PUSH_DURATION);
    s.figure("com_offset_before_push", before.x().hypot(before.y()));
    s.figure("com_excursion_while_standing", standing_drift);
    s.figure("recovered_com_offset", final_offset);
    s.check(
        "recovered",
        final_offset < RECOVERED_WITHIN,
        format!(
            "CoM {:.2} mm from its start {recovery:.1} s after a {:.0} N push",
            1e3 * final_offset,
            force[0]
        ),
    );
    Ok(run.finish())
}
