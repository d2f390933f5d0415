//! `strata controller` and `strata up` when the control loop dies (issue
//! 14, item 4): the process exits 1 and says why, after the safe stop.
//! And the supervisor's plain HTTP, refused beyond loopback unless asked
//! for (issue 13, item 3). And `strata up --record`, replayed by `strata
//! replay` (issue 15).
//! The failure is a `--fault-drill`; what the robot gets (the final damping
//! command, the withdrawn token, the down event) is shown by the
//! controller's own tests.
mod cli_support;

use std::time::Duration;

use cli_support::strata;

/// Runs `strata <args>` on loopback ports of its own and returns its exit
/// code and stderr.
fn died(args: &[&str]) -> (Option<i32>, String) {
    let out = strata()
        .args(args)
        .args(["--zenoh-listen", "tcp/127.0.0.1:0"])
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_controller_whose_loop_panics_exits_1_with_the_reason() {
    let (code, stderr) = died(&["controller", "--fault-drill", "panic:300"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("the control loop died") && stderr.contains("fault drill at cycle 300"),
        "{stderr}"
    );
}

#[test]
fn strata_up_whose_loop_stalls_exits_1_with_the_reason() {
    let state = tempfile::tempdir().unwrap();
    let state_dir = state.path().to_str().unwrap();
    let (code, stderr) = died(&[
        "up",
        "--fault-drill",
        "stall:300",
        "--http",
        "127.0.0.1:0",
        "--state-dir",
        state_dir,
    ]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("the control loop died") && stderr.contains("stalled"),
        "{stderr}"
    );
}

#[test]
fn a_malformed_fault_drill_is_bad_input() {
    let (code, stderr) = died(&["controller", "--fault-drill", "explode:3"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("panic:CYCLE or stall:CYCLE"), "{stderr}");
}

#[test]
fn plain_http_beyond_loopback_is_refused_without_insecure_http() {
    for command in ["supervisor", "up"] {
        let out = strata()
            .args([command, "--http", "0.0.0.0:0"])
            .timeout(Duration::from_secs(60))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{command}: {stderr}");
        assert!(stderr.contains("--insecure-http"), "{command}: {stderr}");
    }
}

#[test]
fn strata_up_records_its_run_and_strata_replay_finds_it_identical() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("up.mcap");
    let out = strata()
        .args(["up", "--seconds", "2", "--http", "127.0.0.1:0"])
        .args(["--zenoh-listen", "tcp/127.0.0.1:0", "--record"])
        .arg(&file)
        .arg("--state-dir")
        .arg(dir.path())
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let out = strata()
        .arg("replay")
        .arg(&file)
        .arg("--json")
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("{e}: {}", String::from_utf8_lossy(&out.stderr));
    });
    assert_eq!(out.status.code(), Some(0), "{report}");
    assert_eq!(report["identical"], true, "{report}");
    assert_eq!(report["warnings"], serde_json::json!([]), "{report}");
    assert!(report["cycles"].as_u64().unwrap() > 500, "{report}");
}
