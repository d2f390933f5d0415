//! A robot folder (JVRC-1 by default) and its behaviour library, loaded
//! from `robots/`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_behaviours::{
    behaviour_path, build_controller, library_dir, read_behaviour, read_library,
};
use strata_control::Controller;
use strata_model::robot::urdf_path;
use strata_model::{LoadedRobot, Model, RobotCollision, RobotSensors};
use strata_schemas::BehaviourSpec;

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
    pub sensors: RobotSensors,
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
        let sensors = RobotSensors::in_dir(dir)?;
        let dir = dir.to_path_buf();
        Ok(Robot {
            model: Arc::new(model),
            collision,
            dir,
            sensors,
        })
    }

    /// The path of the force sensors file.
    pub fn sensors_path(&self) -> PathBuf {
        self.dir.join(strata_model::robot::SENSORS_FILE)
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
