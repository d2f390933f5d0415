//! Runs the reference control cycle (`strata_testkit::reference`, the one
//! the criterion bench times) a fixed number of times, for instruction-count
//! profiling: `valgrind --tool=callgrind --toggle-collect='*Controller::update_probed*'
//! target/release/examples/reference_cycles 1000`.

use std::sync::Arc;

use strata_testkit::reference;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cycles: usize = match std::env::args().nth(1) {
        Some(n) => n.parse()?,
        None => 1000,
    };
    let (model, collision) = strata_testkit::jvrc1();
    let model = Arc::new(model);
    let states = reference::states(&model, &collision);
    let mut ctrl = reference::controller(model.clone(), &collision, &states[0].0)?;
    let mut sum = 0.0;
    for k in 0..cycles {
        let (q, v) = &states[k % states.len()];
        sum += ctrl.update(q, v, 0.001)?.torque[0];
    }
    println!("{cycles} cycles, torque sum {sum:.6}");
    Ok(())
}
