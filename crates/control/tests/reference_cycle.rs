//! The reference cycle of the benchmarks is what it claims: three live
//! joint-limit rows, live obstacle rows, feasible CoM and head tasks and a
//! right-hand 6D task close to its feasibility threshold (one direction
//! damped: the arm also carries two obstacle rows).
mod common;
use common::*;

#[test]
fn reference_cycle_has_three_live_limit_rows_one_obstacle_row_and_feasible_tasks() {
    let (model, collision) = jvrc1();
    let (q, v) = reference::state(&model, &collision, 0);
    let mut c = reference::controller(model, &collision, &q).unwrap();
    for _ in 0..100 {
        c.update(&q, &v, 0.001).unwrap();
    }
    for p in c.primitives() {
        println!(
            "{:12} rows {:2} margin {:.3} feasible {} discarded {}",
            p.name, p.state.rows, p.state.margin, p.state.feasible, p.state.discarded
        );
    }
    assert_eq!(c.primitive("joint_limits").unwrap().state.rows, 3);
    assert!(c.primitive("obstacles").unwrap().state.rows >= 1);
    for name in ["com", "head"] {
        let p = c.primitive(name).unwrap();
        assert!(
            p.state.feasible && p.state.discarded == 0,
            "{name}: margin {}",
            p.state.margin
        );
    }
    let hand = c.primitive("right_hand").unwrap();
    assert!(
        hand.state.margin > 0.02 && hand.state.discarded <= 1,
        "right hand margin {}",
        hand.state.margin
    );
}
