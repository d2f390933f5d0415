//! The URDF's visual meshes that Rerun can draw: each `<visual>` whose
//! geometry is a `<mesh filename=.. scale=..>` in a format of
//! [`FORMATS`], with a file that resolves ([`resolve`]).
//!
//! Rerun 0.36.3's `Asset3D` documents glTF (`.glb`, `.gltf`), Wavefront
//! (`.obj`) and STL (`.stl`); anything else (COLLADA `.dae`, `.ply`, ...)
//! is skipped and its link keeps its collision geometry. (The 0.36.3 viewer
//! carries a partial COLLADA importer, `<triangles>` only, but `Asset3D`
//! does not list the format, and a mesh it cannot draw would leave its link
//! empty.) A `.gltf` must embed its buffers (the asset is that one file)
//! and an `.obj`'s `.mtl` is ignored by the viewer; a URDF `<material>`
//! colour (inline or by name) is the asset's albedo factor.

use std::path::{Path, PathBuf};

use rerun::components::MediaType;
use strata_model::spatial::Mat3;

/// The mesh file extensions Rerun's `Asset3D` loads, with their media types.
pub const FORMATS: [(&str, &str); 4] = [
    ("glb", MediaType::GLB),
    ("gltf", MediaType::GLTF),
    ("obj", MediaType::OBJ),
    ("stl", MediaType::STL),
];

/// A visual mesh to draw in its link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct VisualMesh {
    /// Index of the `<visual>` among its link's visuals.
    pub index: usize,
    /// The `filename` attribute, as written in the URDF.
    pub filename: String,
    /// The file it resolved to.
    pub path: PathBuf,
    /// Its media type, one of [`FORMATS`].
    pub media_type: &'static str,
    /// `link_from_visual` translation (the visual's `origin xyz`).
    pub translation: [f64; 3],
    /// `link_from_visual` rotation `[x, y, z, w]` (the visual's `origin rpy`).
    pub quaternion: [f64; 4],
    /// Scale along the mesh's axes (`scale`, default `1 1 1`).
    pub scale: [f64; 3],
    /// The visual's material colour (RGBA in `[0, 1]`), when it has one.
    pub color: Option<[f64; 4]>,
}

/// Why a visual mesh is not drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SkipReason {
    /// Not a format of [`FORMATS`].
    Format,
    /// No file at any of the places [`resolve`] tries.
    Missing,
}

/// A visual mesh that is not drawn.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SkippedMesh {
    /// URDF link name.
    pub link: String,
    /// The `filename` attribute.
    pub filename: String,
    /// Why.
    pub reason: SkipReason,
}

/// The visuals of one link.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkVisuals {
    /// URDF link name.
    pub link: String,
    /// Its meshes that can be drawn.
    pub meshes: Vec<VisualMesh>,
    /// Whether every `<visual>` of the link is one of `meshes` (no
    /// primitive shape, no skipped mesh).
    pub complete: bool,
}

/// The drawable visual meshes of a URDF, by link (links without one are
/// left out), and the skipped ones.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Visuals {
    /// Links with at least one drawable mesh, in URDF order.
    pub links: Vec<LinkVisuals>,
    /// Visual meshes that are not drawn, in URDF order.
    pub skipped: Vec<SkippedMesh>,
}

impl Visuals {
    /// The visual meshes of `robot`, whose URDF file is in `urdf_dir`,
    /// `package://` names found through `packages`.
    pub fn of_urdf(
        robot: &urdf_rs::Robot,
        urdf_dir: &Path,
        packages: &strata_model::PackagePath,
    ) -> Visuals {
        let mut out = Visuals::default();
        for link in &robot.links {
            let mut visuals = LinkVisuals {
                link: link.name.clone(),
                meshes: Vec::new(),
                complete: true,
            };
            for (index, visual) in link.visual.iter().enumerate() {
                let urdf_rs::Geometry::Mesh { filename, scale } = &visual.geometry else {
                    visuals.complete = false;
                    continue;
                };
                let found = media_type(filename)
                    .ok_or(SkipReason::Format)
                    .and_then(|m| {
                        Ok((
                            m,
                            packages
                                .resolve(filename, urdf_dir)
                                .ok_or(SkipReason::Missing)?,
                        ))
                    });
                let (media_type, path) = match found {
                    Ok(found) => found,
                    Err(reason) => {
                        visuals.complete = false;
                        out.skipped.push(SkippedMesh {
                            link: link.name.clone(),
                            filename: filename.clone(),
                            reason,
                        });
                        continue;
                    }
                };
                let [r, p, y] = visual.origin.rpy.0;
                visuals.meshes.push(VisualMesh {
                    index,
                    filename: filename.clone(),
                    path,
                    media_type,
                    translation: visual.origin.xyz.0,
                    quaternion: Mat3::from_rpy(r, p, y).to_quaternion(),
                    scale: scale.map_or([1.0; 3], |s| s.0),
                    color: material_color(robot, visual.material.as_ref()),
                });
            }
            if !visuals.meshes.is_empty() {
                out.links.push(visuals);
            }
        }
        out
    }
}

/// The media type of a mesh file named `filename`, from its extension
/// (case-insensitive), when Rerun loads it ([`FORMATS`]).
pub fn media_type(filename: &str) -> Option<&'static str> {
    let extension = Path::new(filename)
        .extension()?
        .to_str()?
        .to_ascii_lowercase();
    FORMATS
        .iter()
        .find(|(e, _)| *e == extension)
        .map(|(_, m)| *m)
}

/// The file a URDF mesh `filename` names, for a URDF in `urdf_dir`, as
/// every Strata tool finds it ([`strata_model::PackagePath::resolve`]:
/// `package://` through `$STRATA_PACKAGE_PATH` and the layouts beside the
/// URDF, `file://`, relative paths). Other URL schemes resolve to nothing.
pub fn resolve(filename: &str, urdf_dir: &Path) -> Option<PathBuf> {
    strata_model::PackagePath::from_env(Vec::new()).resolve(filename, urdf_dir)
}

/// A visual's colour: its inline `<color rgba>`, else that of the robot's
/// top-level `<material>` of the same name.
fn material_color(
    robot: &urdf_rs::Robot,
    material: Option<&urdf_rs::Material>,
) -> Option<[f64; 4]> {
    let material = material?;
    let color = material.color.as_ref().or_else(|| {
        robot
            .materials
            .iter()
            .find(|m| !material.name.is_empty() && m.name == material.name)
            .and_then(|m| m.color.as_ref())
    })?;
    Some(color.rgba.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_those_rerun_loads_whatever_the_case() {
        assert_eq!(media_type("meshes/a.STL"), Some(MediaType::STL));
        assert_eq!(media_type("package://p/a.glb"), Some(MediaType::GLB));
        assert_eq!(media_type("a.gltf"), Some(MediaType::GLTF));
        assert_eq!(media_type("a.obj"), Some(MediaType::OBJ));
        assert_eq!(
            media_type("package://jvrc_description/meshes/R_KNEE_S.dae"),
            None
        );
        assert_eq!(media_type("a"), None);
    }

    #[test]
    fn package_file_and_relative_paths_resolve_against_the_urdf_folder() {
        let root = tempfile::tempdir().unwrap();
        let urdf_dir = root.path().join("robot");
        std::fs::create_dir_all(urdf_dir.join("meshes")).unwrap();
        std::fs::create_dir_all(root.path().join("shared")).unwrap();
        let beside = urdf_dir.join("meshes/a.stl");
        let above = root.path().join("shared/b.stl");
        std::fs::write(&beside, b"solid a").unwrap();
        std::fs::write(&above, b"solid b").unwrap();

        assert_eq!(
            resolve("package://pkg/meshes/a.stl", &urdf_dir),
            Some(beside.clone())
        );
        assert_eq!(
            resolve("package://pkg/shared/b.stl", &urdf_dir),
            Some(urdf_dir.join("..").join("shared/b.stl"))
        );
        assert_eq!(resolve("meshes/a.stl", &urdf_dir), Some(beside.clone()));
        let absolute = format!("file://{}", above.display());
        assert_eq!(resolve(&absolute, &urdf_dir), Some(above.clone()));
        assert_eq!(resolve("package://pkg/meshes/none.stl", &urdf_dir), None);
        assert_eq!(resolve("package://pkg", &urdf_dir), None);
        assert_eq!(resolve("https://example.com/a.stl", &urdf_dir), None);
    }
}
