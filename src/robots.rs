//! Where a robot's folder is: `--robot ID` searched through `--robots DIR`
//! (repeatable), the `STRATA_ROBOTS` variable, `./robots`, the folders beside
//! the `strata` executable, and last the robots shipped inside the binary;
//! or `--robot PATH`, a robot folder given directly.
//!
//! The shipped robots (`robots/` of the source tree, [`SHIPPED`]) are written
//! out once per content to a cache folder (`$XDG_CACHE_HOME/strata/` or
//! `~/.cache/strata/`, else the temporary folder), because the services read
//! robot folders from disk; so `strata` works from any folder, not only from
//! the checkout's root.

use std::path::{Path, PathBuf};

use clap::Args;
use strata_schemas::keys::Id;

use crate::cmd::net;
use crate::error::CliError;

/// The variable whose folders (separated as in `PATH`) are searched after
/// `--robots`.
pub const ROBOTS_VARIABLE: &str = "STRATA_ROBOTS";

/// Every file of the source tree's `robots/`, embedded (path relative to
/// `robots/`, contents). A test checks that the list matches the folder.
pub const SHIPPED: &[(&str, &[u8])] = &[
    (
        "jvrc1/README.md",
        include_bytes!("../robots/jvrc1/README.md"),
    ),
    (
        "jvrc1/behaviours/README.md",
        include_bytes!("../robots/jvrc1/behaviours/README.md"),
    ),
    (
        "jvrc1/behaviours/drill.json",
        include_bytes!("../robots/jvrc1/behaviours/drill.json"),
    ),
    (
        "jvrc1/behaviours/reach.json",
        include_bytes!("../robots/jvrc1/behaviours/reach.json"),
    ),
    (
        "jvrc1/behaviours/reach_beyond_wall.json",
        include_bytes!("../robots/jvrc1/behaviours/reach_beyond_wall.json"),
    ),
    (
        "jvrc1/behaviours/stand.json",
        include_bytes!("../robots/jvrc1/behaviours/stand.json"),
    ),
    (
        "jvrc1/collision.json",
        include_bytes!("../robots/jvrc1/collision.json"),
    ),
    (
        "jvrc1/jvrc1.urdf",
        include_bytes!("../robots/jvrc1/jvrc1.urdf"),
    ),
    (
        "jvrc1/sensors.json",
        include_bytes!("../robots/jvrc1/sensors.json"),
    ),
    (
        "planar3/README.md",
        include_bytes!("../robots/planar3/README.md"),
    ),
    (
        "planar3/planar3.urdf",
        include_bytes!("../robots/planar3/planar3.urdf"),
    ),
    (
        "xarm7/IMPORT.md",
        include_bytes!("../robots/xarm7/IMPORT.md"),
    ),
    (
        "xarm7/README.md",
        include_bytes!("../robots/xarm7/README.md"),
    ),
    (
        "xarm7/behaviours/reach.json",
        include_bytes!("../robots/xarm7/behaviours/reach.json"),
    ),
    (
        "xarm7/behaviours/stand.json",
        include_bytes!("../robots/xarm7/behaviours/stand.json"),
    ),
    (
        "xarm7/collision.json",
        include_bytes!("../robots/xarm7/collision.json"),
    ),
    (
        "xarm7/robot.json",
        include_bytes!("../robots/xarm7/robot.json"),
    ),
    (
        "xarm7/xarm7.urdf",
        include_bytes!("../robots/xarm7/xarm7.urdf"),
    ),
];

/// `--robot ID|PATH [--robots DIR]...`: which robot, and where to look.
#[derive(Debug, Clone, Args)]
pub struct RobotArgs {
    /// Robot id (its folder name, and the `<robot>` of the keys), or the path
    /// of a robot folder (holding `<folder name>.urdf`).
    #[arg(long, default_value = "jvrc1")]
    pub robot: String,
    /// A folder of robot folders, searched before `$STRATA_ROBOTS`,
    /// `./robots`, the folders beside the executable and the shipped robots
    /// (repeatable).
    #[arg(long = "robots", value_name = "DIR")]
    pub robots: Vec<PathBuf>,
}

/// A robot found: its id and folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoundRobot {
    /// The robot id (`<robot>` of the keys).
    pub id: Id,
    /// Its folder (`<dir>/<id>.urdf`, `collision.json`, `behaviours/`).
    pub dir: PathBuf,
}

impl FoundRobot {
    /// The folder of robot folders this robot is in (what the supervisor
    /// serves).
    pub fn robots_dir(&self) -> PathBuf {
        robots_dir_of(&self.dir)
    }
}

/// The folder of robot folders that robot folder `dir` is in.
pub fn robots_dir_of(dir: &Path) -> PathBuf {
    dir.parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

impl RobotArgs {
    /// The robot's folder, or an error naming the folders searched and the
    /// robots found there.
    pub fn find(&self) -> Result<FoundRobot, CliError> {
        let given = Path::new(&self.robot);
        if self.robot.contains(std::path::MAIN_SEPARATOR) || given.is_dir() {
            return robot_folder(given);
        }
        let id = net::robot_id(&self.robot)?;
        let holds = |dir: &Path| {
            dir.join(id.as_str())
                .join(format!("{}.urdf", id.as_str()))
                .is_file()
        };
        let mut searched = local_dirs(&self.robots);
        // The shipped robots are written out only when no folder on disk has the robot.
        if let Some(dir) = searched.iter().find(|d| holds(d)) {
            let dir = dir.join(id.as_str());
            return Ok(FoundRobot { id, dir });
        }
        searched.push(shipped_dir()?);
        if let Some(dir) = searched.last().filter(|d| holds(d)) {
            let dir = dir.join(id.as_str());
            return Ok(FoundRobot { id, dir });
        }
        let mut found: Vec<String> = searched.iter().flat_map(|d| robots_in(d)).collect();
        found.sort();
        found.dedup();
        Err(CliError::UnknownRobot {
            id: self.robot.clone(),
            searched,
            found,
        })
    }
}

/// `PATH` as a robot folder: it holds `<its name>.urdf`.
fn robot_folder(path: &Path) -> Result<FoundRobot, CliError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default()
        .to_string();
    let urdf = path.join(format!("{name}.urdf"));
    if !urdf.is_file() {
        return Err(CliError::Input(format!(
            "--robot {}: not a robot folder (no {} in it)",
            path.display(),
            urdf.display()
        )));
    }
    Ok(FoundRobot {
        id: net::robot_id(&name)?,
        dir: path.to_path_buf(),
    })
}

/// The folder of robot folders the supervisor serves by default: the first
/// folder on disk of the search path, else the shipped robots.
pub fn default_robots_dir() -> Result<PathBuf, CliError> {
    match local_dirs(&[]).into_iter().next() {
        Some(dir) => Ok(dir),
        None => shipped_dir(),
    }
}

/// The folders on disk searched for robot ids, in order (only those that
/// exist); the shipped robots come after them.
fn local_dirs(robots: &[PathBuf]) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = robots.to_vec();
    if let Some(value) = std::env::var_os(ROBOTS_VARIABLE) {
        dirs.extend(std::env::split_paths(&value).filter(|d| !d.as_os_str().is_empty()));
    }
    dirs.push(PathBuf::from("robots"));
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        dirs.push(exe_dir.join("robots"));
        dirs.push(exe_dir.join("../share/strata/robots"));
    }
    let mut out: Vec<PathBuf> = Vec::new();
    for d in dirs {
        if d.is_dir() && !out.contains(&d) {
            out.push(d);
        }
    }
    out
}

/// The ids of the robot folders in `dir`, sorted.
fn robots_in(dir: &Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut ids: Vec<String> = entries
        .filter_map(Result::ok)
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|name| dir.join(name).join(format!("{name}.urdf")).is_file())
        .collect();
    ids.sort();
    ids
}

/// The folder holding the shipped robots, written on first use: one folder
/// per content (named by a digest of [`SHIPPED`]), written beside its final
/// place and renamed into it, so that a reader never sees half of it.
pub fn shipped_dir() -> Result<PathBuf, CliError> {
    let root = cache_root().join(format!("robots-{:016x}", shipped_digest()));
    if root.is_dir() {
        return Ok(root);
    }
    let fail = |path: &Path, e: std::io::Error| {
        CliError::Service(format!(
            "cannot write the shipped robots to {}: {e}",
            path.display()
        ))
    };
    let parent = root.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| fail(parent, e))?;
    let staging = parent.join(format!(
        ".robots-{}-{}",
        std::process::id(),
        shipped_digest()
    ));
    for (name, bytes) in SHIPPED {
        let path = staging.join(name);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
        }
        std::fs::write(&path, bytes).map_err(|e| fail(&path, e))?;
    }
    match std::fs::rename(&staging, &root) {
        Ok(()) => Ok(root),
        // Another process got there first with the same content.
        Err(_) if root.is_dir() => {
            let _ = std::fs::remove_dir_all(&staging);
            Ok(root)
        }
        Err(e) => Err(fail(&root, e)),
    }
}

/// `$XDG_CACHE_HOME/strata`, `$HOME/.cache/strata`, or the temporary
/// folder's `strata`.
fn cache_root() -> PathBuf {
    user_dir("XDG_CACHE_HOME", ".cache").unwrap_or_else(|| std::env::temp_dir().join("strata"))
}

/// Strata's folder of a kind of user data, as the XDG base directories
/// say: `$<xdg_var>/strata`, else `$HOME/<home_default>/strata`; `None`
/// when neither variable is set.
pub fn user_dir(xdg_var: &str, home_default: &str) -> Option<PathBuf> {
    let var = |name: &str| {
        std::env::var_os(name)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    var(xdg_var)
        .or_else(|| var("HOME").map(|h| h.join(home_default)))
        .map(|d| d.join("strata"))
}

/// FNV-1a over every shipped file's name and contents.
fn shipped_digest() -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (name, bytes) in SHIPPED {
        for b in name
            .as_bytes()
            .iter()
            .chain([0u8].iter())
            .chain(bytes.iter())
        {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every file under the source tree's `robots/` is embedded, and nothing else.
    #[test]
    fn the_shipped_list_is_the_robots_folder() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let mut on_disk = Vec::new();
        let mut stack = vec![root.clone()];
        while let Some(dir) = stack.pop() {
            for e in std::fs::read_dir(&dir).unwrap() {
                let path = e.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                } else {
                    let rel = path
                        .strip_prefix(&root)
                        .unwrap()
                        .to_str()
                        .unwrap()
                        .to_string();
                    on_disk.push(rel);
                }
            }
        }
        on_disk.sort();
        let mut shipped: Vec<String> = SHIPPED.iter().map(|(n, _)| n.to_string()).collect();
        shipped.sort();
        assert_eq!(shipped, on_disk);
        for (name, bytes) in SHIPPED {
            assert_eq!(
                *bytes,
                std::fs::read(root.join(name)).unwrap().as_slice(),
                "{name}"
            );
        }
    }
}
