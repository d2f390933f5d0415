//! A plant that differs from the controller's model.

mod common;

use common::*;
use strata_sim::{
    LinkOffset, LinkScale, ModelMismatch, SimConfig, Simulator, StandingOptions, World,
};

/// The torso's centre of mass moved by `offset`, as the only offset.
fn torso_com_offset(offset: [f64; 3]) -> Vec<LinkOffset> {
    vec![LinkOffset {
        link: "WAIST_R_S".into(),
        offset,
    }]
}

#[test]
fn scaled_masses_and_moved_centres_of_mass_change_the_plant_only() {
    let (model, collision) = jvrc1();
    let mismatch = ModelMismatch {
        mass_scale: 1.1,
        link_mass_scales: vec![LinkScale {
            link: "WAIST_R_S".into(),
            scale: 1.5,
        }],
        com_offsets: torso_com_offset([0.02, 0.0, 0.0]),
        ..ModelMismatch::default()
    };
    let sim = Simulator::new(
        &model,
        &collision,
        World::default(),
        SimConfig {
            mismatch: Some(mismatch),
            ..SimConfig::default()
        },
    )
    .unwrap();
    let plant = sim.model();
    let torso = model.frames[model.frame("WAIST_R_S").unwrap().0]
        .body
        .unwrap()
        .0;
    let extra = 0.1 * model.total_mass() + 1.1 * 0.5 * model.bodies[torso].inertia.mass;
    assert!((plant.total_mass() - model.total_mass() - extra).abs() < 1e-9);
    let (c0, c1) = (
        model.bodies[torso].inertia.com(),
        plant.bodies[torso].inertia.com(),
    );
    assert!(((c1 - c0).x() - 0.02).abs() < 1e-12 && (c1 - c0).y().abs() < 1e-12);
    // The nominal model is untouched.
    assert_eq!(model.bodies[torso].inertia.com(), c0);
}

/// The standing controller keeps the nominal model; on a plant 5 % heavier
/// with a displaced torso centre of mass it still stands, and the feet carry
/// the plant's weight, not the model's.
#[test]
fn the_nominal_controller_stands_a_heavier_plant() {
    let (model, collision) = jvrc1();
    let mismatch = ModelMismatch {
        mass_scale: 1.05,
        com_offsets: torso_com_offset([0.01, 0.005, 0.0]),
        ..ModelMismatch::default()
    };
    let options = StandingOptions {
        seconds: 2.0,
        config: SimConfig {
            mismatch: Some(mismatch),
            ..SimConfig::default()
        },
        ..StandingOptions::default()
    };
    let summary = strata_sim::run_standing(&model, &collision, &options).unwrap();
    println!("{summary}");
    assert!(!summary.fell);
    let fz: f64 = summary.final_foot_forces.iter().map(|f| f.force[2]).sum();
    assert!((summary.weight - 1.05 * model.total_mass() * 9.81).abs() < 1e-9);
    assert!(
        (fz - summary.weight).abs() < 0.01 * summary.weight,
        "feet {fz} N, plant weight {} N",
        summary.weight
    );
}
