//! Behaviour compositions: a stand-like behaviour builds a controller on
//! JVRC-1, and every bad field is refused with its JSON path.

use std::sync::Arc;

use serde_json::{Value, json};
use strata_behaviours::*;
use strata_control::{Category, Controller, Gains, Law, PrimitiveKind, Shape};
use strata_model::{Model, RobotCollision};
use strata_schemas::*;
use strata_testkit::levels;

#[path = "../../../schemas/tests/common/mod.rs"]
mod common;
use common::{assert_err, round_trip};

fn root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// JVRC-1 as the services load it (the test kit's loader).
fn jvrc1() -> (Arc<Model>, RobotCollision) {
    let (model, collision) = strata_testkit::jvrc1();
    (Arc::new(model), collision)
}

fn stand_text() -> String {
    std::fs::read_to_string(root().join("crates/behaviours/tests/fixtures/stand.json")).unwrap()
}

fn stand() -> BehaviourSpec {
    from_json(&stand_text()).unwrap()
}

/// The stand fixture with one edit.
fn edited(edit: impl FnOnce(&mut Value)) -> Value {
    let mut v: Value = serde_json::from_str(&stand_text()).unwrap();
    edit(&mut v);
    v
}

/// The stand fixture with `value` at `path` (`levels[3].primitives[1].law`),
/// an object field created where it is absent.
fn with_field(path: &str, value: Value) -> Value {
    edited(|v| {
        let field = path
            .split(['.', '[', ']'])
            .filter(|key| !key.is_empty())
            .fold(v, |v, key| match key.parse::<usize>() {
                Ok(i) => &mut v[i],
                Err(_) => &mut v[key],
            });
        *field = value;
    })
}

/// The first error of parsing and converting `v`.
fn spec_error(v: &Value) -> WireError {
    match from_json::<BehaviourSpec>(&v.to_string()) {
        Err(e) => e,
        Ok(b) => match (b.to_spec(), b.obstacles()) {
            (Err(e), _) | (Ok(_), Err(e)) => e,
            (Ok(_), Ok(_)) => panic!("{v} was accepted"),
        },
    }
}

#[test]
fn a_stand_behaviour_builds_a_controller_on_jvrc1() {
    let (model, collision) = jvrc1();
    let behaviour = stand();
    let spec = behaviour.to_spec().unwrap();
    let obstacles = behaviour.obstacles().unwrap();
    assert_eq!(obstacles.len(), 2);
    assert!(matches!(obstacles[1], Shape::Box { .. }));

    let mut ctl = Controller::new(model.clone(), Some(&collision), &spec).unwrap();
    ctl.set_obstacles(&obstacles, &[]).unwrap();
    let mut q = collision.standing_configuration(&model).unwrap();
    q[2] = 0.8;
    let v = vec![0.0; model.nv];
    let out = ctl.update(&q, &v, 1e-3).unwrap();
    assert!(out.torque.iter().all(|t| t.is_finite()));

    // What the controller reports about it travels as the wire types.
    let levels: Vec<(String, Category)> = ctl.levels().map(|(n, c)| (n.to_string(), c)).collect();
    let listing: Vec<PrimitiveInfo> = ctl
        .primitives()
        .iter()
        .map(|p| primitive_info(p, &levels[p.level].0, levels[p.level].1))
        .collect();
    round_trip(&listing);
    for (info, p) in listing.iter().zip(ctl.primitives()) {
        let declared = behaviour
            .levels
            .iter()
            .flat_map(|l| &l.primitives)
            .find(|d| d.name == info.name)
            .unwrap();
        assert_eq!(info.kind, declared.kind, "{}", info.name);
        assert_eq!(
            info.gains.apply_to(&Gains::default()).unwrap(),
            p.gains,
            "{}",
            info.name
        );
        let state = primitive_state_msg(&p.name, &p.kind, &p.state, 12.5);
        round_trip(&state);
    }
    let info = |name: &str| listing.iter().find(|i| i.name == name).unwrap();
    let torso = info("torso");
    assert!(torso.writable.contains(&"goal.orientation".to_string()));
    assert!(!torso.writable.contains(&"goal.position".to_string()));
    assert_eq!(
        (torso.level, torso.category, torso.level_name.as_str()),
        (3, CategoryMsg::Task, "tasks")
    );
    assert_eq!(torso.goal.orientation, Some([0.0, 0.0, 0.0, 1.0]));
    assert!(
        info("posture")
            .writable
            .contains(&"goal.posture".to_string())
    );
    assert!(info("left_foot").readable.contains(&"wrench".to_string()));
    assert!(
        info("joint_limits")
            .writable
            .contains(&"gains.safety_distance".to_string())
    );

    let com = ctl.primitive("com").unwrap();
    let state = primitive_state_msg(&com.name, &com.kind, &com.state, 12.5);
    assert_eq!(
        (state.kind.as_str(), state.rows, state.position.len()),
        ("center_of_mass", 2, 2)
    );
    assert_eq!(
        row_labels(&com.kind),
        Some(vec!["x".to_string(), "y".to_string()])
    );
    let foot = ctl.primitive("left_foot").unwrap();
    let state = primitive_state_msg(&foot.name, &foot.kind, &foot.state, 12.5);
    assert!(
        state.wrench.unwrap()[2] > 0.0,
        "the left foot carries weight: {state:?}"
    );
    let limits = ctl.primitive("joint_limits").unwrap();
    let state = primitive_state_msg(&limits.name, &limits.kind, &limits.state, 12.5);
    assert!(state.distance.is_some() && state.position.is_empty());

    for e in cycle_events(ctl.events(), ctl.primitives(), 12.5) {
        round_trip(&e);
    }
}

#[test]
fn the_stand_behaviour_converts_field_by_field() {
    let behaviour = stand();
    round_trip(&behaviour);

    let spec = behaviour.to_spec().unwrap();
    let names: Vec<(&str, Category)> = spec
        .levels
        .iter()
        .map(|l| (l.name.as_str(), l.category))
        .collect();
    assert_eq!(
        names,
        [
            ("supports", Category::Support),
            ("constraints", Category::Constraint),
            ("balance", Category::Balance),
            ("tasks", Category::Task),
            ("postures", Category::Posture)
        ]
    );
    assert_eq!(spec.options.blend_time, 0.1);
    let torso = &spec.levels[3].primitives[1];
    assert_eq!(
        torso.kind,
        PrimitiveKind::Orientation {
            frame: "WAIST_R_S".into(),
            axes: [true; 3]
        }
    );
    assert_eq!(
        torso.gains.stiffness,
        [100.0, 100.0, 50.0, 100.0, 100.0, 50.0]
    );
    assert_eq!(torso.gains.max_angular_velocity, f64::INFINITY);
    assert_eq!(torso.law, Law::Pd);
    assert!(torso.enabled);
    let pelvis = &spec.levels[3].primitives[0];
    assert_eq!(
        pelvis.kind,
        PrimitiveKind::Position {
            frame: "PELVIS_S".into(),
            offset: [0.0; 3],
            axes: [false, false, true]
        }
    );
    assert_eq!(
        spec.levels[0].primitives[0].kind,
        PrimitiveKind::Foot {
            sole: "left_foot".into(),
            friction: 0.8
        }
    );

    assert_eq!(behaviour.policy_for("com"), Some((Policy::Halt, None)));
    assert_eq!(behaviour.policy_for("torso"), Some((Policy::Retreat, None)));
    assert_eq!(behaviour.policy_for("nobody"), None);
}

#[test]
fn the_minimal_documented_behaviour_is_accepted() {
    let b: BehaviourSpec = from_json(
        r#"{"name": "stand", "levels": [
          {"name": "supports", "category": "support", "primitives": [
            {"name": "left_foot", "kind": {"type": "foot", "sole": "left_foot", "friction": 0.8}},
            {"name": "right_foot", "kind": {"type": "foot", "sole": "right_foot", "friction": 0.8}}]},
          {"name": "balance", "category": "balance", "primitives": [
            {"name": "com", "kind": {"type": "center_of_mass", "axes": [true, true, false]},
             "gains": {"stiffness": 100, "damping": 20}}]},
          {"name": "postures", "category": "posture", "primitives": [
            {"name": "posture", "kind": {"type": "joint_posture"}}]}]}"#,
    )
    .unwrap();
    assert_eq!(b.policy, Policy::Notify);
    let (model, collision) = jvrc1();
    Controller::new(model, Some(&collision), &b.to_spec().unwrap()).unwrap();
}

#[test]
fn bad_fields_are_refused_with_their_json_path() {
    // A bad value: the error names its field.
    for (path, value, code) in [
        (
            "levels[3].primitives[0].kind.type",
            json!("positon"),
            code::UNKNOWN_VARIANT,
        ),
        (
            "levels[1].category",
            json!("constraints"),
            code::UNKNOWN_VARIANT,
        ),
        (
            "levels[2].primitives[0].gains.stiffness",
            json!(-100),
            code::OUT_OF_RANGE,
        ),
        (
            "levels[3].primitives[1].gains.stiffness",
            json!([1, 2]),
            code::WRONG_LENGTH,
        ),
        (
            "levels[2].primitives[0].gains.stifness",
            json!(1),
            code::UNKNOWN_FIELD,
        ),
        (
            "levels[0].primitives[0].kind.frame",
            json!("l_ankle"),
            code::UNKNOWN_FIELD,
        ),
        (
            "levels[0].primitives[0].kind.friction",
            json!(0),
            code::OUT_OF_RANGE,
        ),
        (
            "levels[3].primitives[0].kind.axes",
            json!([false, false, false]),
            code::INVALID_VALUE,
        ),
        (
            "levels[3].primitives[0].kind.axes",
            json!([true, true]),
            code::WRONG_LENGTH,
        ),
        (
            "levels[3].primitives[0].kind.frame",
            json!(""),
            code::INVALID_VALUE,
        ),
        (
            "levels[3].primitives[1].goal.orientation",
            json!([0, 0, 1, 1]),
            code::NON_UNIT_QUATERNION,
        ),
        (
            "levels[3].primitives[1].goal.velocity",
            json!([0, 0]),
            code::WRONG_LENGTH,
        ),
        (
            "levels[3].primitives[1].goal.continuous",
            json!(true),
            code::NOT_APPLICABLE,
        ),
        (
            "levels[3].primitives[1].law",
            json!("p_d"),
            code::UNKNOWN_VARIANT,
        ),
        (
            "levels[3].primitives[1].policy",
            json!("panic"),
            code::UNKNOWN_VARIANT,
        ),
        (
            "levels[3].primitives[1].fallback",
            json!("Sit"),
            code::INVALID_ID,
        ),
        (
            "levels[3].primitives[1].enabled",
            json!("yes"),
            code::INVALID_TYPE,
        ),
        (
            "levels[3].primitives[1].name",
            json!("Torso"),
            code::INVALID_ID,
        ),
        (
            "levels[3].primitives[1].name",
            json!("com"),
            code::DUPLICATE_NAME,
        ),
        ("levels[4].name", json!("tasks"), code::DUPLICATE_NAME),
        ("levels[4].name", json!(""), code::INVALID_ID),
        ("levels[1].primitives", json!([]), code::EMPTY),
        ("levels", json!([]), code::EMPTY),
        ("name", json!("stand up"), code::INVALID_ID),
        ("fallback", json!("stand"), code::INVALID_VALUE),
        ("options.blend_time", json!(-1), code::OUT_OF_RANGE),
        (
            "options.saturate_torques",
            json!(false),
            code::INVALID_VALUE,
        ),
        ("options.blend", json!(1), code::UNKNOWN_FIELD),
        ("obstacles[0].radius", json!(-0.1), code::OUT_OF_RANGE),
        ("obstacles[0].type", json!("cube"), code::UNKNOWN_VARIANT),
        (
            "obstacles[1].orientation",
            json!([0, 0, 0, 3]),
            code::NON_UNIT_QUATERNION,
        ),
        (
            "obstacles",
            json!(vec![
                json!({"type": "sphere", "center": [0, 0, 0], "radius": 1});
                9
            ]),
            code::TOO_MANY,
        ),
        (
            "levels[3].primitives[0].kind.type",
            json!(3),
            code::INVALID_TYPE,
        ),
        (
            "levels[3].primitives[0].kind",
            json!("position"),
            code::INVALID_TYPE,
        ),
        ("obstacles[0].center", json!([0, 0]), code::WRONG_LENGTH),
        (
            "obstacles[0].velocity",
            json!([0, 0.3, 0]),
            code::INVALID_VALUE,
        ),
        (
            "obstacles[0].angular_velocity",
            json!([0, 0, 1]),
            code::INVALID_VALUE,
        ),
        ("extra", json!(1), code::UNKNOWN_FIELD),
    ] {
        assert_err(&spec_error(&with_field(path, value)), code, path);
    }
    // Other edits: the error names the field at fault.
    let cases = [
        (
            edited(|v| v["levels"][3]["primitives"][1]["gains"]["stiffness"] = json!([1, -2, 3])),
            code::OUT_OF_RANGE,
            "levels[3].primitives[1].gains.stiffness[1]",
        ),
        (
            edited(|v| {
                drop(
                    v["levels"][0]["primitives"][0]["kind"]
                        .as_object_mut()
                        .unwrap()
                        .remove("friction"),
                )
            }),
            code::MISSING_FIELD,
            "levels[0].primitives[0].kind.friction",
        ),
        (
            edited(|v| {
                v["levels"][3]["primitives"][1]["goal"]["orientation"] = json!([0, 0, "NaN", 1])
            }),
            code::NON_FINITE,
            "levels[3].primitives[1].goal.orientation[2]",
        ),
        (
            edited(|v| {
                v["levels"][3]["primitives"][1]["law"] = json!({"hybrid": {"force_axes": [true]}})
            }),
            code::WRONG_LENGTH,
            "levels[3].primitives[1].law.hybrid.force_axes",
        ),
        (
            edited(|v| v["levels"][3]["primitives"][1]["policy"] = json!("switch")),
            code::MISSING_FIELD,
            "levels[3].primitives[1].fallback",
        ),
        (
            edited(
                |v| v["levels"][3]["primitives"][0] = json!({"name": "hand_contact", "kind": {"type": "point_contact", "frame": "r_wrist", "friction": 0.5}}),
            ),
            code::WRONG_CATEGORY,
            "levels[3].primitives[0].kind",
        ),
        (
            edited(|v| v["levels"][2]["primitives"][0] = v["levels"][4]["primitives"][0].clone()),
            code::WRONG_CATEGORY,
            "levels[2].primitives[0].kind",
        ),
        (
            edited(|v| v["levels"].as_array_mut().unwrap().swap(0, 1)),
            code::LEVEL_ORDER,
            "levels[1].category",
        ),
        (
            edited(|v| v["policy"] = json!("switch")),
            code::MISSING_FIELD,
            "fallback",
        ),
        (
            edited(|v| v["obstacles"][1]["half_extents"] = json!([0.1, -1, 0.1])),
            code::OUT_OF_RANGE,
            "obstacles[1].half_extents[1]",
        ),
        (
            edited(|v| {
                drop(
                    v["levels"][3]["primitives"][0]["kind"]
                        .as_object_mut()
                        .unwrap()
                        .remove("type"),
                )
            }),
            code::MISSING_FIELD,
            "levels[3].primitives[0].kind.type",
        ),
        (
            edited(|v| v["levels"][3]["primitives"][0]["kind"]["axes"] = json!([true, "no", true])),
            code::INVALID_TYPE,
            "levels[3].primitives[0].kind.axes[1]",
        ),
        (
            edited(
                |v| v["levels"][4]["primitives"][0]["kind"] = json!({"type": "symmetry_posture", "pairs": [{"left": "L_KNEE", "right": "R_KNEE"}]}),
            ),
            code::MISSING_FIELD,
            "levels[4].primitives[0].kind.pairs[0].sign",
        ),
        (
            edited(|v| drop(v.as_object_mut().unwrap().remove("name"))),
            code::MISSING_FIELD,
            "name",
        ),
    ];
    for (v, code, path) in &cases {
        assert_err(&spec_error(v), code, path);
    }
    // serde_json::Value cannot hold 1e400: edit the text.
    let text =
        edited(|v| v["levels"][3]["primitives"][0]["kind"]["offset"] = json!("here")).to_string();
    let e = from_json::<BehaviourSpec>(&text.replace(r#""here""#, "[0, 0, 1e400]")).unwrap_err();
    assert_err(
        &e,
        code::NON_FINITE,
        "levels[3].primitives[0].kind.offset[2]",
    );
}

/// Fuzz finding (behaviour, seed 2; issue 14 item 6): a frame offset of
/// 1e300 m was finite and accepted, and the cycle's torques were not. Every
/// magnitude of a kind has a bound (`strata_control::bounds`), and one
/// beyond it is refused at its path, naming the bound.
#[test]
fn a_kind_magnitude_beyond_its_bound_is_refused_at_its_path_naming_the_bound() {
    for (path, value, bound) in [
        (
            "levels[3].primitives[0].kind.offset",
            json!([0.0, 0.0, -1e300]),
            "1000 m",
        ),
        (
            "levels[3].primitives[0].kind.offset",
            json!([800.0, 0.0, 800.0]),
            "1000 m",
        ),
        ("levels[0].primitives[1].kind.friction", json!(1e300), "10"),
        (
            "levels[0].primitives[0].kind.friction",
            json!(1e-300),
            "0.01",
        ),
    ] {
        let e = spec_error(&with_field(path, value));
        assert_err(&e, code::OUT_OF_RANGE, path);
        assert!(e.message.contains(bound), "{path}: {}", e.message);
    }
    // Within the bounds: accepted, and a controller is built.
    let (model, collision) = jvrc1();
    let v = edited(|v| {
        v["levels"][3]["primitives"][0]["kind"]["offset"] = json!([0.0, 0.0, -999.0]);
        v["levels"][0]["primitives"][0]["kind"]["friction"] = json!(10.0);
    });
    let b: BehaviourSpec = from_json(&v.to_string()).unwrap();
    Controller::new(model, Some(&collision), &b.to_spec().unwrap()).unwrap();
}

#[test]
fn kind_details_are_checked_with_paths() {
    let sym = KindMsg::SymmetryPosture {
        pairs: vec![
            MirrorPairMsg {
                left: "L_HIP_P".into(),
                right: "R_HIP_P".into(),
                sign: 1.0,
            },
            MirrorPairMsg {
                left: "L_HIP_R".into(),
                right: "R_HIP_R".into(),
                sign: 0.5,
            },
        ],
    };
    assert_err(
        &sym.to_kind().unwrap_err(),
        code::INVALID_VALUE,
        "pairs[1].sign",
    );
    let pairs = KindMsg::SelfCollision {
        pairs: vec![["left_hand".into(), String::new()]],
    };
    assert_err(
        &pairs.to_kind().unwrap_err(),
        code::INVALID_VALUE,
        "pairs[0][1]",
    );
    let joints = KindMsg::JointLimits {
        joints: vec!["R_KNEE".into(), String::new()],
    };
    assert_err(
        &joints.to_kind().unwrap_err(),
        code::INVALID_VALUE,
        "joints[1]",
    );
    let point = KindMsg::PointContact {
        frame: "r_wrist".into(),
        offset: [0.0; 3],
        friction: f64::NAN,
    };
    assert_err(
        &point.to_kind().unwrap_err(),
        code::OUT_OF_RANGE,
        "friction",
    );
}

#[test]
fn every_kind_converts_both_ways() {
    let kinds = [
        PrimitiveKind::Position {
            frame: "r_wrist".into(),
            offset: [0.0, 0.0, -0.1],
            axes: [true, false, true],
        },
        levels::orientation("neck", "NECK_P_S").kind,
        PrimitiveKind::Pose {
            frame: "r_wrist".into(),
            offset: [0.0; 3],
            axes: [true, true, true, false, false, true],
        },
        levels::com(Gains::default()).kind,
        levels::posture(Gains::default()).kind,
        PrimitiveKind::EffortPosture {
            joints: vec!["R_KNEE".into()],
        },
        PrimitiveKind::SymmetryPosture {
            pairs: vec![levels::mirror("HIP_R", -1.0)],
        },
        PrimitiveKind::JointLimits {
            joints: vec!["R_KNEE".into(), "L_KNEE".into()],
        },
        PrimitiveKind::Obstacles {
            capsules: vec!["right_hand".into()],
        },
        PrimitiveKind::SelfCollision {
            pairs: vec![["left_hand".into(), "right_hand".into()]],
        },
        PrimitiveKind::Foot {
            sole: "left_foot".into(),
            friction: 0.7,
        },
        PrimitiveKind::PointContact {
            frame: "r_wrist".into(),
            offset: [0.0; 3],
            friction: 0.5,
        },
    ];
    for kind in &kinds {
        let msg = kind_msg(kind);
        assert_eq!(&msg.to_kind().unwrap(), kind);
        round_trip(&msg);
        let tag = serde_json::to_value(&msg).unwrap()["type"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(tag, kind.name(), "the wire tag is the kind's name");
    }
    for law in [
        Law::Pd,
        Law::Impedance,
        Law::Hybrid {
            force_axes: [false, false, true, false, false, false],
        },
    ] {
        let msg = law_msg(law);
        assert_eq!(to_law(msg), law);
        round_trip(&msg);
    }
    assert_eq!(serde_json::to_value(LawMsg::Pd).unwrap(), json!("pd"));
    for c in [
        Category::Support,
        Category::Constraint,
        Category::Balance,
        Category::Task,
        Category::Posture,
    ] {
        let msg = category_msg(c);
        assert_eq!(to_category(msg), c);
        assert_eq!(serde_json::to_value(msg).unwrap(), json!(c.name()));
    }
    for s in [
        ShapeMsg::Sphere {
            center: [1.0, 0.0, 1.0],
            radius: 0.1,
            velocity: Some([0.0, 0.3, 0.0]),
            angular_velocity: None,
        },
        ShapeMsg::Capsule {
            a: [0.0; 3],
            b: [0.0, 0.0, 1.0],
            radius: 0.05,
            velocity: None,
            angular_velocity: Some([0.0, 0.0, 1.0]),
        },
        ShapeMsg::Box {
            center: [1.0, 0.0, 0.5],
            orientation: [0.0, 0.0, 0.0, 1.0],
            half_extents: [0.1, 1.0, 0.5],
            velocity: None,
            angular_velocity: Some([0.5, 0.0, 0.0]),
        },
    ] {
        assert!(s.to_shape().unwrap().is_valid());
        round_trip(&s);
    }
}

#[test]
fn controller_refusals_get_a_json_path() {
    let (model, collision) = jvrc1();
    let refusal = |v: Value, collision: Option<&RobotCollision>| {
        let b: BehaviourSpec = from_json(&v.to_string()).unwrap();
        let err = Controller::new(model.clone(), collision, &b.to_spec().unwrap()).unwrap_err();
        b.locate(&err)
    };
    let cases = [
        (
            edited(|v| v["levels"][3]["primitives"][1]["kind"]["frame"] = json!("no_such_link")),
            code::UNKNOWN_FRAME,
            "levels[3].primitives[1].kind.frame",
        ),
        (
            edited(|v| v["levels"][0]["primitives"][1]["kind"]["sole"] = json!("right_hand")),
            code::UNKNOWN_GEOMETRY,
            "levels[0].primitives[1].kind.sole",
        ),
        (
            edited(|v| {
                v["levels"][4]["primitives"][0]["kind"]["joints"] = json!(["R_KNEE", "KNEE"])
            }),
            code::UNKNOWN_JOINT,
            "levels[4].primitives[0].kind.joints[1]",
        ),
        (
            edited(|v| {
                v["levels"][1]["primitives"][1]["kind"]["capsules"] = json!(["head", "tail"])
            }),
            code::UNKNOWN_GEOMETRY,
            "levels[1].primitives[1].kind.capsules[1]",
        ),
        (
            edited(|v| v["levels"][4]["primitives"][0]["goal"]["posture"] = json!([0.0, 0.1])),
            code::WRONG_LENGTH,
            "levels[4].primitives[0].goal.posture",
        ),
        (
            edited(|v| v["levels"][4]["primitives"][0]["goal"]["position"] = json!([0, 0, 1])),
            code::NOT_APPLICABLE,
            "levels[4].primitives[0].goal.position",
        ),
    ];
    for (v, code, path) in cases {
        assert_err(&refusal(v, Some(&collision)), code, path);
    }
    // Feet need the collision model.
    assert_err(
        &refusal(edited(|_| {}), None),
        code::NO_COLLISION_MODEL,
        "levels[0].primitives[0].kind",
    );

    // A goal or gain write refused by a running controller names the field.
    let mut ctl =
        Controller::new(model.clone(), Some(&collision), &stand().to_spec().unwrap()).unwrap();
    let goal: GoalMsg = from_json(r#"{"posture":[0.1]}"#).unwrap();
    let err = ctl
        .set_goal("posture", &goal.to_goal().unwrap())
        .unwrap_err();
    assert_err(&wire_error(&err), code::WRONG_LENGTH, "posture");
    let goal: GoalMsg = from_json(r#"{"orientation":[0,0,0,1]}"#).unwrap();
    let err = ctl.set_goal("com", &goal.to_goal().unwrap()).unwrap_err();
    assert_err(&wire_error(&err), code::NOT_APPLICABLE, "orientation");
    let err = ctl
        .set_goal("nobody", &goal.to_goal().unwrap())
        .unwrap_err();
    assert_err(&wire_error(&err), code::UNKNOWN_PRIMITIVE, "");
}

/// JVRC-1's force sensors, as its folder names them.
fn jvrc1_sensors() -> strata_model::RobotSensors {
    strata_model::RobotSensors::in_dir(&root().join("robots/jvrc1")).unwrap()
}

#[test]
fn a_task_names_a_force_sensor_of_the_robot_folder_and_its_index_is_found() {
    let mut v = with_field("levels[3].primitives[0].law", json!("impedance"));
    v["levels"][3]["primitives"][0]["sensor"] = json!("left_wrist");
    v["levels"][3]["primitives"][0]["gains"]["inertia"] = json!(2.0);
    let spec: BehaviourSpec = from_json(&v.to_string()).unwrap();
    spec.to_spec().unwrap();
    let uses = sensor_uses(&spec, &jvrc1_sensors()).unwrap();
    assert_eq!(
        uses,
        [SensorUse {
            primitive: "pelvis_height".into(),
            sensor: 1
        }]
    );
    assert!(sensor_uses(&stand(), &jvrc1_sensors()).unwrap().is_empty());
}

#[test]
fn a_sensor_unknown_to_the_robot_is_refused_at_its_path_naming_the_known_ones() {
    let mut v = with_field("levels[3].primitives[1].law", json!("impedance"));
    v["levels"][3]["primitives"][1]["sensor"] = json!("right_ankle");
    v["levels"][3]["primitives"][1]["gains"]["inertia"] = json!(0.1);
    let spec: BehaviourSpec = from_json(&v.to_string()).unwrap();
    let e = sensor_uses(&spec, &jvrc1_sensors()).unwrap_err();
    assert_err(&e, code::UNKNOWN_SENSOR, "levels[3].primitives[1].sensor");
    assert!(e.message.contains("right_wrist, left_wrist"), "{e}");
    let e = sensor_uses(&spec, &strata_model::RobotSensors::default()).unwrap_err();
    assert!(e.message.contains("none"), "{e}");
}

#[test]
fn a_sensor_is_refused_on_a_pd_task_and_on_a_primitive_that_is_not_a_frame_task() {
    let e = spec_error(&with_field(
        "levels[3].primitives[0].sensor",
        json!("right_wrist"),
    ));
    assert_err(&e, code::NOT_APPLICABLE, "levels[3].primitives[0].sensor");
    assert!(e.message.contains("impedance or hybrid"), "{e}");
    let e = spec_error(&with_field(
        "levels[2].primitives[0].sensor",
        json!("right_wrist"),
    ));
    assert_err(&e, code::NOT_APPLICABLE, "levels[2].primitives[0].sensor");
    let e = spec_error(&with_field(
        "levels[3].primitives[0].sensor",
        json!("Right Wrist"),
    ));
    assert_err(&e, code::INVALID_ID, "levels[3].primitives[0].sensor");
}
