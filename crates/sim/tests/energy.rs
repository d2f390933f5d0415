//! Energy behaviour of the integrators on contact-free motion.
//!
//! Measured on this machine (debug build): JVRC-1 without gravity, RK4, 10 s
//! at 1 kHz: relative kinetic-energy drift ~6e-13; semi-implicit Euler, 1 s:
//! ~1e-4. With gravity (total energy): xArm 7 swinging, RK4, 10 s: ~4e-6 of
//! the peak kinetic energy; planar3, semi-implicit Euler, 10 s: ~4e-2.

mod common;

use common::*;
use strata_model::{Model, ModelBuilder, RobotCollision, SplitMix64};
use strata_sim::{Integrator, SimConfig, Simulator, World};

/// Contact-free: no ground, no self-collision, no joint limits, no damping or friction.
fn passive(integrator: Integrator) -> SimConfig {
    SimConfig {
        integrator,
        joint_limits: false,
        self_collision: false,
        joint_damping: Some(0.0),
        joint_friction: Some(0.0),
        ..SimConfig::default()
    }
}

/// Runs `seconds` with zero torques; returns the largest |E - E0| (total
/// energy, sampled every 10 steps) and the largest kinetic energy seen.
fn run(
    model: &Model,
    integrator: Integrator,
    q: &[f64],
    v: &[f64],
    seconds: f64,
) -> (f64, f64, f64) {
    let mut sim = Simulator::new(
        model,
        &RobotCollision::default(),
        World::empty(),
        passive(integrator),
    )
    .unwrap();
    sim.set_state(q, v).unwrap();
    let e0 = sim.kinetic_energy() + sim.potential_energy();
    let k0 = sim.kinetic_energy();
    let tau = vec![0.0; sim.n_actuated()];
    let (mut max_de, mut max_k) = (0.0f64, k0);
    let steps = (seconds / sim.config().dt).round() as usize;
    for i in 0..steps {
        let report = sim.step(&tau).unwrap();
        assert_eq!(
            report.integrator, integrator,
            "no step should have fallen back"
        );
        if i % 10 == 9 || i + 1 == steps {
            let k = sim.kinetic_energy();
            max_k = max_k.max(k);
            max_de = max_de.max((k + sim.potential_energy() - e0).abs());
        }
    }
    (max_de, max_k, k0)
}

fn jvrc1_floating_without_gravity() -> (Model, Vec<f64>, Vec<f64>) {
    let model = ModelBuilder::new()
        .floating(true)
        .gravity([0.0; 3])
        .build_from_file(urdf("jvrc1"))
        .unwrap();
    let mut rng = SplitMix64(11);
    let v = (0..model.nv)
        .map(|k| {
            if k < 6 {
                rng.range(-0.2, 0.2)
            } else {
                rng.range(-0.5, 0.5)
            }
        })
        .collect();
    (model.clone(), model.neutral(), v)
}

/// `max |dKE| / KE0` of the passive JVRC-1 tumbling without gravity for
/// `seconds` at 1 kHz with `integrator` (named `label` in the printed line).
fn passive_jvrc1_drift(integrator: Integrator, label: &str, seconds: f64) -> f64 {
    let (model, q, v) = jvrc1_floating_without_gravity();
    let (max_de, _, k0) = run(&model, integrator, &q, &v, seconds);
    let drift = max_de / k0;
    println!(
        "JVRC-1, no gravity, {label}, {seconds} s at 1 kHz: max |dKE| / KE0 = {drift:.3e} (KE0 {k0:.4} J)"
    );
    drift
}

/// A passive JVRC-1 tumbling without gravity keeps its kinetic energy to
/// 1e-4 (relative) over 10 s at 1 kHz with the RK4 integrator.
#[test]
fn passive_jvrc1_keeps_its_kinetic_energy_for_ten_seconds_with_rk4() {
    assert!(passive_jvrc1_drift(Integrator::RungeKutta4, "RK4", 10.0) < 1e-4);
}

/// The semi-implicit Euler step used with contacts is only first order: its
/// drift on the same motion is reported and kept below 1e-3 over 1 s.
#[test]
fn passive_jvrc1_semi_implicit_energy_drift_is_small_over_one_second() {
    assert!(passive_jvrc1_drift(Integrator::SemiImplicitEuler, "semi-implicit Euler", 1.0) < 1e-3);
}

/// With gravity (a swinging xArm 7, no damping, no limits), the total energy
/// drift of RK4 over 10 s stays below 1e-4 of the peak kinetic energy.
#[test]
fn swinging_xarm7_total_energy_drift_is_bounded_with_rk4() {
    let model = strata_testkit::xarm7();
    let mut q = model.neutral();
    q[1] = 1.2;
    q[3] = 0.5;
    q[5] = 0.3;
    let v = vec![0.0; model.nv];
    let (max_de, max_k, _) = run(&model, Integrator::RungeKutta4, &q, &v, 10.0);
    println!(
        "xArm 7, gravity, RK4, 10 s at 1 kHz: max |dE| = {max_de:.3e} J, peak KE {max_k:.2} J, ratio {:.3e}",
        max_de / max_k
    );
    assert!(max_de / max_k < 1e-4);
}

/// The semi-implicit step on a swinging planar triple pendulum: the total
/// energy drift is reported (it is first order in dt) and bounded.
#[test]
fn swinging_planar3_total_energy_drift_with_semi_implicit_euler_is_reported() {
    let model = strata_testkit::planar3();
    let q = [0.3, 0.5, -0.4];
    for (integrator, bound) in [
        (Integrator::SemiImplicitEuler, 0.1),
        (Integrator::RungeKutta4, 1e-6),
    ] {
        let (max_de, max_k, _) = run(&model, integrator, &q, &[0.0; 3], 10.0);
        println!(
            "planar3, gravity, {integrator:?}, 10 s at 1 kHz: max |dE| = {max_de:.3e} J, peak KE {max_k:.2} J, ratio {:.3e}",
            max_de / max_k
        );
        assert!(max_de / max_k < bound);
    }
}
