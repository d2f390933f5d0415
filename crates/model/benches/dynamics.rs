//! Kernel timings on JVRC-1 with a floating base (nv 50), for comparison with
//! `../shared/tools/pinocchio-bench` run on the same machine. Each iteration
//! takes the next state from a pool of 1024 random states, as the Pinocchio
//! benchmark does.

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use strata_model::*;

struct Pool {
    q: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    a: Vec<Vec<f64>>,
}

fn pool(model: &Model) -> Pool {
    let mut rng = SplitMix64(7);
    let n = 1024;
    let mut p = Pool {
        q: Vec::new(),
        v: Vec::new(),
        a: Vec::new(),
    };
    for _ in 0..n {
        p.q.push(random_configuration(model, &mut || rng.uniform()));
        p.v.push((0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect());
        p.a.push((0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect());
    }
    p
}

fn bench(c: &mut Criterion) {
    let (model, _) = strata_testkit::jvrc1();
    let mut data = Data::new(&model);
    let p = pool(&model);
    let mut g = c.benchmark_group("jvrc1");
    let mut k = 0usize;
    let mut next = || {
        k = (k + 1) % 1024;
        k
    };
    macro_rules! kernel {
        ($name:literal, |$i:ident| $body:expr) => {
            g.bench_function($name, |b| {
                b.iter(|| {
                    let $i = next();
                    black_box($body);
                })
            });
        };
    }
    kernel!("forward_kinematics", |i| forward_kinematics(
        &model, &mut data, &p.q[i]
    ));
    kernel!("forward_kinematics_q_v_a", |i| forward_acceleration(
        &model, &mut data, &p.q[i], &p.v[i], &p.a[i]
    ));
    kernel!("compute_joint_jacobians", |i| compute_joint_jacobians(
        &model, &mut data, &p.q[i]
    ));
    kernel!("crba", |i| crba(&model, &mut data, &p.q[i]));
    kernel!("crba_cholesky", |i| {
        crba(&model, &mut data, &p.q[i]);
        cholesky_decompose(&model, &mut data)
    });
    kernel!("rnea", |i| rnea(
        &model, &mut data, &p.q[i], &p.v[i], &p.a[i]
    )[0]);
    kernel!("nonlinear_effects", |i| nonlinear_effects(
        &model, &mut data, &p.q[i], &p.v[i]
    )[0]);
    kernel!("gravity_torques", |i| gravity_torques(
        &model, &mut data, &p.q[i]
    )[0]);
    kernel!("aba", |i| aba(&model, &mut data, &p.q[i], &p.v[i], &p.a[i])
        [0]);
    kernel!("forward_dynamics_cholesky", |i| forward_dynamics_cholesky(
        &model, &mut data, &p.q[i], &p.v[i], &p.a[i]
    )[0]);
    kernel!("mass_matrix_inverse", |i| {
        crba(&model, &mut data, &p.q[i]);
        cholesky_decompose(&model, &mut data);
        mass_matrix_inverse(&model, &mut data)
    });
    kernel!("center_of_mass", |i| center_of_mass(
        &model, &mut data, &p.q[i], None
    ));
    kernel!("com_jacobian", |i| com_jacobian(&model, &mut data, &p.q[i]));
    let rf = model
        .frame("r_wrist")
        .unwrap_or(FrameId(model.frames.len() - 1));
    let mut j = faer::Mat::<f64>::zeros(6, model.nv);
    compute_joint_jacobians(&model, &mut data, &p.q[0]);
    g.bench_function("frame_jacobian", |b| {
        b.iter_batched_ref(
            || (),
            |_| frame_jacobian(&model, &data, rf, Reference::LocalWorldAligned, j.as_mut()),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(60).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench
}
criterion_main!(benches);
