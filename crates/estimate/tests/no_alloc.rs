//! `Estimator::start` and `Estimator::update` touch no heap, in every path
//! (measured and differenced joint rates, a stale IMU, a saturated foot,
//! a refused stamp): the counting allocator of strata-heap-count.

mod common;

use common::*;
use strata_estimate::{Settings, Start};
use strata_heap_count::{CountingAllocator, heap_ops};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn start_and_update_allocate_nothing() {
    let mut rig = Rig::new(hardware_like());
    let settings = Settings {
        force_range: Some(400.0),
        ..Settings::default()
    };
    let est = strata_estimate::Estimator::new(&rig.model, &rig.collision, settings).unwrap();
    let mut data = est.data();
    let (probe, ()) = heap_ops(|| drop(std::hint::black_box(vec![0u8; 8])));
    assert_eq!(probe, 2, "the counting allocator is installed");
    let s = rig.hw.read(rig.sim.sensors(), true);
    let start = Start::OnGround {
        ground_height: 0.0,
        xy: [0.0; 2],
        yaw: 0.0,
    };
    let (ops, r) = heap_ops(|| est.start(&mut data, &s, start));
    r.unwrap();
    assert_eq!(ops, 0, "start");
    let mut total = 0;
    let mut frozen = None;
    for i in 0..600 {
        rig.cycle(0.0);
        let mut s = rig.hw.read(rig.sim.sensors(), i % 2 == 0);
        let saturated = [[0.0, 0.0, 400.0], s.foot_forces[1]];
        match i / 100 {
            // IMU frozen for 100 samples.
            2 => s.imu = *frozen.get_or_insert(s.imu),
            // Left foot saturated.
            3 => s.foot_forces = &saturated,
            _ => {}
        }
        let (ops, r) = heap_ops(|| {
            let faults = est.update(&mut data, &s);
            let again = est.update(&mut data, &s);
            (faults, again)
        });
        let (faults, again) = r;
        assert!(faults.is_ok() && again.is_err());
        total += ops;
    }
    assert_eq!(total, 0, "heap operations in 1200 updates");
}
