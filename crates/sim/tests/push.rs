//! A push on the torso, held until the robot is static again: the measured
//! foot wrenches balance weight plus push.

mod common;

use common::*;
use strata_model::spatial::Vec3;
use strata_sim::{SimConfig, World};

/// A constant wrench on the torso (`WAIST_R_S`, at its origin) for 4 s.
/// Once the robot has settled, the sum of the foot forces (N, world) is the
/// weight plus the push: `F_feet = m g e_z - F_push`, and the moments about
/// the world origin balance too.
#[test]
fn a_torso_push_changes_the_foot_wrenches_by_the_push_in_static_equilibrium() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    let weight = s.model.total_mass() * 9.81;
    for _ in 0..200 {
        s.cycle();
    }
    let before = s.sim.ground_truth().total_foot_force();
    let push = [25.0, -15.0, -60.0];
    s.sim.push("WAIST_R_S", push, [0.0; 3], 4.0).unwrap();
    // Settle for 3 s, then average over 0.5 s.
    let (mut sum, mut moment, mut n) = ([0.0; 3], Vec3::ZERO, 0.0);
    let torso = s.model.frame("WAIST_R_S").unwrap();
    let mut data = strata_model::Data::new(&s.model);
    for i in 0..3500 {
        s.cycle();
        if i >= 3000 {
            let g = s.sim.ground_truth();
            for w in &g.feet {
                for (s, f) in sum.iter_mut().zip(&w.force) {
                    *s += f;
                }
                moment += Vec3(w.center).cross(&Vec3(w.force)) + Vec3(w.torque);
            }
            // Weight at the centre of mass and the push at the torso origin.
            let com = strata_model::center_of_mass(&s.model, &mut data, s.sim.q(), None);
            strata_model::update_frame_placements(&s.model, &mut data);
            let p = data.world_from_frame[torso.0].translation;
            moment += com.cross(&Vec3([0.0, 0.0, -weight])) + p.cross(&Vec3(push));
            n += 1.0;
        }
    }
    let feet = sum.map(|x| x / n);
    let expected = [-push[0], -push[1], weight - push[2]];
    let err = norm(&[
        feet[0] - expected[0],
        feet[1] - expected[1],
        feet[2] - expected[2],
    ]);
    let residual_moment = moment.scale(1.0 / n).norm();
    println!(
        "before the push: feet {before:.3?} N (weight {weight:.3} N); pushed {push:?} N: feet {feet:.3?} N, \
         expected {expected:.3?} N, error {err:.4} N ({:.4} % of the expected), moment residual {residual_moment:.4} N m",
        100.0 * err / norm(&expected)
    );
    assert!(err < 0.01 * norm(&expected));
    // 1 % of the weight times a 1 m lever.
    assert!(
        residual_moment < 0.01 * weight,
        "moments do not balance: {residual_moment} N m"
    );
    // After the push ends the feet carry the weight alone again.
    for _ in 0..2500 {
        s.cycle();
    }
    let after = s.sim.ground_truth().total_foot_force();
    println!("after the push: feet {after:.3?} N");
    assert!(
        (after[2] - weight).abs() < 0.01 * weight && after[0].abs() < 1.0 && after[1].abs() < 1.0
    );
}

/// A push at a point away from the link origin, scheduled in the future,
/// acts only during its window.
#[test]
fn a_scheduled_push_at_a_point_acts_only_during_its_window() {
    let mut s = Standing::new(SimConfig::default(), World::default());
    s.sim
        .schedule_push(
            "R_WRIST_Y_S",
            [0.0, 0.0, -10.0],
            [0.0; 3],
            Some([0.0, 0.0, -0.1]),
            0.1,
            1.5,
        )
        .unwrap();
    let weight = s.model.total_mass() * 9.81;
    let mut fz = Vec::new();
    for _ in 0..3000 {
        s.cycle();
        fz.push(s.sim.ground_truth().total_foot_force()[2]);
    }
    let mean = |a: usize, b: usize| fz[a..b].iter().sum::<f64>() / (b - a) as f64;
    let (before, during, after) = (mean(0, 100), mean(1200, 1600), mean(2600, 3000));
    println!(
        "foot fz before {before:.3} N, during {during:.3} N, after {after:.3} N (weight {weight:.3} N, push 10 N)"
    );
    assert!((before - weight).abs() < 0.01);
    assert!((during - (weight + 10.0)).abs() < 1.0);
    assert!((after - weight).abs() < 1.0);
}
