//! Support contacts (DESIGN §4): the support forces the controller implies
//! are the ones a model-matched plant with exact supports produces; each
//! support's `state.wrench` is its slice of `CycleOutput::support_forces`;
//! and the support feasibility monitor (unilaterality, friction, centre of
//! pressure) reports a positive margin when standing and flips to
//! infeasible when the commanded motion needs a foot to pull on the ground
//! or its centre of pressure to leave the sole.
mod common;
use common::*;
use strata_control::*;
use strata_model::spatial::Vec3;
use strata_model::*;

const G: f64 = 9.81;

/// Feet, CoM (x, y), a right-hand position, a whole-body posture.
fn standing_spec() -> HierarchySpec {
    HierarchySpec {
        options: Options {
            saturate_torques: false,
            ..Options::default()
        },
        ..standing_hierarchy(vec![
            position("hand", "r_wrist").with_gains(gains(100.0, 20.0)),
        ])
    }
}

fn standing_controller() -> (Controller, Vec<f64>, Vec<f64>) {
    let (model, collision) = jvrc1();
    let c = Controller::new(model.clone(), Some(&collision), &standing_spec()).unwrap();
    let q = standing(&model, &collision);
    let v = vec![0.0; model.nv];
    (c, q, v)
}

/// The model-matched plant driven by `out.torque` at `(q, v)` has the
/// support forces `out` implies (to 1e-6 of the largest).
fn assert_plant_support_forces(
    model: &Model,
    d: &mut Data,
    q: &[f64],
    v: &[f64],
    out: &CycleOutput,
    supports: &SupportSet,
) {
    let (_, lambda) = constrained_qdd(model, d, q, v, &out.torque, supports);
    let e = max_abs(
        &lambda
            .iter()
            .zip(&out.support_forces)
            .map(|(a, b)| a - b)
            .collect::<Vec<_>>(),
    );
    assert!(
        e < 1e-6 * max_abs(&lambda),
        "plant support forces differ by {e:e}"
    );
}

fn wrench(c: &Controller, name: &str) -> [f64; 6] {
    c.primitive(name).unwrap().state.wrench
}

#[test]
fn standing_symmetric_both_feet_carry_half_the_weight_with_positive_margins() {
    let (mut c, q, v) = standing_controller();
    c.update(&q, &v, 0.001).unwrap();
    let weight = c.model().total_mass() * G;
    let (l, r) = (wrench(&c, "left_foot"), wrench(&c, "right_foot"));
    for name in ["left_foot", "right_foot"] {
        let s = &c.primitive(name).unwrap().state;
        println!("{name}: margin {:.3}, wrench {:.3?}", s.margin, s.wrench);
        assert!(
            s.feasible && s.margin > 0.3,
            "{name} is comfortably feasible (margin {})",
            s.margin
        );
        assert!(s.wrench[2] > 0.0);
    }
    assert!(
        (l[2] + r[2] - weight).abs() < 1e-6 * weight,
        "normal forces {} + {} vs weight {weight}",
        l[2],
        r[2]
    );
    assert!(
        (l[2] - r[2]).abs() < 1e-6 * weight,
        "a symmetric stance shares the weight equally"
    );
    for i in [0, 1, 3, 5] {
        assert!(
            l[i].abs() < 1e-6 && r[i].abs() < 1e-6,
            "no tangential force or yaw/roll moment at rest (row {i})"
        );
    }
}

#[test]
fn the_reported_wrenches_are_the_support_force_slices_and_what_the_plant_produces() {
    let (model, collision) = jvrc1();
    let supports = SupportSet::feet(&model, &collision);
    let mut c = Controller::new(model.clone(), Some(&collision), &standing_spec()).unwrap();
    let mut rng = SplitMix64(7);
    let q0 = standing(&model, &collision);
    c.update(&q0, &vec![0.0; model.nv], 0.001).unwrap();
    c.set_goal("hand", &goal_at([0.3, -0.25, 1.0])).unwrap();
    c.set_goal("com", &goal_at([0.05, 0.02, 0.0])).unwrap();
    let mut d = Data::new(&model);
    for _ in 0..5 {
        let mut q = q0.clone();
        for x in q.iter_mut().skip(7) {
            *x += rng.range(-0.03, 0.03);
        }
        let v: Vec<f64> = (0..model.nv).map(|_| rng.range(-0.3, 0.3)).collect();
        let out = c.update(&q, &v, 0.001).unwrap().clone();
        assert_eq!(out.support_forces.len(), 12);
        assert_eq!(&wrench(&c, "left_foot")[..], &out.support_forces[..6]);
        assert_eq!(&wrench(&c, "right_foot")[..], &out.support_forces[6..12]);
        assert_plant_support_forces(&model, &mut d, &q, &v, &out, &supports);
    }
}

#[test]
fn a_point_contact_reports_its_force_and_the_plant_agrees() {
    let (model, collision) = jvrc1();
    let offset = [0.0, 0.0, -0.05];
    let mut spec = standing_spec();
    spec.levels[0].primitives.push(PrimitiveSpec::new(
        "hand_contact",
        PrimitiveKind::PointContact {
            frame: "l_wrist".into(),
            offset,
            friction: 0.6,
        },
    ));
    let mut c = Controller::new(model.clone(), Some(&collision), &spec).unwrap();
    let mut supports = SupportSet::feet(&model, &collision);
    supports
        .frames
        .push((model.frame("l_wrist").unwrap(), Vec3(offset), 3));
    let q = standing(&model, &collision);
    let v: Vec<f64> = (0..model.nv)
        .map(|k| 0.05 * ((k % 7) as f64 - 3.0))
        .collect();
    let out = c.update(&q, &v, 0.001).unwrap().clone();
    assert_eq!(out.support_forces.len(), 15);
    let w = wrench(&c, "hand_contact");
    assert_eq!(&w[..3], &out.support_forces[12..15]);
    assert_eq!(&w[3..], &[0.0; 3]);
    let mut d = Data::new(&model);
    assert_plant_support_forces(&model, &mut d, &q, &v, &out, &supports);
    // Newton: the supports carry the weight plus the CoM's acceleration.
    let mut d2 = Data::new(&model);
    com_jacobian(&model, &mut d2, &q);
    let com_zdd: f64 = (0..model.nv)
        .map(|k| d2.com_jacobian()[(2, k)] * out.qdd[k])
        .sum::<f64>()
        + com_drift(&model, &mut d2, &q, &v).z();
    let fz = out.support_forces[2] + out.support_forces[8] + out.support_forces[14];
    let expect = model.total_mass() * (G + com_zdd);
    assert!(
        (fz - expect).abs() < 1e-6 * expect,
        "vertical support force {fz} vs M (g + com_zdd) = {expect}"
    );
}

/// A feed-forward CoM goal: accelerate by `a` (world x, y).
fn com_acceleration(a: [f64; 2]) -> Goal {
    Goal {
        acceleration: Some([a[0], a[1], 0.0, 0.0, 0.0, 0.0]),
        ..Goal::default()
    }
}

/// The standing controller, its CoM without feedback gains and commanded
/// to accelerate by `a` (world x, y), after one cycle at rest; and that
/// state.
fn commanding_com_acceleration(a: [f64; 2]) -> (Controller, Vec<f64>, Vec<f64>) {
    let (mut c, q, v) = standing_controller();
    c.set_gains(
        "com",
        &Gains {
            stiffness: [0.0; 6],
            damping: [0.0; 6],
            ..gains(0.0, 0.0)
        },
    )
    .unwrap();
    c.set_goal("com", &com_acceleration(a)).unwrap();
    c.update(&q, &v, 0.001).unwrap();
    (c, q, v)
}

/// One cycle at rest with the CoM commanded to accelerate by `a` (world
/// x, y): feed-forward only, no feedback gains.
fn with_com_acceleration(a: [f64; 2]) -> Controller {
    let (c, _, _) = commanding_com_acceleration(a);
    let com = &c.primitive("com").unwrap().state;
    assert!((com.fstar[0] - a[0]).abs() < 1e-12 && (com.fstar[1] - a[1]).abs() < 1e-12);
    c
}

#[test]
fn a_large_lateral_com_acceleration_unloads_a_foot_and_makes_it_infeasible() {
    let c = with_com_acceleration([0.0, 4.0]);
    let m = c.model().total_mass();
    let (l, r) = (wrench(&c, "left_foot"), wrench(&c, "right_foot"));
    let (sl, sr) = (
        &c.primitive("left_foot").unwrap().state,
        &c.primitive("right_foot").unwrap().state,
    );
    println!(
        "left fz {:.1} N margin {:.3}; right fz {:.1} N margin {:.3}",
        l[2], sl.margin, r[2], sr.margin
    );
    // Newton: the horizontal support force accelerates the whole mass.
    assert!(
        (l[1] + r[1] - m * 4.0).abs() < 1e-6 * m * 4.0,
        "lateral force {} vs M a {}",
        l[1] + r[1],
        m * 4.0
    );
    // Pushing the CoM to the left tips the robot onto its right foot: the
    // left foot would have to pull on the floor.
    assert!(
        l[2] < 0.0,
        "the left foot would need a negative normal force ({})",
        l[2]
    );
    assert!(
        sl.margin < 0.0 && !sl.feasible,
        "the left foot is infeasible (margin {})",
        sl.margin
    );
    assert!(
        r[2] > m * G,
        "the right foot carries more than the weight ({})",
        r[2]
    );
}

#[test]
fn a_large_forward_com_acceleration_moves_the_centre_of_pressure_past_the_heels() {
    let (_, collision) = jvrc1();
    let half_length = collision.sole("left_foot").unwrap().half_extents[0];
    let c = with_com_acceleration([3.0, 0.0]);
    for name in ["left_foot", "right_foot"] {
        let s = &c.primitive(name).unwrap().state;
        let w = s.wrench;
        // Flat feet: the sole frame is world-aligned; CoP_x = -tau_y / f_z
        // about the sole centre. Accelerating the CoM forward at constant
        // height needs the CoP behind it (x_cop = x_com - h a / g).
        let cop_x = -w[4] / w[2];
        println!(
            "{name}: fz {:.1} N, CoP x {:.3} m (half length {half_length}), margin {:.3}",
            w[2], cop_x, s.margin
        );
        assert!(w[2] > 0.0, "still pressing on the floor");
        assert!(
            cop_x < -half_length,
            "the centre of pressure leaves the sole at the heel ({cop_x} m)"
        );
        assert!(
            s.margin < 0.0 && !s.feasible,
            "{name} is infeasible (margin {})",
            s.margin
        );
    }
}

#[test]
fn a_com_goal_far_outside_the_support_polygon_makes_the_feet_infeasible() {
    let (mut c, q, v) = standing_controller();
    c.update(&q, &v, 0.001).unwrap();
    let com = c.primitive("com").unwrap().state.x;
    // 0.5 m ahead of the toes: the PD law (K_p 100, K_d 20) commands a
    // forward CoM acceleration the feet cannot provide.
    c.set_goal("com", &goal_at([com[0] + 0.5, com[1], 0.0]))
        .unwrap();
    c.update(&q, &v, 0.001).unwrap();
    let infeasible: Vec<&str> = ["left_foot", "right_foot"]
        .into_iter()
        .filter(|n| !c.primitive(n).unwrap().state.feasible)
        .collect();
    for name in ["left_foot", "right_foot"] {
        let s = &c.primitive(name).unwrap().state;
        println!("{name}: margin {:.2}, wrench {:.1?}", s.margin, s.wrench);
    }
    assert!(c.primitive("com").unwrap().state.fstar[0] > 10.0);
    assert_eq!(
        infeasible.len(),
        2,
        "both feet are infeasible: {infeasible:?}"
    );
}

#[test]
fn a_support_regains_feasibility_when_the_demand_is_lifted() {
    let (mut c, q, v) = commanding_com_acceleration([0.0, 4.0]);
    assert!(!c.primitive("left_foot").unwrap().state.feasible);
    c.set_goal("com", &com_acceleration([0.0, 0.0])).unwrap();
    c.update(&q, &v, 0.001).unwrap();
    let s = &c.primitive("left_foot").unwrap().state;
    assert!(
        s.feasible && s.margin > 0.3,
        "feasible again at rest (margin {})",
        s.margin
    );
}

/// DESIGN §4: "crossing the threshold flips the feasibility flag and emits
/// an event". Supports flip their flag (`compute_torques`) but never push a
/// `FeasibilityFlip`, so a supervisor never hears that a foot is about to
/// tip or slip.
#[test]
fn a_support_feasibility_flip_is_reported_as_an_event() {
    let c = with_com_acceleration([0.0, 4.0]);
    let left = c.primitive_index("left_foot").unwrap();
    assert!(!c.primitive("left_foot").unwrap().state.feasible);
    assert!(
        c.events()
            .feasibility
            .iter()
            .any(|f| f.primitive == left && !f.feasible),
        "events: {:?}",
        c.events().feasibility
    );
}

/// The internal support forces (those that leave the resultant unchanged)
/// are chosen within the contact constraints when they can be: for CoM
/// accelerations the support polygon can deliver, every foot presses on the
/// floor with its centre of pressure inside the sole and its force inside the
/// friction cone, while the resultant is the one the motion needs.
#[test]
fn a_deliverable_demand_plans_every_foot_pressing_inside_its_sole_and_cone() {
    let (_, collision) = jvrc1();
    let half = collision.sole("left_foot").unwrap().half_extents;
    for a in [[0.0, 1.0], [0.3, 0.0], [-0.3, 0.5], [0.2, -0.8]] {
        let c = with_com_acceleration(a);
        let m = c.model().total_mass();
        let (l, r) = (wrench(&c, "left_foot"), wrench(&c, "right_foot"));
        assert!(
            (l[0] + r[0] - m * a[0]).abs() < 1e-6 * m && (l[1] + r[1] - m * a[1]).abs() < 1e-6 * m,
            "{a:?}: the resultant accelerates the whole mass"
        );
        for (name, w) in [("left_foot", l), ("right_foot", r)] {
            let s = &c.primitive(name).unwrap().state;
            let (cx, cy) = (-w[4] / w[2], w[3] / w[2]);
            println!(
                "{a:?} {name}: fz {:.1} N, CoP ({cx:.3}, {cy:.3}) m, margin {:.3}",
                w[2], s.margin
            );
            assert!(w[2] > 0.0, "{a:?}: {name} presses on the floor");
            assert!(
                cx.abs() <= half[0] && cy.abs() <= half[1],
                "{a:?}: {name}'s centre of pressure is inside the sole"
            );
            assert!(s.margin > 0.0 && s.feasible, "{a:?}: {name} is feasible");
        }
    }
}
