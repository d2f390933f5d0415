//! The `strata model` and `strata bench` commands, run as a user runs them:
//! the built binary, files in a temporary directory, exit codes and output.
use assert_cmd::Command;
use serde_json::{Value, json};
use strata_model::{
    Data, Model, ModelBuilder, center_of_mass, crba, gravity_torques, nonlinear_effects, rnea,
};

const TOL: f64 = 1e-12;

mod cli_support;

use cli_support::{json_report, strata, text_report};
use strata_testkit::robots::urdf;

fn model(robot: &str, floating: bool) -> Model {
    ModelBuilder::new()
        .floating(floating)
        .build_from_file(urdf(robot))
        .unwrap()
}

/// `strata <args> --urdf <robot's URDF>`.
fn strata_on(robot: &str, args: &[&str]) -> Command {
    let mut cmd = strata();
    cmd.args(args).arg("--urdf").arg(urdf(robot));
    cmd
}

/// Writes `input` to a temporary file and runs `model eval` on it.
fn eval(robot: &str, floating: bool, input: &str) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("in.json");
    std::fs::write(&path, input).unwrap();
    let mut cmd = strata_on(robot, &["model", "eval"]);
    cmd.arg("--input").arg(&path);
    if floating {
        cmd.arg("--floating");
    }
    cmd.output().unwrap()
}

fn eval_ok(robot: &str, floating: bool, input: &Value) -> Value {
    let out = eval(robot, floating, &input.to_string());
    assert!(
        out.status.success(),
        "eval failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Asserts a bad-input failure (exit code 2, one `error:` message, no
/// panic) and returns the message.
fn assert_bad_input(out: &std::process::Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.starts_with("error: "), "stderr: {stderr}");
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "stderr: {stderr}"
    );
    assert!(out.stdout.is_empty(), "nothing on stdout after an error");
    stderr
}

fn eval_err(robot: &str, floating: bool, input: &str) -> String {
    assert_bad_input(&eval(robot, floating, input))
}

/// [`eval_err`], whose message must say each of `needles`.
#[track_caller]
fn eval_refuses(robot: &str, floating: bool, input: &str, needles: &[&str]) {
    let err = eval_err(robot, floating, input);
    for needle in needles {
        assert!(err.contains(needle), "{err}");
    }
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(floats).collect()
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= TOL * (1.0 + w.abs()),
            "{what}[{k}]: got {g}, want {w}"
        );
    }
}

/// Link names as declared in the URDF file, read without strata-model.
fn urdf_link_names(robot: &str) -> Vec<String> {
    let mut text = std::fs::read_to_string(urdf(robot)).unwrap();
    while let Some(start) = text.find("<!--") {
        let end = text[start..].find("-->").unwrap() + start + 3;
        text.replace_range(start..end, "");
    }
    text.split("<link")
        .skip(1)
        .filter(|tag| tag.starts_with(char::is_whitespace))
        .map(|tag| {
            let start = tag.find("name=\"").unwrap() + 6;
            let len = tag[start..].find('"').unwrap();
            tag[start..start + len].to_string()
        })
        .collect()
}

// ------------------------------------------------------------------ info

#[test]
fn info_on_jvrc1_lists_fifty_dofs_and_mass_62_4() {
    let text = text_report(&mut strata_on("jvrc1", &["model", "info", "--floating"]));
    assert!(text.contains("robot    jvrc1"), "{text}");
    assert!(text.contains("nq, nv   51, 50"), "{text}");
    assert!(text.contains("mass     62.4 kg"), "{text}");
    assert!(text.contains("degrees of freedom (50)"), "{text}");
    assert!(text.contains("frames (60)"), "{text}");
    let m = model("jvrc1", true);
    assert_eq!(m.dof_names.len(), 50);
    for name in &m.dof_names {
        assert!(
            text.lines()
                .any(|l| l.split_whitespace().nth(1) == Some(name)),
            "DoF {name} not listed"
        );
    }

    let info = json_report(&mut strata_on(
        "jvrc1",
        &["model", "info", "--json", "--floating"],
    ));
    assert_eq!(info["name"], "jvrc1");
    assert_eq!(info["nv"], 50);
    assert_eq!(info["dof_names"].as_array().unwrap().len(), 50);
    assert_eq!(info["dof_names"], json!(m.dof_names));
    assert!((info["mass"].as_f64().unwrap() - 62.4).abs() < 1e-9);
    assert_eq!(info["frames"].as_array().unwrap().len(), 60);
    let knee = info["dofs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == "R_KNEE")
        .unwrap();
    assert!(knee["lower"].is_number() && knee["effort"].is_number());
    assert!(info["dofs"][0]["lower"].is_null(), "the base has no limits");
}

#[test]
fn info_shows_the_tree_limits_and_fixed_joint_frames_of_planar3() {
    let text = text_report(&mut strata_on("planar3", &["model", "info"]));
    assert!(
        text.contains("base     fixed (welded to the world: base)"),
        "{text}"
    );
    // Indentation by depth: body, joint, type, axis.
    assert!(
        text.lines()
            .any(|l| l.starts_with("      link3") && l.ends_with("joint3  revolute   [0 1 0]")),
        "{text}"
    );
    assert!(text.lines().any(
        |l| l.split_whitespace().collect::<Vec<_>>() == ["0", "joint1", "-3", "3", "10", "100"]
    ));
    assert!(
        text.contains("  link3: link3, tool"),
        "the fixed tool link is a frame of link3: {text}"
    );

    let out = strata_on("planar3", &["model", "info", "--json"])
        .output()
        .unwrap();
    let info: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["bodies"][2]["frames"], json!(["link3", "tool"]));
    assert_eq!(info["bodies"][2]["parent"], "link2");
    assert_eq!(info["bodies"][2]["depth"], 2);
    assert_eq!(info["world_frames"], json!(["base"]));
}

// ------------------------------------------------------------------ eval

#[test]
fn eval_on_planar3_matches_strata_model_computed_directly() {
    let (q, v, a) = ([0.3, -0.7, 1.1], [0.5, -0.2, 0.9], [1.5, 0.4, -2.0]);
    let input = json!({"samples": [{"joints": {
        "joint1": {"q": q[0], "v": v[0], "a": a[0]},
        "joint2": {"q": q[1], "v": v[1], "a": a[1]},
        "joint3": {"q": q[2], "v": v[2], "a": a[2]},
    }}]});
    let out = eval_ok("planar3", false, &input);
    assert_eq!(out["dof_names"], json!(["joint1", "joint2", "joint3"]));
    let s = &out["samples"][0];

    let m = model("planar3", false);
    let mut d = Data::new(&m);
    assert_close(&floats(&s["tau"]), rnea(&m, &mut d, &q, &v, &a), "tau");
    assert_close(
        &floats(&s["nonlinear_effects"]),
        nonlinear_effects(&m, &mut d, &q, &v),
        "nonlinear_effects",
    );
    assert_close(
        &floats(&s["gravity"]),
        gravity_torques(&m, &mut d, &q),
        "gravity",
    );
    crba(&m, &mut d, &q);
    for (r, row) in matrix(&s["mass_matrix"]).iter().enumerate() {
        let want: Vec<f64> = (0..3).map(|c| d.mass_matrix[c * 3 + r]).collect();
        assert_close(row, &want, "mass_matrix row");
    }
    assert_close(
        &floats(&s["com"]),
        &center_of_mass(&m, &mut d, &q, None).0,
        "com",
    );
}

#[test]
fn eval_treats_absent_joints_and_values_as_zero() {
    let m = model("planar3", false);
    let mut d = Data::new(&m);
    let out = eval_ok(
        "planar3",
        false,
        &json!({"samples": [{}, {"joints": {"joint2": {"v": 1.0}}}]}),
    );
    let zero = [0.0; 3];
    assert_close(
        &floats(&out["samples"][0]["tau"]),
        gravity_torques(&m, &mut d, &zero),
        "tau at rest",
    );
    let v = [0.0, 1.0, 0.0];
    assert_close(
        &floats(&out["samples"][1]["tau"]),
        rnea(&m, &mut d, &zero, &v, &zero),
        "tau with v only",
    );
}

#[test]
fn eval_frame_jacobian_is_world_aligned_at_the_frame_origin() {
    // At q = 0 planar3 lies along +x with the tool at x = 2.4; every joint
    // turns about +y, so the tool's origin moves along -z by the lever arm.
    let out = eval_ok("planar3", false, &json!({"samples": [{}]}));
    let tool = &out["samples"][0]["frames"]["tool"];
    assert_close(
        &floats(&tool["position"]),
        &[2.4, 0.0, 0.0],
        "tool position",
    );
    let j = matrix(&tool["jacobian"]);
    assert_eq!((j.len(), j[0].len()), (6, 3));
    assert_close(&j[2], &[-2.4, -1.4, -0.6], "linear z row");
    assert_close(&j[4], &[1.0, 1.0, 1.0], "angular y row");
    for r in [0, 1, 3, 5] {
        assert_close(&j[r], &[0.0; 3], "other rows");
    }
    assert_eq!(matrix(&out["samples"][0]["com_jacobian"]).len(), 3);
}

#[test]
fn eval_on_floating_jvrc1_uses_the_base_entry() {
    let (c, s) = ((0.3f64 / 2.0).cos(), (0.3f64 / 2.0).sin());
    let input = json!({"samples": [{
        "base": {"position": [0.1, -0.2, 0.85], "orientation_xyzw": [0.0, 0.0, s, c],
                 "linear_velocity": [0.2, 0.0, -0.1], "angular_velocity": [0.0, 0.3, 0.1],
                 "linear_acceleration": [0.0, 0.1, 0.0], "angular_acceleration": [0.5, 0.0, 0.0]},
        "joints": {"R_KNEE": {"q": 0.6, "v": -0.4, "a": 1.0}, "L_SHOULDER_P": {"q": -0.3}},
    }]});
    let out = eval_ok("jvrc1", true, &input);
    let m = model("jvrc1", true);
    assert_eq!(out["dof_names"], json!(m.dof_names));
    let base_names = json!([
        "base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz"
    ]);
    assert_eq!(
        out["dof_names"].as_array().unwrap()[..6],
        base_names.as_array().unwrap()[..]
    );

    let mut q = m.neutral();
    q[..7].copy_from_slice(&[0.1, -0.2, 0.85, 0.0, 0.0, s, c]);
    let mut v = vec![0.0; m.nv];
    v[..6].copy_from_slice(&[0.2, 0.0, -0.1, 0.0, 0.3, 0.1]);
    let mut a = vec![0.0; m.nv];
    a[..6].copy_from_slice(&[0.0, 0.1, 0.0, 0.5, 0.0, 0.0]);
    let knee = m.joint_body("R_KNEE").map(|b| &m.bodies[b.0]).unwrap();
    q[knee.idx_q] = 0.6;
    v[knee.idx_v] = -0.4;
    a[knee.idx_v] = 1.0;
    q[m.joint_body("L_SHOULDER_P")
        .map(|b| m.bodies[b.0].idx_q)
        .unwrap()] = -0.3;
    let mut d = Data::new(&m);
    let sample = &out["samples"][0];
    assert_close(&floats(&sample["tau"]), rnea(&m, &mut d, &q, &v, &a), "tau");

    let base = &sample["frames"]["base_link"];
    assert_close(
        &floats(&base["position"]),
        &[0.1, -0.2, 0.85],
        "base position",
    );
    let rot = matrix(&base["rotation"]);
    let (cz, sz) = (0.3f64.cos(), 0.3f64.sin());
    assert_close(
        &rot.concat(),
        &[cz, -sz, 0.0, sz, cz, 0.0, 0.0, 0.0, 1.0],
        "base rotation (yaw 0.3)",
    );
    assert_eq!(matrix(&sample["mass_matrix"]).len(), 50);
    assert!(matrix(&sample["mass_matrix"]).iter().all(|r| r.len() == 50));
    let j = matrix(&sample["frames"]["R_ANKLE_P_S"]["jacobian"]);
    assert_eq!((j.len(), j[0].len()), (6, 50));
}

#[test]
fn eval_output_has_every_urdf_link_in_frames() {
    for (robot, floating) in [("jvrc1", true), ("xarm7", false), ("planar3", false)] {
        let out = eval_ok(robot, floating, &json!({"samples": [{}]}));
        let frames = out["samples"][0]["frames"].as_object().unwrap();
        let mut got: Vec<&String> = frames.keys().collect();
        let links = urdf_link_names(robot);
        let mut want: Vec<&String> = links.iter().collect();
        got.sort();
        want.sort();
        assert_eq!(got, want, "{robot}");
    }
}

#[test]
fn eval_normalizes_a_nearly_unit_quaternion() {
    let input = json!({"samples": [{"base": {"orientation_xyzw": [0.0, 0.0, 0.0, 1.0 + 5e-7]}}]});
    let out = eval_ok("planar3", true, &input);
    let rot = matrix(&out["samples"][0]["frames"]["base"]["rotation"]);
    assert_close(
        &rot.concat(),
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "identity",
    );
}

#[test]
fn eval_writes_the_output_file_when_given() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.json");
    let output = dir.path().join("out.json");
    std::fs::write(&input, r#"{"samples":[{"joints":{"joint1":{"q":0.2}}}]}"#).unwrap();
    let out = strata_on("planar3", &["model", "eval"])
        .arg("--input")
        .arg(&input)
        .arg("--output")
        .arg(&output)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
    let written: Value = serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
    assert_eq!(written["samples"].as_array().unwrap().len(), 1);
}

#[test]
fn eval_names_every_unknown_joint_and_exits_2() {
    let err = eval_err(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":{},"elbow":{"q":1}}},{"joints":{"wrist":{},"elbow":{}}}]}"#,
    );
    assert!(err.contains("'elbow' (samples 0, 1)"), "{err}");
    assert!(err.contains("'wrist' (sample 1)"), "{err}");
    assert!(!err.contains("joint1"), "{err}");
}

#[test]
fn eval_refuses_base_dof_names_as_joints() {
    eval_refuses(
        "planar3",
        true,
        r#"{"samples":[{"joints":{"base_x":{"q":1}}}]}"#,
        &["'base_x'"],
    );
}

#[test]
fn eval_rejects_malformed_json_with_exit_2() {
    let err = eval_err(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":{"q":0.1}}"#,
    );
    assert!(err.contains("in.json"), "{err}");
    assert!(err.contains("line 1"), "{err}");
    eval_err("planar3", false, "");
    eval_err("planar3", false, r#"{"samples":[]} trailing"#);
    eval_err(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":{"q":NaN}}}]}"#,
    );
}

#[test]
fn eval_rejects_an_out_of_range_number_naming_sample_and_field() {
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[{},{"joints":{"joint2":{"v":1e400}}}]}"#,
        &["samples[1].joints.joint2.v"],
    );
    eval_refuses(
        "planar3",
        true,
        r#"{"samples":[{"base":{"angular_velocity":[0,-1e999,0]}}]}"#,
        &["samples[0].base.angular_velocity"],
    );
}

#[test]
fn eval_rejects_a_wrong_length_array_naming_sample_and_field() {
    eval_refuses(
        "jvrc1",
        true,
        r#"{"samples":[{},{},{"base":{"position":[0,0]}}]}"#,
        &["samples[2].base.position"],
    );
    eval_refuses(
        "jvrc1",
        true,
        r#"{"samples":[{"base":{"orientation_xyzw":[0,0,0,1,0]}}]}"#,
        &["samples[0].base.orientation_xyzw"],
    );
}

#[test]
fn eval_rejects_a_non_unit_quaternion_naming_sample_and_field() {
    let err = eval_err(
        "jvrc1",
        true,
        r#"{"samples":[{"base":{"orientation_xyzw":[0,0,0,0.5]}}]}"#,
    );
    assert!(err.contains("samples[0].base.orientation_xyzw"), "{err}");
    assert!(err.contains("norm"), "{err}");
}

#[test]
fn eval_rejects_unknown_fields_naming_them() {
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":{"q":0,"qd":1}}}]}"#,
        &["samples[0].joints.joint1", "`qd`"],
    );
    eval_refuses(
        "jvrc1",
        true,
        r#"{"samples":[{"base":{"orientation_wxyz":[1,0,0,0]}}]}"#,
        &["samples[0].base", "`orientation_wxyz`"],
    );
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[],"robot":"planar3"}"#,
        &["`robot`"],
    );
}

#[test]
fn eval_rejects_a_joint_given_twice_in_one_sample() {
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":{"q":1},"joint1":{"q":2}}}]}"#,
        &["samples[0].joints", "`joint1` is given twice"],
    );
}

#[test]
fn eval_explains_a_joint_given_as_a_bare_number() {
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[{"joints":{"joint1":0.5}}]}"#,
        &["samples[0].joints.joint1", "expected a joint object"],
    );
}

#[test]
fn eval_rejects_a_base_for_a_fixed_base_robot() {
    eval_refuses(
        "planar3",
        false,
        r#"{"samples":[{"base":{"position":[0,0,1]}}]}"#,
        &["samples[0].base", "fixed base"],
    );
}

#[test]
fn eval_on_a_missing_input_file_exits_2() {
    let out = strata_on("planar3", &["model", "eval"])
        .args(["--input", "no/such/input.json"])
        .output()
        .unwrap();
    let err = assert_bad_input(&out);
    assert!(err.contains("no/such/input.json"), "{err}");
}

// ------------------------------------------------------------------ common

#[test]
fn a_missing_urdf_exits_2_naming_the_path() {
    let runs: [&[&str]; 3] = [
        &["model", "info", "--urdf", "no/such/robot.urdf"],
        &[
            "model",
            "eval",
            "--urdf",
            "no/such/robot.urdf",
            "--input",
            "in.json",
        ],
        &["bench", "--urdf", "no/such/robot.urdf", "--samples", "1"],
    ];
    for args in runs {
        let err = assert_bad_input(&strata().args(args).output().unwrap());
        assert!(err.contains("no/such/robot.urdf"), "{args:?}: {err}");
    }
}

#[test]
fn a_file_that_is_not_urdf_exits_2() {
    let err = assert_bad_input(
        &strata()
            .args(["model", "info", "--urdf", "Cargo.toml"])
            .output()
            .unwrap(),
    );
    assert!(err.contains("Cargo.toml"), "{err}");
}

#[test]
fn bad_arguments_exit_2() {
    let runs: [&[&str]; 3] = [
        &["model", "info"],
        &["bench", "--samples", "0"],
        &["no-such-command"],
    ];
    for args in runs {
        let out = strata().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

// ------------------------------------------------------------------ bench

const KERNELS: [&str; 6] = [
    "forward_kinematics",
    "jacobians",
    "crba",
    "rnea",
    "forward_dynamics",
    "com_jacobian",
];

#[test]
fn bench_json_has_the_six_kernels_with_positive_medians() {
    let report = json_report(&mut strata_on(
        "xarm7",
        &["bench", "--json", "--samples", "3"],
    ));
    let top: Vec<&String> = report.as_object().unwrap().keys().collect();
    assert_eq!(top, ["kernels", "nv"]);
    assert_eq!(report["nv"], 7);
    let kernels = report["kernels"].as_object().unwrap();
    let mut names: Vec<&str> = kernels.keys().map(String::as_str).collect();
    names.sort();
    let mut want = KERNELS;
    want.sort();
    assert_eq!(names, want);
    for (name, t) in kernels {
        let keys: Vec<&String> = t.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["median_ns", "p99_ns"], "{name}");
        let (median, p99) = (
            t["median_ns"].as_f64().unwrap(),
            t["p99_ns"].as_f64().unwrap(),
        );
        assert!(
            median > 0.0 && p99 >= median,
            "{name}: median {median}, p99 {p99}"
        );
    }
}

#[test]
fn bench_defaults_to_floating_jvrc1_in_the_repository() {
    let report = json_report(strata().args(["bench", "--json", "--samples", "2"]));
    assert_eq!(report["nv"], 50);
}

#[test]
fn bench_without_urdf_outside_the_repository_explains_the_default() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_strata"))
        .current_dir(dir.path())
        .args(["bench", "--samples", "1"])
        .output()
        .unwrap();
    let err = assert_bad_input(&out);
    assert!(
        err.contains("robots/jvrc1/jvrc1.urdf") && err.contains("--urdf"),
        "{err}"
    );
}

#[test]
fn bench_prints_a_table_of_the_kernels() {
    let text = text_report(&mut strata_on("planar3", &["bench", "--samples", "2"]));
    assert!(
        text.contains("median ns") && text.contains("p99 ns"),
        "{text}"
    );
    for k in KERNELS {
        assert!(
            text.lines().any(|l| l.starts_with(k)),
            "{k} missing: {text}"
        );
    }
}

#[test]
fn bench_cycle_adds_the_reference_control_cycle_with_its_breakdown() {
    let report = json_report(strata().args(["bench", "--cycle", "--json", "--samples", "2"]));
    let cycle = &report["control_cycle"];
    assert!(cycle["median_ns"].as_f64().unwrap() > 0.0);
    assert!(cycle["p99_ns"].as_f64().is_some());
    for part in ["dynamics", "hierarchy"] {
        assert!(
            cycle["breakdown"][part]["median_ns"].as_f64().is_some(),
            "{part}"
        );
    }
}

#[test]
fn bench_cycle_on_a_robot_without_collision_model_is_a_clear_error() {
    let out = strata_on(
        "planar3",
        &["bench", "--cycle", "--samples", "2", "--floating"],
    )
    .output()
    .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("collision.json"));
}
