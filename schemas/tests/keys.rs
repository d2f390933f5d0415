//! Key expressions: every key of DESIGN.md §5, the wildcards, the parser.

use strata_schemas::code;
use strata_schemas::keys::{self, Id, Key, PrimitiveTopic, RobotTopic};

fn id(s: &str) -> Id {
    Id::new(s).unwrap()
}

#[test]
fn every_key_of_the_design() {
    let (r, p) = (id("jvrc1"), id("right_hand"));
    assert_eq!(keys::state(&r), "strata/jvrc1/state");
    assert_eq!(keys::command(&r), "strata/jvrc1/command");
    assert_eq!(keys::primitives(&r), "strata/jvrc1/primitives");
    assert_eq!(keys::behaviour(&r), "strata/jvrc1/behaviour");
    assert_eq!(keys::events(&r), "strata/jvrc1/events");
    assert_eq!(keys::policy(&r), "strata/jvrc1/policy");
    assert_eq!(keys::alive(&r), "strata/jvrc1/alive");
    for (key, topic) in [
        (keys::primitive_state(&r, &p), "state"),
        (keys::jacobian(&r, &p), "jacobian"),
        (keys::effective_mass(&r, &p), "effective_mass"),
        (keys::goal(&r, &p), "goal"),
        (keys::gains(&r, &p), "gains"),
    ] {
        assert_eq!(key, format!("strata/jvrc1/primitives/right_hand/{topic}"));
    }
}

#[test]
fn wildcards_for_subscriptions() {
    let r = id("jvrc1");
    assert_eq!(
        keys::every_primitive(&r, PrimitiveTopic::Goal),
        "strata/jvrc1/primitives/*/goal"
    );
    assert_eq!(
        keys::every_primitive(&r, PrimitiveTopic::Gains),
        "strata/jvrc1/primitives/*/gains"
    );
    assert_eq!(keys::every_robot(RobotTopic::Alive), "strata/*/alive");
    // A wildcard is not a concrete key.
    let e = Key::parse(&keys::every_primitive(&r, PrimitiveTopic::Goal)).unwrap_err();
    assert_eq!(e.code, code::INVALID_ID);
}

#[test]
fn every_concrete_key_parses_back() {
    let (r, p) = (id("robot_2"), id("com"));
    for topic in RobotTopic::ALL {
        let key = Key::Robot {
            robot: r.clone(),
            topic,
        };
        assert_eq!(Key::parse(&key.to_string()).unwrap(), key);
        assert_eq!(key.robot(), &r);
    }
    for topic in PrimitiveTopic::ALL {
        let key = Key::Primitive {
            robot: r.clone(),
            primitive: p.clone(),
            topic,
        };
        assert_eq!(Key::parse(&key.to_string()).unwrap(), key);
        let (robot, primitive, t) = keys::parse_primitive_key(&key.to_string()).unwrap();
        assert_eq!((robot, primitive, t), (r.clone(), p.clone(), topic));
    }
}

#[test]
fn malformed_ids_are_refused() {
    let long = "a".repeat(keys::MAX_ID_LEN + 1);
    for bad in [
        "",
        "Right_hand",
        "right-hand",
        "right hand",
        "*",
        "**",
        "@x",
        "é",
        long.as_str(),
    ] {
        let e = Id::new(bad).unwrap_err();
        assert_eq!(e.code, code::INVALID_ID, "{bad:?}");
        let key = format!("strata/jvrc1/primitives/{bad}/goal");
        assert_eq!(
            Key::parse(&key).unwrap_err().code,
            code::INVALID_ID,
            "{key}"
        );
        let key = format!("strata/{bad}/state");
        assert_eq!(
            Key::parse(&key).unwrap_err().code,
            code::INVALID_ID,
            "{key}"
        );
    }
    assert!(Id::new(&"a".repeat(keys::MAX_ID_LEN)).is_ok());
    assert!(Id::new("0").is_ok());
}

#[test]
fn malformed_keys_are_refused() {
    for bad in [
        "",
        "strata",
        "strata/jvrc1",
        "other/jvrc1/state",
        "/strata/jvrc1/state",
        "strata/jvrc1/state/",
        "strata/jvrc1/torques",
        "strata/jvrc1/primitives/com",
        "strata/jvrc1/primitives/com/pose",
        "strata/jvrc1/tasks/com/goal",
        "strata/jvrc1/primitives/com/goal/extra",
    ] {
        let e = Key::parse(bad).unwrap_err();
        assert_eq!(e.code, code::INVALID_KEY, "{bad:?}: {e}");
    }
    let e = keys::parse_primitive_key("strata/jvrc1/state").unwrap_err();
    assert_eq!(e.code, code::INVALID_KEY);
}
