//! JVRC-1 on flat ground: it collapses without torques, and stands for 10 s
//! on contact-consistent gravity compensation.

mod common;

use common::*;
use strata_sim::{
    Against, Geometry, SimConfig, Simulator, StandingController, StandingGains, StandingOptions,
    World, run_standing,
};

#[test]
fn jvrc1_collapses_with_zero_torques() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    let z0 = s.q0[2];
    let tau = vec![0.0; s.sim.n_actuated()];
    for _ in 0..1000 {
        s.sim.step(&tau).unwrap();
    }
    let z = s.sim.q()[2];
    println!("zero torques: base {z0:.4} m -> {z:.4} m after 1 s");
    assert!(z < z0 - 0.3, "the base only dropped {} m", z0 - z);
    // Something other than the soles ended up on the ground.
    assert!(s.sim.contacts().iter().any(
        |c| c.against == Against::Ground && !matches!(c.geometry, Geometry::SoleCorner { .. })
    ));
}

/// Contact-consistent gravity compensation (`g(q) = S^T tau + J_c^T F`, the
/// sole wrenches `F` of minimum norm) with a weak joint PD: the base stays
/// within 1 mm of its start height for 10 s, does not drift sideways, and the
/// feet carry the weight.
#[test]
fn jvrc1_stands_for_ten_seconds_with_contact_consistent_gravity_compensation() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    let weight = s.model.total_mass() * 9.81;
    let (mut max_sink, mut max_rise, mut max_drift, mut max_pen, mut max_speed) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut sweeps = 0;
    for _ in 0..10_000 {
        let report = s.cycle();
        sweeps += report.solver_iterations;
        assert_eq!(report.contacts, 8);
        let q = s.sim.q();
        max_sink = max_sink.max(s.q0[2] - q[2]);
        max_rise = max_rise.max(q[2] - s.q0[2]);
        max_drift = max_drift.max(((q[0] - s.q0[0]).powi(2) + (q[1] - s.q0[1]).powi(2)).sqrt());
        max_speed = max_speed.max(norm(&s.sim.v()[..3]));
        for c in s.sim.contacts() {
            max_pen = max_pen.max(c.penetration());
        }
    }
    let fz = s.sim.ground_truth().total_foot_force()[2];
    println!(
        "standing 10 s: max sink {:.2e} m, max rise {:.2e} m, max horizontal drift {:.2e} m, max penetration {:.2e} m, \
         max base speed {:.2e} m/s, foot force {fz:.3} N for weight {weight:.3} N, {:.2} sweeps/step",
        max_sink,
        max_rise,
        max_drift,
        max_pen,
        max_speed,
        sweeps as f64 / 10_000.0
    );
    assert!(max_sink < 1e-3 && max_rise < 1e-3);
    assert!(max_drift < 1e-3);
    assert!((fz - weight).abs() < 1e-3 * weight);
}

/// The same PD without the feed-forward cannot hold the robot: the
/// compensation, not the PD, is what keeps it up.
#[test]
fn the_pd_alone_does_not_hold_jvrc1() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    let mut pd = StandingController::new(&s.model, &s.collision, &s.q0, StandingGains::default())
        .unwrap()
        .without_feedforward();
    let mut tau = vec![0.0; s.sim.n_actuated()];
    for _ in 0..1000 {
        let sensors = s.sim.sensors();
        pd.compute(&s.model, &sensors.q, &sensors.v, &mut tau);
        s.sim.step(&tau).unwrap();
    }
    let sink = s.q0[2] - s.sim.q()[2];
    println!("PD only: sank {sink:.3} m in 1 s");
    assert!(sink > 0.01);
}

/// At 2 ms steps the same standing stays up too (the step is stable there).
#[test]
fn jvrc1_stands_at_two_millisecond_steps() {
    let config = SimConfig {
        dt: 2e-3,
        ..SimConfig::default()
    };
    let mut s = Standing::new(config, World::default());
    let mut max_dev = 0.0f64;
    for _ in 0..1500 {
        s.cycle();
        max_dev = max_dev.max((s.sim.q()[2] - s.q0[2]).abs());
    }
    println!("standing at dt = 2 ms for 3 s: max base height change {max_dev:.2e} m");
    assert!(max_dev < 1e-3);
}

/// The library entry point behind `strata sim`: a short run, a readable
/// summary, and JSON.
#[test]
fn run_standing_summarizes_a_short_run() {
    let (model, collision) = jvrc1();
    let options = StandingOptions {
        seconds: 1.0,
        pushes: vec!["WAIST_R_S:30,0,0@0.3+0.2".parse().unwrap()],
        ..StandingOptions::default()
    };
    let summary = run_standing(&model, &collision, &options).unwrap();
    println!("{summary}");
    assert!(!summary.fell);
    assert_eq!(summary.steps, 1000);
    assert!((summary.sim_seconds - 1.0).abs() < 1e-9);
    assert!(summary.max_sink < 0.01 && summary.max_penetration < 1e-3);
    assert!(summary.real_time_factor > 0.0);
    let text = summary.to_string();
    assert!(
        text.contains("fell          no") && text.contains("left_foot"),
        "{text}"
    );
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(json["fell"], false);
    assert!(json["real_time_factor"].is_number());
}

/// A fixed base has nothing to place on the ground: `stand` sets the
/// posture as given, at rest, and `standing_configuration` returns it.
#[test]
fn a_fixed_base_stands_in_its_posture_as_given_at_rest() {
    let model = strata_testkit::robots::fixed("jvrc1");
    let (_, collision) = jvrc1();
    let posture = collision.standing_configuration(&model).unwrap();
    assert_eq!(posture.len(), model.nv);
    let mut sim =
        Simulator::new(&model, &collision, World::default(), SimConfig::default()).unwrap();
    assert_eq!(sim.standing_configuration(&posture).unwrap(), posture);
    let q = sim.stand(&posture).unwrap();
    assert_eq!(q, posture);
    assert_eq!(sim.q(), posture.as_slice());
    assert!(sim.v().iter().all(|&x| x == 0.0));
}
