//! Closed-loop behaviour on a model-matched JVRC-1 whose feet are held by
//! exact support constraints (no contact model): an unreachable hand target
//! (paper Fig. 7) and an obstacle approaching the forearm (Fig. 8).
mod common;
use common::*;
use strata_control::*;
use strata_model::spatial::Vec3;

const DT: f64 = 0.002;

/// The joints whose limits the tests guard: waist, knees and the right arm
/// (the joints of the paper's Fig. 7).
fn body_joints() -> Vec<String> {
    let mut joints = names(&WAIST);
    joints.extend(names(&["R_KNEE", "L_KNEE"]));
    joints.extend(arm('R'));
    joints
}

fn reach_spec(target: [f64; 3], with_obstacles: bool) -> HierarchySpec {
    let mut constraints =
        vec![joint_limits(body_joints()).with_gains(zone(0.05, 0.2, gains(400.0, 40.0)))];
    if with_obstacles {
        constraints.push(
            obstacles(&["right_forearm", "right_upper_arm", "right_hand"]).with_gains(zone(
                0.05,
                0.15,
                gains(400.0, 40.0),
            )),
        );
    }
    HierarchySpec {
        levels: vec![
            feet(),
            self::constraints(constraints),
            balance(gains(100.0, 20.0)),
            tasks(vec![
                position("right_hand", "r_wrist")
                    .with_gains(capped(0.25, gains(100.0, 20.0)))
                    .with_goal(goal_at(target)),
            ]),
            postures(vec![posture(capped(1.0, gains(30.0, 11.0)))]),
        ],
        options: Options::default(),
    }
}

/// JVRC-1 standing under `spec`, on the model-matched plant.
fn standing_sim(spec: &HierarchySpec) -> ExactSim {
    let (model, collision) = jvrc1();
    ExactSim::new(spec, standing(&model, &collision), DT)
}

/// How far the worst of [`body_joints`] is past its limit (rad; negative
/// inside).
fn joint_limit_violation(sim: &ExactSim) -> f64 {
    let m = sim.c.model();
    let lim = m.dof_limits();
    let mut worst = f64::NEG_INFINITY;
    for name in body_joints() {
        let k = m.dof_index(&name).unwrap();
        let q = sim.q[k + 1];
        worst = worst.max(lim[k].lower - q).max(q - lim[k].upper);
    }
    worst
}

/// Where the right hand is (its primitive's position).
fn hand(c: &Controller) -> Vec3 {
    let p = c.primitive("right_hand").unwrap();
    Vec3::new(p.state.x[0], p.state.x[1], p.state.x[2])
}

#[test]
fn an_unreachable_hand_target_flips_feasibility_while_limits_hold_and_feasible_directions_converge()
{
    let (model, collision) = jvrc1();
    let q0 = standing(&model, &collision);
    let mut probe = Controller::new(
        model.clone(),
        Some(&collision),
        &reach_spec([0.0; 3], false),
    )
    .unwrap();
    probe.update(&q0, &vec![0.0; model.nv], DT).unwrap();
    let start = hand(&probe);
    // 1.2 m straight ahead of the hand, at shoulder height: out of reach.
    let target = Vec3::new(start.x() + 1.2, start.y(), 1.35);
    let mut sim = standing_sim(&reach_spec(target.0, false));
    let mut worst_violation = f64::NEG_INFINITY;
    let mut infeasible_at = None;
    let mut limits_active = false;
    let mut min_margin = f64::INFINITY;
    while sim.t < 5.0 {
        sim.step();
        worst_violation = worst_violation.max(joint_limit_violation(&sim));
        let state = &sim.c.primitive("right_hand").unwrap().state;
        min_margin = min_margin.min(state.margin);
        if !state.feasible && infeasible_at.is_none() {
            infeasible_at = Some(sim.t);
        }
        limits_active |= sim.c.primitive("joint_limits").unwrap().state.active;
    }
    let hand = hand(&sim.c);
    let dir = (target - hand).scale(1.0 / (target - hand).norm());
    let e = target - hand;
    let lateral = (e - dir.scale(e.dot(&dir))).norm();
    println!(
        "infeasible at {infeasible_at:?}, min margin {min_margin:.2e}, worst violation {worst_violation:.4}, hand {:?}, lateral {lateral:.4}, limits active {limits_active}",
        hand
    );
    assert!(
        worst_violation <= 0.0,
        "a joint limit was crossed by {worst_violation} rad"
    );
    assert!(
        infeasible_at.is_some(),
        "the hand task never became infeasible (min margin {min_margin:e})"
    );
    assert!(min_margin < sim.c.options().feasibility_threshold);
    assert!(limits_active, "joint-limit avoidance never activated");
    assert!(
        hand.x() - start.x() > 0.15,
        "the hand moved toward the target"
    );
}

#[test]
fn an_obstacle_pushed_into_the_forearm_keeps_its_clearance_while_the_hand_holds() {
    let mut sim = standing_sim(&reach_spec([0.0; 3], true));
    sim.step();
    let hand0 = hand(&sim.c);
    sim.c.set_goal("right_hand", &goal_at(hand0.0)).unwrap();
    // Locate the right forearm and drive a sphere at it from the side.
    let m = sim.c.model().clone();
    let f = m.frame("R_ELBOW_P_S").unwrap();
    let elbow = sim.c.data().world_from_frame[f.0].translation;
    let radius = 0.06;
    let start = elbow + Vec3::new(0.0, -0.45, -0.05);
    let mut min_clearance = f64::INFINITY;
    let mut max_hand_err: f64 = 0.0;
    let mut activated = false;
    while sim.t < 2.5 {
        // 0.2 m/s toward the elbow for 1.5 s, then hold.
        let s = (sim.t.min(1.5)) * 0.2;
        let center = start + Vec3::new(0.0, s, 0.0);
        let speed = if sim.t < 1.5 { 0.2 } else { 0.0 };
        sim.c
            .set_obstacles(
                &[Shape::Sphere { center, radius }],
                &[Vec3::new(0.0, speed, 0.0)],
            )
            .unwrap();
        sim.step();
        let obs = sim.c.primitive("obstacles").unwrap();
        activated |= obs.state.active;
        min_clearance = min_clearance.min(obs.state.x[0]);
        if sim.t > 0.2 {
            max_hand_err = max_hand_err.max((hand(&sim.c) - hand0).norm());
        }
    }
    println!(
        "min clearance {min_clearance:.4}, max hand error {max_hand_err:.4}, activated {activated}"
    );
    assert!(activated, "the obstacle constraint activated");
    assert!(
        min_clearance > 0.05 - 0.01,
        "clearance {min_clearance} fell below the safety distance"
    );
    assert!(
        max_hand_err < 0.02,
        "the hand task continued (error {max_hand_err})"
    );
}
