//! `Simulator::step` (and the standing controller) allocate nothing: a
//! counting global allocator over many steps with every feature on.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use strata_sim::{Against, SensorNoise, SimConfig};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_and_standing_controller_allocate_nothing() {
    let config = SimConfig {
        noise: SensorNoise {
            joint_position: 1e-4,
            joint_velocity: 1e-3,
            gyroscope: 1e-3,
            ..SensorNoise::default()
        },
        sensor_delay_steps: 3,
        joint_friction: Some(0.05),
        ..SimConfig::default()
    };
    let world = busy_world();
    let mut s = Standing::new(config, world);
    s.sim
        .push("WAIST_R_S", [20.0, 0.0, 0.0], [0.0; 3], 0.3)
        .unwrap();
    s.sim
        .schedule_push(
            "L_WRIST_Y_S",
            [0.0, 0.0, -10.0],
            [0.0; 3],
            Some([0.0, 0.0, -0.1]),
            0.35,
            0.2,
        )
        .unwrap();
    for _ in 0..20 {
        s.cycle();
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    // Contacts seen against the ground and each obstacle (no allocation to count them).
    let mut seen = [0usize; 4];
    let mut rows = 0;
    for _ in 0..600 {
        let r = s.cycle();
        rows = rows.max(r.constraint_rows);
        for c in s.sim.contacts() {
            match c.against {
                Against::Ground => seen[0] += 1,
                Against::Obstacle(i) => seen[1 + i] += 1,
                Against::Capsule(_) => {}
            }
        }
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    println!("contacts with ground, table, ball, pole: {seen:?}; at most {rows} rows");
    assert!(
        seen.iter().all(|&n| n > 0),
        "every obstacle should be touched: {seen:?}"
    );
    assert_eq!(
        after - before,
        0,
        "{} allocations in 600 control cycles",
        after - before
    );
}
