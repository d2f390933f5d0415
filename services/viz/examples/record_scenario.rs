//! Records a scenario to an `.rrd` file:
//! `cargo run -p strata-viz --example record_scenario -- effective_inertia out.rrd`
//! (what `strata scenario NAME --rerun-save FILE` does), then `rerun out.rrd`.

use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;

use strata_scenario::{ROBOT, ScenarioOptions};
use strata_viz::{RerunRecorder, Sink};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "effective_inertia".into());
    let file = PathBuf::from(args.next().unwrap_or_else(|| format!("{name}.rrd")));
    let robots = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let recorder = Rc::new(RefCell::new(RerunRecorder::new(
        ROBOT,
        &robots.join(ROBOT),
        &strata_model::PackagePath::from_env([]),
        &Sink::Save(file.clone()),
    )?));
    let mut options = ScenarioOptions::new(&robots);
    options.recorder = Some(recorder.clone());
    let summary = strata_scenario::run(&name, &options)?;
    recorder.borrow().flush()?;
    println!("{summary}");
    println!("{:?} -> {}", recorder.borrow().counts(), file.display());
    Ok(())
}
