//! Moving obstacles over the wire (paper Fig. 8): a sphere put on
//! `strata/<robot>/obstacles` (100 Hz, and 10 Hz) moves toward the right forearm at
//! 0.3 m/s until, had the arm stayed, it would cut 1 cm into it; a bar
//! turning about a vertical axis sweeps its side into the forearm at
//! 0.3 m/s the same way. The obstacle constraint keeps the arm's clearance
//! above its safety distance less 1 cm, with the velocity given in the
//! message and with the one the loop estimates from successive updates;
//! for the bar, with its angular velocity given.

mod common;

use std::sync::{Arc, Mutex};

use tokio::sync::watch;

use common::{controller, robot, robot_dir, sim_config, within};
use strata_control::Shape;
use strata_control::geometry::capsule_shape;
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, LoadedRobot};
use strata_schemas::PrimitiveStateMsg;
use strata_schemas::keys::{self, Id};

/// The obstacle constraint's safety distance in `reach` (m).
const SAFETY: f64 = 0.05;
const SPEED: f64 = 0.3;
const RADIUS: f64 = 0.06;
/// Seconds of approach, then of standing still at the end.
const APPROACH: f64 = 1.0;
const HOLD: f64 = 0.5;

/// The standing posture's frame placements, and the right forearm
/// capsule's axis ends and radius there (world).
fn standing() -> (impl Fn(&str) -> Vec3, (Vec3, Vec3, f64)) {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let q = collision.standing_configuration(&model).unwrap();
    let mut data = Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut data, &q);
    let cap = collision
        .capsules
        .iter()
        .find(|c| c.name == "right_forearm")
        .unwrap();
    let o = data.world_from_frame[model.frame_id(&cap.link).unwrap().0];
    let forearm = (
        o.act_point(&Vec3(cap.a)),
        o.act_point(&Vec3(cap.b)),
        cap.radius,
    );
    let at = move |frame: &str| data.world_from_frame[model.frame_id(frame).unwrap().0].translation;
    (at, forearm)
}

/// `elbow - wrist` at the standing posture (m, world axes).
fn wrist_to_elbow() -> Vec3 {
    let (at, _) = standing();
    at("R_ELBOW_P_S") - at("r_wrist")
}

/// Runs the shipped `reach` (its obstacle constraint guards the right arm)
/// and puts `obstacle(hand, t)` on the obstacles key at `updates` a second,
/// `hand` the right hand's first position and `t` the loop time since then,
/// for `APPROACH + HOLD` seconds. The obstacle constraint must engage and
/// keep the clearance above its safety distance less 1 cm; returns the
/// smallest clearance.
async fn sweep(what: &str, updates: f64, obstacle: impl Fn(Vec3, f64) -> serde_json::Value) -> f64 {
    let mut config = sim_config();
    config.behaviour =
        strata_behaviours::read_behaviour(&robot_dir().join("behaviours/reach.json")).unwrap();
    let (handle, _a, b) = controller(config).await;
    let seen = Arc::new(Mutex::new(Vec::new()));
    let record = seen.clone();
    let obstacles = Id::new("obstacles").unwrap();
    let _watch = within(
        b.declare_subscriber(keys::primitive_state(&robot(), &obstacles))
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                if let Ok(s) = serde_json::from_slice::<PrimitiveStateMsg>(&bytes) {
                    let mut r = record.lock().unwrap();
                    r.push((s.stamp, s.distance.unwrap_or(f64::INFINITY), s.active));
                }
            }),
    )
    .await
    .unwrap();
    // The hand's states (100 Hz, stamped in loop time) pace the updates:
    // at each, the obstacle goes where it is at that time (the newest
    // state only: a loop on the simulated clock runs ahead of this test).
    let (tx, mut rx) = watch::channel(None);
    let _hand = within(
        b.declare_subscriber(keys::primitive_state(
            &robot(),
            &Id::new("right_hand").unwrap(),
        ))
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            if let Ok(s) = serde_json::from_slice::<PrimitiveStateMsg>(&bytes)
                && s.rows == 3
            {
                tx.send_replace(Some((
                    s.stamp,
                    Vec3::new(s.position[0], s.position[1], s.position[2]),
                )));
            }
        }),
    )
    .await
    .unwrap();
    let (t0, hand) = within(async {
        loop {
            rx.changed().await.unwrap();
            if let Some(first) = *rx.borrow_and_update() {
                return first;
            }
        }
    })
    .await;
    let key = keys::obstacles(&robot());
    let mut next = 0.0;
    loop {
        within(rx.changed()).await.unwrap();
        let Some((stamp, _)) = *rx.borrow_and_update() else {
            continue;
        };
        let t = stamp - t0;
        if t > APPROACH + HOLD {
            break;
        }
        if t < next {
            continue;
        }
        next = t + 1.0 / updates;
        let payload = serde_json::json!([obstacle(hand, t)]).to_string();
        within(b.put(key.clone(), payload)).await.unwrap();
    }
    handle.shutdown().await;
    // While the obstacle moves and then stands (the shutdown ramp after it
    // lets the arm sag).
    let during = |t: f64| t >= t0 && t <= t0 + APPROACH + HOLD;
    let samples = seen.lock().unwrap();
    let run = samples.iter().filter(|(t, ..)| during(*t));
    let min = run.clone().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let engaged = run.clone().any(|s| s.2);
    eprintln!(
        "{what} at {updates} Hz: smallest clearance {:.1} mm over {} states",
        1e3 * min,
        run.count()
    );
    assert!(
        engaged,
        "{what} at {updates} Hz: the obstacle constraint never engaged"
    );
    assert!(
        min > SAFETY - 0.01,
        "{what} at {updates} Hz: clearance {:.1} mm, safety distance {:.0} mm",
        1e3 * min,
        1e3 * SAFETY
    );
    min
}

/// The sphere's approach with `updates` a second, its velocity given or
/// not.
async fn approach(give_velocity: bool, updates: f64) {
    let what = if give_velocity {
        "sphere, velocity given,"
    } else {
        "sphere, velocity estimated,"
    };
    sweep(what, updates, |hand, t| {
        let end = hand + wrist_to_elbow() + Vec3::new(0.0, -0.1, -0.05);
        let start = end - Vec3::new(0.0, SPEED * APPROACH, 0.0);
        let center = start + Vec3::new(0.0, SPEED * t.min(APPROACH), 0.0);
        let mut sphere =
            serde_json::json!({"type": "sphere", "center": center.0, "radius": RADIUS});
        if give_velocity {
            let v = if t < APPROACH { SPEED } else { 0.0 };
            sphere["velocity"] = serde_json::json!([0.0, v, 0.0]);
        }
        sphere
    })
    .await;
}

#[tokio::test(flavor = "multi_thread")]
async fn a_sphere_moved_over_the_wire_at_0_3_m_s_keeps_clear_of_the_forearm_with_its_velocity() {
    approach(true, 100.0).await;
}

/// Without velocity, at the hand's state rate (100 Hz) and at a camera's
/// (10 Hz: the sphere jumps 3 cm an update, and moves on between updates
/// with the estimate).
#[tokio::test(flavor = "multi_thread")]
async fn a_sphere_moved_without_velocity_keeps_clear_with_the_estimated_one() {
    for updates in [100.0, 10.0] {
        approach(false, updates).await;
    }
}

/// The bar: `BAR_REACH` from its pivot to the forearm, `BAR_HALF` its half
/// length, turning at `SPEED / BAR_REACH` about the vertical through its
/// centre, the pivot, so that its side sweeps into the forearm at `SPEED`.
const BAR_REACH: f64 = 0.3;
const BAR_HALF: f64 = 0.32;
/// Its start: this far (rad) from pointing at the forearm, in front of it.
const BAR_START: f64 = 1.0;

/// A bar 2 cm by 4 cm in section and `2 BAR_HALF` long, level, centred at
/// `pivot`, turned by `angle` about the vertical from pointing along +y.
fn bar(pivot: Vec3, angle: f64) -> Shape {
    Shape::Box {
        center: pivot,
        rotation: Mat3::exp(&Vec3::new(0.0, 0.0, angle + std::f64::consts::FRAC_PI_2)),
        half_extents: Vec3::new(BAR_HALF, 0.01, 0.02),
    }
}

/// A bar (a long thin box) level with the forearm's middle, its centre
/// `BAR_REACH` to the forearm's right, starts `BAR_START` rad in front of
/// pointing at it and turns about the vertical through its centre toward
/// the arm (its side at the forearm at 0.3 m/s, the angular velocity in
/// each update) until, had the arm stayed, it would cut 1 cm into the
/// forearm (found on the controller's own capsule-box distance at the
/// standing posture); then it stands. Updates at 100 Hz.
#[tokio::test(flavor = "multi_thread")]
async fn a_bar_turning_toward_the_forearm_over_the_wire_keeps_clear_with_its_angular_velocity() {
    let (at, (a, b, r)) = standing();
    let wrist = at("r_wrist");
    let (a, b) = (a - wrist, b - wrist);
    let pivot = (a + b).scale(0.5) - Vec3::new(0.0, BAR_REACH, 0.0);
    let omega = SPEED / BAR_REACH;
    // The angle (from pointing at the forearm) at which the bar cuts 1 cm
    // into it, by bisection on the distance, which grows with the angle.
    let cut = |angle: f64| capsule_shape(&a, &b, r, &bar(pivot, -angle)).distance + 0.01;
    let (mut lo, mut hi) = (0.0, BAR_START);
    assert!(cut(lo) < 0.0 && cut(hi) > 0.15, "{} {}", cut(lo), cut(hi));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if cut(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let turn = (BAR_START - hi) / omega;
    sweep("bar, angular velocity given,", 100.0, move |hand, t| {
        let turning = t < turn;
        // The bar's long axis, turned from +x: `angle + pi/2` about z.
        let half = 0.5 * (omega * t.min(turn) - BAR_START + std::f64::consts::FRAC_PI_2);
        serde_json::json!({
            "type": "box",
            "center": (hand + pivot).0,
            "orientation": [0.0, 0.0, half.sin(), half.cos()],
            "half_extents": [BAR_HALF, 0.01, 0.02],
            "angular_velocity": [0.0, 0.0, if turning { omega } else { 0.0 }],
        })
    })
    .await;
}
