//! `strata sim`: the headless standing simulation and its summary.
mod cli_support;

use cli_support::{json_report, strata};

#[test]
fn sim_json_reports_a_standing_robot_that_does_not_sink_or_fall() {
    let s = json_report(strata().args(["sim", "--seconds", "0.5", "--json"]));
    for key in [
        "real_time_factor",
        "sim_seconds",
        "final_base_height",
        "max_sink",
        "max_penetration",
        "fell",
    ] {
        assert!(!s[key].is_null(), "{key} missing in {s}");
    }
    assert_eq!(s["fell"], false);
    assert!((s["sim_seconds"].as_f64().unwrap() - 0.5).abs() < 1e-9);
    assert!(s["max_sink"].as_f64().unwrap() < 1e-3);
    assert!(s["max_penetration"].as_f64().unwrap() < 1e-3);
}

/// The shipped xArm 7 (fixed base, imported): held in its posture, nothing
/// of it on the ground it is mounted on, so it does not count as fallen.
#[test]
fn sim_holds_the_fixed_base_xarm7_without_touching_the_ground() {
    let s = json_report(strata().args(["sim", "--robot", "xarm7", "--seconds", "0.5", "--json"]));
    assert_eq!(s["fell"], false, "{s}");
    assert_eq!(s["max_contacts"], 0, "{s}");
    assert_eq!(s["final_base_height"], 0.0, "{s}");
}

#[test]
fn sim_with_a_push_reports_it_and_a_malformed_push_is_a_clear_error() {
    let s = json_report(strata().args([
        "sim",
        "--seconds",
        "0.3",
        "--push",
        "PELVIS_S:20,0,0@0.1",
        "--json",
    ]));
    assert_eq!(s["pushes"], 1);
    let bad = strata()
        .args(["sim", "--seconds", "0.1", "--push", "PELVIS_S:20,0@0.1"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--push"));
    let neg = strata().args(["sim", "--seconds", "-1"]).output().unwrap();
    assert_eq!(neg.status.code(), Some(2));
}
