//! The Python venv `.ci/run` installs (`examples/requirements-mujoco.txt`:
//! the pinned `mujoco` and `eclipse-zenoh`), for the tests that run Python
//! clients: `$STRATA_MUJOCO_VENV`, default `~/.cache/strata/venv-mujoco`.
//!
//! Not a test binary: each user includes it with `mod venv;`.

use std::path::PathBuf;
use std::process::Command;

/// The venv's Python if it imports `modules` (`"mujoco, zenoh"`); else
/// `None`, with a SKIPPED line naming the venv and how to make it, for the
/// test `what`.
pub fn python(modules: &str, what: &str) -> Option<PathBuf> {
    let venv = std::env::var_os("STRATA_MUJOCO_VENV")
        .map(PathBuf::from)
        .or_else(|| {
            let cache = std::env::var_os("XDG_CACHE_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
            Some(cache.join("strata").join("venv-mujoco"))
        })?;
    let python = venv.join("bin").join("python");
    let ok = Command::new(&python)
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        Some(python)
    } else {
        println!(
            "SKIPPED: {what} needs the venv {} with {modules} \
             (python3 -m venv DIR && DIR/bin/pip install -r examples/requirements-mujoco.txt; \
             .ci/run does it)",
            venv.display()
        );
        None
    }
}
