//! `reach`: three hand targets in turn while standing (the hand of
//! [`crate::Dimensions::hand`]); hand error, settling time, CoM excursion,
//! fall. The first target is a step of 10 % of the arm length `L`, forward
//! and up, which must settle within [`STEP_WITHIN`]; the other two are
//! JVRC-1's offsets scaled by `L / L_JVRC-1`. Before any target is set the
//! robot stands at rest for [`REST`], and every primitive must stay
//! feasible there.

use std::collections::BTreeSet;

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// A target is reached when the hand is within this distance (m).
pub(crate) const TOLERANCE: f64 = 0.01;

/// The first target: this fraction of the arm length from the hand's
/// start, along `(1, 0, 1) / sqrt(2)` (world: forward and up).
pub(crate) const STEP: f64 = 0.1;

/// The hand step must settle (stay within [`TOLERANCE`]) within this (s).
pub(crate) const STEP_WITHIN: f64 = 3.0;

/// At rest before the first target (s).
pub(crate) const REST: f64 = 0.1;

/// The second and third targets' offsets from the hand's start for
/// JVRC-1's right hand (m, world); scaled by `L / L_JVRC-1`, `y` mirrored
/// for a left hand.
const OFFSETS: [[f64; 3]; 2] = [[0.2, 0.1, 0.25], [0.1, -0.1, 0.05]];

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("reach", options, "reach", World::default())?;
    let hand = run.hand()?;
    let (arm_length, _) = run.arm()?;
    let phase = run.seconds(3.0, 1.5);
    run.panels = vec![
        Panel::new(&format!("{hand} error"), "m", &["error", "tolerance"]),
        Panel::new("CoM excursion", "m", &["horizontal CoM offset"]),
        Panel::new("feasibility margin", "-", &[hand.as_str(), "com"]),
    ];
    let mut infeasible_at_rest = BTreeSet::new();
    run.until(
        REST,
        |rig| {
            infeasible_at_rest.extend(rig.infeasible());
            Ok(())
        },
        |_, _| {},
    )?;
    infeasible_at_rest.extend(run.rig.infeasible());
    let start = run.rig.position(&hand);
    let com0 = run.rig.com0;
    let scale = run.rig.dims.scale();
    let mirror = if hand == "left_hand" { -1.0 } else { 1.0 };
    let step = Vec3::new(1.0, 0.0, 1.0).scale(STEP * arm_length / 2f64.sqrt());
    let mut offsets = vec![step];
    offsets.extend(
        OFFSETS
            .iter()
            .map(|[x, y, z]| Vec3::new(*x, mirror * y, *z).scale(scale)),
    );
    let mut finals = Vec::new();
    let mut settling = Vec::new();
    let mut max_error: f64 = 0.0;
    for (k, offset) in offsets.iter().enumerate() {
        let target = start + *offset;
        run.rig.set_target(&hand, target)?;
        let t0 = run.rig.time();
        let mut last_outside = t0;
        let duration = if k == 0 {
            phase.max(STEP_WITHIN)
        } else {
            phase
        };
        run.watch(t0 + duration, |rig, panels| {
            let t = rig.time();
            let e = (rig.position(&hand) - target).norm();
            panels[0].push(t, &[e, TOLERANCE]);
            let dc = rig.com() - com0;
            panels[1].push(t, &[dc.x().hypot(dc.y())]);
            panels[2].push(t, &[rig.margin(&hand), rig.margin("com")]);
        })?;
        // Settling from the trace of this phase (1 cm band).
        let trace = &run.panels[0].series[0].points;
        for &(t, e) in trace.iter().filter(|(t, _)| *t >= t0) {
            if e >= TOLERANCE {
                last_outside = t;
            }
            max_error = max_error.max(e);
        }
        let e = (run.rig.position(&hand) - target).norm();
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
        if k == 0 {
            run.summary.check(
                "hand step reached within 3 s",
                e < TOLERANCE && last_outside - t0 < STEP_WITHIN,
                format!(
                    "a {:.1} mm step settled after {:.2} s",
                    1e3 * offset.norm(),
                    last_outside - t0
                ),
            );
        }
    }
    let s = &mut run.summary;
    s.final_task_error = finals.last().copied();
    s.max_task_error = Some(max_error);
    s.figure("target_errors", &finals);
    s.figure("settling_times", &settling);
    s.figure("hand_step", offsets[0].norm());
    s.figure("hand_step_settling_time", settling[0]);
    s.figure(
        "targets",
        offsets.iter().map(|o| (start + *o).0).collect::<Vec<_>>(),
    );
    let infeasible: Vec<String> = infeasible_at_rest.into_iter().collect();
    s.check(
        "every primitive of reach feasible at rest",
        infeasible.is_empty(),
        if infeasible.is_empty() {
            format!("every flag up over the first {:.0} ms", 1e3 * REST)
        } else {
            format!("infeasible at rest: {}", infeasible.join(", "))
        },
    );
    s.figure("infeasible_at_rest", &infeasible);
    Ok(run.finish())
}
