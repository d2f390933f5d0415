//! Robot collision geometry: capsules, boxes and foot soles in link frames,
//! and the capsule pairs to check for self-collision.
//!
//! One description serves the simulator (contacts with the world and between
//! links) and the controller (obstacle and self-collision avoidance). It comes
//! from a per-robot JSON file (`robots/<robot>/collision.json`, see
//! [`RobotCollision::from_json_str`]) or, as a fallback, from the URDF's own
//! `<collision>` elements ([`RobotCollision::from_urdf_str`]).
//!
//! ## The JSON file
//! ```json
//! {
//!   "robot": "jvrc1",
//!   "capsules": [
//!     { "name": "left_shin", "link": "L_KNEE_S", "a": [0.04, 0, -0.08], "b": [0.04, 0, -0.25], "radius": 0.074 }
//!   ],
//!   "boxes": [
//!     { "name": "battery", "link": "WAIST_R_S", "center": [-0.1, 0, 0.2], "rpy": [0, 0, 0], "half_extents": [0.03, 0.08, 0.1] }
//!   ],
//!   "soles": [
//!     { "name": "left_foot", "link": "L_ANKLE_P_S", "center": [0.038, 0, -0.1077],
//!       "half_extents": [0.0994, 0.042], "normal": [0, 0, 1],
//!       "corners": [[0.1374, 0.042, -0.1077], [-0.0614, 0.042, -0.1077],
//!                   [-0.0614, -0.042, -0.1077], [0.1374, -0.042, -0.1077]] }
//!   ],
//!   "self_collision_pairs": [["left_hand", "right_hand"]],
//!   "standing_posture": { "L_KNEE": 0.8, "R_KNEE": 0.8 }
//! }
//! ```
//! Every field but `robot` is optional (empty by default); unknown fields are
//! refused, so a misspelt key fails at load time rather than being ignored.
//! Points are in metres in the frame of the named URDF link (any link,
//! including links merged into their parent by a fixed joint).
//!
//! - A **capsule** is the set of points within `radius` of the segment `a`–`b`
//!   (`a == b` is a sphere).
//! - A **box** is centred at `center`, rotated by `rpy` (URDF roll-pitch-yaw),
//!   with half extents along its own axes.
//! - A **sole** is the flat contact rectangle under a foot: its centre, its half
//!   extents along its two edges, the unit normal pointing *into the foot*
//!   (the direction in which the ground pushes; TSID's `contactNormal`), and
//!   its four corners (the points a simulator puts in contact).
//! - **Self-collision pairs** name two capsules on links that are not the
//!   same moving body and not parent and child in the kinematic tree
//!   ([`RobotCollision::validate`] checks it against a [`Model`]).
//! - The **standing posture** (joint name to position, rad or m; joints not
//!   named stay at zero) is a posture in which the robot stands on its soles,
//!   for simulators and examples that need one.
//!
//! ## Limits
//! - Meshes are never read: URDF `<mesh>` collision elements are skipped.
//! - A URDF cylinder becomes the capsule that contains it (segment of the
//!   cylinder's full length, same radius), so its ends are rounded and reach
//!   `radius` further than the flat ends.
//! - The URDF fallback yields no soles and no self-collision pairs; use
//!   [`RobotCollision::non_adjacent_pairs`] to list candidate pairs.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::{BodyId, Model};
use crate::spatial::{Mat3, Vec3};

/// Tolerance (m) of the consistency checks on a sole's centre, corners and normal.
const SOLE_TOLERANCE: f64 = 1e-6;

/// A capsule: the points within `radius` of the segment from `a` to `b`,
/// in the frame of `link`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Capsule {
    /// Unique name among the capsules, boxes and soles (e.g. `left_forearm`).
    pub name: String,
    /// The URDF link the capsule is attached to.
    pub link: String,
    /// One end of the segment (m, link frame).
    pub a: [f64; 3],
    /// The other end of the segment (m, link frame); equal to `a` for a sphere.
    pub b: [f64; 3],
    /// Radius (m), positive.
    pub radius: f64,
}

/// A box in the frame of `link`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionBox {
    /// Unique name among the capsules, boxes and soles.
    pub name: String,
    /// The URDF link the box is attached to.
    pub link: String,
    /// Centre of the box (m, link frame).
    pub center: [f64; 3],
    /// Orientation of the box axes in the link frame, URDF roll-pitch-yaw (rad).
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Half extents along the box's own axes (m), positive.
    pub half_extents: [f64; 3],
}

impl CollisionBox {
    /// The eight corners in the link frame.
    pub fn corners(&self) -> [[f64; 3]; 8] {
        let r = Mat3::from_rpy(self.rpy[0], self.rpy[1], self.rpy[2]);
        let c = Vec3(self.center);
        let h = self.half_extents;
        let mut out = [[0.0; 3]; 8];
        for (k, o) in out.iter_mut().enumerate() {
            let s = |bit: usize| if k & (1 << bit) == 0 { -1.0 } else { 1.0 };
            let local = Vec3::new(s(0) * h[0], s(1) * h[1], s(2) * h[2]);
            *o = (c + r.mul_vec(&local)).0;
        }
        out
    }
}

/// The flat contact rectangle under a foot, in the frame of `link`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sole {
    /// Unique name, conventionally `left_foot` / `right_foot`.
    pub name: String,
    /// The URDF link of the foot.
    pub link: String,
    /// Centre of the rectangle (m, link frame): where foot wrenches are expressed.
    pub center: [f64; 3],
    /// Half lengths of the rectangle's two edges (m), positive.
    pub half_extents: [f64; 2],
    /// Unit normal of the sole plane pointing into the foot (link frame).
    pub normal: [f64; 3],
    /// The four corners (m, link frame), in order around the rectangle.
    pub corners: [[f64; 3]; 4],
}

/// Collision geometry of one robot. See the [module docs](self) for the file format.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotCollision {
    /// The robot's name (informative).
    #[serde(default)]
    pub robot: Option<String>,
    /// Capsules (and spheres).
    #[serde(default)]
    pub capsules: Vec<Capsule>,
    /// Boxes.
    #[serde(default)]
    pub boxes: Vec<CollisionBox>,
    /// Foot soles.
    #[serde(default)]
    pub soles: Vec<Sole>,
    /// Pairs of capsule names to check for self-collision.
    #[serde(default)]
    pub self_collision_pairs: Vec<[String; 2]>,
    /// A posture in which the robot stands on its soles: joint name to position.
    #[serde(default)]
    pub standing_posture: BTreeMap<String, f64>,
}

/// What can be wrong with a collision description. Every variant names the
/// geometry, link or joint at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CollisionError {
    /// The file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The JSON is malformed, has a field of the wrong type or an unknown field.
    #[error("invalid collision JSON: {message}")]
    Json {
        /// serde_json's message (with line and column).
        message: String,
    },
    /// The URDF text could not be parsed.
    #[error("malformed URDF: {message}")]
    Urdf {
        /// The parser's message.
        message: String,
    },
    /// A geometry is attached to a link the model does not have.
    #[error("collision geometry '{geometry}' is attached to unknown link '{link}'")]
    UnknownLink {
        /// The geometry's name.
        geometry: String,
        /// The link named.
        link: String,
    },
    /// A capsule radius is negative, zero or not finite.
    #[error("capsule '{geometry}' has invalid radius {radius} (must be finite and positive)")]
    InvalidRadius {
        /// The capsule's name.
        geometry: String,
        /// The radius given.
        radius: f64,
    },
    /// A number is NaN or infinite.
    #[error("non-finite value in '{geometry}' ({field})")]
    NonFinite {
        /// The geometry (or joint) name.
        geometry: String,
        /// The field.
        field: &'static str,
    },
    /// A box has a non-positive half extent.
    #[error("box '{geometry}' has invalid half extents {half_extents:?} (must be positive)")]
    InvalidBox {
        /// The box's name.
        geometry: String,
        /// The half extents given.
        half_extents: [f64; 3],
    },
    /// A sole's centre, half extents, normal and corners disagree.
    #[error("sole '{sole}' is inconsistent: {reason}")]
    InvalidSole {
        /// The sole's name.
        sole: String,
        /// What is wrong.
        reason: String,
    },
    /// Two geometries share a name.
    #[error("duplicate collision geometry name '{name}'")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// A self-collision pair names a capsule that does not exist.
    #[error("self-collision pair names unknown capsule '{name}'")]
    UnknownCapsule {
        /// The name.
        name: String,
    },
    /// A self-collision pair joins capsules on the same body or on a parent
    /// and its child, which always touch at the joint.
    #[error("self-collision pair ('{a}', '{b}') is on the same or adjacent links")]
    AdjacentPair {
        /// First capsule.
        a: String,
        /// Second capsule.
        b: String,
    },
    /// The standing posture names a joint that is not a degree of freedom of the model.
    #[error("standing posture names unknown joint '{name}'")]
    UnknownJoint {
        /// The name.
        name: String,
    },
}

fn finite3(x: &[f64; 3]) -> bool {
    x.iter().all(|v| v.is_finite())
}

impl RobotCollision {
    /// Parses and checks a collision JSON document (see the [module docs](self)).
    ///
    /// Checks everything that needs no model: finite numbers, positive radii
    /// and extents, consistent soles, unique names, pairs naming capsules.
    /// Call [`RobotCollision::validate`] with the model next.
    pub fn from_json_str(text: &str) -> Result<Self, CollisionError> {
        let c: RobotCollision = serde_json::from_str(text).map_err(|e| CollisionError::Json {
            message: e.to_string(),
        })?;
        c.check()?;
        Ok(c)
    }

    /// Reads [`RobotCollision::from_json_str`] from a file.
    pub fn from_json_file(path: impl AsRef<std::path::Path>) -> Result<Self, CollisionError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| CollisionError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_json_str(&text)
    }

    /// Collision geometry from the URDF's `<collision>` elements: cylinders and
    /// capsules become capsules, spheres become capsules with `a == b`, boxes
    /// become boxes; meshes are skipped. Geometries are named after the
    /// element's `name` attribute, or `<link>_<index>` without one.
    pub fn from_urdf_str(urdf: &str) -> Result<Self, CollisionError> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| CollisionError::Urdf {
            message: e.to_string(),
        })?;
        let mut out = RobotCollision {
            robot: Some(robot.name.clone()),
            ..Default::default()
        };
        for link in &robot.links {
            for (i, col) in link.collision.iter().enumerate() {
                let name = col
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("{}_{}", link.name, i));
                let [r, p, y] = col.origin.rpy.0;
                let rot = Mat3::from_rpy(r, p, y);
                let centre = Vec3(col.origin.xyz.0);
                let axis = rot.col(2);
                match &col.geometry {
                    urdf_rs::Geometry::Cylinder { radius, length }
                    | urdf_rs::Geometry::Capsule { radius, length } => {
                        let half = axis.scale(0.5 * length);
                        out.capsules.push(Capsule {
                            name,
                            link: link.name.clone(),
                            a: (centre + half).0,
                            b: (centre - half).0,
                            radius: *radius,
                        });
                    }
                    urdf_rs::Geometry::Sphere { radius } => out.capsules.push(Capsule {
                        name,
                        link: link.name.clone(),
                        a: centre.0,
                        b: centre.0,
                        radius: *radius,
                    }),
                    urdf_rs::Geometry::Box { size } => out.boxes.push(CollisionBox {
                        name,
                        link: link.name.clone(),
                        center: centre.0,
                        rpy: [r, p, y],
                        half_extents: [0.5 * size.0[0], 0.5 * size.0[1], 0.5 * size.0[2]],
                    }),
                    urdf_rs::Geometry::Mesh { .. } => {}
                }
            }
        }
        out.check()?;
        Ok(out)
    }

    /// The collision description for a URDF file: `collision.json` in the
    /// same directory when it exists, otherwise the URDF's own `<collision>`
    /// elements ([`RobotCollision::from_urdf_str`]).
    pub fn for_urdf_file(urdf_path: impl AsRef<std::path::Path>) -> Result<Self, CollisionError> {
        Self::read_for_urdf(urdf_path.as_ref()).1
    }

    /// [`RobotCollision::for_urdf_file`], with the file it read (or failed
    /// to read): `collision.json` or the URDF.
    pub(crate) fn read_for_urdf(
        urdf_path: &std::path::Path,
    ) -> (std::path::PathBuf, Result<Self, CollisionError>) {
        let beside = urdf_path.with_file_name("collision.json");
        if beside.is_file() {
            let result = Self::from_json_file(&beside);
            return (beside, result);
        }
        let result = std::fs::read_to_string(urdf_path)
            .map_err(|e| CollisionError::Io {
                path: urdf_path.display().to_string(),
                message: e.to_string(),
            })
            .and_then(|text| Self::from_urdf_str(&text));
        (urdf_path.to_path_buf(), result)
    }

    /// Checks the description against a model: every link exists, no
    /// self-collision pair is on the same or adjacent bodies, every joint of
    /// the standing posture is a degree of freedom.
    pub fn validate(&self, model: &Model) -> Result<(), CollisionError> {
        let link = |geometry: &str, link: &str| {
            model
                .frame_id(link)
                .ok_or_else(|| CollisionError::UnknownLink {
                    geometry: geometry.to_string(),
                    link: link.to_string(),
                })
        };
        for c in &self.capsules {
            link(&c.name, &c.link)?;
        }
        for b in &self.boxes {
            link(&b.name, &b.link)?;
        }
        for s in &self.soles {
            link(&s.name, &s.link)?;
        }
        for [a, b] in &self.self_collision_pairs {
            let ca = self
                .capsule(a)
                .ok_or_else(|| CollisionError::UnknownCapsule { name: a.clone() })?;
            let cb = self
                .capsule(b)
                .ok_or_else(|| CollisionError::UnknownCapsule { name: b.clone() })?;
            let ba = model.frames[link(&ca.name, &ca.link)?.0].body;
            let bb = model.frames[link(&cb.name, &cb.link)?.0].body;
            if adjacent(model, ba, bb) {
                return Err(CollisionError::AdjacentPair {
                    a: a.clone(),
                    b: b.clone(),
                });
            }
        }
        for name in self.standing_posture.keys() {
            if model.dof_index(name).is_none() || name.starts_with("base_") && model.is_floating() {
                return Err(CollisionError::UnknownJoint { name: name.clone() });
            }
        }
        Ok(())
    }

    /// The capsule with this name.
    pub fn capsule(&self, name: &str) -> Option<&Capsule> {
        self.capsules.iter().find(|c| c.name == name)
    }

    /// The sole with this name.
    pub fn sole(&self, name: &str) -> Option<&Sole> {
        self.soles.iter().find(|s| s.name == name)
    }

    /// Every pair of capsules on different, non-adjacent bodies (in the order
    /// of `capsules`), a starting point for `self_collision_pairs`. Capsules
    /// on unknown links are left out.
    pub fn non_adjacent_pairs(&self, model: &Model) -> Vec<[String; 2]> {
        let bodies: Vec<Option<Option<BodyId>>> = self
            .capsules
            .iter()
            .map(|c| model.frame_id(&c.link).map(|f| model.frames[f.0].body))
            .collect();
        let mut out = Vec::new();
        for i in 0..self.capsules.len() {
            for j in i + 1..self.capsules.len() {
                if let (Some(a), Some(b)) = (bodies[i], bodies[j])
                    && !adjacent(model, a, b)
                {
                    out.push([self.capsules[i].name.clone(), self.capsules[j].name.clone()]);
                }
            }
        }
        out
    }

    /// The standing posture as a configuration vector (nq) of `model`:
    /// neutral, with the listed joints set. The base (if any) stays at the
    /// origin with identity orientation.
    pub fn standing_configuration(&self, model: &Model) -> Result<Vec<f64>, CollisionError> {
        let mut q = model.neutral();
        for (name, &value) in &self.standing_posture {
            let b = model
                .joint_body(name)
                .filter(|&b| model.bodies[b.0].mimic.is_none())
                .ok_or_else(|| CollisionError::UnknownJoint { name: name.clone() })?;
            q[model.bodies[b.0].idx_q] = value;
        }
        Ok(q)
    }

    /// Model-independent checks.
    fn check(&self) -> Result<(), CollisionError> {
        let all: Vec<&str> = (self.capsules.iter().map(|c| c.name.as_str()))
            .chain(self.boxes.iter().map(|b| b.name.as_str()))
            .chain(self.soles.iter().map(|s| s.name.as_str()))
            .collect();
        for (i, n) in all.iter().enumerate() {
            if all[..i].contains(n) {
                return Err(CollisionError::DuplicateName {
                    name: n.to_string(),
                });
            }
        }
        let nf = |g: &str, field| CollisionError::NonFinite {
            geometry: g.to_string(),
            field,
        };
        for c in &self.capsules {
            if !finite3(&c.a) {
                return Err(nf(&c.name, "a"));
            }
            if !finite3(&c.b) {
                return Err(nf(&c.name, "b"));
            }
            if !(c.radius.is_finite() && c.radius > 0.0) {
                return Err(CollisionError::InvalidRadius {
                    geometry: c.name.clone(),
                    radius: c.radius,
                });
            }
        }
        for b in &self.boxes {
            if !finite3(&b.center) {
                return Err(nf(&b.name, "center"));
            }
            if !finite3(&b.rpy) {
                return Err(nf(&b.name, "rpy"));
            }
            if !finite3(&b.half_extents) {
                return Err(nf(&b.name, "half_extents"));
            }
            if b.half_extents.iter().any(|&h| h <= 0.0) {
                return Err(CollisionError::InvalidBox {
                    geometry: b.name.clone(),
                    half_extents: b.half_extents,
                });
            }
        }
        for s in &self.soles {
            check_sole(s)?;
        }
        for [a, b] in &self.self_collision_pairs {
            for n in [a, b] {
                if self.capsule(n).is_none() {
                    return Err(CollisionError::UnknownCapsule { name: n.clone() });
                }
            }
        }
        for (name, v) in &self.standing_posture {
            if !v.is_finite() {
                return Err(nf(name, "standing_posture"));
            }
        }
        Ok(())
    }
}

fn check_sole(s: &Sole) -> Result<(), CollisionError> {
    let nf = |field| CollisionError::NonFinite {
        geometry: s.name.clone(),
        field,
    };
    let bad = |reason: String| CollisionError::InvalidSole {
        sole: s.name.clone(),
        reason,
    };
    if !finite3(&s.center) {
        return Err(nf("center"));
    }
    if !finite3(&s.normal) {
        return Err(nf("normal"));
    }
    if !s.half_extents.iter().all(|h| h.is_finite()) {
        return Err(nf("half_extents"));
    }
    if !s.corners.iter().all(finite3) {
        return Err(nf("corners"));
    }
    if s.half_extents.iter().any(|&h| h <= 0.0) {
        return Err(bad(format!(
            "half extents {:?} must be positive",
            s.half_extents
        )));
    }
    let n = Vec3(s.normal);
    if (n.norm() - 1.0).abs() > SOLE_TOLERANCE {
        return Err(bad(format!("normal {:?} is not a unit vector", s.normal)));
    }
    let c = Vec3(s.center);
    let corners: Vec<Vec3> = s.corners.iter().map(|k| Vec3(*k)).collect();
    let centroid = corners
        .iter()
        .fold(Vec3::ZERO, |acc, k| acc + *k)
        .scale(0.25);
    if (centroid - c).norm() > SOLE_TOLERANCE {
        return Err(bad(format!(
            "the corners' centroid {:?} is not the centre {:?}",
            centroid.0, s.center
        )));
    }
    for k in &corners {
        if (*k - c).dot(&n).abs() > SOLE_TOLERANCE {
            return Err(bad(format!(
                "corner {:?} is not in the plane through the centre normal to {:?}",
                k.0, s.normal
            )));
        }
    }
    // A rectangle with these half extents: from any corner, the other three
    // are at 2 hx, 2 hy and the diagonal (in some order).
    let [hx, hy] = s.half_extents;
    let mut expect = [2.0 * hx, 2.0 * hy, 2.0 * (hx * hx + hy * hy).sqrt()];
    expect.sort_by(f64::total_cmp);
    for (i, k) in corners.iter().enumerate() {
        let mut got = [0.0; 3];
        let mut m = 0;
        for (j, l) in corners.iter().enumerate() {
            if i != j {
                got[m] = (*l - *k).norm();
                m += 1;
            }
        }
        got.sort_by(f64::total_cmp);
        if got
            .iter()
            .zip(&expect)
            .any(|(g, e)| (g - e).abs() > SOLE_TOLERANCE)
        {
            return Err(bad(format!(
                "corners do not form a {} x {} rectangle (distances from corner {i}: {got:?})",
                2.0 * hx,
                2.0 * hy
            )));
        }
    }
    Ok(())
}

/// Whether two frames' bodies are the same, or parent and child (`None` is the world).
fn adjacent(model: &Model, a: Option<BodyId>, b: Option<BodyId>) -> bool {
    let parent = |x: Option<BodyId>| x.and_then(|x| model.bodies[x.0].parent);
    a == b || parent(a) == b || parent(b) == a
}

#[cfg(test)]
mod tests {
    use super::*;

    const SOLE: &str = r#"{ "name": "left_foot", "link": "foot", "center": [0.0, 0.0, -0.1],
        "half_extents": [0.1, 0.05], "normal": [0, 0, 1],
        "corners": [[0.1, 0.05, -0.1], [-0.1, 0.05, -0.1], [-0.1, -0.05, -0.1], [0.1, -0.05, -0.1]] }"#;

    fn doc(capsule_radius: &str, extra: &str) -> String {
        format!(
            r#"{{ "capsules": [ {{ "name": "shin", "link": "leg", "a": [0,0,0], "b": [0,0,-0.3], "radius": {capsule_radius} }} ],
                 "soles": [ {SOLE} ] {extra} }}"#
        )
    }

    const URDF: &str = r#"<robot name="r">
      <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
        <collision><origin xyz="0 0 0.5" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.1" length="0.4"/></geometry></collision>
        <collision name="ball"><geometry><sphere radius="0.2"/></geometry></collision>
        <collision><geometry><mesh filename="package://x/y.dae"/></geometry></collision>
      </link>
      <link name="leg"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
        <collision><origin xyz="0 0 -0.2"/><geometry><box size="0.1 0.2 0.4"/></geometry></collision>
      </link>
      <link name="foot"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="hip" type="revolute"><parent link="base"/><child link="leg"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
      <joint name="ankle" type="revolute"><parent link="leg"/><child link="foot"/><origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
    </robot>"#;

    #[test]
    fn a_valid_document_loads_and_validates() {
        let c = RobotCollision::from_json_str(&doc("0.05", "")).unwrap();
        assert_eq!(c.capsules.len(), 1);
        assert_eq!(c.soles[0].name, "left_foot");
        let model = crate::ModelBuilder::new().build_from_str(URDF).unwrap();
        c.validate(&model).unwrap();
    }

    #[test]
    fn negative_or_non_finite_radius_is_refused() {
        for r in ["-0.1", "0"] {
            let e = RobotCollision::from_json_str(&doc(r, "")).unwrap_err();
            assert!(
                matches!(e, CollisionError::InvalidRadius { ref geometry, .. } if geometry == "shin"),
                "{e}"
            );
        }
        // JSON has no NaN literal; a huge number overflows to infinity in serde_json's parser.
        let e = RobotCollision::from_json_str(&doc("1e400", "")).unwrap_err();
        assert!(
            matches!(
                e,
                CollisionError::Json { .. } | CollisionError::InvalidRadius { .. }
            ),
            "{e}"
        );
    }

    #[test]
    fn unknown_fields_are_refused() {
        let e = RobotCollision::from_json_str(&doc("0.05", r#", "capsuls": []"#)).unwrap_err();
        assert!(
            matches!(e, CollisionError::Json { ref message } if message.contains("capsuls")),
            "{e}"
        );
        let text = doc("0.05", "").replace(r#""radius": 0.05"#, r#""radius": 0.05, "colour": 1"#);
        let e = RobotCollision::from_json_str(&text).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
    }

    #[test]
    fn unknown_link_is_named() {
        let model = crate::ModelBuilder::new().build_from_str(URDF).unwrap();
        let c = RobotCollision::from_json_str(
            &doc("0.05", "").replace(r#""link": "leg""#, r#""link": "tibia""#),
        )
        .unwrap();
        let e = c.validate(&model).unwrap_err();
        assert_eq!(
            e,
            CollisionError::UnknownLink {
                geometry: "shin".into(),
                link: "tibia".into()
            }
        );
        assert!(e.to_string().contains("tibia"));
    }

    #[test]
    fn inconsistent_soles_are_refused() {
        let moved = doc("0.05", "").replace(
            "[0.1, 0.05, -0.1], [-0.1, 0.05",
            "[0.1, 0.05, -0.09], [-0.1, 0.05",
        );
        assert!(matches!(
            RobotCollision::from_json_str(&moved),
            Err(CollisionError::InvalidSole { .. })
        ));
        let wrong_extent = doc("0.05", "").replace("[0.1, 0.05]", "[0.1, 0.06]");
        assert!(matches!(
            RobotCollision::from_json_str(&wrong_extent),
            Err(CollisionError::InvalidSole { .. })
        ));
        let not_unit = doc("0.05", "").replace("[0, 0, 1]", "[0, 0, 2]");
        assert!(matches!(
            RobotCollision::from_json_str(&not_unit),
            Err(CollisionError::InvalidSole { .. })
        ));
    }

    #[test]
    fn pairs_must_name_capsules_on_non_adjacent_links() {
        let model = crate::ModelBuilder::new().build_from_str(URDF).unwrap();
        let two = r#"{ "capsules": [
            { "name": "torso", "link": "base", "a": [0,0,0], "b": [0,0,0.3], "radius": 0.1 },
            { "name": "shin", "link": "leg", "a": [0,0,0], "b": [0,0,-0.3], "radius": 0.05 },
            { "name": "toe", "link": "foot", "a": [0,0,0], "b": [0.1,0,0], "radius": 0.02 } ],
            "self_collision_pairs": [PAIRS] }"#;
        let c =
            RobotCollision::from_json_str(&two.replace("PAIRS", r#"["torso", "toe"]"#)).unwrap();
        c.validate(&model).unwrap();
        let c =
            RobotCollision::from_json_str(&two.replace("PAIRS", r#"["torso", "shin"]"#)).unwrap();
        assert!(matches!(
            c.validate(&model),
            Err(CollisionError::AdjacentPair { .. })
        ));
        let e = RobotCollision::from_json_str(&two.replace("PAIRS", r#"["torso", "hand"]"#))
            .unwrap_err();
        assert_eq!(
            e,
            CollisionError::UnknownCapsule {
                name: "hand".into()
            }
        );
        assert_eq!(
            c.non_adjacent_pairs(&model),
            vec![["torso".to_string(), "toe".to_string()]]
        );
    }

    #[test]
    fn urdf_fallback_reads_cylinders_spheres_and_boxes_and_skips_meshes() {
        let c = RobotCollision::from_urdf_str(URDF).unwrap();
        assert_eq!(c.capsules.len(), 2);
        assert_eq!(c.boxes.len(), 1);
        let cyl = &c.capsules[0];
        assert_eq!(cyl.name, "base_0");
        // Pitched by 90 degrees: the cylinder axis is the link's x axis.
        assert!(
            (cyl.a[0] - 0.2).abs() < 1e-12
                && (cyl.b[0] + 0.2).abs() < 1e-12
                && (cyl.a[2] - 0.5).abs() < 1e-12
        );
        assert_eq!(c.capsules[1].name, "ball");
        assert_eq!(c.capsules[1].a, c.capsules[1].b);
        let b = &c.boxes[0];
        assert_eq!(b.half_extents, [0.05, 0.1, 0.2]);
        let corners = b.corners();
        assert!(corners.iter().all(|k| (k[2] + 0.2).abs() <= 0.2 + 1e-12));
    }

    #[test]
    fn standing_posture_maps_to_a_configuration() {
        let model = crate::ModelBuilder::new()
            .floating(true)
            .build_from_str(URDF)
            .unwrap();
        let c = RobotCollision::from_json_str(r#"{ "standing_posture": { "hip": 0.3 } }"#).unwrap();
        c.validate(&model).unwrap();
        let q = c.standing_configuration(&model).unwrap();
        assert_eq!(
            q[model.bodies[model.joint_body("hip").unwrap().0].idx_q],
            0.3
        );
        let c =
            RobotCollision::from_json_str(r#"{ "standing_posture": { "knee": 0.3 } }"#).unwrap();
        assert_eq!(
            c.validate(&model),
            Err(CollisionError::UnknownJoint {
                name: "knee".into()
            })
        );
    }
}
