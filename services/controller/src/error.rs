//! Why the controller could not start.

use std::path::PathBuf;

use strata_schemas::WireError;

/// Why [`crate::start`] (or [`crate::realtime::split`]) refused.
#[derive(Debug, thiserror::Error)]
pub enum ControllerError {
    /// The robot's URDF or its collision model (`collision.json`) did not
    /// load, or the collision model gives no standing posture for the model.
    #[error(transparent)]
    Robot(#[from] strata_model::RobotLoadError),
    /// The robot has more degrees of freedom than the loop's fixed buffers.
    #[error(
        "robot {} has {nv} velocity coordinates; the control loop's fixed buffers (MAX_NV) hold at most {max}",
        path.display()
    )]
    TooManyDofs {
        /// The URDF path.
        path: PathBuf,
        /// The model's `nv`.
        nv: usize,
        /// [`crate::realtime::MAX_NV`].
        max: usize,
    },
    /// The robot folder's `sensors.json` names more force sensors than the
    /// loop's fixed buffers hold.
    #[error(
        "the robot has {count} force sensors; the control loop holds at most {max} (MAX_FORCE_SENSORS)"
    )]
    TooManySensors {
        /// How many `sensors.json` names.
        count: usize,
        /// [`crate::realtime::MAX_FORCE_SENSORS`].
        max: usize,
    },
    /// A force sensor of `sensors.json` is mounted on a frame the model
    /// does not have.
    #[error("force sensor '{sensor}': the robot model has no frame '{frame}'")]
    UnknownSensorFrame {
        /// The sensor.
        sensor: String,
        /// Its frame.
        frame: String,
    },
    /// The base estimator could not be built for the robot
    /// (`--estimate-base`: it needs a floating base and soles).
    #[error("base estimator: {0}")]
    Estimator(String),
    /// A configuration value is out of range.
    #[error("invalid configuration: {field}: {reason}")]
    Config {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// The initial behaviour was refused.
    #[error("initial behaviour: {0}")]
    Behaviour(WireError),
    /// The in-process simulator could not be set up.
    #[error("simulator: {0}")]
    Sim(#[from] strata_sim::SimError),
    /// Another controller holds the robot's `alive` token: two loops would
    /// command one robot.
    #[error(
        "robot '{robot}' already has a running controller (its strata/{robot}/alive token is declared); stop it first, or give this robot another id"
    )]
    RobotAlive {
        /// The robot id.
        robot: String,
    },
    /// The recording file could not be created (`--record`).
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
    /// A Zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The control thread could not be spawned.
    #[error("control thread: {0}")]
    Thread(#[from] std::io::Error),
}
