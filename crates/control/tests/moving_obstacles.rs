//! Obstacles that move as rigid bodies (issue 16, item 4): the obstacle
//! rows' distance rate takes the velocity of the obstacle's material point
//! at its closest point, `v + w x (p - c)`, checked against finite
//! differences of the distance of an obstacle moved over a small time; an
//! obstacle that does not turn keeps the linear-only cycle bit for bit.

mod common;

use std::sync::{Arc, OnceLock};

use common::*;
use strata_control::geometry::moved;
use strata_control::*;
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, Model, RobotCollision, frames_forward_kinematics};

fn robot() -> &'static (Arc<Model>, RobotCollision) {
    static ROBOT: OnceLock<(Arc<Model>, RobotCollision)> = OnceLock::new();
    ROBOT.get_or_init(jvrc1)
}

/// The reference hierarchy (its obstacle constraint guards the right
/// forearm, zone 5-15 cm) at the standing configuration, and the right
/// forearm capsule's axis ends and radius there (world).
fn at_rest() -> (Controller, Vec<f64>, (Vec3, Vec3, f64)) {
    let (model, collision) = robot();
    let c = Controller::new(model.clone(), Some(collision), &reference::hierarchy()).unwrap();
    let q = standing(model, collision);
    let mut d = Data::new(model);
    frames_forward_kinematics(model, &mut d, &q);
    let cap = collision
        .capsules
        .iter()
        .find(|c| c.name == "right_forearm")
        .unwrap();
    let o = d.world_from_frame[model.frame_id(&cap.link).unwrap().0];
    let forearm = (
        o.act_point(&Vec3(cap.a)),
        o.act_point(&Vec3(cap.b)),
        cap.radius,
    );
    (c, q, forearm)
}

/// The obstacle constraint's smallest distance and its reported rate with
/// `shape` moving at `(linear, angular)`, the robot at rest at `q`.
fn distance_and_rate(
    c: &mut Controller,
    q: &[f64],
    shape: Shape,
    linear: Vec3,
    angular: Vec3,
) -> (f64, f64) {
    c.set_moving_obstacles(&[shape], &[linear], &[angular])
        .unwrap();
    let v = vec![0.0; c.model().nv];
    c.update(q, &v, 1e-3).unwrap();
    let s = &c.primitive("obstacles").unwrap().state;
    (s.x[0], s.distance_rate)
}

/// `(d(t + h) - d(t - h)) / 2h` against the rate reported at `t`, for an
/// obstacle moving at `(linear, angular)`; returns the rate.
fn check_rate(shape: Shape, linear: Vec3, angular: Vec3) -> f64 {
    let (mut c, q, _) = at_rest();
    let (d0, rate) = distance_and_rate(&mut c, &q, shape, linear, angular);
    assert!(d0 < 0.15, "the obstacle is inside the zone: {d0}");
    let h = 1e-6;
    let at = |t: f64, c: &mut Controller| {
        let s = moved(&shape, linear.scale(t), angular.scale(t));
        distance_and_rate(c, &q, s, Vec3::ZERO, Vec3::ZERO).0
    };
    let fd = (at(h, &mut c) - at(-h, &mut c)) / (2.0 * h);
    eprintln!("distance {d0:.4} m: rate {rate:.6} m/s, finite difference {fd:.6} m/s");
    assert!(
        (rate - fd).abs() < 1e-6,
        "rate {rate} against d(distance)/dt {fd}"
    );
    rate
}

/// A bar (a long thin box) beside the forearm, at an angle to it, its
/// centre 18 cm along it from the forearm's side (where a turn moves the
/// closest point most).
fn bar(forearm: (Vec3, Vec3, f64)) -> Shape {
    let mid = (forearm.0 + forearm.1).scale(0.5);
    let rotation = Mat3::exp(&Vec3::new(0.2, -0.3, 0.5));
    let along = rotation.mul_vec(&Vec3::new(0.18, 0.0, 0.0));
    Shape::Box {
        center: mid + Vec3::new(0.05, -0.12, 0.02) - along,
        rotation,
        half_extents: Vec3::new(0.25, 0.01, 0.015),
    }
}

#[test]
fn a_turning_box_reports_the_rate_of_its_distance() {
    let (_, _, forearm) = at_rest();
    let w = Vec3::new(0.3, -0.8, 1.5);
    let spun = check_rate(bar(forearm), Vec3::ZERO, w);
    assert!(spun.abs() > 0.01, "the turn alone moves the closest point");
    check_rate(bar(forearm), Vec3::new(0.1, 0.2, -0.05), w);
    // The other way round, the rate changes sign.
    let back = check_rate(bar(forearm), Vec3::ZERO, w.scale(-1.0));
    assert!((back + spun).abs() < 1e-6, "{back} against {spun}");
}

#[test]
fn a_turning_capsule_reports_the_rate_of_its_distance() {
    let (_, _, forearm) = at_rest();
    let mid = (forearm.0 + forearm.1).scale(0.5);
    let center = mid + Vec3::new(-0.03, -0.13, 0.0);
    let half = Vec3::new(0.2, 0.05, 0.08);
    let rod = Shape::Capsule {
        a: center - half,
        b: center + half,
        radius: 0.03,
    };
    let spun = check_rate(rod, Vec3::ZERO, Vec3::new(-0.4, 0.6, 2.0));
    assert!(spun.abs() > 0.01, "the turn alone moves the closest point");
    check_rate(rod, Vec3::new(0.0, 0.3, 0.1), Vec3::new(1.0, 0.2, -0.7));
}

/// A sphere's rotation never moves its surface: the rate is its centre's.
#[test]
fn a_turning_sphere_reports_the_rate_of_its_centre() {
    let (_, _, forearm) = at_rest();
    let mid = (forearm.0 + forearm.1).scale(0.5);
    let ball = Shape::Sphere {
        center: mid + Vec3::new(0.0, -0.15, 0.0),
        radius: 0.05,
    };
    let (mut c, q, _) = at_rest();
    let v = Vec3::new(0.0, 0.2, 0.0);
    let (_, still) = distance_and_rate(&mut c, &q, ball, v, Vec3::ZERO);
    let (_, spun) = distance_and_rate(&mut c, &q, ball, v, Vec3::new(0.0, 0.0, 3.0));
    assert!((still - spun).abs() < 1e-12, "{still} against {spun}");
    check_rate(ball, v, Vec3::new(0.0, 0.0, 3.0));
}

/// With no angular velocity, `set_moving_obstacles` is `set_obstacles`:
/// the same cycles, bit for bit.
#[test]
fn an_obstacle_that_does_not_turn_gives_the_linear_cycle_bit_for_bit() {
    let (mut a, q, forearm) = at_rest();
    let (mut b, ..) = at_rest();
    let shape = bar(forearm);
    let lin = Vec3::new(0.1, 0.2, -0.05);
    a.set_obstacles(&[shape], &[lin]).unwrap();
    b.set_moving_obstacles(&[shape], &[lin], &[Vec3::ZERO])
        .unwrap();
    let v: Vec<f64> = (0..a.model().nv)
        .map(|k| 0.01 * ((k % 5) as f64 - 2.0))
        .collect();
    for k in 0..3 {
        let ta = a.update(&q, &v, 1e-3).unwrap().torque.clone();
        let tb = b.update(&q, &v, 1e-3).unwrap().torque.clone();
        assert_eq!(ta, tb, "cycle {k}");
        for (pa, pb) in a.primitives().iter().zip(b.primitives()) {
            assert_eq!(pa.state, pb.state, "{} in cycle {k}", pa.name);
        }
    }
    assert_eq!(b.obstacle_angular_velocities(), &[Vec3::ZERO]);
}

#[test]
fn set_moving_obstacles_refuses_a_non_finite_fast_or_wrong_size_angular_velocity() {
    let (mut c, _, forearm) = at_rest();
    let shape = bar(forearm);
    let cap = c.bounds().angular_velocity;
    let e = c.set_moving_obstacles(&[shape], &[], &[Vec3::new(f64::NAN, 0.0, 0.0)]);
    assert!(
        matches!(
            e,
            Err(ControlError::NonFinite {
                field: "angular_velocity",
                ..
            })
        ),
        "{e:?}"
    );
    let e = c.set_moving_obstacles(&[shape], &[], &[Vec3::new(0.0, 0.0, 1.5 * cap)]);
    match e {
        Err(ControlError::OutOfRange { field, reason, .. }) => {
            assert_eq!(field, "angular_velocity");
            assert!(reason.contains("angular velocity cap"), "{reason}");
        }
        e => panic!("{e:?}"),
    }
    let e = c.set_moving_obstacles(&[shape, shape], &[], &[Vec3::ZERO]);
    assert!(
        matches!(
            e,
            Err(ControlError::WrongSize {
                field: "angular_velocities",
                got: 1,
                expected: 2,
                ..
            })
        ),
        "{e:?}"
    );
    assert!(c.obstacles().is_empty(), "nothing changes on a refusal");
    c.set_moving_obstacles(&[shape], &[], &[Vec3::new(0.0, 0.0, 0.9 * cap)])
        .unwrap();
    assert_eq!(c.obstacle_velocities(), &[Vec3::ZERO]);
}
