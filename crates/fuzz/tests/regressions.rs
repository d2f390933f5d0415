//! Regression tests of what the fuzzer found, each named after the bug,
//! with the minimal input.

use std::path::PathBuf;
use std::sync::OnceLock;

use strata_fuzz::{Input, Outcome, Robot, Target, replay};

fn robot() -> &'static Robot {
    static ROBOT: OnceLock<Robot> = OnceLock::new();
    ROBOT.get_or_init(|| {
        Robot::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1")).unwrap()
    })
}

fn input(bytes: &str) -> Input {
    Input {
        primitive: None,
        bytes: bytes.as_bytes().to_vec(),
    }
}

fn jvrc1_urdf() -> String {
    std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/jvrc1/jvrc1.urdf"),
    )
    .unwrap()
}

/// Fuzz finding (obstacles, seed 14): a box obstacle enclosing the robot
/// (2 km across, centred on it) is accepted; some ten cycles later the
/// hierarchy's torques are non-finite and the in-process simulator's step
/// fails, which stops the loop. Such an obstacle must be refused, or the
/// loop must keep running on finite torques.
#[test]
fn an_obstacle_box_enclosing_the_robot_neither_fails_the_cycle_nor_stops_the_loop() {
    let enclosing =
        r#"[{"type":"box","center":[0.0,-0.3,0.9],"half_extents":[0.03,1000.0,1000.0]}]"#;
    for behaviour in ["drill", "reach"] {
        // Each input runs 4 cycles: the failure shows in the third.
        let inputs = [enclosing, "[]", "[]", "[]"].map(input);
        let outcomes = replay(robot(), Target::Obstacles, behaviour, &inputs).unwrap();
        let failed: Vec<&Outcome> = outcomes
            .iter()
            .filter(|o| matches!(o, Outcome::Failed(_)))
            .collect();
        assert!(failed.is_empty(), "{behaviour}: {failed:?}");
    }
}

/// Fuzz finding (urdf, seed 14): an `<inertial>` origin of 1e308 m is
/// finite, but the inertia about the body frame it gives is not; the
/// builder accepted it. A URDF whose inertias are not finite must be a load
/// error naming the link.
#[test]
fn an_inertial_origin_of_1e308_is_refused_rather_than_a_non_finite_inertia() {
    let urdf = jvrc1_urdf().replacen(
        r#"<origin rpy="0 -0 0" xyz="0.0 0.0 -0.07"/>"#,
        r#"<origin rpy="0 -0 0" xyz="0.0 0.0 1e308"/>"#,
        1,
    );
    let outcomes = replay(robot(), Target::Urdf, "", &[input(&urdf)]).unwrap();
    assert_eq!(outcomes, [Outcome::Refused]);
}

/// Fuzz finding (goal, seed 1): a centre-of-mass goal at -1e308 m is
/// finite and accepted, but the PD error times the stiffness overflows and
/// the next cycle's torques are non-finite (the loop falls back to the
/// damping hold). A goal that far must be refused with the bound in the
/// message.
#[test]
fn a_com_goal_at_minus_1e308_is_refused_rather_than_failing_the_cycle() {
    for behaviour in ["drill", "reach", "stand"] {
        let goal = Input {
            primitive: Some("com".into()),
            bytes: br#"{"position":[-1e308,0.0,0.0]}"#.to_vec(),
        };
        let outcomes = replay(robot(), Target::Goal, behaviour, &[goal]).unwrap();
        assert_eq!(outcomes, [Outcome::Refused], "{behaviour}");
    }
}

/// A behaviour of the robot's library as JSON, to be edited by a test.
fn behaviour_json(name: &str) -> serde_json::Value {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../robots/jvrc1/behaviours/{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Fuzz finding (behaviour, seed 2, case 338): the drill behaviour with
/// its tool point at `offset: [0, 0, -1e300]` from the wrist was accepted;
/// the offset is finite, but the tool point's Jacobian and velocity are
/// not, and the next cycle's torques were non-finite (the loop fell back to
/// the damping hold). A frame point that far must be refused, naming the
/// bound (`strata_control::bounds::MAX_OFFSET`); one at the bound is
/// accepted and leaves the cycles finite.
#[test]
fn a_frame_offset_of_1e300_is_refused_rather_than_failing_the_cycle() {
    let drill_with_tool_at = |offset: [f64; 3]| {
        let mut drill = behaviour_json("drill");
        let tool = drill["levels"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .flat_map(|l| l["primitives"].as_array_mut().unwrap())
            .find(|p| p["name"] == "tool")
            .unwrap();
        tool["kind"]["offset"] = serde_json::json!(offset);
        input(&drill.to_string())
    };
    for behaviour in ["reach", "drill"] {
        let far = [drill_with_tool_at([0.0, 0.0, -1e300])];
        let outcomes = replay(robot(), Target::Behaviour, behaviour, &far).unwrap();
        assert_eq!(outcomes, [Outcome::Refused], "from {behaviour}");
        let at_bound = [drill_with_tool_at([0.0, 0.0, -1e3])];
        let outcomes = replay(robot(), Target::Behaviour, behaviour, &at_bound).unwrap();
        assert_eq!(outcomes, [Outcome::Accepted], "from {behaviour}");
    }
}

/// Fuzz finding (obstacles, seed 2, case 57669, reported at a thin wall
/// through the right hand; the cause was two inputs before it): under the
/// reach behaviour, a box through JVRC-1's trunk (0.24 x 0.4 x 0.3 m at
/// (0.02, 0, 0.9)) penetrated the torso from below and both thighs from
/// above. The simulator pushed each contact out through its face, which
/// asks the chain between them to stretch; the singular contact set
/// answered with impulses of some 10^6 N s, the ankles reached 70 rad/s in
/// one step, the state diverged over the next inputs (torques saturated but
/// finite, so they passed) and the hierarchy's torques went non-finite at
/// the wall, which stopped the loop. A valid obstacle, whatever it pinches,
/// must leave every cycle finite.
#[test]
fn an_obstacle_pinching_the_torso_and_thighs_neither_diverges_the_robot_nor_stops_the_loop() {
    let trunk = r#"[{"center":[0.02,-1e-300,0.9],"half_extents":[0.1197368446280553,0.2,0.15],"type":"box"}]"#;
    let inputs = [trunk, "[]", "[]", "[]"].map(input);
    let outcomes = replay(robot(), Target::Obstacles, "reach", &inputs).unwrap();
    assert!(
        outcomes.iter().all(|o| *o == Outcome::Accepted),
        "{outcomes:?}"
    );
    // The whole saved case, up to the wall at the hand and past it.
    let saved = [
        r#"[{"a":[0.5,1.0459025439484706,0.8],"b":[0.5,-0.2,0.8],"radius":0.05,"type":"capsule"}]"#,
        r#"[{"center":[0.25351480234822893,-0.3,0.0],"half_extents":[0.02,0.39505143827060096,0.5052565073445736],"type":"box"}]"#,
        trunk,
        r#"[{"center":[0.3017008672469933,-0.3,1.7815372617322194],"half_extents":[0.02,0.39505143827060096,0.5052565073445736],"type":"box"}]"#,
        r#"[{"center":[0.45,-0.3,0.9],"half_extents":[0.0118004851336029,0.2,0.1702156606983706],"type":"box"}]"#,
        "[]",
    ]
    .map(input);
    let outcomes = replay(robot(), Target::Obstacles, "reach", &saved).unwrap();
    assert!(
        outcomes.iter().all(|o| *o == Outcome::Accepted),
        "{outcomes:?}"
    );
}
