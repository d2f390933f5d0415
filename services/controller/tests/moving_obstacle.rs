//! Moving obstacles over the wire (paper Fig. 8): a sphere put on
//! `strata/<robot>/obstacles` (100 Hz, and 10 Hz) moves toward the right forearm at
//! 0.3 m/s until, had the arm stayed, it would cut 1 cm into it. The
//! obstacle constraint keeps the arm's clearance above its safety distance
//! less 1 cm, with the velocity given in the message and with the one the
//! loop estimates from successive updates.

mod common;

use std::sync::{Arc, Mutex};

use tokio::sync::watch;

use common::{controller, robot, robot_dir, sim_config, within};
use strata_model::spatial::Vec3;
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

/// `elbow - wrist` at the standing posture (m, world axes).
fn wrist_to_elbow() -> Vec3 {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let q = collision.standing_configuration(&model).unwrap();
    let mut data = Data::new(&model);
    strata_model::frames_forward_kinematics(&model, &mut data, &q);
    let at = |frame: &str| data.world_from_frame[model.frame_id(frame).unwrap().0].translation;
    at("R_ELBOW_P_S") - at("r_wrist")
}

/// The sphere's approach with `updates` a second, its velocity given or
/// not: the obstacle constraint must engage and keep the clearance above
/// its safety distance less 1 cm while the sphere moves and stands.
async fn approach(give_velocity: bool, updates: f64) {
    // The shipped `reach`: its obstacle constraint guards the right arm.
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
    // at each, the sphere goes where it is at that time (the newest state
    // only: a loop on the simulated clock runs ahead of this test).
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
    let end = hand + wrist_to_elbow() + Vec3::new(0.0, -0.1, -0.05);
    let start = end - Vec3::new(0.0, SPEED * APPROACH, 0.0);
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
        let moving = t < APPROACH;
        let center = start + Vec3::new(0.0, SPEED * t.min(APPROACH), 0.0);
        let mut sphere =
            serde_json::json!({"type": "sphere", "center": center.0, "radius": RADIUS});
        if give_velocity {
            let v = if moving { SPEED } else { 0.0 };
            sphere["velocity"] = serde_json::json!([0.0, v, 0.0]);
        }
        within(b.put(key.clone(), serde_json::json!([sphere]).to_string()))
            .await
            .unwrap();
    }
    handle.shutdown().await;
    // While the sphere moves and then stands (the shutdown ramp after it
    // lets the arm sag).
    let during = |t: f64| t >= t0 && t <= t0 + APPROACH + HOLD;
    let samples = seen.lock().unwrap();
    let run = samples.iter().filter(|(t, ..)| during(*t));
    let min = run.clone().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let engaged = run.clone().any(|s| s.2);
    eprintln!(
        "velocity {} at {updates} Hz: smallest clearance {:.1} mm over {} states",
        if give_velocity { "given" } else { "estimated" },
        1e3 * min,
        run.count()
    );
    assert!(
        engaged,
        "at {updates} Hz: the obstacle constraint never engaged"
    );
    assert!(
        min > SAFETY - 0.01,
        "at {updates} Hz: clearance {:.1} mm, safety distance {:.0} mm",
        1e3 * min,
        1e3 * SAFETY
    );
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
