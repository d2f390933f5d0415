//! `strata fuzz`: a short run of one target reports its cases in the
//! summary table and exits 0; an unknown target is bad input.
mod cli_support;

use cli_support::{strata, succeeded};

#[test]
fn fuzz_of_the_goal_decoder_reports_50_cases_and_no_failure() {
    let out_dir = tempfile::tempdir().unwrap();
    let out = succeeded(
        strata()
            .args([
                "fuzz", "--target", "goal", "--cases", "50", "--seed", "7", "--out",
            ])
            .arg(out_dir.path()),
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let header = text.lines().next().unwrap();
    for column in [
        "target", "cases", "accepted", "refused", "failures", "cases/s",
    ] {
        assert!(header.contains(column), "{column} missing in {text}");
    }
    let row: Vec<&str> = text
        .lines()
        .find(|l| l.starts_with("goal "))
        .unwrap_or_else(|| panic!("no goal row in {text}"))
        .split_whitespace()
        .collect();
    let (cases, accepted, refused, failures) = (row[1], row[2], row[3], row[4]);
    assert_eq!(cases, "50", "{text}");
    assert_eq!(failures, "0", "{text}");
    let sum: u64 = accepted.parse::<u64>().unwrap() + refused.parse::<u64>().unwrap();
    assert_eq!(sum, 50, "{text}");
    assert!(text.contains("seed 7"), "{text}");
    // No failing case is written. The slowest case's input may be, when it
    // took longer than `strata fuzz` reports (a matter of the machine's load).
    let written: Vec<String> = std::fs::read_dir(out_dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name != "goal-slowest")
        .collect();
    assert!(written.is_empty(), "failing inputs written: {written:?}");
}

#[test]
fn fuzz_of_an_unknown_target_is_bad_input_naming_the_targets() {
    let out = strata()
        .args(["fuzz", "--target", "gole", "--cases", "1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("gole") && err.contains("robot_state"), "{err}");
}
