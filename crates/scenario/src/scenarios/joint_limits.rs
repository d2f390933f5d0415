//! `joint_limits` (paper Fig. 7): a hand target out of reach, two arm
//! lengths ahead of the shoulder. The joint-limit constraint keeps every
//! guarded joint inside its limits, the hand task becomes infeasible, and it
//! keeps converging in the directions it can still move. Distances are
//! JVRC-1's scaled by `L / L_JVRC-1`.

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// How many of the arm chain's joints (from the shoulder) are plotted
/// against their limits.
const PLOTTED: usize = 3;

/// Largest tolerated hand error across the arm (m, JVRC-1).
const LATERAL_TOLERANCE: f64 = 0.02;

/// The target's distance ahead of the shoulder (m, JVRC-1): beyond the
/// stretched arm.
const AHEAD: f64 = 1.0;

/// How far the hand must advance toward the target (m, JVRC-1).
const ADVANCE: f64 = 0.15;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("joint_limits", options, "reach", World::default())?;
    let duration = run.seconds(5.0, 2.5);
    let name = run.hand()?;
    let (_, shoulder) = run.arm()?;
    let scale = run.rig.dims.scale();
    run.rig.step()?;
    let start = run.rig.position(&name);
    let target = run.rig.frame_position(&shoulder) + Vec3::new(AHEAD * scale, 0.0, 0.0);
    let hand = run.rig.index(&name)?;
    let model = run.rig.robot.model.clone();
    let lim = model.dof_limits();
    let dofs: Vec<usize> = run
        .rig
        .dims
        .arm_dofs
        .iter()
        .take(PLOTTED)
        .copied()
        .collect();
    let mut labels = Vec::new();
    for &k in &dofs {
        let j = &model.dof_names[k];
        labels.push(format!("{j} - upper"));
        labels.push(format!("{j} - lower"));
    }
    let label_refs: Vec<&str> = labels.iter().map(String::as_str).collect();
    run.panels = vec![
        Panel::new(&format!("{name} error"), "m", &["error", "across the arm"]),
        Panel::new(
            "joint positions relative to their limits",
            "rad",
            &label_refs,
        ),
        Panel::new(
            &format!("{name} feasibility margin"),
            "-",
            &["margin", "threshold"],
        ),
    ];
    let threshold = run.rig.controller.options().feasibility_threshold;
    run.rig.set_target(&name, target)?;
    let t_cmd = run.rig.time();
    run.watch(t_cmd + duration, |rig, panels| {
        let t = rig.time();
        let p = rig.position(&name);
        let at = rig.frame_position(&shoulder);
        panels[0].push(t, &[(target - p).norm(), lateral(at, target, p)]);
        let rel: Vec<f64> = dofs
            .iter()
            .flat_map(|&k| {
                let x = rig.joint_position(k);
                [x - lim[k].upper, x - lim[k].lower]
            })
            .collect();
        panels[1].push(t, &rel);
        let m = rig.controller.primitives()[hand].state.margin;
        panels[2].push(t, &[m, threshold]);
    })?;
    let p = run.rig.position(&name);
    let lat = lateral(run.rig.frame_position(&shoulder), target, p);
    let advanced = (p - start).dot(&(target - start)) / (target - start).norm();
    let event = run.rig.first_infeasible(hand, t_cmd).map(|t| t - t_cmd);
    let s = &mut run.summary;
    s.final_task_error = Some(lat);
    s.infeasible_event_after = event;
    s.figure("distance_to_target", (target - p).norm());
    s.figure("advance_toward_target", advanced);
    s.figure("target", target.0);
    s.check(
        "the hand task became infeasible",
        event.is_some(),
        match event {
            Some(t) => format!("flag false {t:.3} s after the command"),
            None => "never".into(),
        },
    );
    s.check(
        "feasible directions converged",
        lat < LATERAL_TOLERANCE * scale,
        format!("error across the arm {:.2} mm", 1e3 * lat),
    );
    s.check(
        "the hand moved toward the target",
        advanced > ADVANCE * scale,
        format!("{advanced:.3} m along the line"),
    );
    Ok(run.finish())
}

/// The hand error `target - hand` without its component along the arm
/// (shoulder to hand): the direction the stretched arm can no longer move
/// in. What is left is the error in the directions that stay feasible.
fn lateral(shoulder: Vec3, target: Vec3, hand: Vec3) -> f64 {
    let arm = hand - shoulder;
    let n = arm.norm();
    let e = target - hand;
    if n < 1e-9 {
        return e.norm();
    }
    let dir = arm.scale(1.0 / n);
    (e - dir.scale(e.dot(&dir))).norm()
}
