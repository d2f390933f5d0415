//! The `stand` and `reach` scenarios on robots Strata does not ship,
//! imported by `strata-import` from pinned PyPI packages (fetched once per
//! machine by `strata_testkit::published`; skipped, with its printed
//! `SKIPPED:` line, only when the package cannot be fetched): two humanoids
//! (PAL Robotics' Talos, Unitree's G1) and a fixed-base arm (Franka Emika's
//! Panda). Each is imported into a temporary folder and run at
//! `Length::Short` (the reach's hand step keeps its 3 s window).
//!
//! Asserted: the robot did not fall; on a humanoid the soles neither
//! slipped nor sank by 1 mm; the hand step of 10 % of the arm length was
//! reached within 1 cm in 3 s; every primitive of `reach` was feasible at
//! rest.

use std::path::Path;

use strata_import::{ImportOptions, import};
use strata_scenario::{Length, ScenarioOptions, ScenarioSummary};
use strata_testkit::published;

/// Imports example-robot-data's `robot`/`urdf` as `id` into `out`; `None`
/// when the package cannot be fetched.
fn import_robot(robot: &str, urdf: &str, id: &str, out: &Path) -> Option<()> {
    let robots = published::example_robot_data(&[robot])?;
    let opts = ImportOptions {
        urdf: robots.join(urdf),
        id: Some(id.to_string()),
        out: out.to_path_buf(),
        ..ImportOptions::default()
    };
    import(&opts).unwrap_or_else(|e| panic!("{id}: {e}"));
    Some(())
}

const TALOS: (&str, &str, &str) = (
    "talos_data",
    "talos_data/robots/talos_reduced.urdf",
    "talos",
);
const G1: (&str, &str, &str) = (
    "g1_description",
    "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1",
);
const PANDA: (&str, &str, &str) = (
    "panda_description",
    "panda_description/urdf/panda.urdf",
    "panda",
);

/// Runs `scenario` on the imported robot (short); `None` when its package
/// cannot be fetched.
fn run(robot: (&str, &str, &str), scenario: &str) -> Option<ScenarioSummary> {
    let (package, urdf, id) = robot;
    let dir = tempfile::tempdir().unwrap();
    import_robot(package, urdf, id, dir.path())?;
    let mut options = ScenarioOptions::new(dir.path());
    options.robot = id.to_string();
    options.length = Length::Short;
    let t = std::time::Instant::now();
    let summary = strata_scenario::run(scenario, &options).unwrap_or_else(|e| panic!("{e}"));
    println!(
        "{summary}  {id} {scenario}: {:.2} s wall clock",
        t.elapsed().as_secs_f64()
    );
    Some(summary)
}

fn figure(s: &ScenarioSummary, key: &str) -> f64 {
    s.figures[key].as_f64().unwrap_or(f64::NAN)
}

/// Did not fall; on a floating base, no slip or sink of 1 mm.
fn assert_stood(s: &ScenarioSummary, floating: bool) {
    assert!(!s.fell, "{}: fell", s.scenario);
    if floating {
        assert!(s.max_foot_slip < 1e-3, "slip {} m", s.max_foot_slip);
        let sink = figure(s, "max_sink");
        assert!(sink < 1e-3, "sink {sink} m");
    }
}

/// The hand step of 10 % of the arm length, within 1 cm in 3 s.
fn assert_hand_step(s: &ScenarioSummary) {
    let arm = figure(s, "arm_length");
    assert!((figure(s, "hand_step") - 0.1 * arm).abs() < 1e-9);
    let error = s.figures["target_errors"][0].as_f64().unwrap();
    let settling = figure(s, "hand_step_settling_time");
    assert!(error < 0.01, "hand step error {error} m");
    assert!(settling < 3.0, "hand step settled after {settling} s");
}

fn assert_feasible_at_rest(s: &ScenarioSummary) {
    let infeasible = s.figures["infeasible_at_rest"].as_array().unwrap();
    assert!(infeasible.is_empty(), "infeasible at rest: {infeasible:?}");
}

/// Talos has short feet for its height (sole half-length 9.8 cm, CoM
/// 0.9 m high): it recovers because the imported balance gains are its own
/// pendulum's (`strata-import`'s `behaviours` module), not JVRC-1's.
#[test]
fn talos_stands_and_recovers_from_a_push_of_a_tenth_of_its_weight() {
    let Some(s) = run(TALOS, "stand") else {
        return;
    };
    assert_stood(&s, true);
}

#[test]
fn talos_reaches_a_hand_step_of_a_tenth_of_its_arm_without_slipping() {
    let Some(s) = run(TALOS, "reach") else {
        return;
    };
    assert_stood(&s, true);
    assert_hand_step(&s);
}

/// Talos' torso (`torso_2_link`) and head (`head_2_link`) turn about yaw
/// and pitch only; the imported `torso` and `head` orientation tasks
/// control all three axes, so their roll row has no joint of its own
/// (margins 0.045 and 0.0008 at rest) and drags the right hand's margin
/// (0.11) below the threshold (0.15).
#[test]
fn every_primitive_of_talos_reach_is_feasible_at_rest() {
    let Some(s) = run(TALOS, "reach") else {
        return;
    };
    assert_feasible_at_rest(&s);
}

#[test]
fn g1_stands_and_recovers_from_a_push_of_a_tenth_of_its_weight() {
    let Some(s) = run(G1, "stand") else {
        return;
    };
    assert_stood(&s, true);
    assert!(s.passed, "{:?}", s.checks);
}

#[test]
fn g1_reaches_a_hand_step_of_a_tenth_of_its_arm_without_slipping() {
    let Some(s) = run(G1, "reach") else {
        return;
    };
    assert_stood(&s, true);
    assert_hand_step(&s);
}

/// G1's head is a link fixed to its torso: the `head` orientation task
/// (level `tasks`) already fixes the `torso` task below it (level `body`),
/// which is left no direction of its own.
#[test]
fn every_primitive_of_g1_reach_is_feasible_at_rest() {
    let Some(s) = run(G1, "reach") else {
        return;
    };
    assert_feasible_at_rest(&s);
}

/// An arm holds its posture: its hand does not drift.
#[test]
fn panda_holds_its_posture_still() {
    let Some(s) = run(PANDA, "stand") else {
        return;
    };
    assert_stood(&s, false);
    assert!(s.passed, "{:?}", s.checks);
    assert!(s.figures["max_sink"].is_null());
}

#[test]
fn panda_reaches_a_hand_step_of_a_tenth_of_its_arm() {
    let Some(s) = run(PANDA, "reach") else {
        return;
    };
    assert_stood(&s, false);
    assert_hand_step(&s);
}

/// Panda's fingers (prismatic, 0 to 4 cm) stand 1 cm from their lower
/// limit, inside the joint-limit constraint's safety distance (0.05, an
/// angle applied to a length, more than their whole range), so
/// `joint_limits` is infeasible from the first cycle.
#[test]
fn every_primitive_of_panda_reach_is_feasible_at_rest() {
    let Some(s) = run(PANDA, "reach") else {
        return;
    };
    assert_feasible_at_rest(&s);
}

/// A fixed-base arm has no feet to push: `push` says so, naming the robot.
#[test]
fn push_on_an_arm_is_an_error_naming_what_it_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let (package, urdf, id) = PANDA;
    if import_robot(package, urdf, id, dir.path()).is_none() {
        return;
    }
    let mut options = ScenarioOptions::new(dir.path());
    options.robot = id.to_string();
    options.length = Length::Short;
    for (scenario, missing) in [("push", "feet"), ("wall", "reach_beyond_wall")] {
        let e = strata_scenario::run(scenario, &options)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(scenario) && e.contains("panda") && e.contains(missing),
            "{e}"
        );
    }
}
