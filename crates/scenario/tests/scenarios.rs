//! Every scenario runs (short variant, joint_limits at full length) against the simulator and meets its
//! own acceptance; its summary JSON has every required key; its plot is a
//! PNG file.

use std::path::{Path, PathBuf};

use strata_scenario::{Length, ScenarioOptions, ScenarioSummary};

const REQUIRED_KEYS: [&str; 11] = [
    "scenario",
    "passed",
    "fell",
    "max_joint_limit_violation",
    "min_clearance",
    "safety_distance",
    "final_task_error",
    "max_task_error",
    "infeasible_event_after",
    "sim_seconds",
    "real_time_factor",
];

fn options(out: &Path, length: Length) -> ScenarioOptions {
    let mut o =
        ScenarioOptions::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots"));
    o.output_dir = Some(out.to_path_buf());
    o.length = length;
    o
}

/// A PNG: the signature, an IHDR chunk first with a non-zero size, and an
/// IEND chunk last.
fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.len() > 33, "{} is too short", path.display());
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert!(width > 0 && height > 0);
    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
}

fn run(name: &str) -> ScenarioSummary {
    run_for(name, Length::Short)
}

fn run_for(name: &str, length: Length) -> ScenarioSummary {
    let dir = tempfile::tempdir().unwrap();
    let summary = strata_scenario::run(name, &options(dir.path(), length)).unwrap();
    println!("{summary}");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join(format!("{name}.json"))).unwrap(),
    )
    .unwrap();
    for key in REQUIRED_KEYS {
        assert!(json.get(key).is_some(), "{name}: summary has \"{key}\"");
    }
    assert_eq!(json["scenario"], name);
    assert_eq!(json["passed"], summary.passed);
    assert_png(&dir.path().join(format!("{name}.png")));
    summary
}

fn assert_passed(s: &ScenarioSummary) {
    let failed: Vec<_> = s.checks.iter().filter(|c| !c.passed).collect();
    assert!(s.passed, "{}: failed checks {failed:?}", s.scenario);
    assert!(!s.fell);
    assert!(s.max_joint_limit_violation.unwrap() <= 0.0);
}

/// The smallest clearance stayed within 1 cm of the safety distance.
fn assert_clearance_kept(s: &ScenarioSummary) {
    assert!(s.min_clearance.unwrap() >= s.safety_distance.unwrap() - 0.01);
}

/// Standing still, then a push of 10 % of the weight at the torso: no
/// slip, no sink, the CoM back where it was.
#[test]
fn stand_holds_still_and_recovers_from_a_push_of_a_tenth_of_the_weight() {
    let s = run("stand");
    assert_passed(&s);
    assert!(s.max_foot_slip < 1e-3);
    assert!(s.figures["max_sink"].as_f64().unwrap() < 1e-3);
    let weight = s.figures["weight"].as_f64().unwrap();
    let force = s.figures["push_force"][0].as_f64().unwrap();
    assert!((force - 0.1 * weight).abs() < 1e-9);
    assert_eq!(s.figures["push_link"], "WAIST_R_S");
}

#[test]
fn reach_brings_the_hand_to_three_targets_within_a_centimetre() {
    let s = run("reach");
    assert_passed(&s);
    assert!(s.final_task_error.unwrap() < 0.01);
    assert_eq!(s.figures["settling_times"].as_array().unwrap().len(), 3);
    assert!(s.figures["hand_step_settling_time"].as_f64().unwrap() < 3.0);
}

/// JVRC-1's arm is the reference of the scaled distances: its measured
/// arm length is [`strata_scenario::JVRC1_ARM_LENGTH`], so its targets are
/// the ones the scripts were written with.
#[test]
fn jvrc1_is_the_reference_size_of_the_scenarios() {
    let s = run("reach");
    let arm = s.figures["arm_length"].as_f64().unwrap();
    assert!((arm - strata_scenario::JVRC1_ARM_LENGTH).abs() < 1e-12);
    assert_eq!(s.figures["shoulder"], "R_SHOULDER_P_S");
    assert!((s.figures["weight"].as_f64().unwrap() - 612.1).abs() < 0.1);
}

/// At full length: the short phases end before the feasible directions
/// have converged (the flag drops 2.5 s after the command).
#[test]
fn joint_limits_hold_while_an_unreachable_target_flags_the_hand_infeasible() {
    let s = run_for("joint_limits", Length::Full);
    assert_passed(&s);
    assert!(s.infeasible_event_after.is_some());
}

#[test]
fn obstacle_keeps_the_arm_clear_of_an_approaching_sphere() {
    let s = run("obstacle");
    assert_passed(&s);
    assert_clearance_kept(&s);
}

#[test]
fn wall_keeps_the_arm_off_the_wall_and_the_robot_balanced() {
    assert_passed(&run("wall"));
}

#[test]
fn push_on_the_torso_is_recovered_without_a_fall() {
    assert_passed(&run("push"));
}

#[test]
fn self_collision_keeps_the_crossing_arms_apart() {
    let s = run("self_collision");
    assert_passed(&s);
    assert_clearance_kept(&s);
}

#[test]
fn effective_inertia_reports_lambda_and_lambda_star_along_a_reach() {
    let s = run("effective_inertia");
    assert_passed(&s);
    assert!(!s.figures["samples"].as_array().unwrap().is_empty());
}

#[test]
fn every_listed_scenario_is_known_and_an_unknown_one_is_an_error() {
    assert_eq!(strata_scenario::list().len(), 10);
    let dir = tempfile::tempdir().unwrap();
    let err = strata_scenario::run("dance", &options(dir.path(), Length::Short)).unwrap_err();
    assert!(err.to_string().contains("dance"));
    assert!(err.to_string().contains("effective_inertia"));
}

#[test]
fn the_plot_is_written_without_labels_when_no_font_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let mut o = options(dir.path(), Length::Short);
    o.font = Some(dir.path().join("no-such-font.ttf"));
    strata_scenario::run("push", &o).unwrap();
    assert_png(&dir.path().join("push.png"));
}

#[test]
fn the_recorder_receives_every_cycle_with_tasks_supports_and_effective_masses() {
    use std::cell::RefCell;
    use std::rc::Rc;
    #[derive(Default)]
    struct Count {
        samples: usize,
        last_time: f64,
        tasks: usize,
        supports: usize,
        masses: usize,
    }
    impl strata_scenario::Recorder for Count {
        fn record(&mut self, s: &strata_scenario::Sample) {
            assert!(s.time > self.last_time);
            self.samples += 1;
            self.last_time = s.time;
            self.tasks = s.tasks.len();
            self.supports = s.supports.len();
            self.masses = s.effective_masses.len();
        }
    }
    let count = Rc::new(RefCell::new(Count::default()));
    let mut o =
        ScenarioOptions::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots"));
    o.length = Length::Short;
    o.recorder = Some(count.clone());
    let s = strata_scenario::run("push", &o).unwrap();
    let c = count.borrow();
    assert_eq!(c.samples as f64, (s.sim_seconds * 1000.0).round());
    assert_eq!(c.supports, 2);
    assert!(c.tasks >= 2, "com and hip");
    assert_eq!(c.masses, c.tasks);
}

/// Regression test for the closed-loop fall of `wall` (issue #3, supports):
/// the support forces the hierarchy plans must stay unilateral (no pulling
/// normal force) when an obstacle row enters its zone while the hand moves
/// toward the wall. In closed loop with strata-sim the left foot's planned
/// normal force drops to about -900 N within 50 ms of the wall row
/// activating (t = 0.40 s in the full run), the foot lifts (measured 0 N)
/// and the robot falls. With
/// exact support constraints (crates/control/tests/closed_loop.rs) nothing
/// checks the sign of the planned forces, so this is only visible here.
#[test]
fn planned_support_forces_stay_unilateral_when_a_distance_constraint_activates() {
    use std::cell::RefCell;
    use std::rc::Rc;
    let worst = Rc::new(RefCell::new((f64::INFINITY, 0.0)));
    let w = worst.clone();
    let mut o =
        ScenarioOptions::new(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots"));
    o.length = Length::Short;
    o.recorder = Some(Rc::new(RefCell::new(move |s: &strata_scenario::Sample| {
        for f in &s.supports {
            let mut w = w.borrow_mut();
            if f.planned[2] < w.0 {
                *w = (f.planned[2], s.time);
            }
        }
    })));
    strata_scenario::run("wall", &o).unwrap();
    let (force, time) = *worst.borrow();
    assert!(
        force >= 0.0,
        "a planned foot normal force of {force:.0} N at t = {time:.3} s"
    );
}

/// Issue 16 item 3: the hand under the impedance law, pushed in the
/// simulator, settles at F/K within 10 % (its wrist sensor's reading
/// compensated and fed to the law) and comes back within 5 mm.
#[test]
fn impedance_deflects_the_pushed_hand_by_f_over_k_and_returns() {
    let s = run("impedance");
    assert_passed(&s);
    let expected = s.figures["expected_deflection"].as_f64().unwrap();
    let k = s.figures["stiffness"].as_f64().unwrap();
    let f = s.figures["applied_force"].as_f64().unwrap();
    assert!((expected - f / k).abs() < 1e-12);
    let deflection = s.figures["deflection"].as_f64().unwrap();
    assert!(
        (deflection - expected).abs() < 0.1 * expected,
        "{deflection}"
    );
    assert!(s.figures["return_error"].as_f64().unwrap() < 0.005);
}

/// Issue 16 item 2: the tool presses the wall with 20 N under the hybrid
/// law while its tip follows a square in the wall's plane; the force the
/// simulator's contact delivers stays within 1 N RMS and 3 N of the goal
/// after the contact transient, the tip within 5 mm of its path.
#[test]
fn drill_presses_the_wall_with_the_goal_force_while_following_a_square() {
    let s = run("drill");
    assert_passed(&s);
    assert_eq!(s.figures["force_goal"].as_f64().unwrap(), 20.0);
    assert!(s.figures["rms_force_error"].as_f64().unwrap() < 1.0);
    assert!(s.figures["max_force_error"].as_f64().unwrap() < 3.0);
    assert!(s.figures["max_tangential_error"].as_f64().unwrap() < 0.005);
    assert!(s.figures["contact_settle_time"].as_f64().is_some());
    assert!(s.figures["min_margin"].as_f64().is_some());
    assert!(s.max_foot_slip < 0.005);
}
