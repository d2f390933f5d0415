//! Wire payloads into control types: goals and gains convert (and back),
//! every bad value gives a `WireError` with the right code and path, and the
//! robot protocol follows the model. Moved from strata-schemas' payload
//! tests with the conversions.

use std::sync::Arc;

use serde_json::{Value, json};
use strata_behaviours::*;
use strata_control::{Gains, Goal};
use strata_model::{Model, ModelBuilder};
use strata_schemas::*;

#[path = "../../../schemas/tests/common/mod.rs"]
mod common;
use common::{assert_err, assert_parse_errs, parse_err, round_trip};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn jvrc1() -> Arc<Model> {
    Arc::new(
        ModelBuilder::new()
            .floating(true)
            .build_from_file(root().join("robots/jvrc1/jvrc1.urdf"))
            .unwrap(),
    )
}

#[test]
fn minimal_goals_parse() {
    let g: GoalMsg = from_json(r#"{"position":[0.3,-0.2,1.0]}"#).unwrap();
    assert_eq!(
        g.to_goal().unwrap(),
        Goal {
            position: Some([0.3, -0.2, 1.0]),
            ..Goal::default()
        }
    );

    let g: GoalMsg = from_json(r#"{"position":[0.3,-0.2,1],"orientation":[0,0,0,1]}"#).unwrap();
    let goal = g.to_goal().unwrap();
    assert_eq!(goal.orientation, Some([0.0, 0.0, 0.0, 1.0]));

    let g: GoalMsg = from_json(
        r#"{"position":[0,0,1],"velocity":[0.1,0,0],"force":[0,0,-5,0,0,0.5],"continuous":true}"#,
    )
    .unwrap();
    assert!(g.continuous);
    let goal = g.to_goal().unwrap();
    assert_eq!(
        goal.velocity,
        Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]),
        "a 3-vector is the linear part"
    );
    assert_eq!(goal.force, Some([0.0, 0.0, -5.0, 0.0, 0.0, 0.5]));

    let g: GoalMsg = from_json(r#"{"posture":[0.1,-0.2]}"#).unwrap();
    assert_eq!(g.to_goal().unwrap().posture, Some(vec![0.1, -0.2]));
    assert_eq!(
        from_json::<GoalMsg>("{}").unwrap().to_goal().unwrap(),
        Goal::default()
    );
}

#[test]
fn a_near_unit_quaternion_is_normalised_and_others_refused() {
    let g: GoalMsg = from_json(r#"{"orientation":[0,0,0,1.0005]}"#).unwrap();
    assert_eq!(g.to_goal().unwrap().orientation, Some([0.0, 0.0, 0.0, 1.0]));
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let g = GoalMsg {
        orientation: Some([0.0, 0.0, s, s]),
        ..GoalMsg::default()
    };
    let q = g.to_goal().unwrap().orientation.unwrap();
    assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-15);

    for bad in ["[0,0,0,2]", "[0,0,0,0]", "[0,0,0,0.998]"] {
        let g: GoalMsg = from_json(&format!(r#"{{"orientation":{bad}}}"#)).unwrap();
        assert_err(
            &g.to_goal().unwrap_err(),
            code::NON_UNIT_QUATERNION,
            "orientation",
        );
    }
}

#[test]
fn goal_errors_name_the_field() {
    assert_parse_errs::<GoalMsg>(&[
        (r#"{"postion":[0,0,1]}"#, code::UNKNOWN_FIELD, "postion"),
        (r#"{"position":[0,0]}"#, code::WRONG_LENGTH, "position"),
        (
            r#"{"orientation":[0,0,1]}"#,
            code::WRONG_LENGTH,
            "orientation",
        ),
        (r#"{"position":"up"}"#, code::INVALID_TYPE, "position"),
        (r#"{"continuous":1}"#, code::INVALID_TYPE, "continuous"),
    ]);
    let g: GoalMsg = from_json(r#"{"velocity":[1,2,3,4]}"#).unwrap();
    assert_err(&g.to_goal().unwrap_err(), code::WRONG_LENGTH, "velocity");
    let g: GoalMsg = from_json(r#"{"measured_force":[]}"#).unwrap();
    assert_err(
        &g.to_goal().unwrap_err(),
        code::WRONG_LENGTH,
        "measured_force",
    );
}

#[test]
fn non_finite_numbers_are_refused() {
    // JSON has no NaN: too-large numbers, NaN/Infinity literals (Python's
    // json.dumps) and strings all count as non-finite.
    for (json, path) in [
        (r#"{"position":[0,0,1e400]}"#, "position[2]"),
        (r#"{"position":[0,-1e400,0]}"#, "position[1]"),
        (r#"{"velocity":[0,0,0,0,0,1e999]}"#, "velocity[5]"),
        (r#"{"position":[NaN,0,0]}"#, "position[0]"),
        (r#"{"position":[0,Infinity,0]}"#, "position[1]"),
        (r#"{"position":[0,0,-Infinity]}"#, "position[2]"),
        (r#"{"position":[0,0,nan]}"#, "position[2]"),
        (r#"{"position":[0,0,"NaN"]}"#, "position[2]"),
        (r#"{"posture":["inf"]}"#, "posture[0]"),
        ("{\n  \"position\": [0,\n    NaN, 0]\n}", "position[1]"),
    ] {
        assert_err(&parse_err::<GoalMsg>(json), code::NON_FINITE, path);
    }
    assert_parse_errs::<GainsMsg>(&[
        (r#"{"stiffness":1e400}"#, code::NON_FINITE, "stiffness"),
        (r#"{"damping":[1,2,"NaN"]}"#, code::NON_FINITE, "damping[2]"),
    ]);
    // Other strings are plain type errors.
    assert_err(
        &parse_err::<GoalMsg>(r#"{"position":[0,0,"one"]}"#),
        code::INVALID_TYPE,
        "position[2]",
    );

    // Values built in Rust are checked by the conversions.
    for (goal, path) in [
        (
            GoalMsg {
                position: Some([0.0, f64::NAN, 0.0]),
                ..GoalMsg::default()
            },
            "position[1]",
        ),
        (
            GoalMsg {
                orientation: Some([0.0, 0.0, 0.0, f64::INFINITY]),
                ..GoalMsg::default()
            },
            "orientation[3]",
        ),
        (
            GoalMsg {
                acceleration: Some(vec![0.0, 0.0, f64::NAN]),
                ..GoalMsg::default()
            },
            "acceleration[2]",
        ),
    ] {
        assert_err(&goal.to_goal().unwrap_err(), code::NON_FINITE, path);
    }
    for (gains, path) in [
        (
            GainsMsg {
                force_gain: Some(f64::NAN),
                ..GainsMsg::default()
            },
            "force_gain",
        ),
        (
            GainsMsg {
                damping: Some(PerAxis::Axes(vec![1.0, f64::INFINITY, 1.0])),
                ..GainsMsg::default()
            },
            "damping[1]",
        ),
    ] {
        assert_err(
            &gains.apply_to(&Gains::default()).unwrap_err(),
            code::NON_FINITE,
            path,
        );
    }
}

#[test]
fn minimal_gains_parse_and_absent_fields_keep_current() {
    let g: GainsMsg = from_json(r#"{"stiffness":100,"damping":20,"max_velocity":0.5}"#).unwrap();
    let current = Gains {
        safety_distance: 0.02,
        max_force: 50.0,
        ..Gains::default()
    };
    let out = g.apply_to(&current).unwrap();
    assert_eq!(
        out,
        Gains {
            stiffness: [100.0; 6],
            damping: [20.0; 6],
            max_velocity: 0.5,
            ..current
        }
    );

    let g: GainsMsg = from_json(r#"{"stiffness":[1,2,3]}"#).unwrap();
    assert_eq!(
        g.apply_to(&current).unwrap().stiffness,
        [1.0, 2.0, 3.0, 1.0, 2.0, 3.0]
    );
    let g: GainsMsg = from_json(r#"{"damping":[1,2,3,4,5,6],"inertia":2}"#).unwrap();
    let out = g.apply_to(&current).unwrap();
    assert_eq!(
        (out.damping, out.inertia),
        ([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], [2.0; 6])
    );

    // `null` lifts a limit; absent keeps it.
    let g: GainsMsg = from_json(r#"{"max_force":null}"#).unwrap();
    assert_eq!(g.apply_to(&current).unwrap().max_force, f64::INFINITY);
    let g: GainsMsg = from_json(r#"{"max_velocity":2}"#).unwrap();
    assert_eq!(g.apply_to(&current).unwrap().max_force, 50.0);

    let g: GainsMsg = from_json(
        r#"{"max_angular_velocity":3,"force_gain":0.5,"safety_distance":0.1,"activation_distance":0.3,"hysteresis":0}"#,
    )
    .unwrap();
    let out = g.apply_to(&current).unwrap();
    assert_eq!(
        (
            out.max_angular_velocity,
            out.force_gain,
            out.safety_distance,
            out.activation_distance,
            out.hysteresis
        ),
        (3.0, 0.5, 0.1, 0.3, 0.0)
    );
}

#[test]
fn bad_gains_name_the_field() {
    let refused = |field: &str, value: &Value| {
        let json = format!(r#"{{"{field}":{value}}}"#);
        let g: GainsMsg = from_json(&json).unwrap_or_else(|e| panic!("{json}: {e}"));
        g.apply_to(&Gains::default()).unwrap_err()
    };
    for (field, value, path) in [
        ("stiffness", json!(-1), "stiffness"),
        ("stiffness", json!([1, -2, 3]), "stiffness[1]"),
        ("damping", json!(-0.1), "damping"),
        ("inertia", json!(0), "inertia"),
        ("max_velocity", json!(0), "max_velocity"),
        ("max_angular_velocity", json!(-1), "max_angular_velocity"),
        ("max_force", json!(-5), "max_force"),
        ("force_gain", json!(-1), "force_gain"),
        ("hysteresis", json!(-0.5), "hysteresis"),
        ("safety_distance", json!(-0.01), "safety_distance"),
        ("activation_distance", json!(0.01), "activation_distance"),
        ("safety_distance", json!(0.5), "safety_distance"),
    ] {
        assert_err(&refused(field, &value), code::OUT_OF_RANGE, path);
    }
    for (field, value) in [("stiffness", json!([1, 2])), ("damping", json!([]))] {
        assert_err(&refused(field, &value), code::WRONG_LENGTH, field);
    }
    assert_parse_errs::<GainsMsg>(&[
        (r#"{"stifness":1}"#, code::UNKNOWN_FIELD, "stifness"),
        (r#"{"stiffness":"high"}"#, code::INVALID_TYPE, "stiffness"),
        (
            r#"{"stiffness":[1,true,3]}"#,
            code::INVALID_TYPE,
            "stiffness[1]",
        ),
        (r#"{"max_force":"none"}"#, code::INVALID_TYPE, "max_force"),
    ]);
}

#[test]
fn gains_and_goals_convert_both_ways() {
    for gains in [
        Gains::default(),
        Gains {
            stiffness: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
            max_velocity: f64::INFINITY,
            max_force: 12.5,
            ..Gains::default()
        },
    ] {
        let msg = gains_msg(&gains);
        round_trip(&msg);
        let other = Gains {
            stiffness: [7.0; 6],
            max_force: 1.0,
            ..Gains::default()
        };
        assert_eq!(msg.apply_to(&other).unwrap(), gains);
    }
    let goal = Goal {
        position: Some([0.1, 0.2, 0.3]),
        orientation: Some([0.0, 0.0, 0.0, 1.0]),
        velocity: Some([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
        acceleration: Some([0.0; 6]),
        force: Some([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]),
        measured_force: Some([0.5; 6]),
        posture: Some(vec![0.1, 0.2]),
    };
    let msg = goal_msg(&goal);
    round_trip(&msg);
    assert_eq!(msg.to_goal().unwrap(), goal);
}

#[test]
fn robot_state_and_command_follow_the_model() {
    let model = jvrc1();
    let mut q = model.neutral();
    q[2] = 0.8;
    let state: RobotStateMsg = from_json(&format!(
        r#"{{"stamp":12.001,"q":{},"v":{}}}"#,
        serde_json::to_string(&q).unwrap(),
        serde_json::to_string(&vec![0.0; model.nv]).unwrap()
    ))
    .unwrap();
    state.validate(&model).unwrap();
    assert!(state.contact_forces.is_empty() && state.dof_names.is_none());

    let full = RobotStateMsg {
        contact_forces: vec![ContactForceMsg {
            axes: WrenchAxes::World,
            stamp: None,
            name: "left_foot".into(),
            wrench: [0.0, 0.0, 300.0, 0.0, 1.0, 0.0],
        }],
        dof_names: Some(model.dof_names.clone()),
        imu: None,
        ..state.clone()
    };
    full.validate(&model).unwrap();
    round_trip(&full);

    let bad = |f: &dyn Fn(&mut RobotStateMsg)| {
        let mut s = full.clone();
        f(&mut s);
        s.validate(&model).unwrap_err()
    };
    assert_err(
        &bad(&|s| s.q.truncate(s.q.len() - 1)),
        code::WRONG_LENGTH,
        "q",
    );
    assert_err(&bad(&|s| s.v.push(0.0)), code::WRONG_LENGTH, "v");
    assert_err(&bad(&|s| s.v[7] = f64::NAN), code::NON_FINITE, "v[7]");
    assert_err(&bad(&|s| s.q[6] = 2.0), code::NON_UNIT_QUATERNION, "q");
    assert_err(&bad(&|s| s.stamp = -1.0), code::OUT_OF_RANGE, "stamp");
    assert_err(
        &bad(&|s| s.contact_forces[0].wrench[2] = f64::INFINITY),
        code::NON_FINITE,
        "contact_forces[0].wrench[2]",
    );
    assert_err(
        &bad(&|s| s.dof_names.as_mut().unwrap().swap(7, 8)),
        code::INVALID_VALUE,
        "dof_names[7]",
    );
    assert_err(
        &bad(&|s| drop(s.dof_names.as_mut().unwrap().pop())),
        code::WRONG_LENGTH,
        "dof_names",
    );
    assert_parse_errs::<RobotStateMsg>(&[(
        r#"{"stamp":0,"q":[],"v":[],"tau":[]}"#,
        code::UNKNOWN_FIELD,
        "tau",
    )]);
    // Only a hardware-shaped state (the joints alone) may leave `v` out.
    let mut no_v = full.clone();
    no_v.v.clear();
    assert_eq!(no_v.validate(&model).unwrap_err().path, "v");

    let na = model.n_actuated();
    let cmd: CommandMsg = from_json(&format!(
        r#"{{"stamp":12.001,"mode":"torque","tau":{}}}"#,
        serde_json::to_string(&vec![0.5; na]).unwrap()
    ))
    .unwrap();
    cmd.validate(&model).unwrap();
    let named = CommandMsg {
        dof_names: Some(model.dof_names[6..].to_vec()),
        ..cmd.clone()
    };
    named.validate(&model).unwrap();
    round_trip(&named);
    let hold: CommandMsg = from_json(r#"{"stamp":3,"mode":"damping"}"#).unwrap();
    hold.validate(&model).unwrap();
    assert_eq!(hold.mode, CommandMode::Damping);
    round_trip(&hold);
    let short = CommandMsg {
        tau: vec![0.0; na - 1],
        ..cmd.clone()
    };
    assert_err(
        &short.validate(&model).unwrap_err(),
        code::WRONG_LENGTH,
        "tau",
    );
    let wrong = CommandMsg {
        dof_names: Some(model.dof_names[..na].to_vec()),
        ..cmd.clone()
    };
    assert_err(
        &wrong.validate(&model).unwrap_err(),
        code::INVALID_VALUE,
        "dof_names[0]",
    );
    assert_err(
        &parse_err::<CommandMsg>(r#"{"stamp":0,"mode":"position","tau":[]}"#),
        code::UNKNOWN_VARIANT,
        "mode",
    );
}
