//! Wire payloads: the minimal forms parse, every type round-trips, and every
//! malformed input gives a `WireError` with the right code and path.

mod common;

use common::{assert_err, assert_parse_errs, parse_err, round_trip};
use strata_schemas::*;

#[test]
fn malformed_json_is_refused() {
    for json in [
        r#"{"position":[0,0,1]"#,
        r#"{"position":[0,0,1]} x"#,
        "",
        "position",
    ] {
        assert_err(&parse_err::<GoalMsg>(json), code::INVALID_JSON, "");
    }
    assert_parse_errs::<GoalMsg>(&[
        ("true", code::INVALID_TYPE, ""),
        (r#""goal""#, code::INVALID_TYPE, ""),
    ]);
    // Bytes (a Zenoh payload) behave the same.
    let e = from_json_slice::<GoalMsg>(br#"{"position":[0,0,1e400]}"#).unwrap_err();
    assert_err(&e, code::NON_FINITE, "position[2]");
}

#[test]
fn the_feasibility_event_has_its_documented_form() {
    let json = r#"{"type":"feasibility","primitive":"right_hand","feasible":false,"margin":0.012,"stamp":12.5}"#;
    let e: EventMsg = from_json(json).unwrap();
    assert_eq!(
        e,
        EventMsg::Feasibility {
            primitive: "right_hand".into(),
            feasible: false,
            margin: 0.012,
            stamp: 12.5
        }
    );
    assert_eq!(
        serde_json::to_value(&e).unwrap(),
        serde_json::from_str::<serde_json::Value>(json).unwrap()
    );

    assert_parse_errs::<EventMsg>(&[
        (
            r#"{"type":"feasibilty","primitive":"a"}"#,
            code::UNKNOWN_VARIANT,
            "type",
        ),
        (
            r#"{"type":"feasibility","primitive":"a","feasible":true,"stamp":1}"#,
            code::MISSING_FIELD,
            "margin",
        ),
        (
            r#"{"type":"activation","primitive":"a","active":true,"stamp":1,"x":0}"#,
            code::UNKNOWN_FIELD,
            "x",
        ),
        (r#"{"primitive":"a"}"#, code::MISSING_FIELD, "type"),
    ]);
}

#[test]
fn every_event_round_trips() {
    let err = WireError::new(code::NON_FINITE, "position[2]", "value is not finite");
    let events = [
        EventMsg::Feasibility {
            primitive: "com".into(),
            feasible: true,
            margin: 0.4,
            stamp: 1.0,
        },
        EventMsg::Activation {
            primitive: "joint_limits".into(),
            active: true,
            stamp: 1.5,
        },
        EventMsg::rejected("strata/jvrc1/primitives/com/goal", &err, 2.0),
        EventMsg::Watchdog {
            tripped: Watchdog::GoalStream,
            primitive: Some("right_hand".into()),
            silence: 0.25,
            stamp: 3.0,
        },
        EventMsg::Watchdog {
            tripped: Watchdog::RobotState,
            primitive: None,
            silence: 0.05,
            stamp: 3.5,
        },
        EventMsg::DeadlineMiss {
            cycle: 1234,
            overrun_ns: 150_000,
            stamp: 4.0,
        },
        EventMsg::Controller {
            status: ControllerStatus::Up,
            reason: None,
            stamp: 0.0,
        },
        EventMsg::Controller {
            status: ControllerStatus::Down,
            reason: Some("robot state lost".into()),
            stamp: 9.0,
        },
        EventMsg::Policy {
            behaviour: "reach".into(),
            primitive: "right_hand".into(),
            action: Policy::Retreat,
            detail: "goal [0.4, -0.2, 1.0] restored".into(),
            stamp: 5.0,
        },
    ];
    for e in &events {
        round_trip(e);
    }
    let v = serde_json::to_value(&events[2]).unwrap();
    assert_eq!(v["type"], "rejected_input");
    assert_eq!(
        (v["code"].as_str(), v["path"].as_str()),
        (Some("non_finite"), Some("position[2]"))
    );
    assert_eq!(
        serde_json::to_value(&events[5]).unwrap()["type"],
        "deadline_miss"
    );
    assert_eq!(
        serde_json::to_value(&events[3]).unwrap()["tripped"],
        "goal_stream"
    );
}

#[test]
fn error_replies_round_trip() {
    let e = WireError::new(
        code::OUT_OF_RANGE,
        "levels[2].primitives[0].gains.stiffness",
        "-1 is out of range",
    );
    assert_eq!(
        e.to_string(),
        "levels[2].primitives[0].gains.stiffness: -1 is out of range"
    );
    let msg = ErrorMsg::from(&e);
    round_trip(&msg);
    assert_eq!(msg.code, "out_of_range");
    assert_eq!(
        e.clone().within("body").path,
        "body.levels[2].primitives[0].gains.stiffness"
    );
    assert_eq!(
        WireError::new(code::NON_FINITE, "[1]", "x")
            .within("q")
            .path,
        "q[1]"
    );
    assert_eq!(WireError::new(code::EMPTY, "", "x").to_string(), "x");
}

#[test]
fn jacobian_and_effective_mass_check_their_shapes() {
    let jac = JacobianMsg {
        primitive: "com".into(),
        stamp: 1.0,
        dof_names: vec!["a".into(), "b".into(), "c".into()],
        rows: vec!["x".into(), "y".into()],
        jacobian: vec![vec![1.0, 0.0, 0.5], vec![0.0, 1.0, 0.0]],
        prioritized_jacobian: vec![vec![1.0, 0.0, 0.0], vec![0.0, 0.0, 0.0]],
    };
    jac.validate().unwrap();
    round_trip(&jac);
    let mut bad = jac.clone();
    bad.prioritized_jacobian[1].pop();
    assert_err(
        &bad.validate().unwrap_err(),
        code::WRONG_LENGTH,
        "prioritized_jacobian[1]",
    );
    let mut bad = jac.clone();
    bad.jacobian.pop();
    assert_err(&bad.validate().unwrap_err(), code::WRONG_LENGTH, "jacobian");
    let mut bad = jac.clone();
    bad.jacobian[0][2] = f64::NAN;
    assert_err(
        &bad.validate().unwrap_err(),
        code::NON_FINITE,
        "jacobian[0][2]",
    );

    let mass = EffectiveMassMsg {
        primitive: "com".into(),
        stamp: 1.0,
        rows: vec!["x".into(), "y".into()],
        lambda: vec![vec![40.0, 0.0], vec![0.0, 40.0]],
        prioritized_lambda: vec![vec![45.0, 1.0], vec![1.0, 45.0]],
    };
    mass.validate().unwrap();
    round_trip(&mass);
    let mut bad = mass.clone();
    bad.lambda[0].push(0.0);
    assert_err(
        &bad.validate().unwrap_err(),
        code::WRONG_LENGTH,
        "lambda[0]",
    );
}
