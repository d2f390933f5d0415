//! `self_collision`: both hands commanded across each other in front of
//! the chest; the self-collision constraint keeps the arms' capsules apart.
//! It needs both hand tasks and the arm capsules named as JVRC-1's
//! ([`PAIRS`]); the offsets are JVRC-1's scaled by `L / L_JVRC-1`.

use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::{Panel, Series};

/// The capsule pairs between the two arms that are watched.
const PAIRS: [[&str; 2]; 4] = [
    ["right_hand", "left_hand"],
    ["right_hand", "left_forearm"],
    ["left_hand", "right_forearm"],
    ["left_forearm", "right_forearm"],
];
/// Distance may dip this far below the safety distance (m).
const DISTANCE_TOLERANCE: f64 = 0.01;

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    // Both hands from the start (`reach` enables the right one only).
    let mut run = Run::edited(
        "self_collision",
        options,
        "reach",
        World::default(),
        |spec| {
            for p in spec.levels.iter_mut().flat_map(|l| &mut l.primitives) {
                if p.name == "left_hand" {
                    p.enabled = true;
                }
            }
        },
    )?;
    for hand in ["right_hand", "left_hand"] {
        if run.rig.controller.primitive(hand).is_none() {
            return Err(run.unsupported(format!("a {hand} task in reach")));
        }
    }
    let missing: Vec<&str> = PAIRS
        .iter()
        .flatten()
        .copied()
        .filter(|c| run.rig.robot.collision.capsule(c).is_none())
        .collect();
    if !missing.is_empty() {
        return Err(run.unsupported(format!("the capsules {}", missing.join(", "))));
    }
    let scale = run.rig.dims.scale();
    let duration = run.seconds(4.0, 2.0);
    run.rig.step()?;
    let right = run.rig.position("right_hand");
    let left = run.rig.position("left_hand");
    // Each hand to a point in front of the chest on the other side.
    let ahead = Vec3::new(0.25, 0.0, 0.25).scale(scale);
    let mid_y = 0.5 * (right.y() + left.y());
    let right_target = Vec3::new(right.x(), mid_y + 0.05 * scale, right.z()) + ahead;
    let left_target = Vec3::new(left.x(), mid_y - 0.05 * scale, left.z()) + ahead;
    run.rig.set_target("right_hand", right_target)?;
    run.rig.set_target("left_hand", left_target)?;
    let safety = run.rig.safety_distance("self_collision");
    let labels: Vec<String> = PAIRS.iter().map(|[a, b]| format!("{a} - {b}")).collect();
    let mut all: Vec<&str> = labels.iter().map(String::as_str).collect();
    all.push("safety distance");
    run.panels = vec![
        Panel::new("distance between the arms' capsules", "m", &all),
        Panel::new("hand errors", "m", &["right_hand", "left_hand"]),
        Panel::new("feasibility margin", "-", &["right_hand", "left_hand"]),
    ];
    let t0 = run.rig.time();
    run.watch(t0 + duration, |rig, panels| {
        let t = rig.time();
        let mut d: Vec<f64> = PAIRS
            .iter()
            .map(|[a, b]| rig.capsule_distance(a, b))
            .collect();
        d.push(safety);
        panels[0].push(t, &d);
        let e = |n: &str, g: Vec3| (rig.position(n) - g).norm();
        panels[1].push(
            t,
            &[e("right_hand", right_target), e("left_hand", left_target)],
        );
        panels[2].push(t, &[rig.margin("right_hand"), rig.margin("left_hand")]);
    })?;
    let min_distance = run.panels[0].series[..PAIRS.len()]
        .iter()
        .map(Series::min)
        .fold(f64::INFINITY, f64::min);
    let final_error = (run.rig.position("right_hand") - right_target)
        .norm()
        .max((run.rig.position("left_hand") - left_target).norm());
    let s = &mut run.summary;
    s.min_clearance = Some(min_distance);
    s.safety_distance = Some(safety);
    s.final_task_error = Some(final_error);
    s.figure("right_target", right_target.0);
    s.figure("left_target", left_target.0);
    s.check(
        "the arms kept apart",
        min_distance >= safety - DISTANCE_TOLERANCE,
        format!(
            "min capsule distance {:.1} mm vs safety distance {:.1} mm",
            1e3 * min_distance,
            1e3 * safety
        ),
    );
    Ok(run.finish())
}
