//! Every shipped behaviour of JVRC-1 parses, converts and builds a controller.

use std::path::PathBuf;

use strata_behaviours::BehaviourSpecExt;
use strata_scenario::Robot;

fn robots() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots")
}

#[test]
fn every_shipped_behaviour_parses_converts_and_builds_a_controller_on_jvrc1() {
    let robot = Robot::load(&robots()).unwrap();
    let behaviours = robot.behaviours().unwrap();
    let names: Vec<&str> = behaviours.iter().map(|(_, b)| b.name.as_str()).collect();
    for expected in ["stand", "reach", "drill", "reach_beyond_wall"] {
        assert!(
            names.contains(&expected),
            "{expected} is shipped: {names:?}"
        );
    }
    for (path, behaviour) in &behaviours {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap();
        assert_eq!(
            stem,
            behaviour.name,
            "{} is named after its file",
            path.display()
        );
        let controller = robot
            .controller(behaviour)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        for p in controller.primitives() {
            let (_, fallback) = behaviour.policy_for(&p.name).unwrap();
            if let Some(f) = fallback {
                assert!(
                    names.contains(&f),
                    "{}: fallback {f} is shipped",
                    behaviour.name
                );
            }
        }
    }
}

#[test]
fn shipped_behaviours_use_the_primitive_names_clients_rely_on() {
    let robot = Robot::load(&robots()).unwrap();
    let has = |behaviour: &str, names: &[&str]| {
        let b = robot.behaviour(behaviour).unwrap();
        let c = robot.controller(&b).unwrap();
        for n in names {
            assert!(c.primitive(n).is_some(), "{behaviour} has {n}");
        }
    };
    let stand = [
        "left_foot",
        "right_foot",
        "joint_limits",
        "self_collision",
        "com",
        "hip",
        "torso",
        "posture",
    ];
    has("stand", &stand);
    has("reach", &stand);
    has("reach", &["right_hand", "left_hand", "head", "obstacles"]);
    has("drill", &stand);
    has("drill", &["tool", "head", "obstacles"]);
    has(
        "reach_beyond_wall",
        &[
            "left_foot",
            "right_foot",
            "joint_limits",
            "obstacles",
            "com",
            "right_hand",
            "hip",
            "posture",
        ],
    );
}

#[test]
fn shipped_behaviours_name_their_infeasibility_policies() {
    use strata_schemas::behaviour::Policy;
    let robot = Robot::load(&robots()).unwrap();
    let policy = |b: &str, p: &str| {
        let spec = robot.behaviour(b).unwrap();
        let (policy, fallback) = spec.policy_for(p).unwrap();
        (policy, fallback.map(str::to_string))
    };
    assert_eq!(policy("reach", "right_hand").0, Policy::Retreat);
    assert_eq!(policy("drill", "tool").0, Policy::Halt);
    assert_eq!(
        policy("reach_beyond_wall", "com"),
        (Policy::Switch, Some("stand".to_string()))
    );
    let wall = robot.behaviour("reach_beyond_wall").unwrap();
    assert_eq!(wall.obstacles().unwrap().len(), 1, "the wall");
}
