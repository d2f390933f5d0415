//! Why a scenario could not run.

use std::path::PathBuf;

use strata_behaviours::LoadError;
use thiserror::Error;

/// A scenario could not be set up or run to its end. A scenario that runs
/// but misses its acceptance is not an error: its summary says `passed: false`.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// No scenario has this name.
    #[error("unknown scenario '{name}' (known: {known})")]
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// The robot lacks something the scenario needs (a behaviour, feet, a
    /// hand, a named capsule).
    #[error("scenario '{scenario}' cannot run on robot '{robot}': it needs {missing}")]
    Unsupported {
        /// The scenario.
        scenario: String,
        /// The robot's folder name.
        robot: String,
        /// What the robot lacks.
        missing: String,
    },
    /// A robot or behaviour file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The robot model or its collision description could not be loaded.
    #[error(transparent)]
    Robot(#[from] strata_model::RobotLoadError),
    /// The collision description gives no standing posture for the model.
    #[error("collision description {path}: {source}")]
    Collision {
        /// The collision file.
        path: PathBuf,
        /// The cause.
        source: strata_model::CollisionError,
    },
    /// A behaviour file is not a valid behaviour.
    #[error("behaviour {path}: {message}")]
    Behaviour {
        /// The behaviour file.
        path: PathBuf,
        /// The field path and reason.
        message: String,
    },
    /// The robot's force sensors (`sensors.json`) cannot be read, or a
    /// primitive is bound to a sensor the robot does not have.
    #[error("force sensors {path}: {message}")]
    Sensors {
        /// The sensors file.
        path: PathBuf,
        /// What is wrong (the JSON position, or the unknown sensor).
        message: String,
    },
    /// A goal or obstacles of the script refused in their wire form.
    #[error("{what}: {message}")]
    Input {
        /// Which input.
        what: String,
        /// The field path and reason.
        message: String,
    },
    /// The controller refused a hierarchy, a goal or an obstacle.
    #[error("controller: {0}")]
    Control(#[from] strata_control::ControlError),
    /// A control cycle failed.
    #[error("control cycle at t = {time:.3} s: {source}")]
    Cycle {
        /// Simulated time.
        time: f64,
        /// The cause.
        source: strata_control::CycleError,
    },
    /// The base estimator (`--estimate-base`) refused the robot.
    #[error("base estimator: {0}")]
    Estimator(#[from] strata_estimate::BuildError),
    /// The simulator refused its set-up.
    #[error("simulator: {0}")]
    Sim(#[from] strata_sim::SimError),
    /// A simulation step failed.
    #[error("simulation step at t = {time:.3} s: {source}")]
    Step {
        /// Simulated time.
        time: f64,
        /// The cause.
        source: strata_sim::StepError,
    },
    /// The cycle tap refused the run (a recording that cannot be created).
    #[error("{message}")]
    Tap {
        /// Why.
        message: String,
    },
    /// The plot or the summary could not be written.
    #[error("output {path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

impl From<LoadError> for ScenarioError {
    /// A behaviour file that does not load: [`ScenarioError::Io`] when it
    /// cannot be read, [`ScenarioError::Behaviour`] when it does not parse.
    fn from(e: LoadError) -> Self {
        match e {
            LoadError::Read { path, source } => ScenarioError::Io { path, source },
            LoadError::Parse { path, source } => ScenarioError::Behaviour {
                path,
                message: source.to_string(),
            },
        }
    }
}
