//! `strata scenario NAME --record FILE.mcap`: the controller's side of a
//! scenario (the goals and moving obstacles its script gave, the state of
//! every cycle, the outputs) in an MCAP file that `strata replay` runs
//! again bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn strata(args: &[&str], out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(args)
        .args(["--robots", &workspace().join("robots").to_string_lossy()])
        .current_dir(out)
        .output()
        .unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `obstacle` moves a sphere with a velocity and the hand's goal with a
/// feed-forward velocity every cycle; `self_collision` runs an edited
/// behaviour (both hands enabled) with two goals.
#[test]
fn a_recorded_scenario_replays_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for scenario in ["obstacle", "self_collision"] {
        let file = dir.path().join(format!("{scenario}.mcap"));
        let file = file.to_str().unwrap();
        let run = strata(
            &["scenario", scenario, "--short", "--json", "--record", file],
            dir.path(),
        );
        assert!(run.status.success(), "{}", text(&run));
        let summary: Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(summary["passed"], true, "{summary}");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(stderr.contains(&format!("to {file}")), "{stderr}");

        let meta = strata_controller::recording_meta(Path::new(file)).unwrap();
        assert_eq!(meta.backend, "direct");
        assert_eq!(meta.options["scenario"], scenario);
        assert_eq!(meta.options["length"], "short");

        let replay = strata(&["replay", file, "--json"], dir.path());
        let report: Value = serde_json::from_slice(&replay.stdout)
            .unwrap_or_else(|e| panic!("{e}: {}", text(&replay)));
        assert_eq!(replay.status.code(), Some(0), "{report}");
        assert_eq!(report["identical"], true, "{report}");
        assert_eq!(report["max_abs_torque_difference"], 0.0);
        let cycles = report["cycles"].as_u64().unwrap();
        let seconds = summary["sim_seconds"].as_f64().unwrap();
        assert_eq!(cycles, (seconds * 1e3).round() as u64, "{report}");
        assert!(
            report["compared"].as_u64().unwrap() > cycles,
            "a command every cycle and the primitive states: {report}"
        );
    }
}

#[test]
fn a_scenario_that_cannot_create_its_recording_stops_before_it_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("missing/run.mcap");
    let run = strata(
        &["scenario", "stand", "--record", file.to_str().unwrap()],
        dir.path(),
    );
    assert!(!run.status.success());
    let all = text(&run);
    assert!(all.contains("cannot record to"), "{all}");
    assert!(all.contains("missing/run.mcap"), "{all}");
    assert!(!dir.path().join("scenario-output/stand.json").exists());
}

/// `--estimate-base`: the controller runs on the estimated base; the JSON
/// summary has the estimate's errors, the recording says so in its
/// metadata and replays bit for bit (the state it holds is the estimated
/// one); `--duration` is `stand`'s alone.
#[test]
fn a_scenario_on_the_estimated_base_reports_its_errors_and_replays() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("reach.mcap");
    let file = file.to_str().unwrap();
    let run = strata(
        &[
            "scenario",
            "reach",
            "--short",
            "--estimate-base",
            "--json",
            "--record",
            file,
        ],
        dir.path(),
    );
    assert!(run.status.success(), "{}", text(&run));
    let summary: Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["passed"], true, "{summary}");
    for key in [
        "estimate_orientation_rms_deg",
        "estimate_height_max_error",
        "estimate_velocity_rms_error",
    ] {
        assert!(
            summary[key].as_f64().is_some_and(f64::is_finite),
            "{key}: {summary}"
        );
    }
    let meta = strata_controller::recording_meta(Path::new(file)).unwrap();
    assert_eq!(meta.options["estimate_base"], "true");
    let replay = strata(&["replay", file, "--json"], dir.path());
    let report: Value =
        serde_json::from_slice(&replay.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&replay)));
    assert_eq!(report["identical"], true, "{report}");

    let run = strata(&["scenario", "reach", "--duration", "60"], dir.path());
    assert!(!run.status.success());
    assert!(
        text(&run).contains("--duration applies to scenario 'stand' only"),
        "{}",
        text(&run)
    );
}
