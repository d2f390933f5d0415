//! What the service benchmarks share: JVRC-1 holding `reach` (the tests'
//! fixture) against the in-process strata-sim.

use std::path::PathBuf;

use strata_controller::{Backend, Clock, ControllerConfig};
use strata_schemas::keys::Id;
use strata_schemas::{BehaviourSpec, from_json_slice};

pub type Error = Box<dyn std::error::Error + Send + Sync>;

/// The robot id the benchmarks run.
pub fn robot() -> Result<Id, Error> {
    Ok(Id::new("jvrc1")?)
}

/// JVRC-1 from `robots/` holding `tests/fixtures/reach.json`, in-process
/// simulator on `clock`; every other setting the default.
pub fn reach_in_process(clock: Clock) -> Result<ControllerConfig, Error> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let behaviour: BehaviourSpec =
        from_json_slice(&std::fs::read(root.join("tests/fixtures/reach.json"))?)?;
    let mut config = ControllerConfig::new(robot()?, root.join("../../robots/jvrc1"), behaviour);
    config.backend = Backend::InProcess {
        sim: strata_sim::SimConfig::default(),
        clock,
    };
    Ok(config)
}
