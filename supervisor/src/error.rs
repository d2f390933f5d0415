//! Why a supervisor could not start.

use thiserror::Error;

/// A failure to start (or stop) a supervisor.
#[derive(Debug, Error)]
pub enum SupervisorError {
    /// The HTTP address could not be bound.
    #[error("cannot listen on {addr}: {message}")]
    Bind {
        /// The address.
        addr: String,
        /// Why.
        message: String,
    },
    /// The HTTPS certificate or key could not be used.
    #[error("TLS: {path}: {message}")]
    Tls {
        /// The certificate or key file.
        path: String,
        /// Why.
        message: String,
    },
    /// The robots folder could not be read.
    #[error("cannot read the robots folder {path}: {message}")]
    RobotsDir {
        /// The folder.
        path: String,
        /// Why.
        message: String,
    },
    /// A robot model could not be loaded.
    #[error(transparent)]
    Robot(#[from] strata_model::RobotLoadError),
    /// A Zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}
