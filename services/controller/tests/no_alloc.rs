//! The loop body allocates and frees nothing (DESIGN.md §2): a counting
//! global allocator, armed only around `RtLoop::cycle` on this thread, sees
//! no heap operation while every kind of input is in flight — goals (one
//! with a posture vector, continuous ones that then trip the watchdog,
//! floods that coalesce in their latest-value slots), gains, obstacles,
//! policy actions, behaviour swaps mid-blend, Jacobian and effective-mass
//! read-outs — on the in-process simulator and on the external backend.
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
        let obstacles = format!(
            r#"[{{"type":"sphere","center":[0.6,-0.3,1.0],"radius":{r},"velocity":[0,0.2,0]}}]"#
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
    mut before: impl FnMut(&mut Host, usize),
) -> usize {
    let mut total = 0;
    for i in 0..cycles {
        before(&mut parts.host, i);
        let (n, _) = heap_ops(|| parts.rt.cycle());
        total += n;
        parts.host.drain(&mut Null);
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
    let n = count_cycles(&mut parts, 400, |host, i| feed(host, i, hand_x));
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
    let n = count_cycles(&mut parts, 400, |host, i| feed(host, i, 0.13));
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
    let n = count_cycles(&mut parts, 300, |host, i| {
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
