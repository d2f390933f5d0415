//! `strata scenario NAME --estimate-base` (issue 18): the controller
//! balances on the base `strata-estimate` makes of hardware-like sensors,
//! while every measurement stays on the simulator's truth. Short runs of
//! `stand`, `reach` and `push`; the summary's estimation figures are
//! present, finite, and behind the checks.

use std::path::PathBuf;

use strata_scenario::{Length, ScenarioOptions, ScenarioSummary};

/// The figures every `--estimate-base` summary has.
const ESTIMATE_KEYS: [&str; 5] = [
    "estimate_samples",
    "estimate_orientation_rms_deg",
    "estimate_height_max_error",
    "estimate_velocity_rms_error",
    "estimate_horizontal_max_error",
];

/// The drift figures of the scenarios that stand before a push.
const DRIFT_KEYS: [&str; 5] = [
    "estimate_drift_after",
    "estimate_drift_horizontal",
    "estimate_drift_vertical",
    "estimate_max_drift_horizontal",
    "estimate_max_drift_vertical",
];

/// The checks `--estimate-base` adds.
const ESTIMATE_CHECKS: [&str; 3] = [
    "estimated orientation within 0.5 deg RMS",
    "estimated base height within 5 mm",
    "estimated base velocity within 2 cm/s RMS",
];

fn options(estimate_base: bool) -> ScenarioOptions {
    let mut o =
        ScenarioOptions::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots"));
    o.length = Length::Short;
    o.estimate_base = estimate_base;
    o
}

fn figure(s: &ScenarioSummary, key: &str) -> f64 {
    s.figures
        .get(key)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("{}: figure {key} is missing or not a number", s.scenario))
}

fn check<'a>(s: &'a ScenarioSummary, name: &str) -> &'a strata_scenario::Check {
    s.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("{}: no check '{name}'", s.scenario))
}

/// Runs `name` on the estimated base: the estimation figures are there
/// and finite, the checks are the targets on them.
fn run(name: &str) -> ScenarioSummary {
    let s = strata_scenario::run(name, &options(true)).unwrap();
    println!("{s}");
    for key in ESTIMATE_KEYS {
        assert!(figure(&s, key).is_finite(), "{name}: {key}");
    }
    assert!(figure(&s, "estimate_samples") > 1000.0, "{name}");
    let targets = [
        figure(&s, "estimate_orientation_rms_deg") < 0.5,
        figure(&s, "estimate_height_max_error") < 0.005,
        figure(&s, "estimate_velocity_rms_error") < 0.02,
    ];
    for (c, within) in ESTIMATE_CHECKS.iter().zip(targets) {
        assert_eq!(check(&s, c).passed, within, "{name}: {c}");
    }
    assert_eq!(figure(&s, "estimate_refused_samples"), 0.0, "{name}");
    s
}

/// The acceptance: the estimate within the targets, no fall.
fn assert_targets_met(s: &ScenarioSummary) {
    for c in ESTIMATE_CHECKS.iter().chain(&["did not fall"]) {
        assert!(check(s, c).passed, "{}: {:?}", s.scenario, check(s, c));
    }
    assert!(!s.fell);
}

/// Standing then a push of 10 % of the weight, on the estimated base: the
/// issue's targets hold, every check passes (the feet neither slip nor
/// sink, the true CoM recovers), and the drift over the standing is
/// reported. The recovery check was missed on this short length (5.3 mm)
/// while the gyroscope bias started at zero: the controller holds the
/// estimated CoM, and the tilt carried the unlearned bias.
#[test]
fn stand_on_the_estimated_base_meets_the_targets_and_reports_its_drift() {
    let s = run("stand");
    assert_targets_met(&s);
    let failed: Vec<_> = s.checks.iter().filter(|c| !c.passed).collect();
    assert!(s.passed, "failed checks {failed:?}");
    for c in [
        "feet did not slip",
        "soles did not sink",
        "joint limits held",
    ] {
        assert!(check(&s, c).passed, "{:?}", check(&s, c));
    }
    for key in DRIFT_KEYS {
        assert!(figure(&s, key).is_finite(), "{key}");
    }
    assert_eq!(figure(&s, "estimate_drift_after"), 3.0);
}

/// The `reach` targets on the estimated base: the true hand within 1 cm of
/// each, the estimate within the targets; every check passes.
#[test]
fn reach_on_the_estimated_base_puts_the_true_hand_within_a_centimetre() {
    let s = run("reach");
    assert_targets_met(&s);
    let failed: Vec<_> = s.checks.iter().filter(|c| !c.passed).collect();
    assert!(s.passed, "failed checks {failed:?}");
}

/// The push of 13 % of the weight on the estimated base: survived, the
/// estimate within the targets, every check passes. It rolls
/// JVRC-1 onto its toes; before the estimator took the base's own
/// acceleration out of the accelerometer, left the legs of rolling feet
/// out and started the gyroscope bias at its reading (and before the rig
/// let the robot settle first, so that the start is at rest), it missed
/// them: 0.96 deg RMS, 9.2 mm, 2.4 cm/s RMS on this length.
#[test]
fn push_on_the_estimated_base_is_survived_within_the_targets() {
    let s = run("push");
    assert_targets_met(&s);
    let failed: Vec<_> = s.checks.iter().filter(|c| !c.passed).collect();
    assert!(!s.fell && s.passed, "failed checks {failed:?}");
}

/// `stand --duration`: the standing lasts as long as asked, and the drift
/// is taken at its end.
#[test]
fn the_stand_duration_sets_the_standing_before_the_push() {
    let mut o = options(true);
    o.stand_duration = Some(1.0);
    let s = strata_scenario::run("stand", &o).unwrap();
    assert_eq!(figure(&s, "estimate_drift_after"), 1.0);
    assert!(
        (s.sim_seconds - (1.0 + 0.1 + 1.5)).abs() < 1e-6,
        "{}",
        s.sim_seconds
    );
}

/// Without the flag the summary has no estimation figure or check, and an
/// arm (a fixed base) has no base to estimate.
#[test]
fn without_the_flag_nothing_is_estimated_and_a_fixed_base_refuses_it() {
    let s = strata_scenario::run("reach", &options(false)).unwrap();
    assert!(s.figures.keys().all(|k| !k.starts_with("estimate_")), "{s}");
    assert!(s.checks.iter().all(|c| !c.name.starts_with("estimated")));
    let mut arm = options(true);
    arm.robot = "xarm7".into();
    let e = strata_scenario::run("reach", &arm).unwrap_err();
    assert!(e.to_string().contains("floating base"), "{e}");
}
