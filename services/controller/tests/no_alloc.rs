//! The loop body allocates and frees nothing (DESIGN.md §2): a counting
//! global allocator, armed only around `RtLoop::cycle` on this thread, sees
//! no heap operation while every kind of input is in flight — goals (one
//! with a posture vector, continuous ones that then trip the watchdog,
//! floods that coalesce in their latest-value slots), gains, obstacles
//! (moving and turning), policy actions, behaviour swaps mid-blend,
//! Jacobian and effective-mass read-outs — on the in-process simulator and
//! on the external backend.
mod common;

use std::time::Instant;

use common::*;
use strata_controller::Backend;
use strata_controller::realtime::{self, Host, Parts, ReadKind, Sink};
use strata_heap_count::{CountingAllocator, heap_ops};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

struct Null;
impl Sink for Null {
    fn put(&mut self, _: &str, _: Vec<u8>) {}
}

#[test]
fn the_counter_sees_an_allocation_and_a_free_on_its_own_thread() {
    let (n, _) = heap_ops(|| drop(std::hint::black_box(vec![1.0f64; 16])));
    assert_eq!(n, 2);
}

/// Off the loop, between cycles: one input of each kind, chosen by cycle.
fn feed(host: &mut Host, i: usize, hand_x: f64) {
    let now = Instant::now();
    let goal = format!(
        r#"{{"position":[{},-0.368,0.85],"continuous":{}}}"#,
        hand_x + 0.0001 * (i % 50) as f64,
        i < 150
    );
    host.goal("right_hand", goal.as_bytes(), now).unwrap();
    // A flood: all but the last of these are replaced before the loop
    // takes them.
    for k in 0..4 {
        let g = format!(r#"{{"position":[{},0.0,0.8]}}"#, 0.0001 * f64::from(k));
        host.goal("com", g.as_bytes(), now).unwrap();
    }
    if i.is_multiple_of(10) {
        host.gains(
            "right_hand",
            br#"{"stiffness":[90,100,110],"max_velocity":0.4}"#,
        )
        .unwrap();
    }
    if i.is_multiple_of(25) {
        let r = if i.is_multiple_of(50) { 0.1 } else { 0.12 };
        // A moving sphere, and a bar that turns (and, without a given
        // velocity, gets a linear estimate).
        let obstacles = format!(
            r#"[{{"type":"sphere","center":[0.6,-0.3,1.0],"radius":{r},"velocity":[0,0.2,0]}},
                {{"type":"box","center":[0.5,-0.6,1.0],"orientation":[0,0,{s},{c}],"half_extents":[0.3,0.01,0.02],"angular_velocity":[0,0,1.5]}}]"#,
            s = (0.01 * i as f64).sin(),
            c = (0.01 * i as f64).cos(),
        );
        host.obstacles(obstacles.as_bytes()).unwrap();
    }
    if i.is_multiple_of(11) {
        let action = format!(
            r#"{{"policy":"retreat","goals":[{{"primitive":"right_hand","goal":{{"position":[{hand_x},-0.368,0.85]}}}},{{"primitive":"com","goal":{{"position":[0.0,0.0,0.8]}}}}]}}"#
        );
        host.action(action.as_bytes()).unwrap();
    }
    if i.is_multiple_of(7) {
        // Dropped here: the reply (or its refusal) is not what this test checks.
        let _ = host.read("right_hand", ReadKind::Jacobian);
        let _ = host.read("com", ReadKind::EffectiveMass);
    }
    if i % 120 == 60 || i == 70 {
        let mut spec = reach();
        spec.name = format!("reach_{i}");
        let body = serde_json::to_vec(&spec).unwrap();
        let prepared = host.preparer().prepare(&body).unwrap();
        host.install(prepared).unwrap();
    }
    if i.is_multiple_of(30) {
        let posture = host
            .primitives()
            .into_iter()
            .find(|p| p.name == "posture")
            .unwrap();
        let goal = serde_json::json!({ "posture": posture.goal.posture }).to_string();
        host.goal("posture", goal.as_bytes(), now).unwrap();
    }
}

fn count_cycles(
    parts: &mut Parts,
    cycles: usize,
    sink: &mut dyn Sink,
    mut before: impl FnMut(&mut Host, usize),
) -> usize {
    let mut total = 0;
    for i in 0..cycles {
        before(&mut parts.host, i);
        let (n, _) = heap_ops(|| parts.rt.cycle());
        total += n;
        parts.host.drain(sink);
    }
    total
}

#[test]
fn the_loop_body_allocates_nothing_with_every_input_in_flight_on_the_simulator() {
    let mut parts = realtime::split(&sim_config()).unwrap();
    for _ in 0..5 {
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let hand_x = 0.13;
    let n = count_cycles(&mut parts, 400, &mut Null, |host, i| feed(host, i, hand_x));
    assert_eq!(n, 0, "heap operations in 400 cycles");
    let stats = parts.rt.stats();
    assert!(stats.goals_applied >= 400);
    assert!(stats.inputs_coalesced >= 3 * 400, "the flood coalesced");
}

#[test]
fn the_loop_body_allocates_nothing_while_it_records_every_input_and_output() {
    let dir = tempfile::tempdir().unwrap();
    let mut config = sim_config();
    config.record = Some(strata_controller::RecordConfig {
        path: dir.path().join("run.mcap"),
        ..Default::default()
    });
    let mut parts = realtime::split(&config).unwrap();
    for _ in 0..5 {
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let n = count_cycles(&mut parts, 400, &mut Null, |host, i| feed(host, i, 0.13));
    assert_eq!(n, 0, "heap operations in 400 recorded cycles");
    assert!(parts.rt.stats().goals_applied >= 400);
}

#[test]
fn the_loop_body_allocates_nothing_on_the_external_backend_nor_when_its_watchdog_trips() {
    let mut config = sim_config();
    config.backend = Backend::External;
    let mut parts = realtime::split(&config).unwrap();
    // A state at rest in the standing posture.
    let mut sim = realtime::split(&sim_config()).unwrap();
    sim.rt.cycle();
    sim.host.drain(&mut Null);
    let state = sim.host.robot_state().unwrap();
    let mut stamp = 0.0;
    let state_json = |stamp: f64| {
        let mut s = state.clone();
        s.stamp = stamp;
        serde_json::to_vec(&s).unwrap()
    };
    for _ in 0..5 {
        stamp += 0.001;
        parts.host.robot_state_in(&state_json(stamp)).unwrap();
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let n = count_cycles(&mut parts, 300, &mut Null, |host, i| {
        // States stop after 200 cycles: the state watchdog trips.
        if i < 200 {
            stamp += 0.001;
            host.robot_state_in(&state_json(stamp)).unwrap();
        }
        feed(host, i, 0.13);
    });
    assert_eq!(n, 0, "heap operations in 300 cycles");
    assert!(!parts.rt.stats().commanding, "the state watchdog tripped");
}

/// `behaviour` with a left-hand impedance task that reads the left
/// wrist's force sensor.
fn with_sensing(behaviour: strata_schemas::BehaviourSpec) -> strata_schemas::BehaviourSpec {
    let mut v = serde_json::to_value(&behaviour).unwrap();
    v["levels"][2]["primitives"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({
            "name": "left_hand",
            "kind": {"type": "position", "frame": "l_wrist"},
            "law": "impedance",
            "sensor": "left_wrist",
            "gains": {"stiffness": 200, "damping": 40, "inertia": 2.0},
        }));
    serde_json::from_value(v).unwrap()
}

/// A force goal for the left hand every 40 cycles: it re-arms the law
/// after a sensor fault.
fn press_left(host: &mut Host, i: usize) {
    if i.is_multiple_of(40) {
        let goal = br#"{"force":[0.0,0.0,-1.0]}"#;
        host.goal("left_hand", goal, Instant::now()).unwrap();
    }
}

#[test]
fn a_task_reading_a_force_sensor_allocates_nothing_in_the_loop_through_a_fault_and_its_rearm() {
    let mut config = sim_config();
    config.behaviour = with_sensing(reach());
    let mut parts = realtime::split(&config).unwrap();
    for _ in 0..5 {
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let n = count_cycles(&mut parts, 200, &mut Null, |host, i| {
        // Every input but feed's swaps, to a behaviour without the left hand.
        if i < 60 {
            feed(host, i, 0.13);
        }
        if i == 100 {
            let mut spec = with_sensing(reach());
            spec.name = "reach_sensing".into();
            let body = serde_json::to_vec(&spec).unwrap();
            let prepared = host.preparer().prepare(&body).unwrap();
            host.install(prepared).unwrap();
        }
        press_left(host, i);
    });
    assert_eq!(n, 0, "heap operations in 200 cycles on the simulator");

    config.backend = Backend::External;
    let mut parts = realtime::split(&config).unwrap();
    let mut sim = realtime::split(&sim_config()).unwrap();
    sim.rt.cycle();
    sim.host.drain(&mut Null);
    let state = sim.host.robot_state().unwrap();
    assert_eq!(state.contact_forces.len(), 2, "the wrist sensors' readings");
    let mut stamp = 0.0;
    let mut events = Events(Vec::new());
    let n = count_cycles(&mut parts, 300, &mut events, |host, i| {
        // The sensors' readings are missing for 50 cycles: the task falls back.
        let mut s = state.clone();
        if (100..150).contains(&i) {
            s.contact_forces.clear();
        }
        stamp += 0.001;
        s.stamp = stamp;
        host.robot_state_in(&serde_json::to_vec(&s).unwrap())
            .unwrap();
        press_left(host, i);
    });
    assert_eq!(
        n, 0,
        "heap operations in 300 cycles on the external backend"
    );
    let faults = events.0.iter().filter(|e| e.contains(r#""type":"sensor""#));
    // At cycle 100, and again after the force goal of cycle 120 re-armed
    // the law while the readings were still missing; the re-arm of cycle
    // 160, with the readings back, holds.
    assert_eq!(faults.count(), 2, "the faults of the missing readings");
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

#[test]
fn estimating_the_base_allocates_nothing_in_the_loop() {
    let mut config = sim_config();
    config.backend = Backend::InProcess {
        sim: strata_sim::SimConfig::default().with_hardware_sensors(),
        clock: strata_controller::Clock::Simulated,
    };
    config.estimate_base = true;
    let mut parts = realtime::split(&config).unwrap();
    for _ in 0..5 {
        parts.rt.cycle();
        parts.host.drain(&mut Null);
    }
    let n = count_cycles(&mut parts, 300, &mut Null, |host, i| {
        feed(host, i.min(59), 0.13)
    });
    assert_eq!(n, 0, "heap operations in 300 cycles estimating the base");
    let estimate = parts.rt.base_estimate().expect("the base was estimated");
    assert!(estimate.truth.is_some(), "the simulator's truth was kept");
}
