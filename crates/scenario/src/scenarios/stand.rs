//! `stand`: the `stand` behaviour holding the robot still, then a push.
//!
//! A floating-base robot stands for [`Run::seconds`]`(10, 3)` s (or
//! [`ScenarioOptions::stand_duration`], `--duration`), is pushed
//! forward (world `+x`) at its torso link ([`crate::Dimensions::torso`])
//! with [`PUSH_FRACTION`] of its weight for [`PUSH_DURATION`], and is given
//! `(3, 1.5)` s to recover ([`push::recover`]): the CoM must come back
//! within 5 mm of its start, the soles neither slip nor sink.
//!
//! A fixed-base robot (an arm) has nothing to push it over: it holds its
//! posture for the same total time with no push, and the figure is the
//! hand's drift from its start, which must stay below [`HELD_WITHIN`].

use strata_sim::World;

use super::push::{self, PUSH_DURATION};
use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// The push, as a fraction of the robot's weight `m g`.
const PUSH_FRACTION: f64 = 0.1;
/// Held still: a fixed-base hand within this distance of its start (m).
const HELD_WITHIN: f64 = 0.001;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let run = Run::new("stand", options, "stand", World::default())?;
    let standing = options
        .stand_duration
        .unwrap_or_else(|| run.seconds(10.0, 3.0));
    let recovery = run.seconds(3.0, 1.5);
    if run.rig.z0.is_none() {
        return held(run, standing + PUSH_DURATION + recovery);
    }
    push::recover(run, PUSH_FRACTION, standing, recovery)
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
