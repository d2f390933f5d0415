//! `strata robot import` (issue 12): one command turns a published URDF
//! into a robot folder; a re-run changes nothing; the shipped xArm 7's
//! derived files are exactly what the command writes; bad input is a clear
//! error with exit status 2 and nothing written.
//!
//! The meshes come from the pinned PyPI package example-robot-data 6.0.0,
//! fetched once per machine (`strata_testkit::published`); a test that
//! needs them is skipped, saying why, only when the package index cannot be
//! reached.
mod cli_support;

use std::path::Path;

use cli_support::{repo, strata, text_report};
use strata_testkit::published;

/// The folder of example-robot-data's `share/` (what `package://` names
/// resolve under), with the xArm's meshes unpacked.
fn xarm_packages() -> Option<std::path::PathBuf> {
    published::example_robot_data(&["xarm_description"]).map(|robots| robots.join("../.."))
}

fn import_xarm7(out: &Path, packages: &Path) -> String {
    text_report(
        strata()
            .args([
                "robot",
                "import",
                "--urdf",
                "robots/xarm7/xarm7.urdf",
                "--out",
            ])
            .arg(out)
            .arg("--package-path")
            .arg(packages),
    )
}

#[test]
fn importing_the_xarm7_writes_the_shipped_folder_and_a_rerun_changes_nothing() {
    let Some(packages) = xarm_packages() else {
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let first = import_xarm7(out.path(), &packages);
    assert!(first.contains("robot 'xarm7' written"), "{first}");
    assert!(
        first.contains("base fixed, nv 7") && first.contains("hands: hand link7"),
        "{first}"
    );
    let written = out.path().join("xarm7");
    let shipped = repo().join("robots/xarm7");
    for file in [
        "xarm7.urdf",
        "robot.json",
        "collision.json",
        "behaviours/stand.json",
        "behaviours/reach.json",
    ] {
        assert_eq!(
            std::fs::read(written.join(file)).unwrap(),
            std::fs::read(shipped.join(file)).unwrap(),
            "{file} differs from the shipped one"
        );
    }
    assert_eq!(
        std::fs::read(written.join("README.md")).unwrap(),
        std::fs::read(shipped.join("IMPORT.md")).unwrap(),
        "the shipped IMPORT.md is the import's README"
    );
    let again = import_xarm7(out.path(), &packages);
    assert!(again.contains("robot 'xarm7' unchanged"), "{again}");
}

/// Runs `strata robot import ARGS...`, which must fail with exit status 2;
/// its stderr.
fn refused(args: &[&str]) -> String {
    let out = strata()
        .args(["robot", "import"])
        .args(args)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn bad_import_input_is_a_clear_error_and_writes_nothing() {
    let out = tempfile::tempdir().unwrap();
    let dir = out.path().to_str().unwrap();
    let err = refused(&["--urdf", "nosuch.urdf", "--out", dir]);
    assert!(err.contains("cannot read nosuch.urdf"), "{err}");
    let err = refused(&[
        "--urdf",
        "robots/jvrc1/jvrc1.urdf",
        "--feet",
        "a",
        "--out",
        dir,
    ]);
    assert!(err.contains("expected two link names"), "{err}");
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
    // A folder that is there and differs is never overwritten.
    std::fs::create_dir_all(out.path().join("xarm7")).unwrap();
    std::fs::write(out.path().join("xarm7/notes.txt"), b"mine").unwrap();
    if let Some(packages) = xarm_packages() {
        let packages = packages.to_str().unwrap();
        let err = refused(&[
            "--urdf",
            "robots/xarm7/xarm7.urdf",
            "--hands",
            "nosuch,link7",
            "--out",
            dir,
            "--package-path",
            packages,
        ]);
        assert!(err.contains("--hands names link 'nosuch'"), "{err}");
        let err = refused(&[
            "--urdf",
            "robots/xarm7/xarm7.urdf",
            "--out",
            dir,
            "--package-path",
            packages,
        ]);
        assert!(err.contains("already exists and differs"), "{err}");
        assert_eq!(
            std::fs::read(out.path().join("xarm7/notes.txt")).unwrap(),
            b"mine"
        );
    }
}
