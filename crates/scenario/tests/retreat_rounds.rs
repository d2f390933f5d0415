//! Regression (the soak's fall): rounds of a reachable and an unreachable
//! goal on the right hand of the shipped `reach`, each unreachable goal
//! undone by the `retreat` policy one cycle after the hand's feasibility
//! flag drops, leave the robot standing on its feet.
//!
//! With the hands above the body, the unreachable goal bows the pelvis
//! about 68 degrees (paper Fig. 7: the CoM, controlled in x and y only,
//! stays over the feet) until the waist and hip limits end the hand's
//! mobility and the flag drops. Before the hands' task force was capped
//! (20 N in `reach.json`), the retreat's goal step (a step of the hand's
//! `F* = Kd (nu xdot_d - xdot)`, 10.5 m/s^2) asked the soles for a yaw
//! moment of about 49 N m: the right sole spun and slid 6 to 8 mm a round,
//! and the robot fell in round 9.
//!
//! What is left, and bounded here: 0.4 to 0.5 mm of creep a round, both
//! soles together. In the deepest bow nine joint-limit rows are engaged
//! and three of their directions are weak (damped, so the lower levels
//! regain them): the hand pushes the left hip yaw onto its stop, and the
//! stop's reaction loads the left sole with a yaw moment of 33 N m where
//! the controller planned 7, at the sole's friction. Keeping weak
//! constraint directions from the lower levels was tried and tipped a foot
//! at the retreat; holding the torso upright above the hands ends the
//! creep but costs the `obstacle` scenario its tracking (8 mm to 34 mm).
//!
//! The loop is the scenarios' (one control cycle per 1 ms simulator step),
//! paced in simulated time exactly as the soak paces it in real time: the
//! next goal is set in the cycle after the condition the soak waits for.

use std::path::PathBuf;

use strata_control::{Controller, Goal};
use strata_model::spatial::Vec3;
use strata_model::{Data, FrameId};
use strata_scenario::Robot;
use strata_sim::{SimConfig, Simulator, World};

/// Rounds of reachable and unreachable goals.
const ROUNDS: usize = 16;
/// The reachable goal, from the hand's start (m).
const NEAR: [f64; 3] = [0.05, 0.0, 0.05];
/// The unreachable goal, from the hand's start (m).
const FAR: [f64; 3] = [1.5, -0.5, 0.3];
/// The soak's "settled": the hand within this of its goal, and feasible (m).
const SETTLED: f64 = 0.05;
/// Longest wait for either condition (s, simulated).
const PATIENCE: f64 = 5.0;
/// Largest tolerated horizontal displacement of a sole centre over all the
/// rounds (m; 6.7 mm measured, the creep of the module doc).
const MAX_SLIP: f64 = 0.01;
/// Largest tolerated tilt of the pelvis from upright (rad): the bow toward
/// the unreachable goal (1.19 measured), not a fall.
const MAX_TILT: f64 = 1.3;
/// Largest tolerated drop of the base below its start height (m).
const MAX_DROP: f64 = 0.02;

/// The robot in closed loop and what it is measured against.
struct Stand {
    sim: Simulator,
    controller: Controller,
    data: Data,
    /// Each sole's frame, its centre (frame), its corners (frame) and its
    /// centre at the start (world).
    soles: Vec<(FrameId, Vec3, Vec<Vec3>, Vec3)>,
    z0: f64,
    hand: usize,
    worst: Worst,
}

/// The worst of every cycle so far.
#[derive(Debug, Default)]
struct Worst {
    slip: f64,
    tilt: f64,
    drop: f64,
    /// Smallest distance of the CoM inside the support polygon (m; negative
    /// outside).
    com_inside: f64,
}

impl Stand {
    fn new() -> Stand {
        let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1");
        let robot = Robot::open(&dir).unwrap();
        let controller = robot
            .controller(&robot.behaviour("reach").unwrap())
            .unwrap();
        let (model, collision) = (&robot.model, &robot.collision);
        let mut sim =
            Simulator::new(model, collision, World::default(), SimConfig::default()).unwrap();
        let q0 = sim
            .stand(&collision.standing_configuration(model).unwrap())
            .unwrap();
        let mut data = Data::new(model);
        strata_model::frames_forward_kinematics(model, &mut data, &q0);
        let soles = collision
            .soles
            .iter()
            .map(|s| {
                let f = model.frame_id(&s.link).unwrap();
                let corners = s.corners.iter().map(|c| Vec3(*c)).collect();
                let start = data.world_from_frame[f.0].act_point(&Vec3(s.center));
                (f, Vec3(s.center), corners, start)
            })
            .collect();
        let hand = controller.primitive_index("right_hand").unwrap();
        let worst = Worst {
            com_inside: f64::INFINITY,
            ..Worst::default()
        };
        Stand {
            sim,
            controller,
            data,
            soles,
            z0: q0[2],
            hand,
            worst,
        }
    }

    /// One control cycle and one simulator step, then the measurements.
    fn step(&mut self) {
        let s = self.sim.sensors();
        let out = self.controller.update(&s.q, &s.v, 1e-3).unwrap();
        let torque = out.torque.clone();
        self.sim.step(&torque).unwrap();
        self.measure();
    }

    fn measure(&mut self) {
        let model = self.controller.model().clone();
        let q = self.sim.q();
        let com = strata_model::center_of_mass(&model, &mut self.data, q, None);
        strata_model::frames_forward_kinematics(&model, &mut self.data, q);
        let mut corners = Vec::new();
        for (f, centre, local, start) in &self.soles {
            let x = &self.data.world_from_frame[f.0];
            let d = x.act_point(centre) - *start;
            self.worst.slip = self.worst.slip.max(d.x().hypot(d.y()));
            corners.extend(local.iter().map(|c| x.act_point(c)));
        }
        // The base's z axis against the world's: `1 - 2 (x^2 + y^2)` of its quaternion.
        let up = 1.0 - 2.0 * (q[3] * q[3] + q[4] * q[4]);
        let w = &mut self.worst;
        w.tilt = w.tilt.max(up.clamp(-1.0, 1.0).acos());
        w.drop = w.drop.max(self.z0 - q[2]);
        w.com_inside = w.com_inside.min(inside_hull(&corners, com.x(), com.y()));
    }

    fn set_hand(&mut self, goal: Vec3) {
        let goal = Goal {
            position: Some(goal.0),
            ..Goal::default()
        };
        self.controller.set_goal("right_hand", &goal).unwrap();
    }

    fn hand(&self) -> (Vec3, bool) {
        let s = &self.controller.primitives()[self.hand].state;
        (Vec3::new(s.x[0], s.x[1], s.x[2]), s.feasible)
    }

    /// Steps until the hand is feasible and within [`SETTLED`] of `goal`;
    /// the simulated seconds it took, or `None` after [`PATIENCE`].
    fn settle(&mut self, goal: Vec3) -> Option<f64> {
        let t0 = self.sim.time();
        while self.sim.time() - t0 < PATIENCE {
            self.step();
            let (x, feasible) = self.hand();
            if feasible && (x - goal).norm() < SETTLED {
                return Some(self.sim.time() - t0);
            }
        }
        None
    }

    /// Steps until the hand's feasibility flag drops; the simulated seconds
    /// it took, or `None` after [`PATIENCE`].
    fn until_infeasible(&mut self) -> Option<f64> {
        let t0 = self.sim.time();
        while self.sim.time() - t0 < PATIENCE {
            self.step();
            let hand = self.hand;
            let events = &self.controller.events().feasibility;
            if events.iter().any(|f| f.primitive == hand && !f.feasible) {
                return Some(self.sim.time() - t0);
            }
        }
        None
    }
}

/// Signed distance of `(x, y)` inside the convex hull of `points`' ground
/// projections (negative outside).
fn inside_hull(points: &[Vec3], x: f64, y: f64) -> f64 {
    let mut p: Vec<(f64, f64)> = points.iter().map(|v| (v.x(), v.y())).collect();
    p.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    // Andrew's monotone chain, counter-clockwise.
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in [p.clone(), p.into_iter().rev().collect()] {
        let start = hull.len();
        for q in pass {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            cross(a, b, (x, y)) / (b.0 - a.0).hypot(b.1 - a.1)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The robot stood on unmoved feet through round `round`.
fn assert_standing(round: usize, w: &Worst) {
    assert!(
        w.slip < MAX_SLIP,
        "round {round}: a sole slid {:.2} mm: {w:?}",
        1e3 * w.slip
    );
    assert!(
        w.drop < MAX_DROP,
        "round {round}: the base sank {:.1} mm: {w:?}",
        1e3 * w.drop
    );
    assert!(
        w.com_inside > 0.0,
        "round {round}: the CoM left the support polygon: {w:?}"
    );
    assert!(
        w.tilt < MAX_TILT,
        "round {round}: the pelvis tilted {:.1} deg: {w:?}",
        w.tilt.to_degrees()
    );
}

#[test]
fn rounds_of_unreachable_goals_undone_by_retreat_leave_the_robot_standing_on_unmoved_feet() {
    let mut stand = Stand::new();
    stand.step();
    let (start, _) = stand.hand();
    let near = start + Vec3(NEAR);
    let far = start + Vec3(FAR);
    for round in 0..ROUNDS {
        stand.set_hand(near);
        let settled = stand.settle(near);
        assert!(settled.is_some(), "round {round}: the hand never settled");
        stand.set_hand(far);
        let flagged = stand.until_infeasible();
        assert!(
            flagged.is_some(),
            "round {round}: the unreachable goal never flagged the hand"
        );
        // The retreat: the last feasible goal, one cycle after the flag.
        stand.step();
        assert_standing(round, &stand.worst);
    }
}
