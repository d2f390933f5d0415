//! `push`: a push on the torso while standing under `stand`; the balance
//! task brings the centre of mass back without a step.

use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// The pushed link (the torso).
const LINK: &str = "WAIST_R_S";
/// The push: force (N, world) and duration (s).
const PUSH: ([f64; 3], f64) = ([80.0, 0.0, 0.0], 0.1);
/// Recovered: CoM back within this distance of its start (m).
const RECOVERED_WITHIN: f64 = 0.005;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("push", options, "stand", World::default())?;
    let before = 0.5;
    let after = run.seconds(3.5, 1.5);
    run.panels = vec![
        Panel::new("CoM offset from its start", "m", &["x", "y"]),
        Panel::new("base height change", "m", &["z - z0"]),
        Panel::new(
            "support feasibility margin",
            "-",
            &["left_foot", "right_foot"],
        ),
    ];
    let (force, duration) = PUSH;
    run.rig
        .sim
        .schedule_push(LINK, force, [0.0; 3], None, before, duration)?;
    let com0 = run.rig.com0;
    let z0 = run.rig.z0;
    run.watch(before + after, |rig, panels| {
        let t = rig.time();
        let c = rig.com() - com0;
        panels[0].push(t, &[c.x(), c.y()]);
        panels[1].push(t, &[rig.sim.q()[2] - z0]);
        panels[2].push(t, &[rig.margin("left_foot"), rig.margin("right_foot")]);
    })?;
    let offset = run.rig.com() - com0;
    let final_offset = offset.x().hypot(offset.y());
    let s = &mut run.summary;
    s.final_task_error = Some(final_offset);
    s.figure("push_force", force);
    s.figure("push_duration", duration);
    s.figure("push_impulse", force[0].hypot(force[1]) * duration);
    s.check(
        "recovered",
        final_offset < RECOVERED_WITHIN,
        format!("CoM {:.2} mm from its start at the end", 1e3 * final_offset),
    );
    Ok(run.finish())
}
