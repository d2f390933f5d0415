//! `stand`: the `stand` behaviour holding the robot still, then a push.
//!
//! A floating-base robot stands for [`Run::seconds`]`(10, 3)` s, is pushed
//! forward (world `+x`) at its torso link ([`crate::Dimensions::torso`])
//! with [`PUSH_FRACTION`] of its weight for [`PUSH_DURATION`], and is given
//! `(3, 1.5)` s to recover: the CoM must come back within
//! [`RECOVERED_WITHIN`] of its start, the soles neither slip nor sink.
//!
//! A fixed-base robot (an arm) has nothing to push it over: it holds its
//! posture for the same total time with no push, and the figure is the
//! hand's drift from its start, which must stay below [`HELD_WITHIN`].

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// The push, as a fraction of the robot's weight `m g`.
const PUSH_FRACTION: f64 = 0.1;
/// How long the push lasts (s).
const PUSH_DURATION: f64 = 0.1;
/// Recovered: CoM back within this distance of its start (m).
const RECOVERED_WITHIN: f64 = 0.005;
/// Held still: a fixed-base hand within this distance of its start (m).
const HELD_WITHIN: f64 = 0.001;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("stand", options, "stand", World::default())?;
    let standing = run.seconds(10.0, 3.0);
    let recovery = run.seconds(3.0, 1.5);
    if run.rig.z0.is_none() {
        return held(run, standing + PUSH_DURATION + recovery);
    }
    let torso = run.torso()?;
    let force = [PUSH_FRACTION * run.rig.dims.weight, 0.0, 0.0];
    run.rig
        .sim
        .schedule_push(&torso, force, [0.0; 3], None, standing, PUSH_DURATION)?;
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
    run.watch(standing, |rig, panels| plot(rig, panels, com0, z0))?;
    let before = run.rig.com() - com0;
    let standing_drift = run.rig.max_com_excursion;
    run.watch(standing + PUSH_DURATION + recovery, |rig, panels| {
        plot(rig, panels, com0, z0)
    })?;
    let offset = run.rig.com() - com0;
    let final_offset = offset.x().hypot(offset.y());
    let s = &mut run.summary;
    s.final_task_error = Some(final_offset);
    s.figure("push_link", &torso);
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

fn plot(rig: &crate::rig::Rig, panels: &mut [Panel], com0: Vec3, z0: f64) {
    let t = rig.time();
    let c = rig.com() - com0;
    panels[0].push(t, &[c.x(), c.y()]);
    panels[1].push(t, &[rig.base_height().unwrap_or(z0) - z0]);
    panels[2].push(t, &[rig.margin("left_foot"), rig.margin("right_foot")]);
}

/// A fixed base holds its posture for `duration`: the hand's drift.
fn held(mut run: Run, duration: f64) -> Outcome {
    let frame = run.rig.dims.hand_frame.clone();
    let frame = frame.ok_or_else(|| run.unsupported("a hand task in reach"))?;
    run.panels = vec![Panel::new(
        &format!("{frame} drift from its start"),
        "m",
        &["drift"],
    )];
    let start = run.rig.frame_position(&frame);
    let mut max_drift: f64 = 0.0;
    run.until(
        duration,
        |rig| {
            max_drift = max_drift.max((rig.frame_position(&frame) - start).norm());
            Ok(())
        },
        |rig, panels| panels[0].push(rig.time(), &[(rig.frame_position(&frame) - start).norm()]),
    )?;
    let drift = max_drift.max((run.rig.frame_position(&frame) - start).norm());
    let s = &mut run.summary;
    s.final_task_error = Some((run.rig.frame_position(&frame) - start).norm());
    s.figure("push_force", None::<[f64; 3]>);
    s.figure("push_duration", None::<f64>);
    s.figure("hand_drift", drift);
    s.check(
        "held still",
        drift < HELD_WITHIN,
        format!("{frame} drifted at most {:.3} mm", 1e3 * drift),
    );
    Ok(run.finish())
}
