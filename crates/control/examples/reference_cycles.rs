//! Runs the reference control cycle (`strata_control::reference`, the one
//! the criterion bench times) a fixed number of times, for instruction-count
//! profiling: `valgrind --tool=callgrind --toggle-collect='*Controller::update_probed*'
//! target/release/examples/reference_cycles 1000`.

use std::sync::Arc;

use strata_control::{Controller, reference};
use strata_model::{ModelBuilder, RobotCollision};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cycles: usize = match std::env::args().nth(1) {
        Some(n) => n.parse()?,
        None => 1000,
    };
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/jvrc1");
    let model = Arc::new(
        ModelBuilder::new()
            .floating(true)
            .build_from_file(format!("{root}/jvrc1.urdf"))?,
    );
    let collision = RobotCollision::from_json_file(format!("{root}/collision.json"))?;
    let mut ctrl = Controller::new(model.clone(), Some(&collision), &reference::hierarchy())?;
    let states: Vec<_> = (0..64)
        .map(|s| reference::state(&model, &collision, s))
        .collect();
    ctrl.set_obstacles(&[reference::obstacle(&model, &states[0].0)], &[])?;
    let mut sum = 0.0;
    for k in 0..cycles {
        let (q, v) = &states[k % states.len()];
        sum += ctrl.update(q, v, 0.001)?.torque[0];
    }
    println!("{cycles} cycles, torque sum {sum:.6}");
    Ok(())
}
