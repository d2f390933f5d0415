//! Safe magnitudes from the wire (issue 14, item 2): gains unstable at the
//! loop rate, undamped stiffness, feed-forwards and forces beyond the
//! robot's caps are refused with a `WireError` whose path names the field,
//! in a behaviour and in a goal or gains write; every shipped behaviour is
//! within the bounds at 1 kHz; and the wire's obstacle cap is the
//! controller's.

use std::path::PathBuf;
use std::sync::Arc;

use serde_json::{Value, json};
use strata_behaviours::*;
use strata_control::{Controller, Gains};
use strata_model::robot::LoadedRobot;
use strata_model::{Model, RobotCollision};
use strata_schemas::*;

fn root() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn jvrc1() -> (Arc<Model>, RobotCollision) {
    let (model, collision) = strata_testkit::jvrc1();
    (Arc::new(model), collision)
}

/// JVRC-1's shipped `reach` behaviour with `value` at `field` of its
/// right hand (`gains.stiffness`, `goal.acceleration`).
fn reach_with(field: &str, value: Value) -> BehaviourSpec {
    let text = std::fs::read_to_string(root().join("robots/jvrc1/behaviours/reach.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    let (section, key) = field.split_once('.').unwrap();
    let hand = v["levels"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .flat_map(|l| l["primitives"].as_array_mut().unwrap().iter_mut())
        .find(|p| p["name"] == "right_hand")
        .unwrap();
    hand[section][key] = value;
    serde_json::from_value(v).unwrap()
}

/// The path of `right_hand` in `reach.json`.
fn right_hand_path(behaviour: &BehaviourSpec) -> String {
    for (li, l) in behaviour.levels.iter().enumerate() {
        if let Some(pi) = l.primitives.iter().position(|p| p.name == "right_hand") {
            return format!("levels[{li}].primitives[{pi}]");
        }
    }
    panic!("no right_hand")
}

/// `build_controller`'s refusal of `behaviour`: its code, path and message.
fn refusal(behaviour: &BehaviourSpec) -> WireError {
    let (model, collision) = jvrc1();
    build_controller(&model, Some(&collision), behaviour).unwrap_err()
}

#[test]
fn a_behaviours_unstable_gains_are_refused_at_their_path_with_the_bound() {
    for (field, value, culprit, words) in [
        (
            "gains.stiffness",
            json!(1e300),
            "stiffness",
            "Kp dt^2 + 2 Kd dt must stay below",
        ),
        (
            "gains.damping",
            json!(1e300),
            "damping",
            "Kd dt must stay below",
        ),
        ("gains.damping", json!(0), "damping", "undamped"),
        (
            "gains.stiffness",
            json!(3e6),
            "stiffness",
            "unstable at 1000 Hz",
        ),
        ("gains.max_force", json!(1e300), "max_force", "force cap"),
        ("gains.force_gain", json!(0.9), "force_gain", "below 0.5"),
    ] {
        let behaviour = reach_with(field, value);
        let e = refusal(&behaviour);
        let path = format!("{}.gains.{culprit}", right_hand_path(&behaviour));
        assert_eq!(
            (e.code, e.path.as_str()),
            (code::OUT_OF_RANGE, path.as_str()),
            "{e}"
        );
        assert!(e.message.contains(words), "{field}: {e}");
    }
}

#[test]
fn a_behaviours_goals_beyond_the_caps_are_refused_at_their_path() {
    for field in ["velocity", "acceleration", "force", "measured_force"] {
        let behaviour = reach_with(&format!("goal.{field}"), json!([1e300, 0, 0]));
        let e = refusal(&behaviour);
        let path = format!("{}.goal.{field}", right_hand_path(&behaviour));
        assert_eq!(
            (e.code, e.path.as_str()),
            (code::OUT_OF_RANGE, path.as_str()),
            "{e}"
        );
        assert!(e.message.contains("beyond the robot's cap"), "{e}");
    }
}

/// The reach controller on JVRC-1.
fn reach_controller() -> Controller {
    let (model, collision) = jvrc1();
    build_controller(
        &model,
        Some(&collision),
        &reach_with("gains.stiffness", json!(100)),
    )
    .unwrap()
}

#[test]
fn goal_and_gains_writes_beyond_the_bounds_are_refused_with_the_field() {
    let mut c = reach_controller();
    let write_gains = |c: &mut Controller, json: &str| {
        let msg: GainsMsg = from_json(json).unwrap();
        let g = msg
            .apply_to(&c.primitive("right_hand").unwrap().gains)
            .unwrap();
        c.set_gains("right_hand", &g).map_err(|e| wire_error(&e))
    };
    for (json, path) in [
        (r#"{"stiffness":1e300}"#, "stiffness"),
        (r#"{"damping":0}"#, "damping"),
        (r#"{"max_force":1e300}"#, "max_force"),
    ] {
        let e = write_gains(&mut c, json).unwrap_err();
        assert_eq!((e.code, e.path.as_str()), (code::OUT_OF_RANGE, path), "{e}");
    }
    // null is the robot's force cap, a finite one.
    write_gains(&mut c, r#"{"max_force":null}"#).unwrap();
    let cap = c.bounds().force;
    assert!(cap.is_finite());
    assert_eq!(c.primitive("right_hand").unwrap().gains.max_force, cap);
    assert_eq!(
        gains_msg(&c.primitive("right_hand").unwrap().gains).max_force,
        Some(Some(cap))
    );
    for field in ["velocity", "acceleration", "force", "measured_force"] {
        let msg: GoalMsg = from_json(&format!(r#"{{"{field}":[1e300,0,0]}}"#)).unwrap();
        let e = c
            .set_goal("right_hand", &msg.to_goal().unwrap())
            .map_err(|e| wire_error(&e))
            .unwrap_err();
        assert_eq!(
            (e.code, e.path.as_str()),
            (code::OUT_OF_RANGE, field),
            "{e}"
        );
    }
    let ok: GoalMsg = from_json(r#"{"velocity":[0.1,0,0],"acceleration":[1,0,0]}"#).unwrap();
    c.set_goal("right_hand", &ok.to_goal().unwrap()).unwrap();
    let ok: GainsMsg = from_json(r#"{"stiffness":400,"damping":40}"#).unwrap();
    c.set_gains("right_hand", &ok.apply_to(&Gains::default()).unwrap())
        .unwrap();
}

#[test]
fn every_shipped_behaviour_is_within_the_bounds_at_1_khz() {
    let robots = root().join("robots");
    let mut built = 0;
    for entry in std::fs::read_dir(&robots).unwrap() {
        let dir = entry.unwrap().path();
        let id = dir.file_name().unwrap().to_string_lossy().into_owned();
        let Ok(library) = read_library(&library_dir(&dir)) else {
            continue;
        };
        let robot = LoadedRobot::load(&dir, &id).unwrap();
        let model = Arc::new(robot.model);
        for (path, behaviour) in &library {
            let c = build_controller(&model, Some(&robot.collision), behaviour)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(c.period(), 1e-3);
            built += 1;
        }
    }
    assert!(built >= 6, "{built} behaviours");
}

#[test]
fn the_wire_obstacle_cap_is_the_controllers() {
    assert_eq!(strata_schemas::MAX_OBSTACLES, strata_control::MAX_OBSTACLES);
}

/// Fuzz finding (obstacles, seed 14; issue 14 item 6): a box 2 km across
/// enclosing the robot, and a sphere of radius 1e300 m, were accepted.
/// Obstacles larger than `MAX_OBSTACLE_SIZE` or placed beyond the
/// `WORKSPACE` are `out_of_range` at the field, naming the bound; room-sized
/// ones are accepted.
#[test]
fn obstacles_beyond_the_size_and_workspace_bounds_are_out_of_range() {
    let refused = [
        (
            json!({"type": "box", "center": [0.0, -0.3, 0.9], "half_extents": [0.03, 1000.0, 1000.0]}),
            "half_extents",
            "obstacle size bound of 100 m",
        ),
        (
            json!({"type": "sphere", "center": [0.6, -0.74, 0.75], "radius": 1e300}),
            "radius",
            "obstacle size bound of 100 m",
        ),
        (
            json!({"type": "sphere", "center": [1e308, 0.0, 0.0], "radius": 0.1}),
            "center",
            "workspace bound of 1000 m",
        ),
        (
            json!({"type": "capsule", "a": [0.0, 0.0, 0.0], "b": [0.0, 0.0, 2e3], "radius": 0.1}),
            "b",
            "workspace bound of 1000 m",
        ),
        (
            json!({"type": "capsule", "a": [0.0, 0.0, -150.0], "b": [0.0, 0.0, 150.0], "radius": 0.1}),
            "b",
            "obstacle size bound of 100 m",
        ),
    ];
    for (shape, path, bound) in refused {
        let msg: ShapeMsg = serde_json::from_value(shape.clone()).unwrap();
        let err = msg.to_shape().unwrap_err();
        assert_eq!(err.code, code::OUT_OF_RANGE, "{shape}");
        assert_eq!(err.path, path, "{shape}");
        assert!(err.message.contains(bound), "{shape}: {}", err.message);
    }
    let wall: ShapeMsg = serde_json::from_value(
        json!({"type": "box", "center": [2.0, 0.0, 1.0], "half_extents": [0.1, 50.0, 1.5]}),
    )
    .unwrap();
    assert!(wall.to_shape().is_ok());
}
