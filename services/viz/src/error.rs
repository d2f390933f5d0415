//! Why the view could not start or log.

use std::path::PathBuf;

/// Errors of `strata-viz`.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The robot's URDF or its collision description did not load, or the
    /// description does not fit the model.
    #[error(transparent)]
    Robot(#[from] strata_model::RobotLoadError),
    /// The URDF's `<visual>` elements could not be read.
    #[error("robot visuals in {path}: {message}")]
    Visuals {
        /// The URDF path.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A configuration that the model cannot pose: wrong size, non-finite
    /// values or a zero base quaternion.
    #[error("configuration of {got} values cannot be posed (expected {expected} finite values)")]
    Configuration {
        /// The model's `nq`.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// Rerun refused to open the recording (bad viewer URL, file not writable).
    #[error("rerun recording: {0}")]
    Recording(String),
    /// Rerun could not flush the recording.
    #[error("rerun flush: {0}")]
    Flush(String),
    /// A Zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The logging thread could not be started.
    #[error("cannot start the logging thread: {0}")]
    Thread(#[from] std::io::Error),
}
