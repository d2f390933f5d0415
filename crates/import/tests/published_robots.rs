//! Robots that Strata does not ship, imported as published: two humanoids
//! (PAL Robotics' Talos, Unitree's G1) and two arms (Franka Emika's Panda,
//! UFACTORY's xArm 7, the URDF shipped in `robots/xarm7/` with the meshes
//! of the same package). Each import must find the feet and hands, stand
//! with its soles within 1 mm of the ground and its centre of mass over the
//! support polygon (placed as the simulator places it), and write behaviours
//! that build into controllers.
//!
//! They come from the PyPI package `example-robot-data==6.0.0` (a 131 MB
//! wheel, fetched once per machine into the robot cache by `common`, of
//! which only these robots' folders are unpacked). Licences, as that
//! package's README of each robot states them; none of their files is
//! committed here:
//! - `talos_data` (Talos): Apache-2.0, upstream
//!   <https://github.com/pal-robotics/talos_robot>;
//! - `g1_description` (Unitree G1, 29 DoF rev 1.0): BSD-3-Clause, upstream
//!   <https://github.com/unitreerobotics/unitree_ros>;
//! - `panda_description` (Franka Emika Panda): Apache-2.0, upstream
//!   <https://github.com/frankaemika/franka_ros>;
//! - `xarm_description` (UFACTORY xArm 7): BSD-3-Clause (see `robots/xarm7/README.md`).
//!
//! example-robot-data itself is BSD-2-Clause (LAAS-CNRS, University of
//! Edinburgh, INRIA).

mod common;

use std::path::Path;

use strata_import::{ImportOptions, ImportReport, import};
use strata_model::PackagePath;
use strata_testkit::published;

/// Imports `urdf` (relative to example-robot-data's robots folder, which
/// must hold `robot`) into `out` as `id` (default: from the file name);
/// `None` when the package cannot be fetched.
fn import_named(robot: &str, urdf: &str, id: &str, out: &Path) -> Option<ImportReport> {
    let robots = published::example_robot_data(&[robot])?;
    let opts = ImportOptions {
        urdf: robots.join(urdf),
        id: (!id.is_empty()).then(|| id.to_string()),
        out: out.to_path_buf(),
        ..ImportOptions::default()
    };
    let t = std::time::Instant::now();
    let report = import(&opts).unwrap_or_else(|e| panic!("{e}"));
    println!("{report}  imported in {:.2} s", t.elapsed().as_secs_f64());
    Some(report)
}

/// A humanoid's import: two feet and two hands on the expected links,
/// standing, behaviours building.
fn check_humanoid(out: &Path, report: &ImportReport, feet: [&str; 2], hands: [&str; 2]) {
    assert!(!report.fixed_base);
    assert_eq!(report.feet, Some(feet.map(String::from)));
    assert_eq!(report.hands, hands.map(String::from));
    assert_eq!(
        common::build_behaviours(out, &report.id),
        ["reach", "stand"]
    );
    common::assert_stands(out, &report.id);
    assert!(report.self_collision_pairs > 0 && report.capsules > 10);
}

/// Imports the humanoid `(package folder, URDF, id)` into a temporary
/// folder and checks it ([`check_humanoid`]); `None` when the package
/// cannot be fetched.
fn humanoid(
    (robot, urdf, id): (&str, &str, &str),
    feet: [&str; 2],
    hands: [&str; 2],
) -> Option<ImportReport> {
    let out = tempfile::tempdir().unwrap();
    let report = import_named(robot, urdf, id, out.path())?;
    check_humanoid(out.path(), &report, feet, hands);
    Some(report)
}

/// Talos as published: its sensor frames are point masses (a mass and a
/// zero rotational inertia, welded to a moving body), which the model
/// accepts.
#[test]
fn talos_imports_and_stands() {
    let Some(report) = humanoid(
        (
            "talos_data",
            "talos_data/robots/talos_reduced.urdf",
            "talos",
        ),
        ["leg_left_6_link", "leg_right_6_link"],
        ["arm_left_7_link", "arm_right_7_link"],
    ) else {
        return;
    };
    assert_eq!(report.head.as_deref(), Some("head_2_link"));
    assert_eq!(report.torso.as_deref(), Some("torso_2_link"));
}

#[test]
fn g1_imports_and_stands() {
    let Some(report) = humanoid(
        (
            "g1_description",
            "g1_description/urdf/g1_29dof_rev_1_0.urdf",
            "",
        ),
        ["left_ankle_roll_link", "right_ankle_roll_link"],
        ["left_wrist_yaw_link", "right_wrist_yaw_link"],
    ) else {
        return;
    };
    // G1's head is a link fixed to the torso.
    assert_eq!(report.head.as_deref(), Some("head_link"));
}

/// An arm: no legs, so a fixed base without being told; one hand; no
/// supports or balance in its behaviours.
fn check_arm(out: &Path, report: &ImportReport, hand: &str) {
    assert!(report.fixed_base);
    assert_eq!(report.feet, None);
    assert_eq!(report.hands, [hand]);
    assert_eq!(report.hand_primitives, ["hand"]);
    let dir = out.join(&report.id);
    assert_eq!(
        std::fs::read_to_string(dir.join("robot.json")).unwrap(),
        "{\n  \"base\": \"fixed\"\n}\n"
    );
    for name in ["stand", "reach"] {
        let text = std::fs::read_to_string(dir.join(format!("behaviours/{name}.json"))).unwrap();
        for absent in ["\"foot\"", "\"center_of_mass\"", "\"balance\""] {
            assert!(!text.contains(absent), "{name} has {absent}");
        }
    }
    assert_eq!(
        common::build_behaviours(out, &report.id),
        ["reach", "stand"]
    );
    let robot = strata_model::LoadedRobot::load(&dir, &report.id).unwrap();
    assert!(!robot.model.is_floating());
    assert_eq!(robot.model.nv, report.nv);
}

#[test]
fn panda_imports_as_a_fixed_base_arm() {
    let out = tempfile::tempdir().unwrap();
    let Some(report) = import_named(
        "panda_description",
        "panda_description/urdf/panda.urdf",
        "",
        out.path(),
    ) else {
        return;
    };
    check_arm(out.path(), &report, "panda_link7");
    assert_eq!(report.nv, 9);
}

#[test]
fn the_shipped_xarm7_imports_as_a_fixed_base_arm() {
    let out = tempfile::tempdir().unwrap();
    let Some(robots) = published::example_robot_data(&["xarm_description"]) else {
        return;
    };
    // The shipped URDF, its meshes found through the package path.
    let opts = ImportOptions {
        urdf: common::robots().join("xarm7/xarm7.urdf"),
        out: out.path().to_path_buf(),
        fixed_base: true,
        package_path: PackagePath::new().with(robots.join("../..")),
        ..ImportOptions::default()
    };
    let report = import(&opts).unwrap_or_else(|e| panic!("{e}"));
    println!("{report}");
    check_arm(out.path(), &report, "link7");
    assert_eq!(report.nv, 7);
}
