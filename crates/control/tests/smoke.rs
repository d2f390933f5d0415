//! The reference hierarchy runs on JVRC-1 and its torques, fed to a
//! model-matched plant with exact supports, give back the commanded motion
//! and support forces that balance the robot's momentum rate.
mod common;
use common::*;
use strata_control::*;

#[test]
fn reference_cycle_torques_reproduce_the_commanded_acceleration_and_support_forces() {
    let (model, collision) = jvrc1();
    let mut c = Controller::new(model.clone(), Some(&collision), &reference::hierarchy()).unwrap();
    let q = standing(&model, &collision);
    let v = vec![0.0; model.nv];
    let out = c.update(&q, &v, 0.001).unwrap().clone();
    let supports = SupportSet::feet(&model, &collision);
    let mut d = strata_model::Data::new(&model);
    let (qdd, lambda) = constrained_qdd(&model, &mut d, &q, &v, &out.torque, &supports);
    let qdd_err = qdd
        .iter()
        .zip(&out.qdd)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let lambda_err = lambda
        .iter()
        .zip(&out.support_forces)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(qdd_err < 1e-8, "qdd error {qdd_err:e}");
    assert!(lambda_err < 1e-6, "support force error {lambda_err:e}");
    // Newton for the whole robot: the vertical support force is M (g + com_zdd).
    strata_model::com_jacobian(&model, &mut d, &q);
    let com_zdd: f64 = (0..model.nv)
        .map(|k| d.com_jacobian()[(2, k)] * qdd[k])
        .sum();
    let expect = model.total_mass() * (9.81 + com_zdd);
    let fz = out.support_forces[2] + out.support_forces[8];
    assert!(
        (fz - expect).abs() < 1e-6 * expect,
        "vertical support force {fz} vs M (g + com_zdd) = {expect}"
    );
}

/// A cloned controller (the service keeps a validation copy and sends a
/// clone to its loop) still has room for the events of a cycle, so its
/// feasibility flips and activations are reported.
#[test]
fn a_cloned_controller_keeps_room_for_its_cycle_events() {
    let (model, collision) = jvrc1();
    let c = Controller::new(model, Some(&collision), &reference::hierarchy()).unwrap();
    let copy = c.clone();
    assert!(copy.events().feasibility.capacity() >= MAX_CYCLE_EVENTS);
    assert!(copy.events().activations.capacity() >= MAX_CYCLE_EVENTS);
    assert!(copy.events().clone().feasibility.capacity() >= MAX_CYCLE_EVENTS);
}
