//! `strata scenario effective_inertia --rerun-save FILE`: the scenario's
//! samples recorded to an `.rrd` file, with the ellipsoid sequence.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use strata_model::PackagePath;
use strata_scenario::{Length, ROBOT, ScenarioOptions};
use strata_viz::{MASS_PERIOD, RerunRecorder, SEQUENCE_PERIOD, Sink};

#[test]
fn effective_inertia_scenario_records_its_ellipsoid_sequence() {
    let robots: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("effective_inertia.rrd");
    let recorder = Rc::new(RefCell::new(
        RerunRecorder::new(
            ROBOT,
            &robots.join(ROBOT),
            &PackagePath::new(),
            &Sink::Save(path.clone()),
        )
        .unwrap(),
    ));
    let mut options = ScenarioOptions::new(&robots);
    options.length = Length::Short;
    options.recorder = Some(recorder.clone());
    let summary = strata_scenario::run("effective_inertia", &options).unwrap();
    let recorder = recorder.borrow();
    recorder.flush().unwrap();
    let c = recorder.counts();
    assert!(summary.sim_seconds >= 1.0, "{summary}");
    assert_eq!(c.samples as f64, (summary.sim_seconds * 1000.0).round());
    // At least the right hand's pair every MASS_PERIOD of the run.
    let periods = (summary.sim_seconds / MASS_PERIOD).floor() as u64;
    assert!(
        c.ellipsoids >= periods,
        "{c:?} over {} s",
        summary.sim_seconds
    );
    assert!(c.poses > 0);
    // The overlaid sequence: one pair every SEQUENCE_PERIOD.
    assert!(c.sequence >= (summary.sim_seconds / SEQUENCE_PERIOD).floor() as u64);
    assert!(std::fs::metadata(&path).unwrap().len() > 0);
}
