//! `reach`: three right-hand targets in turn while standing; hand error,
//! settling time, CoM excursion, fall.

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// A target is reached when the hand is within this distance (m).
pub(crate) const TOLERANCE: f64 = 0.01;

/// Target offsets from the hand's start (m, world).
const OFFSETS: [[f64; 3]; 3] = [[0.15, 0.0, 0.15], [0.2, 0.1, 0.25], [0.1, -0.1, 0.05]];

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("reach", options, "reach", World::default())?;
    let phase = run.seconds(3.0, 1.5);
    run.panels = vec![
        Panel::new("right hand error", "m", &["error", "tolerance"]),
        Panel::new("CoM excursion", "m", &["horizontal CoM offset"]),
        Panel::new("feasibility margin", "-", &["right_hand", "com"]),
    ];
    run.rig.step()?;
    let start = run.rig.position("right_hand");
    let com0 = run.rig.com0;
    let mut finals = Vec::new();
    let mut settling = Vec::new();
    let mut max_error: f64 = 0.0;
    for (k, offset) in OFFSETS.iter().enumerate() {
        let target = start + Vec3(*offset);
        run.rig.set_target("right_hand", target)?;
        let t0 = run.rig.time();
        let mut last_outside = t0;
        run.watch(t0 + phase, |rig, panels| {
            let t = rig.time();
            let e = (rig.position("right_hand") - target).norm();
            panels[0].push(t, &[e, TOLERANCE]);
            let dc = rig.position("com") - com0;
            panels[1].push(t, &[dc.x().hypot(dc.y())]);
            panels[2].push(t, &[rig.margin("right_hand"), rig.margin("com")]);
        })?;
        // Settling from the trace of this phase (1 cm band).
        let trace = &run.panels[0].series[0].points;
        for &(t, e) in trace.iter().filter(|(t, _)| *t >= t0) {
            if e >= TOLERANCE {
                last_outside = t;
            }
            max_error = max_error.max(e);
        }
        let e = (run.rig.position("right_hand") - target).norm();
        finals.push(e);
        settling.push(last_outside - t0);
        run.summary.check(
            &format!("target {} reached within 1 cm", k + 1),
            e < TOLERANCE,
            format!(
                "error {:.2} mm, settled after {:.2} s",
                1e3 * e,
                last_outside - t0
            ),
        );
    }
    let s = &mut run.summary;
    s.final_task_error = finals.last().copied();
    s.max_task_error = Some(max_error);
    s.figure("target_errors", &finals);
    s.figure("settling_times", &settling);
    s.figure(
        "targets",
        OFFSETS
            .iter()
            .map(|o| (start + Vec3(*o)).0)
            .collect::<Vec<_>>(),
    );
    Ok(run.finish())
}
