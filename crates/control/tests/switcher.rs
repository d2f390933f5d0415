//! Swapping hierarchies between cycles (a behaviour change) blends the
//! torques: the largest per-cycle torque change across the switch is a small
//! fraction of the instant switch's jump, and the new hierarchy ends in
//! control with the old one handed back to be dropped off the loop.
mod common;
use common::*;
use strata_control::*;

fn stand() -> HierarchySpec {
    standing_hierarchy(vec![])
}

fn reach(target: [f64; 3]) -> HierarchySpec {
    standing_hierarchy(vec![
        position("right_hand", "r_wrist")
            .with_gains(gains(100.0, 20.0))
            .with_goal(goal_at(target)),
    ])
}

fn largest_step(blend_time: f64) -> (f64, bool) {
    let (model, collision) = jvrc1();
    let q0 = standing(&model, &collision);
    let mut probe = Controller::new(model.clone(), Some(&collision), &reach([0.0; 3])).unwrap();
    probe.update(&q0, &vec![0.0; model.nv], 0.001).unwrap();
    let h = probe.primitive("right_hand").unwrap().state.x;
    let target = [h[0] + 0.15, h[1], h[2] + 0.1];
    let mut sw = Switcher::new(
        Controller::new(model.clone(), Some(&collision), &stand()).unwrap(),
        blend_time,
    );
    let supports = SupportSet::feet(&model, &collision);
    let mut d = strata_model::Data::new(&model);
    let (mut q, mut v) = (q0, vec![0.0; model.nv]);
    let mut prev: Option<Vec<f64>> = None;
    let mut largest: f64 = 0.0;
    let mut retired = false;
    for k in 0..200 {
        if k == 50 {
            assert!(
                sw.switch_to(
                    Controller::new(model.clone(), Some(&collision), &reach(target)).unwrap()
                )
                .is_none()
            );
        }
        let tau = sw.update(&q, &v, 0.001).unwrap().to_vec();
        retired |= sw.take_retired().is_some();
        if let Some(p) = &prev
            && k >= 50
        {
            largest = largest.max(
                tau.iter()
                    .zip(p)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max),
            );
        }
        prev = Some(tau.clone());
        let (qdd, _) = constrained_qdd(&model, &mut d, &q, &v, &tau, &supports);
        step(&model, &mut q, &mut v, &qdd, 0.001);
    }
    assert!(
        sw.current().primitive("right_hand").is_some(),
        "the new hierarchy is in control"
    );
    assert!(!sw.switching());
    (largest, retired)
}

#[test]
fn a_behaviour_switch_blends_the_torques_and_retires_the_old_hierarchy() {
    let (instant, _) = largest_step(0.0);
    let (blended, retired) = largest_step(0.05);
    println!("instant switch step {instant:.2} N m, blended largest step {blended:.3} N m");
    assert!(retired, "the old hierarchy is handed back");
    assert!(instant > 5.0, "the instant switch jumps ({instant} N m)");
    assert!(
        blended < 0.15 * instant,
        "blended {blended} N m vs instant {instant} N m"
    );
}
