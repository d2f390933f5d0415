//! The URDF's geometry as points in each link's frame: boxes, cylinders,
//! spheres and capsules sampled on polytopes that contain them, meshes
//! (STL, OBJ, COLLADA through `mesh-loader`) by their vertices, each scaled
//! and placed by its element's `origin`.
//!
//! A link's `<collision>` elements are used; its `<visual>` elements when it
//! has no collision element, or when none of its collision elements could be
//! read. Missing and malformed meshes are warnings naming the link, the file
//! and what was assumed instead, never errors: the caller decides whether a
//! link without geometry is fatal (a foot is).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use strata_model::PackagePath;
use strata_model::spatial::{Mat3, Se3, Vec3};

/// Longitudes of the sampled circles and spheres. A circle is sampled on
/// its circumscribed polygon, so that the polygon contains the circle; a
/// sphere on a latitude-longitude polytope scaled by `1 / cos^2(pi / N)`,
/// which contains the sphere to within 0.1 % of its radius.
const SEGMENTS: usize = 32;

/// Which elements a link's points came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Source {
    /// Its `<collision>` elements.
    Collision,
    /// Its `<visual>` elements (no collision element, or none readable).
    Visual,
}

impl Source {
    /// `collision` or `visual`.
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Source::Collision => "collision",
            Source::Visual => "visual",
        }
    }
}

/// The points of one link, in the link's frame.
#[derive(Clone, Debug)]
pub(crate) struct LinkGeometry {
    /// Points (m, link frame) whose convex hull contains the link's geometry.
    pub(crate) points: Vec<Vec3>,
    /// Where they came from.
    pub(crate) source: Source,
}

/// Every link's geometry, the meshes read and what went wrong.
#[derive(Debug, Default)]
pub(crate) struct Geometry {
    /// Links with usable geometry, by name.
    pub(crate) links: BTreeMap<String, LinkGeometry>,
    /// Every mesh read: the file name as the URDF writes it, and the sha256
    /// of its bytes.
    pub(crate) meshes: BTreeMap<String, String>,
    /// Missing or malformed geometry, each naming the link and what was assumed.
    pub(crate) warnings: Vec<String>,
}

/// One mesh file read, or why not.
type MeshResult = Result<(Vec<Vec3>, String), String>;

struct Reader<'a> {
    urdf_dir: &'a Path,
    package_path: &'a PackagePath,
    cache: BTreeMap<PathBuf, MeshResult>,
    meshes: BTreeMap<String, String>,
}

/// Reads the geometry of every link of `robot`, resolving mesh files for a
/// URDF in `urdf_dir` through `package_path`.
pub(crate) fn read(
    robot: &urdf_rs::Robot,
    urdf_dir: &Path,
    package_path: &PackagePath,
) -> Geometry {
    let mut reader = Reader {
        urdf_dir,
        package_path,
        cache: BTreeMap::new(),
        meshes: BTreeMap::new(),
    };
    let mut out = Geometry::default();
    for link in &robot.links {
        let collision: Vec<(&urdf_rs::Pose, &urdf_rs::Geometry)> = link
            .collision
            .iter()
            .map(|c| (&c.origin, &c.geometry))
            .collect();
        let visual: Vec<(&urdf_rs::Pose, &urdf_rs::Geometry)> = link
            .visual
            .iter()
            .map(|v| (&v.origin, &v.geometry))
            .collect();
        let mut problems = Vec::new();
        let mut got = None;
        if !collision.is_empty() {
            let points = reader.elements(&collision, &mut problems);
            if !points.is_empty() {
                got = Some((points, Source::Collision));
            }
        }
        let collision_failed = !collision.is_empty() && got.is_none();
        if got.is_none() && !visual.is_empty() {
            let points = reader.elements(&visual, &mut problems);
            if !points.is_empty() {
                got = Some((points, Source::Visual));
            }
        }
        let name = &link.name;
        for p in &problems {
            out.warnings.push(format!("link '{name}': {p}"));
        }
        match got {
            Some((points, source)) => {
                if collision_failed {
                    out.warnings.push(format!(
                        "link '{name}': no collision element could be read; assumed its visual geometry instead"
                    ));
                } else if !problems.is_empty() {
                    out.warnings.push(format!(
                        "link '{name}': assumed the geometry that could be read ({} elements)",
                        source.as_str()
                    ));
                }
                out.links
                    .insert(name.clone(), LinkGeometry { points, source });
            }
            None if !problems.is_empty() => out.warnings.push(format!(
                "link '{name}': no geometry could be read; assumed it has none (no capsule)"
            )),
            None => {}
        }
    }
    out.meshes = reader.meshes;
    out
}

impl Reader<'_> {
    /// The points of a list of elements, in the link frame; a problem for
    /// each element that could not be read.
    fn elements(
        &mut self,
        elements: &[(&urdf_rs::Pose, &urdf_rs::Geometry)],
        problems: &mut Vec<String>,
    ) -> Vec<Vec3> {
        let mut out = Vec::new();
        for (origin, geometry) in elements {
            let [r, p, y] = origin.rpy.0;
            let link_from_element = Se3::new(Mat3::from_rpy(r, p, y), Vec3(origin.xyz.0));
            if !(origin.rpy.0.iter().chain(&origin.xyz.0)).all(|x| x.is_finite()) {
                problems.push("an element's origin is not finite; element skipped".into());
                continue;
            }
            match self.element(geometry) {
                Ok(points) => out.extend(points.iter().map(|q| link_from_element.act_point(q))),
                Err(e) => problems.push(e),
            }
        }
        out
    }

    /// The points of one element, in its own frame.
    fn element(&mut self, geometry: &urdf_rs::Geometry) -> Result<Vec<Vec3>, String> {
        let positive = |what: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(format!("{what} {x} is not positive; element skipped"))
            }
        };
        match geometry {
            urdf_rs::Geometry::Box { size } => {
                let h = [
                    positive("box size", size.0[0])? / 2.0,
                    positive("box size", size.0[1])? / 2.0,
                    positive("box size", size.0[2])? / 2.0,
                ];
                Ok((0..8)
                    .map(|k| {
                        let s = |bit: usize| if k & (1 << bit) == 0 { -1.0 } else { 1.0 };
                        Vec3::new(s(0) * h[0], s(1) * h[1], s(2) * h[2])
                    })
                    .collect())
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                let r = positive("cylinder radius", *radius)?;
                let l = positive("cylinder length", *length)?;
                let mut out = circle(r, l / 2.0);
                out.extend(circle(r, -l / 2.0));
                Ok(out)
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                let r = positive("capsule radius", *radius)?;
                let l = positive("capsule length", *length)?;
                let mut out = sphere(r, Vec3::new(0.0, 0.0, l / 2.0));
                out.extend(sphere(r, Vec3::new(0.0, 0.0, -l / 2.0)));
                Ok(out)
            }
            urdf_rs::Geometry::Sphere { radius } => {
                Ok(sphere(positive("sphere radius", *radius)?, Vec3::ZERO))
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map_or([1.0; 3], |s| s.0);
                if !s.iter().all(|x| x.is_finite() && *x != 0.0) {
                    return Err(format!(
                        "mesh '{filename}' has scale {s:?}; element skipped"
                    ));
                }
                let points = self.mesh(filename)?;
                Ok(points
                    .iter()
                    .map(|p| Vec3::new(p.0[0] * s[0], p.0[1] * s[1], p.0[2] * s[2]))
                    .collect())
            }
        }
    }

    /// The vertices of a mesh file (read once per file).
    fn mesh(&mut self, filename: &str) -> Result<&Vec<Vec3>, String> {
        let Some(path) = self.package_path.resolve(filename, self.urdf_dir) else {
            let looked = self.package_path.candidates(filename, self.urdf_dir);
            let shown: Vec<String> = looked
                .iter()
                .take(4)
                .map(|p| p.display().to_string())
                .collect();
            let more = if looked.len() > 4 {
                format!(" and {} more", looked.len() - 4)
            } else {
                String::new()
            };
            return Err(format!(
                "mesh '{filename}' not found (looked in {}{more}; pass --package-path DIR)",
                if shown.is_empty() {
                    "no folder: unsupported URL".to_string()
                } else {
                    shown.join(", ")
                }
            ));
        };
        let entry = self
            .cache
            .entry(path.clone())
            .or_insert_with(|| load_mesh(&path));
        match entry {
            Ok((points, sha)) => {
                self.meshes.insert(filename.to_string(), sha.clone());
                Ok(points)
            }
            Err(e) => Err(format!(
                "mesh '{filename}' ({}) cannot be read: {e}",
                path.display()
            )),
        }
    }
}

/// The vertices of the mesh at `path` and the sha256 of its bytes.
fn load_mesh(path: &Path) -> Result<(Vec<Vec3>, String), String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let sha = sha256_hex(&bytes);
    // The parsers are not ours: a malformed file must be an error, never a
    // panic of the import.
    let scene =
        std::panic::catch_unwind(|| mesh_loader::Loader::default().load_from_slice(&bytes, path))
            .map_err(|_| "the mesh parser failed on this file".to_string())?
            .map_err(|e| e.to_string())?;
    let mut points = Vec::new();
    for mesh in &scene.meshes {
        for v in &mesh.vertices {
            let p = Vec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
            if !p.is_finite() {
                return Err("a vertex is not finite".into());
            }
            points.push(p);
        }
    }
    if points.is_empty() {
        return Err("it has no vertices".into());
    }
    Ok((points, sha))
}

/// Lower-case hex sha256 of `bytes`.
pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The circumscribed polygon of the circle of radius `r` in the plane
/// `z = z`, centred on the z axis.
fn circle(r: f64, z: f64) -> Vec<Vec3> {
    let rr = r / (std::f64::consts::PI / SEGMENTS as f64).cos();
    (0..SEGMENTS)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / SEGMENTS as f64;
            Vec3::new(rr * a.cos(), rr * a.sin(), z)
        })
        .collect()
}

/// A latitude-longitude polytope around the sphere of radius `r` at `c`
/// (poles on the z axis, so that the lowest point of a sphere is sampled).
fn sphere(r: f64, c: Vec3) -> Vec<Vec3> {
    let step = std::f64::consts::PI / SEGMENTS as f64;
    let rr = r / (step.cos() * step.cos()) * 1.001;
    let rings = SEGMENTS / 2;
    let mut out = vec![c + Vec3::new(0.0, 0.0, rr), c - Vec3::new(0.0, 0.0, rr)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for k in 0..SEGMENTS {
            let phi = 2.0 * std::f64::consts::PI * k as f64 / SEGMENTS as f64;
            out.push(
                c + Vec3::new(
                    rr * theta.sin() * phi.cos(),
                    rr * theta.sin() * phi.sin(),
                    rr * theta.cos(),
                ),
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampled_circles_and_spheres_contain_the_shape() {
        // The polygon's inradius is the circle's radius.
        let c = circle(0.1, 0.0);
        let inradius = (c[0] + c[1]).scale(0.5).norm();
        assert!((inradius - 0.1).abs() < 1e-12, "{inradius}");
        // Every sampled point of the sphere is outside it, by at most 1.2 %.
        for p in sphere(0.1, Vec3::ZERO) {
            let d = p.norm();
            assert!((0.1..0.1012).contains(&d), "{d}");
        }
    }
}
