//! The behaviour library on disk: `robots/<robot>/behaviours/*.json`, read
//! and parsed, every error naming the file.

use std::path::{Path, PathBuf};

use strata_schemas::{BehaviourSpec, WireError, from_json_slice};
use thiserror::Error;

/// The folder of a robot's library, inside the robot's folder.
pub const LIBRARY_DIR: &str = "behaviours";

/// A behaviour file or library folder that could not be loaded.
#[derive(Debug, Error)]
pub enum LoadError {
    /// The file or folder could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a behaviour: bad JSON, or a field that does not
    /// parse (`source.path` names it).
    #[error("behaviour {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The field path and reason.
        source: WireError,
    },
}

/// `<robot_dir>/behaviours`: the library of the robot whose folder is `robot_dir`.
pub fn library_dir(robot_dir: &Path) -> PathBuf {
    robot_dir.join(LIBRARY_DIR)
}

/// `<robot_dir>/behaviours/<name>.json`: a behaviour of the library by name.
pub fn behaviour_path(robot_dir: &Path, name: &str) -> PathBuf {
    library_dir(robot_dir).join(format!("{name}.json"))
}

/// The `*.json` files of the library folder `dir`, sorted by file name.
pub fn library_files(dir: &Path) -> Result<Vec<PathBuf>, LoadError> {
    let unreadable = |source| LoadError::Read {
        path: dir.to_path_buf(),
        source,
    };
    let mut paths = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(unreadable)? {
        let path = entry.map_err(unreadable)?.path();
        if path.extension().is_some_and(|e| e == "json") {
            paths.push(path);
        }
    }
    paths.sort();
    Ok(paths)
}

/// Reads and parses one behaviour file. Parsing only: the composition's
/// rules are `BehaviourSpecExt::to_spec`, the robot's [`crate::build_controller`].
pub fn read_behaviour(path: &Path) -> Result<BehaviourSpec, LoadError> {
    let bytes = std::fs::read(path).map_err(|source| LoadError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    from_json_slice(&bytes).map_err(|source| LoadError::Parse {
        path: path.to_path_buf(),
        source,
    })
}

/// Every behaviour of the library folder `dir`, sorted by file name; the
/// first file that does not load is the error.
pub fn read_library(dir: &Path) -> Result<Vec<(PathBuf, BehaviourSpec)>, LoadError> {
    library_files(dir)?
        .into_iter()
        .map(|p| read_behaviour(&p).map(|b| (p, b)))
        .collect()
}
