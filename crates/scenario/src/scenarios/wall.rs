//! `wall` (paper Fig. 10): `reach_beyond_wall`, a hand target behind a
//! wall (JVRC-1's offset from the wall scaled by `L / L_JVRC-1`). The wall
//! constraint keeps the arm (the capsules the obstacle constraint guards)
//! off the wall, the hand gets as close as the wall lets it, and a
//! floating-base robot keeps its balance.

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run, check_clearance};
use crate::error::ScenarioError;
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// Target behind the wall, from the wall's centre (m, world).
const BEHIND: [f64; 3] = [0.12, 0.0, -0.05];

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("wall", options, "reach_beyond_wall", World::default())?;
    let duration = run.seconds(5.0, 2.5);
    let Some(strata_control::Shape::Box { center, .. }) =
        run.rig.controller.obstacles().first().copied()
    else {
        return Err(ScenarioError::Behaviour {
            path: run
                .rig
                .robot
                .behaviours_dir()
                .join("reach_beyond_wall.json"),
            message: "obstacles: the behaviour needs a wall (a box) as its first obstacle".into(),
        });
    };
    let hand = run.hand()?;
    let arm = run.guarded_capsules()?;
    let safety = run.rig.safety_distance("obstacles");
    run.panels = vec![
        Panel::new(
            "arm clearance to the wall",
            "m",
            &["clearance", "safety distance"],
        ),
        Panel::new(&format!("{hand} error"), "m", &["distance to the target"]),
        Panel::new("balance", "m", &["horizontal CoM error"]),
        Panel::new("feasibility margin", "-", &[hand.as_str(), "com"]),
    ];
    run.rig.step()?;
    let start = run.rig.position(&hand);
    let target = center + Vec3(BEHIND).scale(run.rig.dims.scale());
    run.rig.set_target(&hand, target)?;
    let index = run.rig.index(&hand)?;
    let t_cmd = run.rig.time();
    run.watch(t_cmd + duration, |rig, panels| {
        let t = rig.time();
        panels[0].push(t, &[rig.clearance(&arm), safety]);
        panels[1].push(t, &[(rig.position(&hand) - target).norm()]);
        let com_error = rig
            .controller
            .primitive("com")
            .map_or(f64::NAN, |p| p.state.error);
        panels[2].push(t, &[com_error]);
        panels[3].push(t, &[rig.margin(&hand), rig.margin("com")]);
    })?;
    let min_clearance = run.panels[0].series[0].min();
    let max_com_error = run.panels[2].series[0].max_from_zero();
    let p = run.rig.position(&hand);
    let final_error = (p - target).norm();
    let initial_error = (start - target).norm();
    let event = run.rig.first_infeasible(index, t_cmd).map(|t| t - t_cmd);
    let floating = run.rig.z0.is_some();
    let s = &mut run.summary;
    s.final_task_error = Some(final_error);
    s.max_task_error = Some(initial_error);
    s.infeasible_event_after = event;
    s.figure("max_com_error", max_com_error);
    s.figure("target", target.0);
    s.figure("wall_center", center.0);
    check_clearance(s, "the arm kept off the wall", min_clearance, safety);
    s.check(
        "the hand got closer to the target",
        final_error < 0.5 * initial_error,
        format!(
            "{:.3} m from the target (start {:.3} m)",
            final_error, initial_error
        ),
    );
    if floating {
        s.check(
            "balance kept",
            max_com_error < 0.02,
            format!("largest CoM error {:.1} mm", 1e3 * max_com_error),
        );
    }
    Ok(run.finish())
}
