//! A plant Strata did not write (issue 18, item 5): JVRC-1 simulated in
//! MuJoCo by `examples/mujoco_driver.py`, driven by `strata controller
//! --backend external` through the robot protocol, unchanged. Short
//! versions of the three runs (`tests/mujoco/check.py` starts both
//! processes on loopback and prints the figures): standing, the `reach`
//! teleop sequence, the push scenario's push.
//!
//! The driver runs in lock-step (`--pace lockstep`): it steps MuJoCo only
//! once the command answering its last state has arrived, so this debug
//! build on a loaded machine sees the plant a release build sees in real
//! time, and nothing here depends on the wall clock.
//!
//! Then the same three with the base estimated (issue 18, item 5, "then
//! estimated"): the driver publishes hardware-shaped states
//! (`--hardware-like`: joints, MuJoCo's gyro and accelerometer at the base
//! link's origin, the soles' wrenches in their own axes), the controller
//! runs with `--estimate-base`, and its estimate (telemetry) is compared
//! with MuJoCo's base at the same stamps.
//!
//! Needs Python with the pinned `mujoco` and `eclipse-zenoh`
//! (`examples/requirements-mujoco.txt`) in the venv `.ci/run` installs
//! (`$STRATA_MUJOCO_VENV`, default `~/.cache/strata/venv-mujoco`); without
//! it the test prints SKIPPED and passes.

mod venv;

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Runs one case of `tests/mujoco/check.py`; its figures.
fn check(python: &Path, case: &str, extra: &[&str]) -> Value {
    let out = Command::new(python)
        .arg(repo().join("tests/mujoco/check.py"))
        .args(["--strata", env!("CARGO_BIN_EXE_strata"), "--case", case])
        .args(["--pace", "lockstep", "--timeout", "900"])
        .args(extra)
        .output()
        .expect("run tests/mujoco/check.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check.py --case {case} failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout.lines().last().unwrap_or_default();
    let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    println!("{case}: {line}");
    let d = &v["driver"];
    assert_eq!(d["diverged"], false, "{case}: MuJoCo diverged: {line}");
    assert_eq!(d["fell"], false, "{case}: the robot fell: {line}");
    assert!(d["commands_received"].as_u64().unwrap_or(0) > 0, "{line}");
    v
}

fn figure(v: &Value, name: &str) -> f64 {
    v["driver"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no {name} in {v}"))
}

/// Standing 3 s, the reach sequence (three targets, 1.5 s each) and the
/// push (80 N for 0.1 s on the torso, 3.4 s of recovery) in MuJoCo.
#[test]
fn jvrc1_in_mujoco_stands_reaches_and_survives_the_push() {
    let Some(python) = venv::python("mujoco, zenoh", "the MuJoCo test") else {
        return;
    };

    let stand = check(&python, "stand", &["--seconds", "3"]);
    assert!(figure(&stand, "max_foot_slip") < 1e-3, "{stand}");
    assert!(figure(&stand, "base_drift") < 5e-3, "{stand}");

    let reach = check(&python, "reach", &["--hold", "1.5"]);
    let error = reach["reach_max_error"].as_f64().expect("reach_max_error");
    assert!(error < 0.01, "the hand is {error} m from a target: {reach}");
    assert!(figure(&reach, "max_foot_slip") < 1e-3, "{reach}");

    let push = check(&python, "push", &[]);
    assert!(figure(&push, "push_at") > 0.0, "no push: {push}");
    assert!(figure(&push, "com_offset") < 5e-3, "not recovered: {push}");
    assert!(figure(&push, "max_foot_slip") < 5e-3, "{push}");
}

fn estimation(v: &Value, name: &str) -> f64 {
    v["estimation"][name]
        .as_f64()
        .unwrap_or_else(|| panic!("no estimation.{name} in {v}"))
}

/// The estimate against MuJoCo's base: the bounds (orientation
/// 0.5 degree RMS, height 5 mm, velocity 2 cm/s RMS).
fn assert_estimated_well(v: &Value) {
    assert!(
        estimation(v, "samples") >= 3.0,
        "too few estimates compared: {v}"
    );
    assert!(estimation(v, "orientation_rms_deg") < 0.5, "{v}");
    assert!(estimation(v, "height_max_abs_m") < 5e-3, "{v}");
    assert!(estimation(v, "velocity_rms_m_s") < 0.02, "{v}");
}

/// The short versions again, the base estimated by the controller from
/// MuJoCo's own sensors: standing 3 s, the reach sequence (the hand
/// measured in MuJoCo), the push, and the push with joint positions only.
#[test]
fn jvrc1_in_mujoco_with_the_base_estimated() {
    let Some(python) = venv::python("mujoco, zenoh", "the MuJoCo test") else {
        return;
    };
    let est = ["--estimate-base"];

    let stand = check(&python, "stand", &["--seconds", "3", est[0]]);
    assert_estimated_well(&stand);
    assert!(figure(&stand, "max_foot_slip") < 1e-3, "{stand}");
    assert!(figure(&stand, "base_drift") < 5e-3, "{stand}");

    let reach = check(&python, "reach", &["--hold", "1.5", est[0]]);
    assert_estimated_well(&reach);
    let error = reach["reach_true_max_error"]
        .as_f64()
        .expect("reach_true_max_error");
    assert!(
        error < 0.01,
        "the hand is {error} m from a target in MuJoCo: {reach}"
    );

    let push = check(&python, "push", &est);
    assert_estimated_well(&push);
    assert!(figure(&push, "push_at") > 0.0, "no push: {push}");
    assert!(figure(&push, "com_offset") < 5e-3, "not recovered: {push}");
    assert!(figure(&push, "max_foot_slip") < 5e-3, "{push}");

    // Joint positions only (`v` empty): the estimator differences them and
    // the cycle gets its rates (with zeros, or the estimator's default
    // velocity noise for differenced rates, this push felled the robot).
    let push = check(
        &python,
        "push",
        &["--estimate-base", "--driver-arg=--no-joint-rates"],
    );
    assert_estimated_well(&push);
    assert!(figure(&push, "com_offset") < 5e-3, "not recovered: {push}");
    assert!(figure(&push, "max_foot_slip") < 5e-3, "{push}");
}
