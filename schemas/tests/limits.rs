//! Issue 14, item 1: every list of the wire has a documented maximum,
//! checked while parsing. A list one beyond its cap is refused with
//! `too_many` at the list's path, and the values beyond the cap are never
//! converted (a 9th obstacle of an unknown type is still `too_many`).

mod common;

use common::{assert_err, assert_parse_errs, parse_err};
use serde_json::{Value, json};
use strata_schemas::*;

/// `n` copies of `item`, as a JSON array.
fn list(item: &str, n: usize) -> String {
    format!("[{}]", vec![item; n].join(","))
}

#[test]
fn spatial_vectors_and_postures_stop_at_their_caps() {
    for field in ["velocity", "acceleration", "force", "measured_force"] {
        let e = parse_err::<GoalMsg>(&format!(r#"{{"{field}":{}}}"#, list("0", 7)));
        assert_err(&e, code::TOO_MANY, field);
        // 3 and 6 values parse; their lengths are the conversions' rules.
        from_json::<GoalMsg>(&format!(r#"{{"{field}":{}}}"#, list("0", 6))).unwrap();
    }
    let e = parse_err::<GoalMsg>(&format!(r#"{{"posture":{}}}"#, list("0", MAX_DOFS + 1)));
    assert_err(&e, code::TOO_MANY, "posture");
    let goal: GoalMsg = from_json(&format!(r#"{{"posture":{}}}"#, list("0", MAX_DOFS))).unwrap();
    assert_eq!(goal.posture.map(|p| p.len()), Some(MAX_DOFS));
    let goal: GoalMsg = from_json(r#"{"velocity":null}"#).unwrap();
    assert_eq!(goal.velocity, None);
}

#[test]
fn a_per_axis_gain_stops_at_its_seventh_value() {
    let e = parse_err::<GainsMsg>(&format!(r#"{{"stiffness":{}}}"#, list("1", 7)));
    assert_err(&e, code::TOO_MANY, "stiffness");
    // Stopping at the 7th: the 8th value is never read, whatever it is.
    let e = parse_err::<GainsMsg>(r#"{"damping":[1,1,1,1,1,1,1,"x"]}"#);
    assert_err(&e, code::TOO_MANY, "damping");
}

#[test]
fn robot_states_and_commands_stop_at_the_controllers_dofs() {
    let state = |q: usize, v: usize, extra: &str| {
        format!(
            r#"{{"stamp":0,"q":{},"v":{}{extra}}}"#,
            list("0", q),
            list("0", v)
        )
    };
    from_json::<RobotStateMsg>(&state(MAX_DOFS + 1, MAX_DOFS, "")).unwrap();
    assert_parse_errs::<RobotStateMsg>(&[
        (&state(MAX_DOFS + 2, 1, ""), code::TOO_MANY, "q"),
        (&state(1, MAX_DOFS + 1, ""), code::TOO_MANY, "v"),
        (
            &state(
                1,
                1,
                &format!(
                    r#","contact_forces":{}"#,
                    list(
                        r#"{"name":"left_foot","wrench":[0,0,0,0,0,0]}"#,
                        MAX_CONTACTS + 1
                    )
                ),
            ),
            code::TOO_MANY,
            "contact_forces",
        ),
        (
            &state(
                1,
                1,
                &format!(r#","dof_names":{}"#, list(r#""j""#, MAX_DOFS + 1)),
            ),
            code::TOO_MANY,
            "dof_names",
        ),
    ]);
    let command = |tau: usize| format!(r#"{{"stamp":0,"mode":"torque","tau":{}}}"#, list("0", tau));
    from_json::<CommandMsg>(&command(MAX_DOFS)).unwrap();
    assert_err(
        &parse_err::<CommandMsg>(&command(MAX_DOFS + 1)),
        code::TOO_MANY,
        "tau",
    );
    let e = parse_err::<CommandMsg>(&format!(
        r#"{{"stamp":0,"mode":"damping","dof_names":{}}}"#,
        list(r#""j""#, MAX_DOFS + 1)
    ));
    assert_err(&e, code::TOO_MANY, "dof_names");
}

const SPHERE: &str = r#"{"type":"sphere","center":[0,0,1],"radius":0.1}"#;

#[test]
fn the_obstacle_list_stops_at_the_controllers_cap_without_reading_further() {
    let ok: ObstaclesMsg = from_json(&list(SPHERE, MAX_OBSTACLES)).unwrap();
    assert_eq!(ok.len(), MAX_OBSTACLES);
    assert_err(
        &parse_err::<ObstaclesMsg>(&list(SPHERE, MAX_OBSTACLES + 1)),
        code::TOO_MANY,
        "",
    );
    // The shape beyond the cap is skipped, not converted: its unknown type
    // is not what is reported.
    let json = format!(
        "[{},{{\"type\":\"cone\"}}]",
        [SPHERE; MAX_OBSTACLES].join(",")
    );
    assert_err(&parse_err::<ObstaclesMsg>(&json), code::TOO_MANY, "");
    let behaviour = format!(
        r#"{{"name":"b","levels":[],"obstacles":{}}}"#,
        list(SPHERE, MAX_OBSTACLES + 1)
    );
    assert_err(
        &parse_err::<BehaviourSpec>(&behaviour),
        code::TOO_MANY,
        "obstacles",
    );
}

/// Fuzz finding (issue 14 item 6): an action's `goals` were parsed
/// whatever their number and refused only after; the list stops at
/// `MAX_ACTION_GOALS` while parsing, without reading further.
#[test]
fn an_actions_goals_stop_at_their_cap_without_reading_further() {
    let action = |goals: String| format!(r#"{{"policy":"halt","goals":{goals}}}"#);
    let goal = r#"{"primitive":"com","goal":{}}"#;
    let ok: ActionMsg = from_json(&action(list(goal, MAX_ACTION_GOALS))).unwrap();
    assert_eq!(ok.goals.len(), MAX_ACTION_GOALS);
    let e = parse_err::<ActionMsg>(&action(list(goal, MAX_ACTION_GOALS + 1)));
    assert_err(&e, code::TOO_MANY, "goals");
    let beyond = format!("[{},\"x\"]", [goal; MAX_ACTION_GOALS].join(","));
    assert_err(
        &parse_err::<ActionMsg>(&action(beyond)),
        code::TOO_MANY,
        "goals",
    );
}

/// A behaviour of `levels` task levels of `per_level` position primitives.
fn behaviour(levels: usize, per_level: usize) -> String {
    let prim = r#"{"name":"p","kind":{"type":"position","frame":"hand"}}"#;
    let level = format!(
        r#"{{"name":"l","category":"task","primitives":{}}}"#,
        list(prim, per_level)
    );
    format!(r#"{{"name":"b","levels":{}}}"#, list(&level, levels))
}

#[test]
fn behaviours_stop_at_their_level_and_primitive_caps() {
    // Names repeat: parsing counts, the conversions check names.
    from_json::<BehaviourSpec>(&behaviour(MAX_LEVELS, 1)).unwrap();
    from_json::<BehaviourSpec>(&behaviour(1, MAX_PRIMITIVES)).unwrap();
    from_json::<BehaviourSpec>(&behaviour(2, MAX_PRIMITIVES / 2)).unwrap();
    assert_parse_errs::<BehaviourSpec>(&[
        (&behaviour(MAX_LEVELS + 1, 1), code::TOO_MANY, "levels"),
        (
            &behaviour(1, MAX_PRIMITIVES + 1),
            code::TOO_MANY,
            "levels[0].primitives",
        ),
        // In total: the level that goes beyond is named.
        (
            &behaviour(3, MAX_PRIMITIVES / 2),
            code::TOO_MANY,
            "levels[2].primitives",
        ),
    ]);
}

/// A behaviour whose one primitive has `kind`.
fn with_kind(kind: &str) -> String {
    format!(
        r#"{{"name":"b","levels":[{{"name":"l","category":"posture","primitives":[{{"name":"p","kind":{kind}}}]}}]}}"#
    )
}

#[test]
fn a_kinds_lists_stop_at_their_caps() {
    let path = "levels[0].primitives[0].kind";
    let joints = |n| list(r#""j""#, n);
    for kind in ["joint_posture", "effort_posture", "joint_limits"] {
        from_json::<BehaviourSpec>(&with_kind(&format!(
            r#"{{"type":"{kind}","joints":{}}}"#,
            joints(MAX_DOFS)
        )))
        .unwrap();
        let e = parse_err::<BehaviourSpec>(&with_kind(&format!(
            r#"{{"type":"{kind}","joints":{}}}"#,
            joints(MAX_DOFS + 1)
        )));
        assert_err(&e, code::TOO_MANY, &format!("{path}.joints"));
    }
    let e = parse_err::<BehaviourSpec>(&with_kind(&format!(
        r#"{{"type":"obstacles","capsules":{}}}"#,
        list(r#""c""#, MAX_CAPSULES + 1)
    )));
    assert_err(&e, code::TOO_MANY, &format!("{path}.capsules"));
    let e = parse_err::<BehaviourSpec>(&with_kind(&format!(
        r#"{{"type":"self_collision","pairs":{}}}"#,
        list(r#"["a","b"]"#, MAX_CAPSULE_PAIRS + 1)
    )));
    assert_err(&e, code::TOO_MANY, &format!("{path}.pairs"));
    let e = parse_err::<BehaviourSpec>(&with_kind(&format!(
        r#"{{"type":"symmetry_posture","pairs":{}}}"#,
        list(r#"{"left":"a","right":"b","sign":1}"#, MAX_MIRROR_PAIRS + 1)
    )));
    assert_err(&e, code::TOO_MANY, &format!("{path}.pairs"));
}

#[test]
fn a_tagged_object_is_buffered_within_bounds() {
    let path = "levels[0].primitives[0].kind";
    // More fields than any kind has: refused before they are all stored.
    let fields: Vec<String> = (0..9).map(|i| format!(r#""f{i}":0"#)).collect();
    let e = parse_err::<BehaviourSpec>(&with_kind(&format!(
        r#"{{"type":"joint_posture",{}}}"#,
        fields.join(",")
    )));
    assert_err(&e, code::TOO_MANY, path);
    // Nesting deeper than any kind's.
    let e =
        parse_err::<BehaviourSpec>(&with_kind(r#"{"type":"self_collision","pairs":[[["a"]]]}"#));
    assert_eq!(e.code, code::TOO_MANY, "{e}");
    assert!(e.path.starts_with(&format!("{path}.pairs")), "{e}");
    // An obstacle too.
    let e = parse_err::<ObstaclesMsg>(r#"[{"type":"sphere","center":[[[[0]]]],"radius":1}]"#);
    assert_eq!(e.code, code::TOO_MANY, "{e}");
}

#[test]
fn every_shipped_behaviour_is_within_the_caps() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots");
    let mut checked = 0;
    for robot in std::fs::read_dir(dir).unwrap() {
        let behaviours = robot.unwrap().path().join("behaviours");
        let Ok(files) = std::fs::read_dir(&behaviours) else {
            continue;
        };
        for file in files {
            let path = file.unwrap().path();
            if path.extension().is_some_and(|e| e == "json") {
                let text = std::fs::read_to_string(&path).unwrap();
                from_json::<BehaviourSpec>(&text)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                checked += 1;
            }
        }
    }
    assert!(checked >= 4, "{checked} behaviour files");
}

/// The schema at `pointer` in payload `name`'s schema.
fn schema_at(name: &str, pointer: &str) -> Value {
    let (_, schema) = all_schemas().into_iter().find(|(n, _)| *n == name).unwrap();
    schema
        .pointer(pointer)
        .unwrap_or_else(|| panic!("{name}: no {pointer}"))
        .clone()
}

#[test]
fn the_schemas_carry_the_caps_as_max_items() {
    for (name, pointer, max) in [
        ("goal", "/properties/posture/maxItems", MAX_DOFS),
        ("obstacles", "/maxItems", MAX_OBSTACLES),
        ("behaviour", "/properties/levels/maxItems", MAX_LEVELS),
        ("behaviour", "/properties/obstacles/maxItems", MAX_OBSTACLES),
        ("robot_state", "/properties/q/maxItems", MAX_DOFS + 1),
        ("robot_state", "/properties/v/maxItems", MAX_DOFS),
        (
            "robot_state",
            "/properties/contact_forces/maxItems",
            MAX_CONTACTS,
        ),
        ("robot_state", "/properties/dof_names/maxItems", MAX_DOFS),
        ("command", "/properties/tau/maxItems", MAX_DOFS),
        ("actions", "/properties/goals/maxItems", MAX_ACTION_GOALS),
    ] {
        assert_eq!(schema_at(name, pointer), json!(max), "{name} {pointer}");
    }
    assert_eq!(
        schema_at(
            "behaviour",
            "/$defs/LevelMsg/properties/primitives/maxItems"
        ),
        json!(MAX_PRIMITIVES)
    );
}
