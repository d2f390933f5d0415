//! `obstacle` (paper Fig. 8): a sphere approaches the forearm (the link of
//! the second capsule the behaviour's obstacle constraint guards) while the
//! hand tracks a slowly moving target. The obstacle constraint keeps the
//! arm's clearance above the safety distance; the hand keeps tracking with
//! what the constraint leaves it. Distances and speeds are JVRC-1's scaled
//! by `L / L_JVRC-1`.

use std::f64::consts::TAU;

use strata_control::{Goal, Shape};
use strata_model::spatial::Vec3;
use strata_schemas::ShapeMsg;
use strata_sim::{Obstacle, World};

use super::{Outcome, Run, check_clearance};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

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
    let hand = run.hand()?;
    let arm = run.guarded_capsules()?;
    let forearm = &arm[1.min(arm.len() - 1)];
    let forearm_link = run
        .rig
        .robot
        .collision
        .capsule(forearm)
        .map(|c| c.link.clone())
        .ok_or_else(|| run.unsupported(format!("the capsule {forearm}")))?;
    let scale = run.rig.dims.scale();
    let side = if hand == "left_hand" { -1.0 } else { 1.0 };
    let (radius, speed) = (RADIUS * scale, SPEED * scale);
    run.rig.step()?;
    let hand0 = run.rig.position(&hand);
    let elbow = run.rig.frame_position(&forearm_link);
    // Where the sphere stops, its surface would cut 1 cm into the forearm
    // left where it is: the arm has to give way.
    let end = elbow + Vec3::new(0.0, -0.1 * side, -0.05).scale(scale);
    let start = end - Vec3::new(0.0, side * speed * approach, 0.0);
    let sphere = |c: Vec3| Shape::Sphere { center: c, radius };
    run.rig
        .sim
        .set_world(World::default().with(Obstacle::from_shape("sphere", &sphere(start))))?;
    let safety = run.rig.safety_distance("obstacles");
    run.panels = vec![
        Panel::new("arm clearance", "m", &["clearance", "safety distance"]),
        Panel::new(&format!("{hand} tracking error"), "m", &["error"]),
        Panel::new("feasibility margin", "-", &[hand.as_str(), "obstacles"]),
    ];
    let t0 = run.rig.time();
    run.until(
        t0 + approach + hold,
        |rig| {
            let t = rig.time() - t0;
            let moving = t < approach;
            let center = start + Vec3::new(0.0, side * speed * t.min(approach), 0.0);
            let velocity = Vec3::new(0.0, if moving { side * speed } else { 0.0 }, 0.0);
            rig.set_obstacles(&[ShapeMsg::Sphere {
                center: center.0,
                radius,
                velocity: Some(velocity.0),
                angular_velocity: None,
            }])?;
            if let Some(o) = rig.sim.obstacle_mut(0) {
                o.position = center.0;
                o.linear_velocity = velocity.0;
            }
            let (r, f) = (CIRCLE.0 * scale, CIRCLE.1);
            let w = TAU * f;
            let (s, c) = (w * t).sin_cos();
            let goal = Goal {
                position: Some((hand0 + Vec3::new(0.0, r * s, r * (c - 1.0))).0),
                velocity: Some([0.0, r * w * c, -r * w * s, 0.0, 0.0, 0.0]),
                ..Goal::default()
            };
            rig.set_goal(&hand, &goal)?;
            Ok(())
        },
        |rig, panels| {
            let t = rig.time();
            let c = rig.clearance(&arm);
            let e = (rig.position(&hand) - rig.goal(&hand)).norm();
            panels[0].push(t, &[c, safety]);
            panels[1].push(t, &[e]);
            panels[2].push(t, &[rig.margin(&hand), rig.margin("obstacles")]);
        },
    )?;
    let min_clearance = run.panels[0].series[0].min();
    let max_error = run.panels[1].series[0].max_from_zero();
    let activated = run
        .rig
        .controller
        .primitive("obstacles")
        .is_some_and(|p| p.state.active);
    let final_error = (run.rig.position(&hand) - run.rig.goal(&hand)).norm();
    let s = &mut run.summary;
    s.final_task_error = Some(final_error);
    s.max_task_error = Some(max_error);
    s.figure("constraint_active_at_end", activated);
    check_clearance(s, "clearance kept", min_clearance, safety);
    s.check(
        "the hand kept tracking",
        max_error < TRACKING_TOLERANCE * scale,
        format!("largest tracking error {:.1} mm", 1e3 * max_error),
    );
    Ok(run.finish())
}
