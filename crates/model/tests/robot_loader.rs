//! The robot loader (`strata_model::robot`): what it loads from `robots/`,
//! and that each of its errors names the file at fault.

mod common;

use std::path::Path;

use common::assert_matches;

use strata_model::robot::{load_collision, load_model};
use strata_model::{CollisionError, LoadedRobot, ModelError, RobotCollision, RobotLoadError};

/// A copy of `robots/jvrc1/jvrc1.urdf` in a fresh folder, with
/// `collision` (if any) as its `collision.json`.
fn jvrc1_folder(collision: Option<&str>) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(common::robot_path("jvrc1"), dir.path().join("jvrc1.urdf")).unwrap();
    if let Some(text) = collision {
        std::fs::write(dir.path().join("collision.json"), text).unwrap();
    }
    dir
}

/// `err` is about `file`, and its message says so.
fn assert_names(err: &RobotLoadError, file: &Path) {
    assert_eq!(err.path(), file, "{err:?}");
    assert!(
        err.to_string().contains(&file.display().to_string()),
        "{err}"
    );
}

/// The error of loading `name` from `dir`, which must name `file` there.
fn load_error(dir: &Path, name: &str, file: &str) -> RobotLoadError {
    let err = LoadedRobot::load(dir, name).unwrap_err();
    assert_names(&err, &dir.join(file));
    err
}

#[test]
fn load_gives_jvrc1_with_a_floating_base_and_its_collision_json() {
    let dir = common::repo_root().join("robots/jvrc1");
    let robot = LoadedRobot::load(&dir, "jvrc1").unwrap();
    assert!(robot.model.is_floating());
    assert_eq!((robot.model.nq, robot.model.nv), (51, 50));
    assert_eq!(robot.urdf, dir.join("jvrc1.urdf"));
    let json = RobotCollision::from_json_file(dir.join("collision.json")).unwrap();
    assert_eq!(robot.collision, json);
    assert!(!robot.collision.soles.is_empty());
    robot.collision.validate(&robot.model).unwrap();
}

#[test]
fn without_collision_json_the_urdf_collision_elements_are_used() {
    let dir = jvrc1_folder(None);
    let robot = LoadedRobot::load(dir.path(), "jvrc1").unwrap();
    let urdf_text = std::fs::read_to_string(dir.path().join("jvrc1.urdf")).unwrap();
    assert_eq!(
        robot.collision,
        RobotCollision::from_urdf_str(&urdf_text).unwrap()
    );
    assert!(robot.collision.soles.is_empty());
}

#[test]
fn a_missing_urdf_is_a_model_error_naming_the_urdf() {
    let dir = tempfile::tempdir().unwrap();
    assert_matches!(
        &load_error(dir.path(), "nobody", "nobody.urdf"),
        RobotLoadError::Model {
            source: ModelError::Io { .. },
            ..
        }
    );
}

#[test]
fn a_broken_collision_json_is_a_collision_error_naming_that_file() {
    let dir = jvrc1_folder(Some("{ \"robot\": \"jvrc1\", \"capsules\": [ }"));
    let err = load_error(dir.path(), "jvrc1", "collision.json");
    assert_matches!(
        &err,
        RobotLoadError::Collision {
            source: CollisionError::Json { .. },
            ..
        }
    );
    assert_eq!(load_collision(&dir.path().join("jvrc1.urdf")), Err(err));
}

#[test]
fn the_model_loads_on_its_own_when_the_collision_json_is_broken() {
    let dir = jvrc1_folder(Some("not json"));
    let model = load_model(&dir.path().join("jvrc1.urdf")).unwrap();
    assert_eq!(model.nv, 50);
}

#[test]
fn collision_geometry_on_an_unknown_link_loads_unvalidated() {
    let dir = jvrc1_folder(Some(
        r#"{ "robot": "jvrc1", "capsules": [ { "name": "c", "link": "NO_SUCH_LINK", "a": [0, 0, 0], "b": [0, 0, 0.1], "radius": 0.05 } ] }"#,
    ));
    let robot = LoadedRobot::load(dir.path(), "jvrc1").unwrap();
    assert!(matches!(
        robot.collision.validate(&robot.model),
        Err(CollisionError::UnknownLink { .. })
    ));
}

#[test]
fn with_collision_file_refuses_a_missing_file_and_names_it() {
    let dir = jvrc1_folder(None);
    let json = dir.path().join("collision.json");
    let err = LoadedRobot::with_collision_file(dir.path().join("jvrc1.urdf"), &json).unwrap_err();
    assert_matches!(
        &err,
        RobotLoadError::Collision {
            source: CollisionError::Io { .. },
            ..
        }
    );
    assert_names(&err, &json);
}

#[test]
fn with_collision_file_reads_the_file_given() {
    let robots = common::repo_root().join("robots/jvrc1");
    let robot =
        LoadedRobot::with_collision_file(robots.join("jvrc1.urdf"), &robots.join("collision.json"))
            .unwrap();
    assert_eq!(
        robot.collision,
        LoadedRobot::load(&robots, "jvrc1").unwrap().collision
    );
}

/// `sensors.json` names JVRC-1's wrist force sensors, each at a frame of
/// the model; a folder without the file has no sensor; a malformed file is
/// an error naming it.
#[test]
fn sensors_json_names_force_sensors_at_frames_of_the_model() {
    use strata_model::RobotSensors;
    let dir = common::repo_root().join("robots/jvrc1");
    let robot = LoadedRobot::load(&dir, "jvrc1").unwrap();
    let sensors = RobotSensors::in_dir(&dir).unwrap();
    assert_eq!(sensors.force_sensor_index("right_wrist"), Some(0));
    for s in &sensors.force_sensors {
        assert!(robot.model.frame_id(&s.frame).is_some(), "{s:?}");
    }
    let empty = jvrc1_folder(None);
    assert_eq!(
        RobotSensors::in_dir(empty.path()).unwrap(),
        RobotSensors::default()
    );
    std::fs::write(
        empty.path().join("sensors.json"),
        r#"{"force_sensors": [{"name": "wrist"}]}"#,
    )
    .unwrap();
    let err = RobotSensors::in_dir(empty.path()).unwrap_err();
    assert_names(&err, &empty.path().join("sensors.json"));
    assert!(err.to_string().contains("frame"), "{err}");
}
