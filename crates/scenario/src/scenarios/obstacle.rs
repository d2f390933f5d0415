//! `obstacle` (paper Fig. 8): a sphere approaches the right forearm while
//! the right hand tracks a slowly moving target. The obstacle constraint
//! keeps the arm's clearance above the safety distance; the hand keeps
//! tracking with what the constraint leaves it.

use std::f64::consts::TAU;

use strata_control::{Goal, Shape};
use strata_model::spatial::Vec3;
use strata_sim::{Obstacle, World};

use super::{Outcome, Run, check_clearance};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// The right arm's capsules, which the constraint guards.
pub(crate) const ARM: [&str; 3] = ["right_hand", "right_forearm", "right_upper_arm"];
/// Sphere radius (m).
const RADIUS: f64 = 0.06;
/// Sphere speed toward the forearm (m/s).
const SPEED: f64 = 0.2;
/// Circle the hand target follows: radius (m) and frequency (Hz).
const CIRCLE: (f64, f64) = (0.03, 0.25);
/// Largest tolerated hand tracking error (m).
const TRACKING_TOLERANCE: f64 = 0.03;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("obstacle", options, "reach", World::default())?;
    let approach = run.seconds(1.5, 1.0);
    let hold = run.seconds(1.5, 0.5);
    run.rig.step()?;
    let hand0 = run.rig.position("right_hand");
    let elbow = run.rig.frame_position("R_ELBOW_P_S");
    // Where the sphere stops, its surface would cut 1 cm into the forearm
    // left where it is: the arm has to give way.
    let end = elbow + Vec3::new(0.0, -0.1, -0.05);
    let start = end - Vec3::new(0.0, SPEED * approach, 0.0);
    let sphere = |c: Vec3| Shape::Sphere {
        center: c,
        radius: RADIUS,
    };
    run.rig
        .sim
        .set_world(World::default().with(Obstacle::from_shape("sphere", &sphere(start))))?;
    let safety = run.rig.safety_distance("obstacles");
    run.panels = vec![
        Panel::new("arm clearance", "m", &["clearance", "safety distance"]),
        Panel::new("right hand tracking error", "m", &["error"]),
        Panel::new("feasibility margin", "-", &["right_hand", "obstacles"]),
    ];
    let t0 = run.rig.time();
    run.until(
        t0 + approach + hold,
        |rig| {
            let t = rig.time() - t0;
            let moving = t < approach;
            let center = start + Vec3::new(0.0, SPEED * t.min(approach), 0.0);
            let velocity = Vec3::new(0.0, if moving { SPEED } else { 0.0 }, 0.0);
            rig.controller
                .set_obstacles(&[sphere(center)], &[velocity])?;
            if let Some(o) = rig.sim.obstacle_mut(0) {
                o.position = center.0;
                o.linear_velocity = velocity.0;
            }
            let (r, f) = CIRCLE;
            let w = TAU * f;
            let (s, c) = (w * t).sin_cos();
            let goal = Goal {
                position: Some((hand0 + Vec3::new(0.0, r * s, r * (c - 1.0))).0),
                velocity: Some([0.0, r * w * c, -r * w * s, 0.0, 0.0, 0.0]),
                ..Goal::default()
            };
            rig.controller.set_goal("right_hand", &goal)?;
            Ok(())
        },
        |rig, panels| {
            let t = rig.time();
            let c = rig.clearance(&ARM);
            let e = (rig.position("right_hand") - rig.goal("right_hand")).norm();
            panels[0].push(t, &[c, safety]);
            panels[1].push(t, &[e]);
            panels[2].push(t, &[rig.margin("right_hand"), rig.margin("obstacles")]);
        },
    )?;
    let min_clearance = run.panels[0].series[0].min();
    let max_error = run.panels[1].series[0].max_from_zero();
    let activated = run
        .rig
        .controller
        .primitive("obstacles")
        .is_some_and(|p| p.state.active);
    let final_error = (run.rig.position("right_hand") - run.rig.goal("right_hand")).norm();
    let s = &mut run.summary;
    s.final_task_error = Some(final_error);
    s.max_task_error = Some(max_error);
    s.figure("constraint_active_at_end", activated);
    check_clearance(s, "clearance kept", min_clearance, safety);
    s.check(
        "the hand kept tracking",
        max_error < TRACKING_TOLERANCE,
        format!("largest tracking error {:.1} mm", 1e3 * max_error),
    );
    Ok(run.finish())
}
