//! One simulator step of JVRC-1 standing on flat ground in its standing
//! posture under the standing controller (8 sole-corner contacts, 24
//! constraint rows), and, for comparison, the controller and the
//! forward-dynamics kernels the step could be built on (CRBA + RNEA, which
//! the step uses, against ABA).
//!
//! Run with `cargo bench -p strata-sim`; the figure to read is
//! `sim/step_standing_jvrc1`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use strata_sim::{SimConfig, Simulator, StandingController, StandingGains, World};
use strata_testkit::jvrc1;

fn bench(c: &mut Criterion) {
    let (model, collision) = jvrc1();
    let mut sim =
        Simulator::new(&model, &collision, World::default(), SimConfig::default()).unwrap();
    let q0 = sim
        .stand(&collision.standing_configuration(&model).unwrap())
        .unwrap();
    let v0 = vec![0.0; model.nv];
    let mut ctrl =
        StandingController::new(&model, &collision, &q0, StandingGains::default()).unwrap();
    let mut tau = vec![0.0; sim.n_actuated()];
    // Settle, then check the scene is what the benchmark claims.
    for _ in 0..200 {
        let s = sim.sensors();
        ctrl.compute(&model, &s.q, &s.v, &mut tau);
        sim.step(&tau).unwrap();
    }
    assert_eq!(
        sim.last_report().contacts,
        8,
        "JVRC-1 should stand on its 8 sole corners"
    );
    let (mut sweeps, mut direct) = (0, 0);
    for _ in 0..1000 {
        let s = sim.sensors();
        ctrl.compute(&model, &s.q, &s.v, &mut tau);
        let r = sim.step(&tau).unwrap();
        sweeps += r.solver_iterations;
        direct += r.direct_solve as usize;
    }
    let r = sim.last_report();
    eprintln!(
        "scene: {} contacts, {} constraint rows, {:.2} sweeps per step, exact active-set solve in {:.0} % of the steps",
        r.contacts,
        r.constraint_rows,
        sweeps as f64 / 1000.0,
        direct as f64 / 10.0
    );

    let mut g = c.benchmark_group("sim");
    g.bench_function("step_standing_jvrc1", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for i in 0..iters {
                if i % 20_000 == 0 {
                    sim.set_state(&q0, &v0).unwrap();
                }
                let s = sim.sensors();
                ctrl.compute(&model, &s.q, &s.v, &mut tau);
                let t = Instant::now();
                black_box(sim.step(black_box(&tau)).unwrap());
                total += t.elapsed();
            }
            total
        })
    });
    g.bench_function("standing_controller_jvrc1", |b| {
        let q = sim.q().to_vec();
        let v = sim.v().to_vec();
        b.iter(|| ctrl.compute(&model, black_box(&q), black_box(&v), &mut tau))
    });
    // The forward-dynamics kernels the step could be built on.
    let mut data = strata_model::Data::new(&model);
    let q = q0.clone();
    let v: Vec<f64> = (0..model.nv).map(|k| 0.01 * k as f64).collect();
    let tau_full = vec![0.0; model.nv];
    g.bench_function("kernel_crba_jvrc1", |b| {
        b.iter(|| strata_model::crba(&model, &mut data, black_box(&q)))
    });
    g.bench_function("kernel_nonlinear_effects_jvrc1", |b| {
        b.iter(|| {
            strata_model::nonlinear_effects(&model, &mut data, black_box(&q), black_box(&v));
        })
    });
    g.bench_function("kernel_aba_jvrc1", |b| {
        b.iter(|| {
            strata_model::aba(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&tau_full),
            );
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
