//! The reference control cycle on JVRC-1 (see `strata_testkit::reference`)
//! and its parts: the model update (CRBA, factorization, b + g, drift
//! accelerations, CoM), and the small eigen-decompositions of the
//! feasibility monitor. Projections are the rest.

use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use strata_model::dense::symmetric_eigen;
use strata_model::*;
use strata_testkit::reference;

fn bench(c: &mut Criterion) {
    let (model, collision) = strata_testkit::jvrc1();
    let model = Arc::new(model);
    let states = reference::states(&model, &collision);
    let mut ctrl = reference::controller(model.clone(), &collision, &states[0].0).unwrap();
    for _ in 0..200 {
        ctrl.update(&states[0].0, &states[0].1, 0.001).unwrap();
    }
    let live: usize = ctrl
        .primitives()
        .iter()
        .filter(|p| p.name == "joint_limits" || p.name == "obstacles")
        .map(|p| p.state.rows)
        .sum();
    eprintln!("reference cycle: {live} live constraint rows");
    let mut g = c.benchmark_group("jvrc1");
    let mut k = 0;
    g.bench_function("control_cycle", |b| {
        b.iter(|| {
            k = (k + 1) % states.len();
            black_box(
                ctrl.update(&states[k].0, &states[k].1, 0.001)
                    .unwrap()
                    .torque[0],
            )
        })
    });
    let mut d = Data::new(&model);
    let zero = vec![0.0; model.nv];
    g.bench_function("cycle_model_update", |b| {
        b.iter(|| {
            k = (k + 1) % states.len();
            let (q, v) = &states[k];
            crba(&model, &mut d, q);
            update_frame_placements(&model, &mut d);
            cholesky_decompose(&model, &mut d);
            nonlinear_effects(&model, &mut d, q, v);
            forward_acceleration(&model, &mut d, q, v, &zero);
            com_jacobian_from_kinematics(&model, &mut d);
            black_box(com_drift_from_kinematics(&model, &mut d))
        })
    });
    // The eigen-decompositions one reference cycle performs: per primitive
    // (constraints, CoM, hand 6, head 3) and per level (constraints, CoM,
    // tasks 9, supports 12).
    let sizes = [4usize, 2, 6, 3, 4, 2, 9, 12];
    let mut a = vec![0.0; 24 * 24];
    let mut vals = vec![0.0; 24];
    let mut vecs = vec![0.0; 24 * 24];
    g.bench_function("cycle_eigen", |b| {
        b.iter(|| {
            for &n in &sizes {
                for i in 0..n {
                    for j in 0..n {
                        a[i * n + j] = if i == j {
                            2.0 + i as f64
                        } else {
                            0.1 / (1.0 + (i + j) as f64)
                        };
                    }
                }
                symmetric_eigen(n, &mut a, &mut vals, &mut vecs);
            }
            black_box(vals[0])
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(60).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(3));
    targets = bench
}
criterion_main!(benches);
