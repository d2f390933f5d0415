//! `Simulator::step` (and the standing controller) touch no heap: the
//! counting allocator of strata-heap-count (allocations and frees on this
//! thread) over many steps with every feature on (force sensors on both
//! wrists among them, one touching the table and pushed).

mod common;

use common::*;
use strata_heap_count::{CountingAllocator, heap_ops};
use strata_sim::{Against, ForceSensor, SensorNoise, SimConfig, WrenchNoise};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn step_and_standing_controller_allocate_nothing() {
    let config = SimConfig {
        noise: SensorNoise {
            joint_position: 1e-4,
            joint_velocity: 1e-3,
            gyroscope: 1e-3,
            ..SensorNoise::default()
        },
        wrench_noise: WrenchNoise {
            force: 0.2,
            torque: 0.01,
        },
        sensor_delay_steps: 3,
        joint_friction: Some(0.05),
        ..SimConfig::default()
    };
    let world = busy_world();
    let mut s = Standing::new(config, world);
    let wrist = |name: &str, frame: &str| ForceSensor {
        name: name.into(),
        frame: frame.into(),
    };
    s.sim
        .set_force_sensors(&[
            wrist("right_wrist", "rhsensor"),
            wrist("left_wrist", "lhsensor"),
        ])
        .unwrap();
    s.sim
        .push("WAIST_R_S", [20.0, 0.0, 0.0], [0.0; 3], 0.3)
        .unwrap();
    let (down, below_wrist) = ([0.0, 0.0, -10.0], Some([0.0, 0.0, -0.1]));
    s.sim
        .schedule_push("L_WRIST_Y_S", down, [0.0; 3], below_wrist, 0.35, 0.2)
        .unwrap();
    for _ in 0..20 {
        s.cycle();
    }
    let (probe, ()) = heap_ops(|| drop(std::hint::black_box(vec![0u8; 8])));
    assert_eq!(probe, 2, "the counting allocator is installed");
    // Contacts seen against the ground and each obstacle (no allocation to count them).
    let mut seen = [0usize; 4];
    let mut rows = 0;
    let (ops, ()) = heap_ops(|| {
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
    });
    println!("contacts with ground, table, ball, pole: {seen:?}; at most {rows} rows");
    assert!(
        seen.iter().all(|&n| n > 0),
        "every obstacle should be touched: {seen:?}"
    );
    assert_eq!(ops, 0, "{ops} heap operations in 600 control cycles");
}
