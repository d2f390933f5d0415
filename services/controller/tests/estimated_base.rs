//! The floating base estimated in the loop (issue 18): the in-process
//! simulator read as hardware would be (joints, base IMU, sole forces in
//! their own axes; hardware's noise, biases and a 2-step delay), the base
//! from `strata-estimate`, and the simulator's own base as ground truth.
//! Standing 30 s, the `reach` teleop sequence, the push scenario's push;
//! and the hardware-shaped robot protocol's refusals and faults.

mod common;

use std::collections::VecDeque;
use std::time::Instant;

use common::*;
use strata_controller::realtime::{self, Host, Parts, Sink};
use strata_controller::{Backend, Clock, ControllerConfig};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, LoadedRobot};
use strata_schemas::{BehaviourSpec, ContactForceMsg, ImuMsg, RobotStateMsg, WrenchAxes, code};
use strata_sim::SimConfig;

struct Null;
impl Sink for Null {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

/// Keeps the events a drain publishes.
struct Events(Vec<String>);
impl Sink for Events {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        if key.ends_with("/events") {
            self.0.push(String::from_utf8_lossy(&payload).into_owned());
        }
    }
}

fn shipped(name: &str) -> BehaviourSpec {
    strata_behaviours::read_behaviour(&robot_dir().join(format!("behaviours/{name}.json"))).unwrap()
}

/// The in-process simulator with hardware's sensors, the base estimated.
fn hardware(behaviour: BehaviourSpec) -> ControllerConfig {
    let mut c = ControllerConfig::new(robot(), robot_dir(), behaviour);
    c.backend = Backend::InProcess {
        sim: SimConfig::default().with_hardware_sensors(),
        clock: Clock::Simulated,
    };
    c.estimate_base = true;
    c
}

/// Errors of the estimate against the simulator's base at the estimate's
/// stamp (the sensors are late).
#[derive(Default, Debug)]
struct Errors {
    orientation_sq: f64,
    velocity_sq: f64,
    height_max: f64,
    n: usize,
    truth: VecDeque<(f64, Vec<f64>, Vec<f64>)>,
}

impl Errors {
    fn sample(&mut self, parts: &Parts) {
        let (t, q, v) = parts.rt.ground_truth().unwrap();
        self.truth.push_back((t, q[..7].to_vec(), v[..6].to_vec()));
        if self.truth.len() > 20 {
            self.truth.pop_front();
        }
        let Some(e) = parts.rt.base_estimate() else {
            return;
        };
        let Some((_, q, v)) = self.truth.iter().find(|(t, ..)| (t - e.stamp).abs() < 1e-6) else {
            return;
        };
        let rotation = |p: &[f64]| Mat3::from_quaternion(&[p[3], p[4], p[5], p[6]]);
        let angle = rotation(q).tr_mul_mat(&rotation(&e.base_pose)).log().norm();
        let dv = Vec3::new(v[0], v[1], v[2])
            - Vec3::new(e.base_twist[0], e.base_twist[1], e.base_twist[2]);
        self.orientation_sq += angle * angle;
        self.velocity_sq += dv.norm().powi(2);
        self.height_max = self.height_max.max((q[2] - e.base_pose[2]).abs());
        self.n += 1;
    }
    fn orientation_rms_deg(&self) -> f64 {
        (self.orientation_sq / self.n as f64).sqrt().to_degrees()
    }
    fn velocity_rms(&self) -> f64 {
        (self.velocity_sq / self.n as f64).sqrt()
    }
    /// Asserts the errors are within `orientation` (deg RMS), `height` (m,
    /// max) and `velocity` (m/s RMS).
    fn within(&self, what: &str, orientation: f64, height: f64, velocity: f64) {
        assert!(self.n > 0, "{what}: no estimate");
        let (o, h, v) = (
            self.orientation_rms_deg(),
            self.height_max,
            self.velocity_rms(),
        );
        println!(
            "{what}: orientation {o:.3} deg RMS, height {:.2} mm max, velocity {:.2} cm/s RMS over {} states",
            h * 1e3,
            v * 1e2,
            self.n
        );
        assert!(o < orientation, "{what}: orientation error {o} deg RMS");
        assert!(h < height, "{what}: height error {h} m");
        assert!(v < velocity, "{what}: velocity error {v} m/s RMS");
    }
    /// The issue's targets: 0.5 deg RMS, 5 mm, 2 cm/s RMS.
    fn check(&self, what: &str) {
        self.within(what, 0.5, 0.005, 0.02);
    }
}

/// Runs `cycles` cycles, each after `before`, measuring the estimate.
fn run(
    parts: &mut Parts,
    cycles: usize,
    errors: &mut Errors,
    mut before: impl FnMut(&mut Parts, usize),
) {
    for i in 0..cycles {
        before(parts, i);
        parts.rt.cycle();
        parts.host.drain(&mut Null);
        errors.sample(parts);
    }
}

/// The true base height (m) and whether the robot stands (base above
/// 80 % of its start).
fn standing(parts: &Parts, z0: f64) -> bool {
    let (_, q, _) = parts.rt.ground_truth().unwrap();
    q[2] > 0.8 * z0
}

#[test]
fn standing_30_s_on_the_estimated_base_tracks_the_true_base() {
    let mut parts = realtime::split(&hardware(shipped("stand"))).unwrap();
    let mut errors = Errors::default();
    run(&mut parts, 10, &mut errors, |_, _| {});
    let z0 = parts.rt.ground_truth().unwrap().1[2];
    run(&mut parts, 30_000, &mut errors, |_, _| {});
    errors.check("standing 30 s");
    assert!(standing(&parts, z0), "the robot fell");
    let stats = parts.rt.stats();
    assert!(stats.commanding && stats.estimate.is_some(), "{stats:?}");
    let e = stats.estimate.unwrap();
    assert!(
        e.contacts[0] && e.contacts[1],
        "both soles in contact: {e:?}"
    );
}

/// The right hand's true position (m, world).
fn true_hand(parts: &Parts, model: &strata_model::Model, data: &mut Data) -> Vec3 {
    let (_, q, _) = parts.rt.ground_truth().unwrap();
    strata_model::frames_forward_kinematics(model, data, q);
    data.world_from_frame[model.frame_id("r_wrist").unwrap().0].translation
}

#[test]
fn the_reach_sequence_on_the_estimated_base_puts_the_true_hand_within_1_cm() {
    let LoadedRobot { model, .. } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let mut data = Data::new(&model);
    let mut parts = realtime::split(&hardware(shipped("reach"))).unwrap();
    let mut errors = Errors::default();
    run(&mut parts, 200, &mut errors, |_, _| {});
    let start = true_hand(&parts, &model, &mut data);
    for (dx, dy, dz) in [(0.10, 0.0, 0.05), (0.05, -0.08, 0.12), (0.12, 0.04, -0.02)] {
        let target = start + Vec3::new(dx, dy, dz);
        let goal = format!(
            r#"{{"position":[{},{},{}]}}"#,
            target.x(),
            target.y(),
            target.z()
        );
        parts
            .host
            .goal("right_hand", goal.as_bytes(), Instant::now())
            .unwrap();
        run(&mut parts, 2000, &mut errors, |_, _| {});
        let off = (true_hand(&parts, &model, &mut data) - target).norm();
        println!("target {target:?}: true hand {:.1} mm off", off * 1e3);
        assert!(off < 0.01, "the true hand is {off} m from {target:?}");
    }
    errors.check("reach");
}

/// The push scenario's push (13 % of the weight on the waist for 0.1 s)
/// under the sensor noise of ten seeds: the robot stands through each, and
/// the estimate meets the issue's targets in each. JVRC-1 rolls onto its
/// toes and, for a few milliseconds, off the ground under this push even
/// with its true base given; before the estimator took the base's own
/// acceleration out of the accelerometer, held the legs of rolling feet
/// unused and started the gyroscope bias at its reading, 6 of 14 seeds fell
/// (0.70 deg RMS, 8.5 mm on seed 0).
#[test]
fn the_push_scenarios_push_is_survived_on_the_estimated_base_for_ten_noise_seeds() {
    for seed in 0..10 {
        let mut config = hardware(shipped("stand"));
        if let Backend::InProcess { sim, .. } = &mut config.backend {
            sim.seed = seed;
        }
        let mut parts = realtime::split(&config).unwrap();
        let mut errors = Errors::default();
        run(&mut parts, 500, &mut errors, |_, _| {});
        let z0 = parts.rt.ground_truth().unwrap().1[2];
        let sim = parts.rt.simulator_mut().unwrap();
        let weight = 9.81 * sim.model().total_mass();
        sim.push("WAIST_R_S", [0.13 * weight, 0.0, 0.0], [0.0; 3], 0.1)
            .unwrap();
        run(&mut parts, 3500, &mut errors, |_, _| {});
        assert!(standing(&parts, z0), "seed {seed}: the robot fell");
        errors.check(&format!("push, seed {seed}"));
    }
}

/// Keeps the telemetry a drain publishes.
struct Telemetry(Vec<serde_json::Value>);
impl Sink for Telemetry {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        if key.ends_with("/telemetry") {
            self.0.push(serde_json::from_slice(&payload).unwrap());
        }
    }
}

#[test]
fn the_telemetry_carries_the_simulators_true_base_at_the_estimates_stamp() {
    let mut parts = realtime::split(&hardware(shipped("stand"))).unwrap();
    let mut truths = VecDeque::new();
    let mut published = Telemetry(Vec::new());
    for _ in 0..300 {
        parts.rt.cycle();
        parts.host.drain(&mut published);
        let (t, q, v) = parts.rt.ground_truth().unwrap();
        truths.push_back((t, q[..7].to_vec(), v[..6].to_vec()));
    }
    let (now, ..) = parts.rt.ground_truth().unwrap();
    let e = parts.rt.stats().estimate.expect("an estimate");
    let truth = e.truth.expect("the simulator's base beside the estimate");
    assert_eq!(truth.stamp, e.stamp);
    // The last cycle read a state measured 2 steps late, then stepped the
    // simulator once: the truth is 3 steps behind the simulator's time.
    assert!((now - e.stamp - 0.003).abs() < 1e-9, "{now} {}", e.stamp);
    let (_, q, v) = truths
        .iter()
        .find(|(t, ..)| *t == truth.stamp)
        .expect("the simulator stepped through the estimate's stamp");
    assert_eq!(
        (&truth.base_pose[..], &truth.base_twist[..]),
        (&q[..], &v[..])
    );
    // On the wire too, about 10 times a second.
    assert!(published.0.len() >= 2, "{} telemetry", published.0.len());
    let last = published.0.last().unwrap();
    let wire = &last["estimate"]["truth"];
    assert_eq!(wire["stamp"], last["estimate"]["stamp"], "{last}");
    assert_eq!(
        wire["base_pose"].as_array().map(Vec::len),
        Some(7),
        "{last}"
    );
}

#[test]
fn without_estimation_or_without_the_simulator_the_telemetry_has_no_truth() {
    let mut plain = hardware(shipped("stand"));
    plain.estimate_base = false;
    let mut parts = realtime::split(&plain).unwrap();
    let mut published = Telemetry(Vec::new());
    for _ in 0..200 {
        parts.rt.cycle();
        parts.host.drain(&mut published);
    }
    assert!(parts.rt.ground_truth().is_some());
    assert_eq!(parts.rt.stats().estimate, None);
    assert!(!published.0.is_empty());
    for t in &published.0 {
        assert!(t.get("estimate").is_none(), "{t}");
    }
    // An external robot estimated: the estimate, no truth.
    let mut parts = external(true);
    feed(&mut parts, 0, 100, |_, _| {});
    let e = parts.rt.base_estimate().expect("an estimate");
    assert_eq!(e.truth, None);
}

/// A hardware-shaped state of JVRC-1 standing at rest: joints, the IMU
/// reading gravity, half the weight on each sole in its own axes.
fn hardware_state(stamp: f64) -> RobotStateMsg {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&robot_dir(), "jvrc1").unwrap();
    let q = collision.standing_configuration(&model).unwrap();
    let half = 0.5 * 9.81 * model.total_mass();
    RobotStateMsg {
        stamp,
        q: q[7..].to_vec(),
        v: vec![0.0; model.nv - 6],
        contact_forces: collision
            .soles
            .iter()
            .map(|s| ContactForceMsg {
                name: s.name.clone(),
                wrench: [0.0, 0.0, half, 0.0, 0.0, 0.0],
                stamp: None,
                axes: WrenchAxes::Sensor,
            })
            .collect(),
        dof_names: None,
        imu: Some(ImuMsg {
            stamp: None,
            orientation: None,
            angular_velocity: [0.0; 3],
            linear_acceleration: [0.0, 0.0, 9.81],
        }),
    }
}

fn external(estimate: bool) -> Parts {
    let mut c = hardware(reach());
    c.backend = Backend::External;
    c.estimate_base = estimate;
    realtime::split(&c).unwrap()
}

fn refusal(host: &mut Host, state: &RobotStateMsg) -> strata_schemas::WireError {
    host.robot_state_in(&serde_json::to_vec(state).unwrap())
        .unwrap_err()
}

#[test]
fn a_state_without_the_base_is_refused_naming_what_is_missing() {
    let mut plain = external(false);
    let e = refusal(&mut plain.host, &hardware_state(0.001));
    assert_eq!((e.code, e.path.as_str()), (code::MISSING_FIELD, "q"));
    assert!(e.message.contains("--estimate-base"), "{e}");

    let mut parts = external(true);
    let mut s = hardware_state(0.001);
    s.imu = None;
    let e = refusal(&mut parts.host, &s);
    assert_eq!((e.code, e.path.as_str()), (code::MISSING_FIELD, "imu"));
    let mut s = hardware_state(0.001);
    s.contact_forces.remove(1);
    let e = refusal(&mut parts.host, &s);
    assert_eq!(
        (e.code, e.path.as_str()),
        (code::MISSING_FIELD, "contact_forces")
    );
    assert!(e.message.contains("right_foot"), "{e}");
    let mut s = hardware_state(0.001);
    s.contact_forces[0].axes = WrenchAxes::World;
    let e = refusal(&mut parts.host, &s);
    assert_eq!(e.path, "contact_forces[0].axes");
    let mut s = hardware_state(0.001);
    s.imu.as_mut().unwrap().angular_velocity[1] = f64::NAN;
    let e = refusal(&mut parts.host, &s);
    assert_eq!(e.path, "imu.angular_velocity[1]");
    let mut s = hardware_state(0.001);
    s.v.pop();
    let e = refusal(&mut parts.host, &s);
    assert_eq!((e.code, e.path.as_str()), (code::WRONG_LENGTH, "v"));
}

/// Feeds `states` hardware-shaped states made by `edit` from the resting
/// one; the events and whether the loop commands torques at the end.
fn feed(
    parts: &mut Parts,
    from: usize,
    states: usize,
    mut edit: impl FnMut(usize, &mut RobotStateMsg),
) -> (Vec<String>, bool) {
    let mut events = Events(Vec::new());
    for i in from..from + states {
        let mut s = hardware_state(0.001 * (i + 1) as f64);
        edit(i, &mut s);
        parts
            .host
            .robot_state_in(&serde_json::to_vec(&s).unwrap())
            .unwrap();
        parts.rt.cycle();
        parts.host.drain(&mut events);
    }
    (events.0, parts.rt.stats().commanding)
}

fn estimation_events(events: &[String]) -> Vec<&String> {
    events
        .iter()
        .filter(|e| e.contains(r#""type":"estimation""#))
        .collect()
}

#[test]
fn an_imu_that_stops_is_reported_once_and_the_estimate_goes_on_from_the_feet() {
    let mut parts = external(true);
    let (events, commanding) = feed(&mut parts, 0, 100, |_, _| {});
    assert!(estimation_events(&events).is_empty(), "{events:?}");
    assert!(commanding);
    // The IMU's stamp freezes at 0.1 s.
    let (events, commanding) = feed(&mut parts, 100, 300, |_, s| {
        s.imu.as_mut().unwrap().stamp = Some(0.1)
    });
    let faults = estimation_events(&events);
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert!(faults[0].contains("IMU"), "{faults:?}");
    assert!(commanding, "the controller stopped on a stale IMU");
    let e = parts.rt.base_estimate().unwrap();
    assert!(e.base_pose.iter().all(|x| x.is_finite()), "{e:?}");
}

#[test]
fn a_saturated_foot_sensor_is_reported_and_the_other_foot_carries_the_estimate() {
    let mut parts = external(true);
    feed(&mut parts, 0, 100, |_, _| {});
    let (events, commanding) = feed(&mut parts, 100, 100, |_, s| {
        s.contact_forces[0].wrench[2] = 1.0e5
    });
    let faults = estimation_events(&events);
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert!(faults[0].contains("saturated"), "{faults:?}");
    assert!(commanding);
}

#[test]
fn a_stamp_that_jumps_backwards_is_refused_reported_and_damping_follows() {
    let mut parts = external(true);
    feed(&mut parts, 0, 100, |_, _| {});
    // Stamps go back to the start and stay behind the last accepted one.
    let (events, commanding) = feed(&mut parts, 100, 60, |i, s| {
        s.stamp = 0.001 * (i - 100) as f64
    });
    let faults = estimation_events(&events);
    assert_eq!(faults.len(), 1, "{faults:?}");
    assert!(faults[0].contains("not after"), "{faults:?}");
    assert!(
        !commanding,
        "past the state watchdog the controller holds with damping"
    );
}
