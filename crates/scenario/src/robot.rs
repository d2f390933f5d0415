//! JVRC-1 and its behaviour library, loaded from `robots/`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use strata_control::Controller;
use strata_model::robot::urdf_path;
use strata_model::{LoadedRobot, Model, RobotCollision};
use strata_schemas::BehaviourSpec;

use crate::error::ScenarioError;

/// The robot every scenario runs: its folder name in `robots/`.
pub const ROBOT: &str = "jvrc1";

/// The robot's model (floating base) and collision description.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The kinematic and dynamic model.
    pub model: Arc<Model>,
    /// Capsules, soles, self-collision pairs and the standing posture.
    pub collision: RobotCollision,
    /// `robots/<robot>/`.
    pub dir: PathBuf,
}

impl Robot {
    /// Loads `robots_dir/jvrc1/jvrc1.urdf` and `collision.json`, which must
    /// exist: the scenarios need its soles, which the URDF's `<collision>`
    /// elements do not give.
    pub fn load(robots_dir: &Path) -> Result<Robot, ScenarioError> {
        let dir = robots_dir.join(ROBOT);
        let LoadedRobot {
            model, collision, ..
        } = LoadedRobot::with_collision_file(urdf_path(&dir, ROBOT), &dir.join("collision.json"))?;
        Ok(Robot {
            model: Arc::new(model),
            collision,
            dir,
        })
    }

    /// The folder of the shipped behaviours.
    pub fn behaviours_dir(&self) -> PathBuf {
        self.dir.join("behaviours")
    }

    /// Reads and parses `behaviours/<name>.json`.
    pub fn behaviour(&self, name: &str) -> Result<BehaviourSpec, ScenarioError> {
        read_behaviour(&self.behaviours_dir().join(format!("{name}.json")))
    }

    /// Every `behaviours/*.json`, sorted by file name.
    pub fn behaviours(&self) -> Result<Vec<(PathBuf, BehaviourSpec)>, ScenarioError> {
        let dir = self.behaviours_dir();
        let entries = std::fs::read_dir(&dir).map_err(|source| ScenarioError::Io {
            path: dir.clone(),
            source,
        })?;
        let mut paths = Vec::new();
        for entry in entries {
            let path = entry
                .map_err(|source| ScenarioError::Io {
                    path: dir.clone(),
                    source,
                })?
                .path();
            if path.extension().is_some_and(|e| e == "json") {
                paths.push(path);
            }
        }
        paths.sort();
        paths
            .into_iter()
            .map(|p| read_behaviour(&p).map(|b| (p, b)))
            .collect()
    }

    /// Builds the controller of a behaviour, with its world obstacles set.
    pub fn controller(&self, behaviour: &BehaviourSpec) -> Result<Controller, ScenarioError> {
        let invalid = |message: String| ScenarioError::Behaviour {
            path: self
                .behaviours_dir()
                .join(format!("{}.json", behaviour.name)),
            message,
        };
        let spec = behaviour.to_spec().map_err(|e| invalid(e.to_string()))?;
        let mut controller = Controller::new(self.model.clone(), Some(&self.collision), &spec)
            .map_err(|e| invalid(behaviour.locate(&e).to_string()))?;
        let obstacles = behaviour.obstacles().map_err(|e| invalid(e.to_string()))?;
        controller.set_obstacles(&obstacles, &[])?;
        Ok(controller)
    }
}

fn read_behaviour(path: &Path) -> Result<BehaviourSpec, ScenarioError> {
    let bytes = std::fs::read(path).map_err(|source| ScenarioError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    strata_schemas::from_json_slice(&bytes).map_err(|e| ScenarioError::Behaviour {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}
