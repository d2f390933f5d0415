//! Wire messages as the fake controllers of tests publish them.

use strata_schemas::PrimitiveStateMsg;

/// The state of a task `primitive` at `position` (the values of its rows,
/// one per row), enabled and fully blended in, `feasible` or not (margin
/// 0.5 or 0.01).
pub fn task_state(primitive: &str, position: Vec<f64>, feasible: bool) -> PrimitiveStateMsg {
    PrimitiveStateMsg {
        name: primitive.into(),
        kind: "position".into(),
        stamp: 1.5,
        rows: position.len(),
        position,
        velocity: vec![],
        force: vec![],
        distance: None,
        wrench: None,
        active: true,
        activation: 1.0,
        feasible,
        margin: if feasible { 0.5 } else { 0.01 },
        discarded: 0,
        error: 0.0,
    }
}
