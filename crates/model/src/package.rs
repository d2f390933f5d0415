//! Where the files a URDF names (`package://NAME/rest`, `file://path`, plain
//! relative paths) are on this machine, as ROS's package path finds them.
//!
//! A [`PackagePath`] is a list of folders, from `--package-path DIR`
//! (repeatable) and the `STRATA_PACKAGE_PATH` variable (folders separated as
//! in `PATH`). [`PackagePath::resolve`] tries, in order, for
//! `package://NAME/rest` and a URDF in `urdf_dir`:
//!
//! 1. every folder `D` of the path: `D/NAME/rest`, or `D/rest` when `D` is
//!    itself the package (its last component is `NAME`);
//! 2. the layouts beside the URDF: the nearest ancestor of `urdf_dir` named
//!    `NAME` (`NAME/urdf/robot.urdf` with `NAME/meshes/...`), `A/NAME/rest`
//!    for every ancestor `A` (packages side by side), then `urdf_dir/rest`
//!    and `urdf_dir/../rest` (a robot folder that copied the package's
//!    contents).
//!
//! The first existing file wins. Other URL schemes (`http://`, ...) resolve to
//! nothing: nothing is fetched.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

/// The variable that adds folders to every [`PackagePath::from_env`].
pub const PACKAGE_PATH_VARIABLE: &str = "STRATA_PACKAGE_PATH";

/// Folders searched for `package://` names, first to last.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PackagePath {
    dirs: Vec<PathBuf>,
}

impl PackagePath {
    /// An empty path: only the layouts beside the URDF are searched.
    pub fn new() -> Self {
        PackagePath::default()
    }

    /// `dirs` (from `--package-path`, in order) followed by the folders of
    /// `STRATA_PACKAGE_PATH`.
    pub fn from_env(dirs: impl IntoIterator<Item = PathBuf>) -> Self {
        let mut path = PackagePath {
            dirs: dirs.into_iter().collect(),
        };
        if let Some(value) = std::env::var_os(PACKAGE_PATH_VARIABLE) {
            path.dirs
                .extend(std::env::split_paths(&value).filter(|d| !d.as_os_str().is_empty()));
        }
        path
    }

    /// Adds `dir` at the end.
    pub fn with(mut self, dir: impl Into<PathBuf>) -> Self {
        self.dirs.push(dir.into());
        self
    }

    /// The folders, first to last.
    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }

    /// The existing file that the URDF reference `filename` names, for a URDF
    /// in `urdf_dir` (see the module docs for the order), or `None`.
    pub fn resolve(&self, filename: &str, urdf_dir: &Path) -> Option<PathBuf> {
        self.candidates(filename, urdf_dir)
            .into_iter()
            .find(|p| p.is_file())
    }

    /// Every place [`PackagePath::resolve`] looks, in order (for an error
    /// message that says where a missing file was looked for).
    pub fn candidates(&self, filename: &str, urdf_dir: &Path) -> Vec<PathBuf> {
        if let Some(rest) = filename.strip_prefix("package://") {
            let Some((package, rest)) = rest.split_once('/') else {
                return Vec::new();
            };
            self.package_candidates(package, rest, urdf_dir)
        } else if let Some(path) = filename.strip_prefix("file://") {
            vec![urdf_dir.join(path)]
        } else if filename.contains("://") {
            Vec::new()
        } else {
            vec![urdf_dir.join(filename)]
        }
    }

    fn package_candidates(&self, package: &str, rest: &str, urdf_dir: &Path) -> Vec<PathBuf> {
        let named = |d: &Path| d.file_name() == Some(OsStr::new(package));
        let mut out = Vec::new();
        for d in &self.dirs {
            out.push(d.join(package).join(rest));
            if named(d) {
                out.push(d.join(rest));
            }
        }
        if let Some(root) = urdf_dir.ancestors().find(|a| named(a)) {
            out.push(root.join(rest));
        }
        out.extend(urdf_dir.ancestors().map(|a| a.join(package).join(rest)));
        out.push(urdf_dir.join(rest));
        out.push(urdf_dir.join("..").join(rest));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(path: &Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, b"solid x").unwrap();
    }

    #[test]
    fn a_package_beside_its_urdf_resolves_through_the_nearest_ancestor_of_that_name() {
        let root = tempfile::tempdir().unwrap();
        let urdf_dir = root.path().join("robots/talos_data/robots");
        let mesh = root.path().join("robots/talos_data/meshes/leg.stl");
        touch(&mesh);
        let path = PackagePath::new();
        assert_eq!(
            path.resolve("package://talos_data/meshes/leg.stl", &urdf_dir),
            Some(mesh)
        );
    }

    #[test]
    fn a_sibling_package_and_the_copied_layouts_resolve() {
        let root = tempfile::tempdir().unwrap();
        let urdf_dir = root.path().join("share/robot_description/urdf");
        let sibling = root.path().join("share/robot_meshes/arm.dae");
        touch(&sibling);
        let path = PackagePath::new();
        assert_eq!(
            path.resolve("package://robot_meshes/arm.dae", &urdf_dir),
            Some(sibling)
        );

        let robot = root.path().join("robots/g1");
        let beside = robot.join("meshes/a.stl");
        touch(&beside);
        assert_eq!(
            path.resolve("package://g1_description/meshes/a.stl", &robot),
            Some(beside.clone())
        );
        assert_eq!(path.resolve("meshes/a.stl", &robot), Some(beside.clone()));
        let absolute = format!("file://{}", beside.display());
        assert_eq!(path.resolve(&absolute, &robot), Some(beside));
    }

    #[test]
    fn package_path_folders_come_first_and_may_be_the_package_itself() {
        let root = tempfile::tempdir().unwrap();
        let urdf_dir = root.path().join("robot");
        touch(&urdf_dir.join("meshes/a.stl"));
        let parent = root.path().join("ws/src");
        let in_parent = parent.join("pkg/meshes/a.stl");
        touch(&in_parent);
        let path = PackagePath::new().with(&parent);
        assert_eq!(
            path.resolve("package://pkg/meshes/a.stl", &urdf_dir),
            Some(in_parent)
        );

        let package = root.path().join("other/pkg");
        let in_package = package.join("meshes/a.stl");
        touch(&in_package);
        let path = PackagePath::new().with(&package);
        assert_eq!(
            path.resolve("package://pkg/meshes/a.stl", &urdf_dir),
            Some(in_package)
        );
    }

    #[test]
    fn missing_files_and_other_schemes_resolve_to_nothing() {
        let root = tempfile::tempdir().unwrap();
        let path = PackagePath::new().with(root.path());
        assert_eq!(
            path.resolve("package://pkg/meshes/none.stl", root.path()),
            None
        );
        assert_eq!(path.resolve("package://pkg", root.path()), None);
        assert_eq!(path.resolve("https://example.com/a.stl", root.path()), None);
        assert!(
            path.candidates("https://example.com/a.stl", root.path())
                .is_empty()
        );
    }
}
