//! Loading a robot as every Strata service does: `<robot_dir>/<id>.urdf`
//! built with a floating base ([`ModelBuilder::floating`]) unless the
//! folder's `robot.json` ([`RobotManifest`]) says `"base": "fixed"`, and its
//! collision description ([`RobotCollision::for_urdf_file`]:
//! `collision.json` beside the URDF, or else the URDF's own `<collision>`
//! elements). Every [`RobotLoadError`] names the file at fault.
//! A folder's `sensors.json` ([`RobotSensors`]) names its force-torque
//! sensors. [`LoadedRobot::with_collision_file`] reads a given JSON file instead,
//! with no fallback; [`load_model`] and [`load_collision`] are the two
//! halves, for a caller that can do without a collision model.
//!
//! ```no_run
//! let robot = strata_model::LoadedRobot::load("robots/jvrc1".as_ref(), "jvrc1")?;
//! assert_eq!(robot.model.nv, 50);
//! # Ok::<(), strata_model::RobotLoadError>(())
//! ```
//!
//! The collision description is not checked against the model here
//! ([`RobotCollision::validate`]): the simulator and the viewer check it
//! where they use it, and a caller that only needs part of it (a controller
//! driving an external robot) is not refused for the rest.

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::collision::{CollisionError, RobotCollision};
use crate::error::ModelError;
use crate::model::Model;
use crate::urdf::ModelBuilder;

/// A robot's model (floating base unless `robot.json` says fixed) and collision description, with the URDF
/// they came from.
#[derive(Clone, Debug)]
pub struct LoadedRobot {
    /// The kinematic and dynamic model, with a free-flyer root unless the
    /// robot's manifest welds its base.
    pub model: Model,
    /// Capsules, boxes, soles, self-collision pairs and the standing posture.
    pub collision: RobotCollision,
    /// The URDF file.
    pub urdf: PathBuf,
}

/// How a robot's base moves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Base {
    /// A free-flyer root: a humanoid (the default).
    #[default]
    Floating,
    /// The root link welded to the world: an arm on a table.
    Fixed,
}

/// `robot.json` of a robot folder: what the URDF does not say about how the
/// robot is used. Optional; without it the base is floating.
///
/// ```json
/// { "base": "fixed" }
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotManifest {
    /// Floating (default) or fixed base.
    #[serde(default)]
    pub base: Base,
}

/// The file name of [`RobotManifest`] in a robot folder.
pub const MANIFEST_FILE: &str = "robot.json";

impl RobotManifest {
    /// The manifest beside the URDF at `urdf` (its folder's `robot.json`),
    /// or the default when there is none.
    pub fn for_urdf(urdf: &Path) -> Result<RobotManifest, RobotLoadError> {
        let path = urdf.with_file_name(MANIFEST_FILE);
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(RobotManifest::default());
            }
            Err(e) => {
                return Err(RobotLoadError::Manifest {
                    path,
                    message: e.to_string(),
                });
            }
        };
        serde_json::from_str(&text).map_err(|e| RobotLoadError::Manifest {
            path,
            message: e.to_string(),
        })
    }
}

/// A force-torque sensor of the robot: its name (how the robot state names
/// its wrench, `ContactForceMsg::name` on the wire) and the URDF link
/// (frame) it is mounted at; its wrench is reduced to that frame's origin,
/// in world axes. The soles' wrenches need no entry: they are the collision
/// description's soles.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSensor {
    /// The sensor's name (`right_wrist`).
    pub name: String,
    /// The frame it is mounted at (`rhsensor`).
    pub frame: String,
}

/// `sensors.json` of a robot folder: its force-torque sensors. Optional;
/// without it the robot has none. Names are not checked against the model
/// here (the simulator checks the frames where it mounts them).
///
/// ```json
/// { "force_sensors": [{ "name": "right_wrist", "frame": "rhsensor" }] }
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSensors {
    /// The force-torque sensors.
    #[serde(default)]
    pub force_sensors: Vec<ForceSensor>,
}

/// The file name of [`RobotSensors`] in a robot folder.
pub const SENSORS_FILE: &str = "sensors.json";

impl RobotSensors {
    /// The sensors of the robot folder `robot_dir` (its `sensors.json`), or
    /// none when there is no such file.
    pub fn in_dir(robot_dir: &Path) -> Result<RobotSensors, RobotLoadError> {
        let path = robot_dir.join(SENSORS_FILE);
        let error = |message: String| RobotLoadError::Sensors {
            path: path.clone(),
            message,
        };
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(RobotSensors::default());
            }
            Err(e) => return Err(error(e.to_string())),
        };
        serde_json::from_str(&text).map_err(|e| error(e.to_string()))
    }

    /// The index of force sensor `name`.
    pub fn force_sensor_index(&self, name: &str) -> Option<usize> {
        self.force_sensors.iter().position(|s| s.name == name)
    }
}

/// Why a robot did not load; each variant names the file it read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotLoadError {
    /// `robot.json` could not be read or is not a [`RobotManifest`].
    #[error("robot manifest {path}: {message}")]
    Manifest {
        /// The `robot.json` file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The URDF did not build into a model.
    #[error("robot model {path}: {source}")]
    Model {
        /// The URDF file.
        path: PathBuf,
        /// Why.
        source: ModelError,
    },
    /// The collision description did not load.
    #[error("robot collision model {path}: {source}")]
    Collision {
        /// The file read: `collision.json`, or the URDF when there is none
        /// beside it.
        path: PathBuf,
        /// Why.
        source: CollisionError,
    },
    /// `sensors.json` could not be read or is not a [`RobotSensors`].
    #[error("robot sensors {path}: {message}")]
    Sensors {
        /// The `sensors.json` file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The collision description loaded but does not fit the model (a link
    /// it names is not in the URDF, no standing posture for this model).
    #[error("robot collision model beside {path}: {source}")]
    Mismatch {
        /// The URDF path.
        path: PathBuf,
        /// Why.
        source: CollisionError,
    },
}

impl RobotLoadError {
    /// The file at fault.
    pub fn path(&self) -> &Path {
        match self {
            RobotLoadError::Manifest { path, .. }
            | RobotLoadError::Sensors { path, .. }
            | RobotLoadError::Model { path, .. }
            | RobotLoadError::Collision { path, .. }
            | RobotLoadError::Mismatch { path, .. } => path,
        }
    }
}

impl LoadedRobot {
    /// Loads robot `id` of `robot_dir`: [`urdf_path`] and the collision
    /// description beside it ([`LoadedRobot::from_urdf`]).
    pub fn load(robot_dir: &Path, id: &str) -> Result<LoadedRobot, RobotLoadError> {
        LoadedRobot::from_urdf(urdf_path(robot_dir, id))
    }

    /// Loads the URDF at `urdf` ([`load_model`]) and its collision
    /// description ([`load_collision`]).
    pub fn from_urdf(urdf: impl Into<PathBuf>) -> Result<LoadedRobot, RobotLoadError> {
        let urdf = urdf.into();
        let model = load_model(&urdf)?;
        let collision = load_collision(&urdf)?;
        Ok(LoadedRobot {
            model,
            collision,
            urdf,
        })
    }

    /// Loads the URDF at `urdf` ([`load_model`]) and the collision
    /// description of the JSON file `collision_file`, which must exist (no
    /// fallback to the URDF's `<collision>` elements).
    pub fn with_collision_file(
        urdf: impl Into<PathBuf>,
        collision_file: &Path,
    ) -> Result<LoadedRobot, RobotLoadError> {
        let urdf = urdf.into();
        let model = load_model(&urdf)?;
        let collision = RobotCollision::from_json_file(collision_file).map_err(|source| {
            RobotLoadError::Collision {
                path: collision_file.to_path_buf(),
                source,
            }
        })?;
        Ok(LoadedRobot {
            model,
            collision,
            urdf,
        })
    }
}

/// `<robot_dir>/<id>.urdf`.
pub fn urdf_path(robot_dir: &Path, id: &str) -> PathBuf {
    robot_dir.join(format!("{id}.urdf"))
}

/// The model of the URDF at `urdf`, with a floating base unless the
/// folder's [`RobotManifest`] says the base is fixed.
pub fn load_model(urdf: &Path) -> Result<Model, RobotLoadError> {
    let manifest = RobotManifest::for_urdf(urdf)?;
    ModelBuilder::new()
        .floating(manifest.base == Base::Floating)
        .build_from_file(urdf)
        .map_err(|source| RobotLoadError::Model {
            path: urdf.to_path_buf(),
            source,
        })
}

/// The collision description of the URDF at `urdf`
/// ([`RobotCollision::for_urdf_file`]); the error names the file read.
pub fn load_collision(urdf: &Path) -> Result<RobotCollision, RobotLoadError> {
    let (path, collision) = RobotCollision::read_for_urdf(urdf);
    collision.map_err(|source| RobotLoadError::Collision { path, source })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot folder holding a copy of the shipped xArm 7 as `arm.urdf`.
    fn arm_folder(manifest: Option<&str>) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let src =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/xarm7/xarm7.urdf");
        std::fs::copy(src, dir.path().join("arm.urdf")).unwrap();
        if let Some(text) = manifest {
            std::fs::write(dir.path().join(MANIFEST_FILE), text).unwrap();
        }
        dir
    }

    #[test]
    fn a_fixed_base_manifest_welds_the_base_and_none_means_floating() {
        let floating = arm_folder(None);
        let fixed = arm_folder(Some(r#"{"base": "fixed"}"#));
        let explicit = arm_folder(Some(r#"{"base": "floating"}"#));
        let nv = |d: &tempfile::TempDir| load_model(&d.path().join("arm.urdf")).unwrap().nv;
        assert_eq!(nv(&floating), 7 + 6);
        assert_eq!(nv(&fixed), 7);
        assert_eq!(nv(&explicit), 7 + 6);
    }

    #[test]
    fn a_bad_manifest_is_an_error_naming_the_file() {
        for text in [r#"{"base": "welded"}"#, r#"{"bse": "fixed"}"#, "{"] {
            let dir = arm_folder(Some(text));
            let err = load_model(&dir.path().join("arm.urdf")).unwrap_err();
            assert!(matches!(err, RobotLoadError::Manifest { .. }), "{err}");
            assert_eq!(err.path(), dir.path().join(MANIFEST_FILE));
            assert!(err.to_string().contains("robot.json"), "{err}");
        }
    }
}
