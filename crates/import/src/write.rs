//! Writing a robot folder all at once: built in a hidden temporary folder
//! beside it, checked there, then renamed into place, so that no reader
//! ever sees a half-written robot. An existing folder is never changed: an
//! import into it succeeds only when the folder already holds exactly the
//! files this import writes, byte for byte (a re-run), and fails otherwise.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::ImportError;

/// The files of a robot folder: path relative to the folder, bytes.
pub(crate) type Files = BTreeMap<PathBuf, Vec<u8>>;

/// Removes the temporary folder unless it was renamed into place.
struct TempDir(Option<PathBuf>);

impl Drop for TempDir {
    fn drop(&mut self) {
        if let Some(dir) = self.0.take() {
            // Best effort: the folder is hidden and named after the process.
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> ImportError + '_ {
    move |source| ImportError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `files` as the folder `out/id`, running `check` on the complete
/// temporary folder first. Returns `true` when the folder already existed
/// with exactly these files (nothing was changed).
pub(crate) fn write_folder(
    out: &Path,
    id: &str,
    files: &Files,
    check: impl FnOnce(&Path) -> Result<(), ImportError>,
) -> Result<bool, ImportError> {
    std::fs::create_dir_all(out).map_err(write_err(out))?;
    let target = out.join(id);
    let temp = out.join(format!(".{id}.import-{}", std::process::id()));
    if temp.exists() {
        std::fs::remove_dir_all(&temp).map_err(write_err(&temp))?;
    }
    let mut guard = TempDir(Some(temp.clone()));
    for (rel, bytes) in files {
        let path = temp.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(write_err(parent))?;
        }
        std::fs::write(&path, bytes).map_err(write_err(&path))?;
    }
    check(&temp)?;
    if target.exists() {
        return if same_files(&target, files) {
            Ok(true)
        } else {
            Err(ImportError::Exists { path: target })
        };
    }
    std::fs::rename(&temp, &target).map_err(|source| {
        if target.exists() {
            ImportError::Exists {
                path: target.clone(),
            }
        } else {
            ImportError::Write {
                path: target.clone(),
                source,
            }
        }
    })?;
    guard.0 = None;
    Ok(false)
}

/// Whether `dir` holds exactly `files` (no other file, same bytes).
fn same_files(dir: &Path, files: &Files) -> bool {
    let mut found = Vec::new();
    if !list(dir, Path::new(""), &mut found) {
        return false;
    }
    found.sort();
    found.len() == files.len()
        && found.iter().zip(files).all(|(rel, (want, bytes))| {
            rel == want && std::fs::read(dir.join(rel)).is_ok_and(|b| &b == bytes)
        })
}

/// Every file under `dir/rel`, relative to `dir`; false on a read error.
fn list(dir: &Path, rel: &Path, out: &mut Vec<PathBuf>) -> bool {
    let Ok(entries) = std::fs::read_dir(dir.join(rel)) else {
        return false;
    };
    for entry in entries {
        let Ok(entry) = entry else { return false };
        let rel = rel.join(entry.file_name());
        match entry.file_type() {
            Ok(t) if t.is_dir() => {
                if !list(dir, &rel, out) {
                    return false;
                }
            }
            Ok(_) => out.push(rel),
            Err(_) => return false,
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> Files {
        let mut f = Files::new();
        f.insert("a.txt".into(), b"a".to_vec());
        f.insert("sub/b.txt".into(), b"b".to_vec());
        f
    }

    #[test]
    fn a_folder_is_written_once_rewritten_identically_and_never_changed() {
        let out = tempfile::tempdir().unwrap();
        assert!(!write_folder(out.path(), "r", &files(), |_| Ok(())).unwrap());
        assert_eq!(std::fs::read(out.path().join("r/sub/b.txt")).unwrap(), b"b");
        assert!(write_folder(out.path(), "r", &files(), |_| Ok(())).unwrap());
        let mut other = files();
        other.insert("a.txt".into(), b"changed".to_vec());
        let e = write_folder(out.path(), "r", &other, |_| Ok(())).unwrap_err();
        assert!(matches!(e, ImportError::Exists { .. }), "{e}");
        assert_eq!(std::fs::read(out.path().join("r/a.txt")).unwrap(), b"a");
        // Nothing is left beside it.
        let names: Vec<_> = std::fs::read_dir(out.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("r")]);
    }

    #[test]
    fn a_failed_check_writes_nothing() {
        let out = tempfile::tempdir().unwrap();
        let e = write_folder(out.path(), "r", &files(), |dir| {
            assert!(dir.join("sub/b.txt").is_file());
            Err(ImportError::Conflict("no".into()))
        })
        .unwrap_err();
        assert!(matches!(e, ImportError::Conflict(_)));
        assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
    }
}
