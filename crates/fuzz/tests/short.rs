//! A short fuzz run of every target with a fixed seed (the long runs are
//! `strata fuzz --minutes M`): no failure, and the mutants reach both sides
//! of each decoder, some accepted and some refused.

use std::path::PathBuf;
use std::sync::OnceLock;

use strata_fuzz::{Fuzzer, Outcome, Robot, Target};

const SEED: u64 = 14;

fn robot() -> &'static Robot {
    static ROBOT: OnceLock<Robot> = OnceLock::new();
    ROBOT.get_or_init(|| {
        Robot::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")).unwrap()
    })
}

fn short_run(target: Target, cases: u64) {
    let mut fuzzer = Fuzzer::new(robot(), target, SEED);
    for _ in 0..cases {
        fuzzer.step();
    }
    let t = fuzzer.tally();
    let failures: Vec<String> = t
        .failures
        .iter()
        .map(|f| {
            let input = String::from_utf8_lossy(&f.input.bytes);
            let shown: String = input.chars().take(300).collect();
            format!("case {}: {} (input {shown:?})", f.case, f.reason)
        })
        .collect();
    assert_eq!(t.failed, 0, "{target}: {failures:#?}");
    assert_eq!(t.cases, cases);
    assert_eq!(t.accepted + t.refused, cases);
    assert!(
        t.accepted > 0,
        "{target}: nothing accepted in {cases} cases"
    );
    assert!(t.refused > 0, "{target}: nothing refused in {cases} cases");
}

#[test]
fn goal_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Goal, 60);
}

#[test]
fn gains_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Gains, 60);
}

#[test]
fn obstacles_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Obstacles, 60);
}

#[test]
fn behaviour_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Behaviour, 30);
}

#[test]
fn robot_state_decoder_survives_a_short_fuzz_run() {
    short_run(Target::RobotState, 60);
}

#[test]
fn command_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Command, 200);
}

#[test]
fn collision_json_decoder_survives_a_short_fuzz_run() {
    short_run(Target::CollisionJson, 40);
}

#[test]
fn urdf_decoder_survives_a_short_fuzz_run() {
    short_run(Target::Urdf, 40);
}

#[test]
fn a_seed_replays_the_same_outcomes() {
    let outcomes = |seed| {
        let mut f = Fuzzer::new(robot(), Target::Command, seed);
        (0..100).map(|_| f.step()).collect::<Vec<Outcome>>()
    };
    assert_eq!(outcomes(3), outcomes(3));
    assert_ne!(outcomes(3), outcomes(4));
}
