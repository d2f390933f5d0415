//! A free box (one link, its eight corners as contact points): dropped, it
//! settles flat; on a slope, Coulomb friction holds it below the friction
//! angle and lets it slide above.

mod common;

use common::*;
use strata_model::spatial::{Mat3, Vec3};
use strata_sim::{Obstacle, Shape, SimConfig, Simulator, World};

const SIZE: [f64; 3] = [0.3, 0.2, 0.1];

fn quat(rotation_vector: [f64; 3]) -> [f64; 4] {
    Mat3::exp(&Vec3(rotation_vector)).to_quaternion()
}

/// Dropped from 30 cm, slightly tilted and spinning, the box lands, stops
/// bouncing, and rests flat on its large face: no bounce after 1 s, at rest
/// after 2 s, penetration within the solver slop once resting; at 1 ms and
/// at 2 ms steps.
#[test]
fn dropped_box_settles_flat_without_bouncing_or_sinking() {
    for dt in [1e-3, 2e-3] {
        drop_box(dt);
    }
}

fn drop_box(dt: f64) {
    let (model, collision) = box_body(SIZE, 2.0);
    let mut sim = Simulator::new(
        &model,
        &collision,
        World::default(),
        SimConfig {
            dt,
            ..SimConfig::default()
        },
    )
    .unwrap();
    let o = quat([0.1, -0.15, 0.3]);
    let q = [0.0, 0.0, 0.3, o[0], o[1], o[2], o[3]];
    sim.set_state(&q, &[0.2, 0.0, -1.0, 0.5, 1.0, 0.2]).unwrap();
    let (mut max_pen_impact, mut max_pen_rest, mut liftoffs_after_1s) = (0.0f64, 0.0f64, 0);
    let mut was_touching = false;
    let steps = (3.0 / dt).round() as usize;
    for i in 0..steps {
        sim.step(&[]).unwrap();
        let pen = sim
            .contacts()
            .iter()
            .map(|c| c.penetration())
            .fold(0.0, f64::max);
        let touching = sim.contacts().iter().any(|c| c.normal_force() > 0.0);
        if (i as f64) * dt < 1.0 {
            max_pen_impact = max_pen_impact.max(pen);
        } else {
            max_pen_rest = max_pen_rest.max(pen);
            if was_touching && !touching {
                liftoffs_after_1s += 1;
            }
        }
        was_touching = touching;
    }
    let q = sim.q();
    let r = Mat3::from_quaternion(&[q[3], q[4], q[5], q[6]]);
    let up = r.col(2).z().abs();
    let speed = norm(sim.v());
    println!(
        "box drop at dt {dt}: rest height {:.6} m (half height {}), |cos tilt| {up:.9}, |v| {speed:.2e}, \
         max penetration at impact {:.3} mm, at rest {:.4} mm, lift-offs after 1 s: {liftoffs_after_1s}",
        q[2],
        SIZE[2] / 2.0,
        max_pen_impact * 1e3,
        max_pen_rest * 1e3
    );
    assert_eq!(liftoffs_after_1s, 0, "the box keeps bouncing");
    assert!(speed < 1e-4, "not at rest: |v| = {speed}");
    assert!((1.0 - up) < 1e-6, "not flat");
    assert!(
        (q[2] - SIZE[2] / 2.0).abs() < 2e-4,
        "rests at {} instead of {}",
        q[2],
        SIZE[2] / 2.0
    );
    assert!(max_pen_impact < 5e-3);
    assert!(max_pen_rest < 2e-4);
    assert_eq!(sim.last_report().contacts, 4);
}

/// A slope: a large box obstacle tilted by `angle` about y, its top face
/// through the origin; the box rests on it, at rest. Returns the box's
/// displacement along the slope after `seconds`.
fn slide(angle: f64, mu: f64, seconds: f64) -> f64 {
    let (model, collision) = box_body(SIZE, 2.0);
    let slope = Obstacle::new(
        "slope",
        Shape::Box {
            half_extents: [5.0, 5.0, 0.5],
        },
        [0.0; 3],
    )
    .rotated([0.0, angle, 0.0]);
    let r = Mat3::exp(&Vec3([0.0, angle, 0.0]));
    let centre = r.mul_vec(&Vec3([0.0, 0.0, -0.5]));
    let mut slope = slope;
    slope.position = centre.0;
    let world = World {
        ground: None,
        obstacles: vec![slope],
    };
    let config = SimConfig {
        friction: mu,
        ..SimConfig::default()
    };
    let mut sim = Simulator::new(&model, &collision, world, config).unwrap();
    let p0 = r.mul_vec(&Vec3([0.0, 0.0, SIZE[2] / 2.0]));
    let o = r.to_quaternion();
    sim.set_state(&[p0.x(), p0.y(), p0.z(), o[0], o[1], o[2], o[3]], &[0.0; 6])
        .unwrap();
    for _ in 0..(seconds / 1e-3).round() as usize {
        sim.step(&[]).unwrap();
    }
    let q = sim.q();
    let d = Vec3([q[0], q[1], q[2]]) - p0;
    // Along the slope's downhill direction.
    d.dot(&r.col(0)).abs().max(d.norm())
}

#[test]
fn box_on_a_slope_below_the_friction_angle_stays() {
    let mu: f64 = 0.5; // friction angle 26.6 deg
    let angle = 20f64.to_radians();
    let d = slide(angle, mu, 1.0);
    println!("slope 20 deg, mu 0.5: drift over 1 s = {:.3e} m", d);
    assert!(d < 1e-3);
}

#[test]
fn box_on_a_slope_above_the_friction_angle_slides_as_coulomb_predicts() {
    let mu: f64 = 0.5;
    let angle = 35f64.to_radians();
    let d = slide(angle, mu, 1.0);
    // a = g (sin - mu cos), from rest: d = a t^2 / 2.
    let expected = 0.5 * 9.81 * (angle.sin() - mu * angle.cos());
    println!("slope 35 deg, mu 0.5: slid {d:.4} m in 1 s, Coulomb predicts {expected:.4} m");
    assert!(
        (d - expected).abs() < 0.03 * expected,
        "slid {d}, expected {expected}"
    );
}
