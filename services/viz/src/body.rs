//! The robot's drawable body, posed by forward kinematics of `q`: for each
//! link, the URDF's visual meshes that Rerun loads (see [`crate::mesh`])
//! and the collision geometry (capsules, boxes, soles of
//! `robots/<id>/collision.json`, or the URDF's own `<collision>`
//! primitives). A link whose every `<visual>` is a drawable mesh is drawn
//! with its meshes; any other link (a visual primitive shape, a mesh file
//! that is missing or in a format Rerun does not load, no visual at all)
//! with its collision geometry, plus whatever meshes it has. Soles are
//! always drawn.

use std::path::Path;

use strata_control::Shape;
use strata_control::geometry::{Proximity, capsule_shape};
use strata_model::spatial::{Mat3, Se3, Vec3, shortest_arc_from_z};
use strata_model::{
    Capsule, CollisionBox, Data, FrameId, LoadedRobot, Model, PackagePath, RobotCollision,
    RobotLoadError, Sole, frames_forward_kinematics,
};

use crate::error::VizError;
use crate::mesh::{SkippedMesh, VisualMesh, Visuals};

/// The geometry attached to one link, in the link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkGeometry {
    /// URDF link name.
    pub link: String,
    /// Its frame in the model.
    pub frame: FrameId,
    /// Capsules on the link.
    pub capsules: Vec<Capsule>,
    /// Boxes on the link.
    pub boxes: Vec<CollisionBox>,
    /// Foot soles on the link.
    pub soles: Vec<Sole>,
    /// The link's drawable visual meshes.
    pub meshes: Vec<VisualMesh>,
    /// Whether `meshes` are all of the link's `<visual>`s (none is a
    /// primitive shape or a skipped mesh): then they replace its capsules
    /// and boxes in the view.
    pub meshes_complete: bool,
}

/// Where a capsule of length `length` along +Z starting at the origin must
/// be moved to span the segment `a`-`b`: translated to `a`, rotated by
/// `quaternion` (`[x, y, z, w]`, the shortest arc from +Z to `b - a`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CapsulePlacement {
    /// The first end, `a`.
    pub translation: Vec3,
    /// The rotation from +Z to the segment's direction.
    pub quaternion: [f64; 4],
    /// `|b - a|`; 0 for a sphere.
    pub length: f64,
}

impl CapsulePlacement {
    /// The placement of the segment `a`-`b`.
    pub fn of_segment(a: &Vec3, b: &Vec3) -> CapsulePlacement {
        let d = *b - *a;
        let length = d.norm();
        let quaternion = shortest_arc_from_z(&d);
        CapsulePlacement {
            translation: *a,
            quaternion,
            length,
        }
    }
}

/// The robot's model, its geometry grouped by link, and a kinematics
/// workspace.
pub struct RobotBody {
    model: Model,
    collision: RobotCollision,
    links: Vec<LinkGeometry>,
    skipped_meshes: Vec<SkippedMesh>,
    data: Data,
}

impl RobotBody {
    /// Loads `<robot_dir>/<robot>.urdf` (floating base) and its collision
    /// description (`collision.json` beside it, or the URDF's `<collision>`
    /// primitives) as the controller does ([`LoadedRobot::load`]), and its
    /// visual meshes ([`Visuals::of_urdf`], resolved against `robot_dir`).
    pub fn load(
        robot: &str,
        robot_dir: &Path,
        packages: &PackagePath,
    ) -> Result<RobotBody, VizError> {
        let LoadedRobot {
            model,
            collision,
            urdf,
        } = LoadedRobot::load(robot_dir, robot)?;
        let visuals = std::fs::read_to_string(&urdf)
            .map_err(|e| e.to_string())
            .and_then(|text| urdf_rs::read_from_string(&text).map_err(|e| e.to_string()))
            .map(|description| Visuals::of_urdf(&description, robot_dir, packages))
            .map_err(|message| VizError::Visuals {
                path: urdf.clone(),
                message,
            })?;
        RobotBody::new(model, collision, visuals)
            .map_err(|source| VizError::Robot(RobotLoadError::Mismatch { path: urdf, source }))
    }

    /// Groups `collision` and `visuals` by link after checking the collision
    /// geometry against `model`; a visual mesh of a link that is not a frame
    /// of `model` is left out.
    pub fn new(
        model: Model,
        collision: RobotCollision,
        visuals: Visuals,
    ) -> Result<RobotBody, strata_model::CollisionError> {
        collision.validate(&model)?;
        let mut links: Vec<LinkGeometry> = Vec::new();
        for c in &collision.capsules {
            let i = link_entry(&mut links, &model, &c.link);
            links[i].capsules.push(c.clone());
        }
        for b in &collision.boxes {
            let i = link_entry(&mut links, &model, &b.link);
            links[i].boxes.push(b.clone());
        }
        for s in &collision.soles {
            let i = link_entry(&mut links, &model, &s.link);
            links[i].soles.push(s.clone());
        }
        for v in visuals.links {
            if model.frame_id(&v.link).is_none() {
                continue;
            }
            let i = link_entry(&mut links, &model, &v.link);
            links[i].meshes = v.meshes;
            links[i].meshes_complete = v.complete;
        }
        let data = Data::new(&model);
        Ok(RobotBody {
            model,
            collision,
            links,
            skipped_meshes: visuals.skipped,
            data,
        })
    }

    /// The kinematic model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The links that carry geometry: those with collision geometry in the
    /// order of the collision description, then those with visual meshes
    /// only, in URDF order.
    pub fn links(&self) -> &[LinkGeometry] {
        &self.links
    }

    /// The URDF's visual meshes that are not drawn (missing file or a
    /// format Rerun does not load), in URDF order.
    pub fn skipped_meshes(&self) -> &[SkippedMesh] {
        &self.skipped_meshes
    }

    /// Forward kinematics at `q` (`nq` finite values); the poses below are
    /// those of the latest successful update.
    pub fn update(&mut self, q: &[f64]) -> Result<(), VizError> {
        if q.len() != self.model.nq || !q.iter().all(|x| x.is_finite()) {
            return Err(VizError::Configuration {
                expected: self.model.nq,
                got: q.len(),
            });
        }
        let mut q = q.to_vec();
        if self.model.is_floating() {
            let n = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
            if n < 1e-9 {
                return Err(VizError::Configuration {
                    expected: self.model.nq,
                    got: q.len(),
                });
            }
            q[3..7].iter_mut().for_each(|x| *x /= n);
        }
        frames_forward_kinematics(&self.model, &mut self.data, &q);
        Ok(())
    }

    /// `world_from_link` of a link of [`RobotBody::links`].
    pub fn world_from_link(&self, link: &LinkGeometry) -> Se3 {
        self.data.world_from_frame[link.frame.0]
    }

    /// Every capsule in world coordinates: `(name, a, b, radius)`.
    pub fn world_capsules(&self) -> Vec<(&str, Vec3, Vec3, f64)> {
        let mut out = Vec::new();
        for link in &self.links {
            let x = self.world_from_link(link);
            for c in &link.capsules {
                out.push((
                    c.name.as_str(),
                    x.act_point(&Vec3(c.a)),
                    x.act_point(&Vec3(c.b)),
                    c.radius,
                ));
            }
        }
        out
    }

    /// The soles of the collision description, in its order (that of a
    /// base estimate's contacts).
    pub fn soles(&self) -> &[Sole] {
        &self.collision.soles
    }

    /// The world position of the centre of the sole `name`.
    pub fn sole_center(&self, name: &str) -> Option<Vec3> {
        let sole = self.collision.sole(name)?;
        let frame = self.model.frame_id(&sole.link)?;
        Some(self.data.world_from_frame[frame.0].act_point(&Vec3(sole.center)))
    }

    /// For each obstacle, the closest pair of points between it and the
    /// robot's capsules (the smallest signed distance over the capsules);
    /// `None` for a robot without capsules.
    pub fn clearance(&self, obstacles: &[Shape]) -> Vec<Option<Proximity>> {
        let capsules = self.world_capsules();
        obstacles
            .iter()
            .map(|shape| {
                capsules
                    .iter()
                    .map(|(_, a, b, r)| capsule_shape(a, b, *r, shape))
                    .min_by(|p, q| p.distance.total_cmp(&q.distance))
            })
            .collect()
    }
}

/// The index of `link`'s entry in `links`, added when missing.
fn link_entry(links: &mut Vec<LinkGeometry>, model: &Model, link: &str) -> usize {
    if let Some(i) = links.iter().position(|l| l.link == link) {
        return i;
    }
    links.push(LinkGeometry {
        link: link.to_string(),
        // `RobotCollision::validate` and `RobotBody::new` checked that every
        // link is a frame.
        frame: model.frame_id(link).unwrap_or(FrameId(0)),
        capsules: Vec::new(),
        boxes: Vec::new(),
        soles: Vec::new(),
        meshes: Vec::new(),
        meshes_complete: false,
    });
    links.len() - 1
}

/// A box's rotation in its link frame as a quaternion `[x, y, z, w]`.
pub fn box_quaternion(b: &CollisionBox) -> [f64; 4] {
    let [r, p, y] = b.rpy;
    Mat3::from_rpy(r, p, y).to_quaternion()
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    fn robots() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
    }

    fn jvrc1() -> RobotBody {
        RobotBody::load("jvrc1", &robots().join("jvrc1"), &PackagePath::new()).unwrap()
    }

    fn rotate_z(q: &[f64; 4]) -> Vec3 {
        Mat3::from_quaternion(q).col(2)
    }

    #[test]
    fn capsule_placement_rotates_z_onto_the_segment() {
        let a = Vec3::new(0.1, -0.2, 0.3);
        for d in [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(0.0, 0.0, -0.5),
            Vec3::new(-0.3, 0.4, -0.1),
        ] {
            let p = CapsulePlacement::of_segment(&a, &(a + d));
            assert_eq!(p.translation, a);
            assert!((p.length - d.norm()).abs() < 1e-12);
            let z = rotate_z(&p.quaternion);
            assert!((z - d.scale(1.0 / d.norm())).norm() < 1e-9, "{d:?}");
        }
        let sphere = CapsulePlacement::of_segment(&a, &a);
        assert_eq!(sphere.length, 0.0);
        assert_eq!(sphere.quaternion, [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn jvrc1_geometry_is_grouped_by_link() {
        let body = jvrc1();
        let text = std::fs::read_to_string(robots().join("jvrc1/collision.json")).unwrap();
        let c = RobotCollision::from_json_str(&text).unwrap();
        let capsules: usize = body.links().iter().map(|l| l.capsules.len()).sum();
        let soles: usize = body.links().iter().map(|l| l.soles.len()).sum();
        assert_eq!(capsules, c.capsules.len());
        assert_eq!(soles, c.soles.len());
        for link in body.links() {
            assert_eq!(body.model().frames[link.frame.0].name, link.link);
        }
    }

    #[test]
    fn capsules_follow_the_base_pose_of_q() {
        let mut body = jvrc1();
        let mut q = body.model().neutral();
        body.update(&q).unwrap();
        let before: Vec<(Vec3, Vec3)> = body.world_capsules().iter().map(|c| (c.1, c.2)).collect();
        // Lift the base by 1 m and turn it half a turn about Z.
        q[2] += 1.0;
        q[3..7].copy_from_slice(&[0.0, 0.0, 1.0, 0.0]);
        body.update(&q).unwrap();
        let turn = |p: Vec3| Vec3::new(-p.x(), -p.y(), p.z() + 1.0);
        for ((a0, b0), (_, a, b, _)) in before.iter().zip(body.world_capsules()) {
            assert!((turn(*a0) - a).norm() < 1e-9);
            assert!((turn(*b0) - b).norm() < 1e-9);
        }
    }

    #[test]
    fn soles_are_under_the_robot_and_named() {
        let mut body = jvrc1();
        let q = body.model().neutral();
        body.update(&q).unwrap();
        let left = body.sole_center("left_foot").unwrap();
        let right = body.sole_center("right_foot").unwrap();
        assert!(left.y() > right.y());
        assert!(left.z() < 0.0 && right.z() < 0.0);
        assert!(body.sole_center("no_such_sole").is_none());
    }

    #[test]
    fn clearance_is_the_smallest_capsule_distance_to_each_obstacle() {
        let mut body = jvrc1();
        let q = body.model().neutral();
        body.update(&q).unwrap();
        let far = Shape::Sphere {
            center: Vec3::new(5.0, 0.0, 0.0),
            radius: 0.5,
        };
        let near = Shape::Sphere {
            center: Vec3::new(1.0, 0.0, 0.0),
            radius: 0.1,
        };
        let out = body.clearance(&[far, near]);
        let (d_far, d_near) = (out[0].unwrap().distance, out[1].unwrap().distance);
        assert!(d_near < d_far);
        let best = body
            .world_capsules()
            .iter()
            .map(|(_, a, b, r)| capsule_shape(a, b, *r, &near).distance)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(d_near, best);
    }

    #[test]
    fn a_configuration_of_the_wrong_size_or_not_finite_is_refused() {
        let mut body = jvrc1();
        let mut q = body.model().neutral();
        assert!(body.update(&q[1..]).is_err());
        q[9] = f64::NAN;
        assert!(body.update(&q).is_err());
        q[9] = 0.0;
        q[3..7].copy_from_slice(&[0.0; 4]);
        assert!(body.update(&q).is_err());
    }

    #[test]
    fn fixed_base_urdf_without_collision_file_uses_its_collision_elements() {
        let body =
            RobotBody::load("planar3", &robots().join("planar3"), &PackagePath::new()).unwrap();
        assert!(body.model().nq > 0);
        for link in body.links() {
            assert!(body.model().frame_id(&link.link).is_some());
        }
    }
}
