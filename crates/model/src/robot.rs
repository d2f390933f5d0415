//! Loading a robot as every Strata service does: `<robot_dir>/<id>.urdf`
//! built with a floating base ([`ModelBuilder::floating`]), and its
//! collision description ([`RobotCollision::for_urdf_file`]:
//! `collision.json` beside the URDF, or else the URDF's own `<collision>`
//! elements). Every [`RobotLoadError`] names the file at fault.
//! [`LoadedRobot::with_collision_file`] reads a given JSON file instead,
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

/// A robot's model (floating base) and collision description, with the URDF
/// they came from.
#[derive(Clone, Debug)]
pub struct LoadedRobot {
    /// The kinematic and dynamic model, with a free-flyer root.
    pub model: Model,
    /// Capsules, boxes, soles, self-collision pairs and the standing posture.
    pub collision: RobotCollision,
    /// The URDF file.
    pub urdf: PathBuf,
}

/// Why a robot did not load; each variant names the file it read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotLoadError {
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
}

impl RobotLoadError {
    /// The file at fault.
    pub fn path(&self) -> &Path {
        match self {
            RobotLoadError::Model { path, .. } | RobotLoadError::Collision { path, .. } => path,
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

/// The model of the URDF at `urdf`, with a floating base.
pub fn load_model(urdf: &Path) -> Result<Model, RobotLoadError> {
    ModelBuilder::new()
        .floating(true)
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
