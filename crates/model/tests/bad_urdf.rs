//! Bad input is refused, not obeyed and not a panic: each malformed or
//! unphysical URDF returns an `Err` of the right `ModelError` variant whose
//! message names the element at fault. Property tests feed random bytes and
//! random mutations of planar3's URDF to `build_from_str` and check that it
//! never panics, and that a model it accepts can run every algorithm.

mod common;

use common::*;
use proptest::prelude::*;
use strata_model::*;

/// A link with a valid inertia.
fn link(name: &str) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"#
    )
}

/// A link with the given `<inertial>` body.
fn link_with(name: &str, inertial: &str) -> String {
    format!(r#"<link name="{name}"><inertial>{inertial}</inertial></link>"#)
}

/// A revolute joint about z with limits [-1, 1].
fn joint(name: &str, parent: &str, child: &str) -> String {
    joint_with(
        name,
        "revolute",
        parent,
        child,
        r#"<origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
    )
}

fn joint_with(name: &str, kind: &str, parent: &str, child: &str, inner: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{inner}</joint>"#
    )
}

fn robot(parts: &[String]) -> String {
    format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"bad\">\n{}\n</robot>\n",
        parts.join("\n")
    )
}

/// base -> (j1) -> link1 -> (j2) -> link2: a valid two-joint arm.
fn arm() -> Vec<String> {
    vec![
        r#"<link name="base"/>"#.to_string(),
        link("link1"),
        link("link2"),
        joint("j1", "base", "link1"),
        joint("j2", "link1", "link2"),
    ]
}

fn build(text: &str) -> Result<Model, ModelError> {
    ModelBuilder::new().build_from_str(text)
}

/// Asserts the message names every one of `names`.
#[track_caller]
fn assert_names(err: &ModelError, names: &[&str]) {
    let msg = err.to_string();
    for n in names {
        assert!(msg.contains(n), "message {msg:?} does not name {n:?}");
    }
}

#[test]
fn the_valid_template_builds() {
    let model = build(&robot(&arm())).unwrap();
    assert_eq!(model.dof_names, ["j1", "j2"]);
}

#[test]
fn malformed_xml_is_malformed() {
    for text in [
        r#"<robot name="bad"><link name="a">"#.to_string(),
        "this is not xml at all".to_string(),
        String::new(),
        r#"<robot name="bad"><link name="a"/><joint name="j" type="revolute"><parent link="a"/></robot>"#.to_string(),
        robot(&arm()).replace("</robot>", ""),
        robot(&arm()).replace(r#"xyz="0 0 1""#, r#"xyz="0 1""#),
    ] {
        let err = build(&text).unwrap_err();
        assert_matches!(err, ModelError::Malformed { .. }, "{text:?}");
        assert_names(&err, &["malformed"]);
    }
}

#[test]
fn a_moving_link_with_non_positive_definite_inertia_is_invalid_inertia() {
    for (inertia, why) in [
        (
            r#"<inertia ixx="-0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
            "negative ixx",
        ),
        (
            r#"<inertia ixx="0.1" ixy="0.2" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
            "indefinite 2x2 minor",
        ),
        (
            r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/>"#,
            "singular",
        ),
    ] {
        let mut parts = arm();
        parts[2] = link_with("link2", &format!(r#"<mass value="1"/>{inertia}"#));
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::InvalidInertia { link, .. } if link == "link2", "{why}");
        assert_names(&err, &["link2"]);
    }
    let mut parts = arm();
    parts[2] = link_with(
        "link2",
        r#"<mass value="-1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#,
    );
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::InvalidInertia { link, .. }
        if link == "link2", "negative mass");
}

/// A point mass (Talos' sensor frames: a mass, a zero tensor) welded to a
/// moving body adds its mass there; as a moving body's own link it is
/// refused like any singular tensor.
#[test]
fn a_point_mass_is_accepted_welded_to_a_body_and_refused_as_a_moving_link() {
    let point = r#"<mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#;
    let mut parts = arm();
    parts.push(link_with("sensor", point));
    parts.push(joint_with(
        "sensor_joint",
        "fixed",
        "link2",
        "sensor",
        r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
    ));
    let with_sensor = build(&robot(&parts)).unwrap();
    let without = build(&robot(&arm())).unwrap();
    let mass = |m: &Model| m.bodies.iter().map(|b| b.inertia.mass).sum::<f64>();
    assert!((mass(&with_sensor) - mass(&without) - 0.5).abs() < 1e-12);
    let mut parts = arm();
    parts[2] = link_with("link2", point);
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::InvalidInertia { link, .. } if link == "link2");
}

/// A moving joint must say what its actuator can give: `effort="0"`, a
/// missing `<limit>` and a `<limit>` without `effort` are load errors
/// naming the joint, not an infinite limit that never saturates (issue
/// 14, item 2).
#[test]
fn a_moving_joint_without_an_effort_limit_is_an_error_naming_it() {
    for (inner, why) in [
        (
            r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="1"/>"#,
            "effort 0",
        ),
        (
            r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>"#,
            "no <limit>",
        ),
        (
            r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/>"#,
            "a <limit> without effort",
        ),
    ] {
        let mut parts = arm();
        parts[4] = joint_with("j2", "revolute", "link1", "link2", inner);
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::NoEffortLimit { joint } if joint == "j2", "{why}");
        assert_names(&err, &["j2", "effort"]);
    }
}

/// Fuzz finding (urdf, seed 14; issue 14 item 6): finite numbers no robot
/// has (an inertial origin at 1e308 m, a mass of 1e308 kg) loaded into a
/// model whose inertias and gravity torques were not finite. Each physical
/// magnitude beyond its `urdf_bounds` bound is `OutOfBounds`, naming the
/// link or joint, the field and the bound; a model at the bounds still
/// computes finite dynamics.
#[test]
fn magnitudes_beyond_the_physical_bounds_are_out_of_bounds_naming_the_element() {
    let inertial = |origin: &str, mass: &str, ixx: &str| {
        format!(
            r#"<origin xyz="{origin}" rpy="0 0 0"/><mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#
        )
    };
    let joint_inner = |origin: &str, limit: &str, extra: &str| {
        format!(r#"<origin xyz="{origin}"/><axis xyz="0 0 1"/><limit {limit}/>{extra}"#)
    };
    let ok_limit = r#"lower="-1" upper="1" effort="10" velocity="1""#;
    let links = [
        (
            inertial("0 0 1e308", "1", "0.1"),
            "inertial origin xyz",
            "MAX_LENGTH",
        ),
        (
            inertial("0 0 1001", "1", "0.1"),
            "inertial origin xyz",
            "MAX_LENGTH",
        ),
        (
            inertial("0 0 0.1", "1e308", "0.1"),
            "inertial mass",
            "MAX_MASS",
        ),
        (
            inertial("0 0 0.1", "1.1e5", "0.1"),
            "inertial mass",
            "MAX_MASS",
        ),
        (
            inertial("0 0 0.1", "1", "2e6"),
            "inertial inertia",
            "MAX_GYRATION",
        ),
    ];
    for (inner, field, bound) in links {
        let mut parts = arm();
        parts[2] = link_with("link2", &inner);
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::OutOfBounds { element, field: f, .. }
            if element == "link 'link2'" && f == field, "{inner}");
        assert_names(&err, &["link2", field, bound]);
    }
    let joints = [
        (
            joint_inner("0 0 1e308", ok_limit, ""),
            "origin xyz",
            "MAX_LENGTH",
        ),
        (
            joint_inner(
                "0 0 0.2",
                r#"lower="-1e308" upper="1" effort="10" velocity="1""#,
                "",
            ),
            "limit lower",
            "MAX_ANGLE",
        ),
        (
            joint_inner(
                "0 0 0.2",
                r#"lower="-1" upper="1" effort="1e308" velocity="1""#,
                "",
            ),
            "limit effort",
            "MAX_EFFORT",
        ),
        (
            joint_inner(
                "0 0 0.2",
                r#"lower="-1" upper="1" effort="10" velocity="1e308""#,
                "",
            ),
            "limit velocity",
            "MAX_VELOCITY",
        ),
        (
            joint_inner(
                "0 0 0.2",
                r#"lower="-1" upper="1" effort="10" velocity="-1""#,
                "",
            ),
            "limit velocity",
            ">= 0",
        ),
        (
            joint_inner(
                "0 0 0.2",
                ok_limit,
                r#"<dynamics damping="1e308" friction="0"/>"#,
            ),
            "dynamics damping",
            "MAX_DAMPING",
        ),
        (
            joint_inner(
                "0 0 0.2",
                ok_limit,
                r#"<dynamics damping="-1" friction="0"/>"#,
            ),
            "dynamics damping",
            ">= 0",
        ),
        (
            joint_inner(
                "0 0 0.2",
                ok_limit,
                r#"<dynamics damping="0" friction="1e308"/>"#,
            ),
            "dynamics friction",
            "MAX_FRICTION",
        ),
        (
            joint_inner(
                "0 0 0.2",
                ok_limit,
                r#"<mimic joint="j1" multiplier="1e308"/>"#,
            ),
            "mimic multiplier",
            "MAX_MIMIC",
        ),
    ];
    for (inner, field, bound) in joints {
        let mut parts = arm();
        parts[4] = joint_with("j2", "revolute", "link1", "link2", &inner);
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::OutOfBounds { element, field: f, .. }
            if element == "joint 'j2'" && f == field, "{inner}");
        assert_names(&err, &["j2", field, bound]);
    }
    let mut parts = arm();
    parts[4] = joint_with(
        "j2",
        "prismatic",
        "link1",
        "link2",
        &joint_inner(
            "0 0 0.2",
            r#"lower="-2e3" upper="1" effort="10" velocity="1""#,
            "",
        ),
    );
    let err = build(&robot(&parts)).unwrap_err();
    assert_names(&err, &["j2", "limit lower", "MAX_LENGTH"]);

    // At the bounds: loads, and its gravity torques are finite.
    let mut parts = arm();
    parts[2] = link_with("link2", &inertial("0 0 1000", "1e5", "1e11"));
    parts[4] = joint_with(
        "j2",
        "revolute",
        "link1",
        "link2",
        &joint_inner(
            "1000 0 0",
            r#"lower="-1000" upper="1000" effort="1e6" velocity="1e4""#,
            "",
        ),
    );
    let model = ModelBuilder::new()
        .floating(true)
        .build_from_str(&robot(&parts))
        .unwrap();
    let mut data = Data::new(&model);
    let zero = vec![0.0; model.nv];
    let tau = rnea(&model, &mut data, &model.neutral(), &zero, &zero);
    assert!(tau.iter().all(|t| t.is_finite()), "{tau:?}");
}

/// Fuzz finding (urdf; issue 14 item 6): a mimic joint whose `<limit>` was
/// removed (as JVRC-1's `L_LTHUMB` can be) loaded as an independent joint
/// with an infinite effort limit, never saturated. It takes its master's
/// effort limit; a mimic of an unknown joint without one is `NoEffortLimit`.
#[test]
fn a_mimic_joint_without_an_effort_limit_takes_its_masters() {
    let mimic = r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><mimic joint="j1" multiplier="2"/>"#;
    let mut parts = arm();
    parts[4] = joint_with("j2", "revolute", "link1", "link2", mimic);
    let text = robot(&parts);
    for honour in [false, true] {
        let model = ModelBuilder::new()
            .honour_mimic(honour)
            .build_from_str(&text)
            .unwrap();
        assert!(
            model.limits.iter().all(|l| l.effort == 10.0),
            "{:?}",
            model.limits
        );
    }
    let no_master_limit = text.replacen(r#"effort="10""#, r#"effort="0""#, 1);
    let err = build(&no_master_limit).unwrap_err();
    assert_matches!(&err, ModelError::NoEffortLimit { joint } if joint == "j1");
    let ghost = text.replacen(r#"joint="j1""#, r#"joint="ghost""#, 1);
    let err = build(&ghost).unwrap_err();
    assert_matches!(&err, ModelError::NoEffortLimit { joint } if joint == "j2");
}

#[test]
fn a_moving_leaf_link_without_inertial_is_missing_inertia() {
    let mut parts = arm();
    parts[2] = r#"<link name="link2"/>"#.to_string();
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::MissingInertia { link, joint }
        if link == "link2" && joint == "j2");
    assert_names(&err, &["link2", "j2"]);
    // A massless leaf on a fixed joint is fine (a sensor frame).
    let mut parts = arm();
    parts.push(r#"<link name="tip"/>"#.to_string());
    parts.push(joint_with("tip_joint", "fixed", "link2", "tip", ""));
    build(&robot(&parts)).unwrap();
}

#[test]
fn an_unknown_joint_type_is_unknown_joint_type() {
    let text = robot(&arm()).replacen(
        r#"name="j2" type="revolute""#,
        r#"name="j2" type="hinge""#,
        1,
    );
    let err = build(&text).unwrap_err();
    assert_matches!(&err, ModelError::UnknownJointType { joint, kind }
        if joint == "j2" && kind == "hinge");
    assert_names(&err, &["j2", "hinge"]);
}

#[test]
fn urdf_joint_types_that_strata_does_not_model_are_unsupported() {
    for kind in ["floating", "planar"] {
        let text = robot(&arm()).replacen(
            r#"name="j2" type="revolute""#,
            &format!(r#"name="j2" type="{kind}""#),
            1,
        );
        let err = build(&text).unwrap_err();
        assert_matches!(&err, ModelError::UnsupportedJointType { joint, kind: k }
            if joint == "j2" && k == kind);
        assert_names(&err, &["j2", kind]);
    }
}

#[test]
fn a_joint_cycle_is_joint_cycle() {
    // Every link has a parent: no root at all.
    let parts = vec![
        link("a"),
        link("b"),
        link("c"),
        joint("ab", "a", "b"),
        joint("bc", "b", "c"),
        joint("ca", "c", "a"),
    ];
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(err, ModelError::JointCycle { .. });
    assert_names(&err, &["cycle"]);
    // A cycle beside a valid tree: the root is found, the cycle is not reachable.
    let mut parts = arm();
    parts.extend([
        link("x"),
        link("y"),
        joint("xy", "x", "y"),
        joint("yx", "y", "x"),
    ]);
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::JointCycle { link } if link == "x" || link == "y");
    // A joint from a link to itself.
    let mut parts = arm();
    parts.push(joint("self", "link2", "link2"));
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(
        err,
        ModelError::JointCycle { .. } | ModelError::MultipleParents { .. }
    );
}

#[test]
fn two_root_links_are_multiple_roots() {
    let mut parts = arm();
    parts.push(link("orphan"));
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::MultipleRoots { roots }
        if roots.contains(&"base".to_string()) && roots.contains(&"orphan".to_string()));
    assert_names(&err, &["base", "orphan"]);
}

#[test]
fn a_link_with_two_parent_joints_is_multiple_parents() {
    let mut parts = arm();
    parts.push(joint("j3", "base", "link2"));
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::MultipleParents { link, .. } if link == "link2");
    assert_names(&err, &["link2", "j2", "j3"]);
}

/// Issue 12: xacro output keeps `xmlns:xacro` on `<robot>` and may keep
/// xacro text in comments; it is plain URDF and loads.
#[test]
fn xacro_output_with_its_namespace_and_commented_macros_loads() {
    let text = robot(&arm()).replace(
        r#"<robot name="bad">"#,
        r#"<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- <xacro:macro name="leg" params="side"> ${side} </xacro:macro> -->"#,
    );
    let model = build(&text).unwrap();
    assert_eq!(model.nv, build(&robot(&arm())).unwrap().nv);
}

/// Unexpanded xacro: an element of the xacro namespace, or a `${...}` or
/// `$(...)` substitution in an attribute.
#[test]
fn unexpanded_xacro_elements_and_substitutions_are_xacro() {
    let base = robot(&arm());
    let cases = [
        base.replace(
            r#"<robot name="bad">"#,
            r#"<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="leg.xacro"/>"#,
        ),
        base.replace(
            r#"<robot name="bad">"#,
            r#"<robot name="bad"><xacro:macro name="m" params="x"></xacro:macro>"#,
        ),
        base.replace(r#"xyz="0 0 0.2""#, r#"xyz="0 0 ${length}""#),
        base.replace(r#"xyz="0 0 0.2""#, r#"xyz="$(arg offset) 0 0.2""#),
    ];
    for text in &cases {
        assert_ne!(text, &base, "the case must change the arm");
        let err = build(text).unwrap_err();
        assert_matches!(err, ModelError::Xacro { .. });
        assert_names(&err, &["xacro"]);
    }
}

#[test]
fn a_xacro_file_is_xacro() {
    let text = robot(&arm()).replace(
        r#"<robot name="bad">"#,
        r#"<robot name="bad" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:property name="l" value="0.2"/>"#,
    );
    let err = build(&text).unwrap_err();
    assert_matches!(err, ModelError::Xacro { .. });
    assert_names(&err, &["xacro"]);
    // From a file, the message names the file.
    let path = std::env::temp_dir().join(format!(
        "strata-model-bad-urdf-{}.urdf.xacro",
        std::process::id()
    ));
    std::fs::write(&path, &text).unwrap();
    let err = ModelBuilder::new().build_from_file(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    assert_matches!(&err, ModelError::Xacro { path: p } if p.contains("strata-model-bad-urdf"));
    assert_names(&err, &["strata-model-bad-urdf"]);
}

#[test]
fn non_finite_numbers_are_non_finite() {
    let arm_text = robot(&arm());
    let j2_origin = r#"<joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>"#;
    let j2 = |origin: &str, axis: &str| {
        format!(
            r#"<joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin {origin}/><axis xyz="{axis}"/>"#
        )
    };
    let link2 = |inertial: &str| link_with("link2", inertial);
    let good_inertia = r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#;
    let cases: Vec<(String, &str, &str)> = vec![
        (arm_text.replace(j2_origin, &j2(r#"xyz="nan 0 0.2" rpy="0 0 0""#, "0 0 1")), "j2", "origin"),
        (arm_text.replace(j2_origin, &j2(r#"xyz="0 0 0.2" rpy="0 inf 0""#, "0 0 1")), "j2", "origin"),
        (arm_text.replace(j2_origin, &j2(r#"xyz="0 0 0.2" rpy="0 0 0""#, "0 -inf 1")), "j2", "axis"),
        (arm_text.replace(j2_origin, &j2(r#"xyz="0 0 0.2" rpy="0 0 0""#, "NaN 0 1")), "j2", "axis"),
        (arm_text.replace(&link("link2"), &link2(&format!(r#"<mass value="nan"/>{good_inertia}"#))), "link2", "mass"),
        (arm_text.replace(&link("link2"), &link2(&format!(r#"<mass value="inf"/>{good_inertia}"#))), "link2", "mass"),
        (
            arm_text.replace(
                &link("link2"),
                &link2(r#"<mass value="1"/><inertia ixx="inf" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#),
            ),
            "link2",
            "inertia",
        ),
        (
            arm_text.replace(
                &link("link2"),
                &link2(r#"<mass value="1"/><inertia ixx="0.1" ixy="nan" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#),
            ),
            "link2",
            "inertia",
        ),
        (
            arm_text
                .replace(&link("link2"), &link2(&format!(r#"<origin xyz="0 inf 0"/><mass value="1"/>{good_inertia}"#))),
            "link2",
            "origin",
        ),
        (arm_text.replacen(r#"lower="-1""#, r#"lower="nan""#, 1), "j1", "limit"),
        (arm_text.replacen(r#"upper="1""#, r#"upper="inf""#, 1), "j1", "limit"),
    ];
    for (text, element, field) in cases {
        assert_ne!(
            text, arm_text,
            "the case for {element} {field} did not change the text"
        );
        let err = build(&text).unwrap_err();
        assert_matches!(&err, ModelError::NonFinite { element: e, field: f }
            if e.contains(element) && f.contains(field), "{element} {field}");
        assert_names(&err, &[element, field]);
    }
}

#[test]
fn a_joint_referencing_an_unknown_link_is_unknown_link() {
    for (parent, child) in [("nowhere", "link2"), ("link1", "nowhere")] {
        let mut parts = arm();
        parts[4] = joint("j2", parent, child);
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::UnknownLink { joint, link }
            if joint == "j2" && link == "nowhere");
        assert_names(&err, &["j2", "nowhere"]);
    }
}

#[test]
fn duplicate_names_are_duplicate_name() {
    let mut parts = arm();
    parts.push(link("link1"));
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::DuplicateName { kind: "link", name } if name == "link1");
    assert_names(&err, &["link", "link1"]);
    let mut parts = arm();
    parts.push(link("link3"));
    parts.push(joint("j2", "link2", "link3"));
    let err = build(&robot(&parts)).unwrap_err();
    assert_matches!(&err, ModelError::DuplicateName { kind: "joint", name } if name == "j2");
    assert_names(&err, &["joint", "j2"]);
}

#[test]
fn a_zero_axis_is_zero_axis() {
    for kind in ["revolute", "continuous", "prismatic"] {
        let mut parts = arm();
        parts[4] = joint_with(
            "j2",
            kind,
            "link1",
            "link2",
            r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        );
        let err = build(&robot(&parts)).unwrap_err();
        assert_matches!(&err, ModelError::ZeroAxis { joint } if joint == "j2", "{kind}");
        assert_names(&err, &["j2"]);
    }
}

#[test]
fn lower_limit_above_upper_is_invalid_limits() {
    let text = robot(&arm()).replacen(r#"lower="-1" upper="1""#, r#"lower="0.5" upper="-0.5""#, 1);
    let err = build(&text).unwrap_err();
    assert_matches!(&err, ModelError::InvalidLimits { joint, lower, upper }
        if joint == "j1" && *lower == 0.5 && *upper == -0.5);
    assert_names(&err, &["j1", "0.5", "-0.5"]);
}

#[test]
fn locking_an_unknown_joint_is_unknown_joint() {
    let err = ModelBuilder::new()
        .lock_joint("elbow", 0.1)
        .build_from_str(&robot(&arm()))
        .unwrap_err();
    assert_matches!(&err, ModelError::UnknownJoint { name } if name == "elbow");
    assert_names(&err, &["elbow"]);
    let err = ModelBuilder::new()
        .lock_joint("nope", 0.0)
        .build_from_file(robot_path("jvrc1"))
        .unwrap_err();
    assert_matches!(&err, ModelError::UnknownJoint { name } if name == "nope");
}

#[test]
fn a_file_that_does_not_exist_is_io() {
    let path = repo_root().join("robots/no_such_robot/no_such_robot.urdf");
    let err = ModelBuilder::new().build_from_file(&path).unwrap_err();
    assert_matches!(&err, ModelError::Io { path: p, .. } if p.contains("no_such_robot.urdf"));
    assert_names(&err, &["no_such_robot.urdf"]);
}

#[test]
fn a_urdf_without_links_is_refused() {
    let err = build(r#"<robot name="empty"></robot>"#).unwrap_err();
    assert_matches!(err, ModelError::NoLinks | ModelError::Malformed { .. });
}

#[test]
fn a_mimic_of_a_fixed_or_locked_joint_is_invalid_mimic() {
    let mimic = r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/><mimic joint="j1" multiplier="2" offset="0"/>"#;
    let mut parts = arm();
    parts[4] = joint_with("j2", "revolute", "link1", "link2", mimic);
    let text = robot(&parts);
    // Honoured, it follows j1; not honoured, it is an independent dof.
    assert_eq!(
        ModelBuilder::new()
            .honour_mimic(true)
            .build_from_str(&text)
            .unwrap()
            .nv,
        1
    );
    assert_eq!(ModelBuilder::new().build_from_str(&text).unwrap().nv, 2);
    let err = ModelBuilder::new()
        .honour_mimic(true)
        .lock_joint("j1", 0.2)
        .build_from_str(&text)
        .unwrap_err();
    assert_matches!(&err, ModelError::InvalidMimic { joint, master }
        if joint == "j2" && master == "j1");
    assert_names(&err, &["j2", "j1"]);
    let fixed = text.replacen(
        r#"name="j1" type="revolute""#,
        r#"name="j1" type="fixed""#,
        1,
    );
    let err = ModelBuilder::new()
        .honour_mimic(true)
        .build_from_str(&fixed)
        .unwrap_err();
    assert_matches!(&err, ModelError::InvalidMimic { joint, master }
        if joint == "j2" && master == "j1");
}

#[test]
fn a_mimic_of_an_unknown_joint_is_unknown_joint() {
    let mimic = r#"<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/><mimic joint="ghost"/>"#;
    let mut parts = arm();
    parts[4] = joint_with("j2", "revolute", "link1", "link2", mimic);
    let err = ModelBuilder::new()
        .honour_mimic(true)
        .build_from_str(&robot(&parts))
        .unwrap_err();
    assert_matches!(&err, ModelError::UnknownJoint { name } if name == "ghost");
}

#[test]
fn a_commented_out_joint_does_not_count() {
    // Comments are not part of the document: a reader must not act on them.
    let mut parts = arm();
    parts.push(
        r#"<!-- retired: <joint name="old_hinge" type="hinge"><parent link="base"/><child link="link2"/></joint> -->"#
            .to_string(),
    );
    let model = build(&robot(&parts)).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(model.dof_names, ["j1", "j2"]);
}

#[test]
fn joint_elements_outside_robot_joints_are_not_joints() {
    // <transmission> and <ros2_control> have <joint> children without a type
    // (xArm 7 has both): they are neither joints nor errors.
    let mut parts = arm();
    parts.push(r#"<transmission name="t1"><type>transmission_interface/SimpleTransmission</type><joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint></transmission>"#.to_string());
    parts.push(r#"<ros2_control name="hw" type="system"><joint name="j2"><command_interface name="effort"/></joint></ros2_control>"#.to_string());
    let model = build(&robot(&parts)).unwrap();
    assert_eq!(model.dof_names, ["j1", "j2"]);
}

#[test]
fn errors_are_std_errors_that_compare_and_clone() {
    let err = build("not xml").unwrap_err();
    let boxed: Box<dyn std::error::Error + Send + Sync> = Box::new(err.clone());
    assert_eq!(boxed.to_string(), err.to_string());
    assert_eq!(err.clone(), err);
}

// ---------------------------------------------------------------------------
// Fuzzing: never a panic.
// ---------------------------------------------------------------------------

/// Builds `text` with a few option sets; when a model is accepted, runs every
/// algorithm once on a random state (a valid model must not make them panic).
fn build_and_run(text: &str) {
    for builder in [
        ModelBuilder::new(),
        ModelBuilder::new().floating(true).honour_mimic(true),
    ] {
        let Ok(model) = builder.build_from_str(text) else {
            continue;
        };
        let mut data = Data::new(&model);
        let mut rng = SplitMix64(1);
        let q = random_q(&model, &mut rng);
        let v = random_vec(model.nv, &mut rng, 1.0);
        let tau = rnea(&model, &mut data, &q, &v, &v).to_vec();
        aba(&model, &mut data, &q, &v, &tau);
        forward_dynamics_cholesky(&model, &mut data, &q, &v, &tau);
        mass_matrix_inverse(&model, &mut data);
        com_jacobian(&model, &mut data, &q);
        com_drift(&model, &mut data, &q, &v);
        compute_joint_jacobians(&model, &mut data, &q);
        update_frame_placements(&model, &mut data);
        for f in 0..model.frames.len() {
            jacobian(&model, &data, FrameId(f), Reference::LocalWorldAligned);
        }
        let mut out = vec![0.0; model.nq];
        integrate(&model, &q, &v, &mut out);
    }
}

/// Edits to apply to planar3's text: tokens that matter to a URDF reader.
const SNIPPETS: [&str; 24] = [
    "<",
    ">",
    "/>",
    "\"",
    "'",
    "=",
    " ",
    "nan",
    "inf",
    "-1",
    "0",
    "1e308",
    "-0",
    "é",
    "&amp;",
    "&bogus;",
    r#"<joint name="x" type="fixed"><parent link="link1"/><child link="link1"/></joint>"#,
    r#"<link name="link2"/>"#,
    r#"type="hinge""#,
    r#"type="continuous""#,
    r#"type="prismatic""#,
    r#"<mimic joint="joint1" multiplier="-1"/>"#,
    "<!--",
    "]]>",
];

#[derive(Clone, Debug)]
enum Edit {
    Delete { at: usize, len: usize },
    Insert { at: usize, snippet: usize },
    Replace { at: usize, byte: u8 },
    Duplicate { at: usize, len: usize },
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1..40usize).prop_map(|(at, len)| Edit::Delete { at, len }),
        (any::<usize>(), 0..SNIPPETS.len()).prop_map(|(at, snippet)| Edit::Insert { at, snippet }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, byte)| Edit::Replace { at, byte }),
        (any::<usize>(), 1..200usize).prop_map(|(at, len)| Edit::Duplicate { at, len }),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut b = text.as_bytes().to_vec();
    for e in edits {
        let n = b.len().max(1);
        match *e {
            Edit::Delete { at, len } => {
                let at = at % n;
                let end = (at + len).min(b.len());
                b.drain(at.min(end)..end);
            }
            Edit::Insert { at, snippet } => {
                let at = at % (b.len() + 1);
                b.splice(at..at, SNIPPETS[snippet].bytes());
            }
            Edit::Replace { at, byte } => {
                if !b.is_empty() {
                    let at = at % b.len();
                    b[at] = byte;
                }
            }
            Edit::Duplicate { at, len } => {
                let at = at % n;
                let end = (at + len).min(b.len());
                let piece: Vec<u8> = b[at.min(end)..end].to_vec();
                b.splice(end..end, piece);
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        build_and_run(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_xml_like_text_never_panics(text in r#"(<robot name="r">)?(<link name="[ab]"( ?/)?>|<joint name="j" type="[a-z]{0,10}">|<(parent|child) link="[ab]"/>|<inertia[ a-z="0-9.-]{0,40}/>|</(link|joint|robot)>|<mass value="[-0-9.naif]{0,5}"/>){0,12}"#) {
        build_and_run(&text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutations_of_planar3_never_panic(edits in proptest::collection::vec(edit(), 1..6)) {
        let text = robot_text("planar3");
        build_and_run(&apply(&text, &edits));
    }
}
