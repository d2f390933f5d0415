//! The reference control cycle that the benchmarks (criterion and `strata
//! bench --cycle`) time and the golden test records: JVRC-1 standing with
//! two foot supports, joint-limit avoidance live on three joints, one
//! obstacle near the right forearm, a CoM balance task, a right-hand 6D
//! task, a head orientation task and a whole-body posture.

use std::sync::Arc;

use strata_control::{ControlError, Controller, Goal, HierarchySpec, Options, Shape};
use strata_model::spatial::Vec3;
use strata_model::{Model, RobotCollision};

use crate::levels::{
    balance, capped, constraints, feet, joint_limits, names, obstacles, orientation, pd, pose,
    posture, postures, tasks, zone,
};
use crate::robots::{NECK, WAIST, arm, leg};

/// Body joints (no fingers) whose limits the reference cycle guards: waist,
/// neck, right and left leg, right and left arm.
pub fn guarded_joints() -> Vec<String> {
    let mut joints = names(&WAIST);
    joints.extend(names(&NECK));
    for limb in [leg('R'), leg('L'), arm('R'), arm('L')] {
        joints.extend(limb);
    }
    joints
}

/// How many states [`states`] gives the benchmarks to cycle through.
pub const STATES: u64 = 64;

/// The reference hierarchy (primitive names as the shipped behaviours use them).
pub fn hierarchy() -> HierarchySpec {
    HierarchySpec {
        levels: vec![
            feet(),
            constraints(vec![
                joint_limits(guarded_joints()).with_gains(zone(0.05, 0.2, pd(400.0, 40.0))),
                obstacles(&["right_forearm"]).with_gains(zone(0.05, 0.15, pd(400.0, 40.0))),
            ]),
            balance(pd(100.0, 20.0)),
            tasks(vec![
                pose("right_hand", "r_wrist").with_gains(capped(0.5, pd(100.0, 20.0))),
                orientation("head", "NECK_P_S").with_gains(pd(100.0, 20.0)),
            ]),
            postures(vec![
                posture(capped(1.0, pd(30.0, 11.0))).with_goal(Goal::default()),
            ]),
        ],
        options: Options::default(),
    }
}

/// A state of the reference cycle: standing, with three guarded joints
/// inside their activation zones (waist yaw, left elbow, left wrist roll —
/// away from the right hand and the head) and a small random velocity from
/// `seed`. The right hand's 6D task reads a margin of about 0.04 there,
/// below the default 0.15 threshold: one orientation direction is discarded,
/// so the cycle also pays for the infeasible path (the level's full
/// eigen-decomposition and the discarded-direction report).
pub fn state(model: &Model, collision: &RobotCollision, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut q = collision
        .standing_configuration(model)
        .unwrap_or_else(|_| model.neutral());
    q[2] = 0.8;
    let lim = model.dof_limits();
    for (name, offset) in [("WAIST_Y", 0.1), ("L_ELBOW_P", 0.12), ("L_WRIST_R", 0.12)] {
        if let Some(d) = model.dof_index(name) {
            let l = lim[d];
            q[d + 1] = if offset > 0.0 {
                l.upper - offset
            } else {
                l.lower - offset
            };
        }
    }
    // The right arm a little off its hanging pose: there the forearm roll
    // and the wrist yaw line up and the hand loses an orientation direction.
    for (name, value) in [("R_ELBOW_P", -1.3), ("R_WRIST_R", 0.6)] {
        if let Some(d) = model.dof_index(name) {
            q[d + 1] = value;
        }
    }
    let mut rng = strata_model::SplitMix64(seed);
    let v = (0..model.nv).map(|_| rng.range(-0.05, 0.05)).collect();
    (q, v)
}

/// The [`state`]s of seeds `0..STATES`, which the benchmarks cycle through.
pub fn states(model: &Model, collision: &RobotCollision) -> Vec<(Vec<f64>, Vec<f64>)> {
    (0..STATES).map(|s| state(model, collision, s)).collect()
}

/// The obstacle of the reference cycle: a sphere of radius 5 cm whose surface
/// is 10 cm from the right forearm.
pub fn obstacle(model: &Model, q: &[f64]) -> Shape {
    let mut d = strata_model::Data::new(model);
    strata_model::frames_forward_kinematics(model, &mut d, q);
    let elbow = model
        .frame("R_ELBOW_P_S")
        .map(|f| d.world_from_frame[f.0].translation)
        .unwrap_or(Vec3::ZERO);
    Shape::Sphere {
        center: elbow + Vec3::new(0.0, -0.2, -0.05),
        radius: 0.05,
    }
}

/// A controller of the reference [`hierarchy`] on `model`, with the
/// reference [`obstacle`] placed for the configuration `q` (at rest).
pub fn controller(
    model: Arc<Model>,
    collision: &RobotCollision,
    q: &[f64],
) -> Result<Controller, ControlError> {
    let mut c = Controller::new(model.clone(), Some(collision), &hierarchy())?;
    c.set_obstacles(&[obstacle(&model, q)], &[])?;
    Ok(c)
}
