//! The behaviour library on disk and the behaviour -> controller
//! conversion: files are read sorted, every failure names its file, and
//! every shipped behaviour builds its controller with its obstacles.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_behaviours::*;
use strata_model::{Model, RobotCollision};
use strata_schemas::{BehaviourSpec, code, from_json};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// JVRC-1 as the services load it (the test kit's loader).
fn jvrc1() -> (Arc<Model>, RobotCollision) {
    let (model, collision) = strata_testkit::jvrc1();
    (Arc::new(model), collision)
}

/// A robot folder whose library holds `files` (name, contents).
fn robot_dir(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(library_dir(dir.path())).unwrap();
    for (name, text) in files {
        std::fs::write(library_dir(dir.path()).join(name), text).unwrap();
    }
    dir
}

const MINIMAL: &str = r#"{"name":"NAME","levels":[{"name":"postures","category":"posture",
    "primitives":[{"name":"posture","kind":{"type":"joint_posture"}}]}]}"#;

fn minimal(name: &str) -> String {
    MINIMAL.replace("NAME", name)
}

#[test]
fn a_library_is_its_json_files_sorted_by_name() {
    let dir = robot_dir(&[
        ("b.json", &minimal("b")),
        ("a.json", &minimal("a")),
        ("notes.txt", "not a behaviour"),
    ]);
    let library = read_library(&library_dir(dir.path())).unwrap();
    let names: Vec<_> = library.iter().map(|(_, b)| b.name.as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    assert_eq!(library[0].0, behaviour_path(dir.path(), "a"));
    assert_eq!(
        library_files(&library_dir(dir.path())).unwrap(),
        [
            behaviour_path(dir.path(), "a"),
            behaviour_path(dir.path(), "b")
        ]
    );
}

#[test]
fn a_behaviour_that_does_not_parse_names_its_file_and_field() {
    let dir = robot_dir(&[("a.json", &minimal("a")), ("bad.json", r#"{"name":"bad"}"#)]);
    let path = behaviour_path(dir.path(), "bad");
    match read_library(&library_dir(dir.path())).unwrap_err() {
        LoadError::Parse { path: p, source } => {
            assert_eq!(p, path);
            assert_eq!(
                (source.code, source.path.as_str()),
                (code::MISSING_FIELD, "levels")
            );
        }
        e => panic!("{e}"),
    }
    let e = read_behaviour(&path).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("behaviour {}: ", path.display())),
        "{e}"
    );
}

#[test]
fn a_missing_file_or_folder_is_a_read_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = behaviour_path(dir.path(), "nothing");
    match read_behaviour(&missing).unwrap_err() {
        LoadError::Read { path, .. } => assert_eq!(path, missing),
        e => panic!("{e}"),
    }
    match read_library(&library_dir(dir.path())).unwrap_err() {
        LoadError::Read { path, .. } => assert_eq!(path, library_dir(dir.path())),
        e => panic!("{e}"),
    }
}

#[test]
fn every_shipped_behaviour_builds_its_controller_with_its_obstacles() {
    let (model, collision) = jvrc1();
    let library = read_library(&library_dir(&root().join("robots/jvrc1"))).unwrap();
    assert!(library.len() >= 4, "{library:?}");
    for (path, behaviour) in &library {
        let controller = build_controller(&model, Some(&collision), behaviour)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(
            controller.obstacles(),
            behaviour.obstacles().unwrap().as_slice(),
            "{}",
            path.display()
        );
        assert_eq!(
            controller.primitives().len(),
            behaviour
                .to_spec()
                .unwrap()
                .levels
                .iter()
                .map(|l| l.primitives.len())
                .sum::<usize>()
        );
    }
}

#[test]
fn a_refusal_of_the_controller_carries_the_json_path() {
    let (model, collision) = jvrc1();
    let behaviour: BehaviourSpec = from_json(
        r#"{"name":"reach","levels":[{"name":"tasks","category":"task","primitives":[
            {"name":"hand","kind":{"type":"position","frame":"no_such_link"}}]}]}"#,
    )
    .unwrap();
    let e = build_controller(&model, Some(&collision), &behaviour).unwrap_err();
    assert_eq!(
        (e.code, e.path.as_str()),
        (code::UNKNOWN_FRAME, "levels[0].primitives[0].kind.frame")
    );
    let too_many = format!(
        r#"{{"name":"walls","obstacles":[{}],"levels":[{{"name":"postures","category":"posture",
            "primitives":[{{"name":"posture","kind":{{"type":"joint_posture"}}}}]}}]}}"#,
        [r#"{"type":"sphere","center":[1,0,1],"radius":0.1}"#; 9].join(",")
    );
    // Refused while parsing now (issue 14, item 1), at the same path.
    let e = from_json::<BehaviourSpec>(&too_many).unwrap_err();
    assert_eq!((e.code, e.path.as_str()), (code::TOO_MANY, "obstacles"));
}
