//! Writing the deployment folder: refuse a folder in use, private keys
//! created mode 0600.

use std::fs::{self, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::DeployError;

/// Mode of the private keys: read and write by their owner only.
pub const PRIVATE_MODE: u32 = 0o600;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DeployError + '_ {
    move |source| DeployError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Makes `dir` (and its parents) and returns its absolute path. An
/// existing folder must be empty unless `force`.
pub fn prepare(dir: &Path, force: bool) -> Result<PathBuf, DeployError> {
    match fs::metadata(dir) {
        Ok(meta) if !meta.is_dir() => {
            return Err(DeployError::NotAFolder {
                dir: dir.to_path_buf(),
            });
        }
        Ok(_) => {
            let mut entries = fs::read_dir(dir).map_err(io(dir))?;
            if entries.next().is_some() && !force {
                return Err(DeployError::NotEmpty {
                    dir: dir.to_path_buf(),
                });
            }
        }
        Err(e) if e.kind() == ErrorKind::NotFound => fs::create_dir_all(dir).map_err(io(dir))?,
        Err(e) => return Err(io(dir)(e)),
    }
    fs::canonicalize(dir).map_err(io(dir))
}

/// Writes `contents` to a new file `path`, replacing one that is there
/// (removed first, so that a private key never takes an old file's mode).
/// `private`: created with mode [`PRIVATE_MODE`] (on Unix).
pub fn file(path: &Path, contents: &str, private: bool) -> Result<(), DeployError> {
    match fs::remove_file(path) {
        Err(e) if e.kind() != ErrorKind::NotFound => return Err(io(path)(e)),
        _ => {}
    }
    let mut options = OpenOptions::new();
    options.write(true).create_new(true);
    if private {
        private_mode(&mut options);
    }
    let mut f = options.open(path).map_err(io(path))?;
    f.write_all(contents.as_bytes()).map_err(io(path))?;
    f.sync_all().map_err(io(path))
}

#[cfg(unix)]
fn private_mode(options: &mut OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    options.mode(PRIVATE_MODE);
}

/// Elsewhere the folder's permissions are what protect the keys.
#[cfg(not(unix))]
fn private_mode(_: &mut OpenOptions) {}
