//! One estimator update on JVRC-1 standing (`cargo bench -p strata-estimate`):
//! with measured joint velocities, and with joint positions only
//! (differenced). The control cycle's budget is 1 ms.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use strata_estimate::Settings;

fn update(c: &mut Criterion) {
    let mut rig = common::Rig::new(common::hardware_like());
    let (est, mut data) = rig.estimator(Settings::default());
    let mut sample = rig.hw.read(rig.sim.sensors(), true);
    let dt = 1e-3;
    c.bench_function("estimate_update_jvrc1", |b| {
        b.iter(|| {
            sample.stamp += dt;
            est.update(&mut data, std::hint::black_box(&sample))
                .unwrap()
        })
    });
    sample.joint_velocities = None;
    c.bench_function("estimate_update_jvrc1_positions_only", |b| {
        b.iter(|| {
            sample.stamp += dt;
            est.update(&mut data, std::hint::black_box(&sample))
                .unwrap()
        })
    });
}

criterion_group!(benches, update);
criterion_main!(benches);
