//! The crate's error type.

use std::path::PathBuf;

use thiserror::Error;

/// A failure of [`crate::init`] or of parsing its options.
#[derive(Debug, Error)]
pub enum DeployError {
    /// `--router` is not `quic/HOST:PORT` or `tls/HOST:PORT`.
    #[error("--router '{value}' is not quic/HOST:PORT or tls/HOST:PORT: {reason}")]
    InvalidRouter {
        /// The value given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An `--http-host` is not a DNS name or an IP address.
    #[error("--http-host '{value}': {reason}")]
    InvalidHttpHost {
        /// The value given.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A `--robot` id breaks the id rule of the key space.
    #[error("--robot: {message}")]
    InvalidRobot {
        /// The id rule's message, naming the id.
        message: String,
    },
    /// The output folder exists and holds files, and `force` was not given.
    #[error(
        "{} exists and is not empty: choose another --out, or pass --force to replace its files \
         (the old certificates and keys are then lost)",
        dir.display()
    )]
    NotEmpty {
        /// The output folder.
        dir: PathBuf,
    },
    /// The output path exists and is not a folder.
    #[error("{} exists and is not a folder", dir.display())]
    NotAFolder {
        /// The output path.
        dir: PathBuf,
    },
    /// Reading or writing a file or folder failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// rcgen refused to make a key or a certificate.
    #[error("cannot make the {what}: {source}")]
    Certificate {
        /// Which certificate or key (`CA certificate`, `controller key`, ...).
        what: String,
        /// rcgen's error.
        source: rcgen::Error,
    },
}

impl DeployError {
    /// True when the user can fix the failure by changing the options
    /// (a bad `--router`, `--http-host` or `--robot`, an output folder in the way); false
    /// for a failure of the machine (a write, key generation).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            DeployError::InvalidRouter { .. }
                | DeployError::InvalidHttpHost { .. }
                | DeployError::InvalidRobot { .. }
                | DeployError::NotEmpty { .. }
                | DeployError::NotAFolder { .. }
        )
    }
}
