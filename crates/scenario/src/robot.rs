//! A robot folder (JVRC-1 by default) and its behaviour library, loaded
//! from `robots/`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_behaviours::{
    behaviour_path, build_controller, library_dir, read_behaviour, read_library,
};
use strata_control::Controller;
use strata_model::robot::urdf_path;
use strata_model::{LoadedRobot, Model, RobotCollision};
use strata_schemas::BehaviourSpec;
use strata_sim::ForceSensor;

use crate::error::ScenarioError;

/// The robot scenarios run by default: its folder name in `robots/`.
pub const ROBOT: &str = "jvrc1";

/// The robot's model (floating base unless its `robot.json` welds it) and
/// collision description.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The kinematic and dynamic model.
    pub model: Arc<Model>,
    /// Capsules, soles, self-collision pairs and the standing posture.
    pub collision: RobotCollision,
    /// `robots/<robot>/`.
    pub dir: PathBuf,
    /// Its force-torque sensors (`sensors.json`; none without the file).
    pub force_sensors: Vec<ForceSensor>,
}

/// `robots/<robot>/sensors.json`: the robot's force-torque sensors, each a
/// name (how the robot state names its wrench) and the frame it is
/// mounted at (the wrench is reduced to that frame's origin, world axes).
/// The soles' wrenches are the collision file's soles and need no entry.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsFile {
    force_sensors: Vec<ForceSensor>,
}

impl Robot {
    /// Loads `robots_dir/jvrc1/jvrc1.urdf` and `collision.json`, which must
    /// exist: the scenarios need its soles, which the URDF's `<collision>`
    /// elements do not give.
    pub fn load(robots_dir: &Path) -> Result<Robot, ScenarioError> {
        Robot::open(&robots_dir.join(ROBOT))
    }

    /// Loads the robot of folder `dir` (`<dir>/<folder name>.urdf` and
    /// `collision.json`, which must exist).
    pub fn open(dir: &Path) -> Result<Robot, ScenarioError> {
        let id = dir.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let LoadedRobot {
            model, collision, ..
        } = LoadedRobot::with_collision_file(urdf_path(dir, id), &dir.join("collision.json"))?;
        let force_sensors = read_sensors(&dir.join("sensors.json"))?;
        let dir = dir.to_path_buf();
        Ok(Robot {
            model: Arc::new(model),
            collision,
            dir,
            force_sensors,
        })
    }

    /// The path of the force sensors file.
    pub fn sensors_path(&self) -> PathBuf {
        self.dir.join("sensors.json")
    }

    /// The folder of the shipped behaviours.
    pub fn behaviours_dir(&self) -> PathBuf {
        library_dir(&self.dir)
    }

    /// Reads and parses `behaviours/<name>.json`.
    pub fn behaviour(&self, name: &str) -> Result<BehaviourSpec, ScenarioError> {
        Ok(read_behaviour(&behaviour_path(&self.dir, name))?)
    }

    /// Whether the robot has `behaviours/<name>.json`.
    pub fn has_behaviour(&self, name: &str) -> bool {
        behaviour_path(&self.dir, name).is_file()
    }

    /// Reads and parses `behaviours/<name>.json` when the file exists.
    pub fn optional_behaviour(&self, name: &str) -> Result<Option<BehaviourSpec>, ScenarioError> {
        if self.has_behaviour(name) {
            self.behaviour(name).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Every `behaviours/*.json`, sorted by file name.
    pub fn behaviours(&self) -> Result<Vec<(PathBuf, BehaviourSpec)>, ScenarioError> {
        Ok(read_library(&self.behaviours_dir())?)
    }

    /// Builds the controller of a behaviour, with its world obstacles set.
    pub fn controller(&self, behaviour: &BehaviourSpec) -> Result<Controller, ScenarioError> {
        build_controller(&self.model, Some(&self.collision), behaviour).map_err(|e| {
            ScenarioError::Behaviour {
                path: behaviour_path(&self.dir, &behaviour.name),
                message: e.to_string(),
            }
        })
    }
}

/// The force sensors of `path`, none when the file does not exist.
fn read_sensors(path: &Path) -> Result<Vec<ForceSensor>, ScenarioError> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let error = |message: String| ScenarioError::Sensors {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| error(e.to_string()))?;
    let file: SensorsFile = serde_json::from_str(&text).map_err(|e| error(e.to_string()))?;
    Ok(file.force_sensors)
}
