//! Where the CLI finds robots (issue 12): the shipped robots from any
//! folder, `--robots` and `STRATA_ROBOTS` folders, a robot folder given by
//! path, and an unknown id named with the folders searched and the robots
//! found.
mod cli_support;

use cli_support::{json_report, repo, strata};

/// Run from a folder with no `robots/` in it, and with an empty cache, so
/// that only the embedded robots can be found.
fn strata_elsewhere(dir: &std::path::Path) -> assert_cmd::Command {
    let mut cmd = strata();
    cmd.current_dir(dir)
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .env_remove("STRATA_ROBOTS");
    cmd
}

#[test]
fn sim_runs_the_shipped_jvrc1_from_a_folder_without_robots() {
    let dir = tempfile::tempdir().unwrap();
    let s = json_report(strata_elsewhere(dir.path()).args(["sim", "--seconds", "0.2", "--json"]));
    assert_eq!(s["fell"], false);
    // The shipped robots were written to the cache, once per content.
    let cached: Vec<_> = std::fs::read_dir(dir.path().join("cache/strata"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    assert!(cached[0].starts_with("robots-"), "{cached:?}");
    let again =
        json_report(strata_elsewhere(dir.path()).args(["sim", "--seconds", "0.2", "--json"]));
    assert_eq!(again["fell"], false);
    assert_eq!(
        std::fs::read_dir(dir.path().join("cache/strata"))
            .unwrap()
            .count(),
        1
    );
}

#[test]
fn an_unknown_robot_names_the_folders_searched_and_the_robots_found() {
    let dir = tempfile::tempdir().unwrap();
    let out = strata_elsewhere(dir.path())
        .args(["sim", "--robot", "nosuch", "--seconds", "0.1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unknown robot 'nosuch'"), "{err}");
    assert!(err.contains("nosuch/nosuch.urdf"), "{err}");
    assert!(
        err.contains("robots-"),
        "the shipped robots' folder is named: {err}"
    );
    assert!(err.contains("jvrc1"), "the robots found are listed: {err}");
}

#[test]
fn robots_folders_from_the_flag_the_variable_and_a_path_are_searched() {
    let dir = tempfile::tempdir().unwrap();
    let extra = dir.path().join("lab");
    let robot = extra.join("twin");
    std::fs::create_dir_all(&robot).unwrap();
    let src = repo().join("robots/jvrc1");
    std::fs::copy(src.join("jvrc1.urdf"), robot.join("twin.urdf")).unwrap();
    std::fs::copy(src.join("collision.json"), robot.join("collision.json")).unwrap();

    let by_flag = json_report(strata_elsewhere(dir.path()).args([
        "sim",
        "--robots",
        extra.to_str().unwrap(),
        "--robot",
        "twin",
        "--seconds",
        "0.1",
        "--json",
    ]));
    assert_eq!(by_flag["fell"], false);
    let by_variable = json_report(
        strata_elsewhere(dir.path())
            .env("STRATA_ROBOTS", &extra)
            .args(["sim", "--robot", "twin", "--seconds", "0.1", "--json"]),
    );
    assert_eq!(by_variable["fell"], false);
    let by_path = json_report(strata_elsewhere(dir.path()).args([
        "sim",
        "--robot",
        robot.to_str().unwrap(),
        "--seconds",
        "0.1",
        "--json",
    ]));
    assert_eq!(by_path["fell"], false);

    let out = strata_elsewhere(dir.path())
        .args([
            "sim",
            "--robot",
            extra.to_str().unwrap(),
            "--seconds",
            "0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a robot folder"), "{err}");
}
