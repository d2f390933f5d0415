//! Building from a spec, per primitive: what a [`PrimitiveKind`] names
//! (frames, joints, capsules, soles) resolved against the robot into a
//! [`Resolved`]. Reads the robot model and its collision model; writes
//! nothing else. Runs once, from [`super::build`].

use strata_model::spatial::{Mat3, Vec3};
use strata_model::{BodyId, FrameId, JointLimits, Model, RobotCollision};

use super::model::{CapsuleRef, LimitRow, Resolved};
use super::tolerances::PARALLEL_AXES;
use super::validate::finite;
use crate::bounds::kind_out_of_bounds;
use crate::error::ControlError;
use crate::spec::{MirrorPair, PrimitiveKind, PrimitiveSpec};

/// What a primitive's names are resolved against.
pub(crate) struct Resolver<'a> {
    /// The robot.
    pub(crate) model: &'a Model,
    /// Its collision model, when it has one.
    pub(crate) collision: Option<&'a RobotCollision>,
    /// Names of [`Resolver::capsules`].
    pub(crate) capsule_names: &'a [String],
    /// The robot's capsules.
    pub(crate) capsules: &'a [CapsuleRef],
    /// The actuated DoFs (a posture or limit with no joints takes them all).
    pub(crate) actuated: &'a [usize],
    /// Every DoF's position limits.
    pub(crate) limits: &'a [JointLimits],
}

/// The selected rows of six (`sel[..n]`).
fn normalize_rows(axes: &[bool]) -> ([usize; 6], usize) {
    let mut sel = [0usize; 6];
    let mut n = 0;
    for (i, &on) in axes.iter().enumerate() {
        if on {
            sel[n] = i;
            n += 1;
        }
    }
    (sel, n)
}

impl Resolver<'_> {
    /// Resolves primitive `ps`.
    pub(crate) fn resolve(&self, ps: &PrimitiveSpec) -> Result<Resolved, ControlError> {
        let name = &ps.name;
        if let Some((field, reason)) = kind_out_of_bounds(&ps.kind) {
            return Err(ControlError::OutOfRange {
                primitive: name.to_string(),
                field,
                reason,
            });
        }
        Ok(match &ps.kind {
            PrimitiveKind::Position {
                frame: f,
                offset,
                axes,
            } => {
                self.check3(name, offset, "offset")?;
                let axes = [axes[0], axes[1], axes[2], false, false, false];
                self.frame_task(name, f, Vec3(*offset), &axes)?
            }
            PrimitiveKind::Orientation { frame: f, axes } => {
                let axes = [false, false, false, axes[0], axes[1], axes[2]];
                self.frame_task(name, f, Vec3::ZERO, &axes)?
            }
            PrimitiveKind::Pose {
                frame: f,
                offset,
                axes,
            } => {
                self.check3(name, offset, "offset")?;
                self.frame_task(name, f, Vec3(*offset), axes)?
            }
            PrimitiveKind::CenterOfMass { axes } => {
                no_rows(name, axes)?;
                let (sel, n) = normalize_rows(&[axes[0], axes[1], axes[2], false, false, false]);
                Resolved::Com { sel, n }
            }
            PrimitiveKind::JointPosture { joints } => Resolved::JointPosture {
                dofs: self.dofs(name, joints)?,
            },
            PrimitiveKind::EffortPosture { joints } => Resolved::EffortPosture {
                dofs: self.dofs(name, joints)?,
            },
            PrimitiveKind::SymmetryPosture { pairs } => self.symmetry(name, pairs)?,
            PrimitiveKind::JointLimits { joints } => self.joint_limits(name, joints)?,
            PrimitiveKind::Obstacles { capsules } => self.obstacles(name, capsules)?,
            PrimitiveKind::SelfCollision { pairs } => self.self_collision(name, pairs)?,
            PrimitiveKind::Foot { sole, friction } => self.foot(name, sole, *friction)?,
            PrimitiveKind::PointContact {
                frame: f,
                offset,
                friction,
            } => {
                self.check3(name, offset, "offset")?;
                let (fid, body) = self.frame(name, f)?;
                let x = self.model.frames[fid.0].body_from_frame;
                Resolved::Point {
                    frame: fid,
                    body,
                    offset: x.act_point(&Vec3(*offset)),
                    friction: *friction,
                }
            }
        })
    }

    /// A symmetry posture over joint pairs.
    fn symmetry(&self, name: &str, pairs: &[MirrorPair]) -> Result<Resolved, ControlError> {
        let mut out = Vec::new();
        for pr in pairs {
            let l = self.dofs(name, std::slice::from_ref(&pr.left))?[0];
            let r = self.dofs(name, std::slice::from_ref(&pr.right))?[0];
            if !pr.sign.is_finite() {
                return Err(ControlError::NonFinite {
                    primitive: name.to_string(),
                    field: "sign",
                });
            }
            out.push((l, r, pr.sign));
        }
        Ok(Resolved::Symmetry { pairs: out })
    }

    /// One row per finite limit side of each joint.
    fn joint_limits(&self, name: &str, joints: &[String]) -> Result<Resolved, ControlError> {
        let mut rows = Vec::new();
        for d in self.dofs(name, joints)? {
            let l = self.limits[d];
            if l.lower.is_finite() {
                rows.push(LimitRow {
                    dof: d,
                    side: 1.0,
                    limit: l.lower,
                });
            }
            if l.upper.is_finite() {
                rows.push(LimitRow {
                    dof: d,
                    side: -1.0,
                    limit: l.upper,
                });
            }
        }
        Ok(Resolved::JointLimits { rows })
    }

    /// Obstacle rows of the named capsules (every capsule when empty).
    fn obstacles(&self, name: &str, names: &[String]) -> Result<Resolved, ControlError> {
        self.need_collision(name)?;
        let idx: Vec<usize> = if names.is_empty() {
            (0..self.capsules.len()).collect()
        } else {
            names
                .iter()
                .map(|c| self.capsule_index(name, c))
                .collect::<Result<_, _>>()?
        };
        Ok(Resolved::Obstacles { capsules: idx })
    }

    /// Self-collision rows of the named pairs (the collision model's when empty).
    fn self_collision(&self, name: &str, pairs: &[[String; 2]]) -> Result<Resolved, ControlError> {
        let c = self.need_collision(name)?;
        let list: Vec<[String; 2]> = if pairs.is_empty() {
            c.self_collision_pairs.clone()
        } else {
            pairs.to_vec()
        };
        let mut out = Vec::new();
        for [a, b] in &list {
            out.push((self.capsule_index(name, a)?, self.capsule_index(name, b)?));
        }
        Ok(Resolved::SelfCollision { pairs: out })
    }

    /// A frame task on the selected `axes` (three linear, three angular).
    fn frame_task(
        &self,
        name: &str,
        f: &str,
        offset: Vec3,
        axes: &[bool; 6],
    ) -> Result<Resolved, ControlError> {
        no_rows(name, axes)?;
        let (frame, body) = self.frame(name, f)?;
        let (sel, n) = normalize_rows(axes);
        Ok(Resolved::Frame {
            frame,
            body,
            offset,
            sel,
            n,
        })
    }

    /// A foot support on sole `sole`.
    fn foot(&self, name: &str, sole: &str, friction: f64) -> Result<Resolved, ControlError> {
        let c = self.need_collision(name)?;
        let s = c.sole(sole).ok_or_else(|| ControlError::UnknownGeometry {
            primitive: name.to_string(),
            name: sole.to_string(),
        })?;
        let (fid, body) = self.frame(name, &s.link)?;
        let x = self.model.frames[fid.0].body_from_frame;
        let n_body = x.rotation.mul_vec(&Vec3(s.normal));
        Ok(Resolved::Foot {
            frame: fid,
            body,
            offset: x.act_point(&Vec3(s.center)),
            sole_from_body: sole_rotation(&n_body, &x.rotation).transpose(),
            half: s.half_extents,
            friction,
        })
    }

    /// A frame and its body (a frame fixed to the world is refused).
    fn frame(&self, name: &str, f: &str) -> Result<(FrameId, BodyId), ControlError> {
        let id = self
            .model
            .frame_id(f)
            .ok_or_else(|| ControlError::UnknownFrame {
                primitive: name.to_string(),
                name: f.to_string(),
            })?;
        let body = self.model.frames[id.0]
            .body
            .ok_or_else(|| ControlError::OutOfRange {
                primitive: name.to_string(),
                field: "frame",
                reason: format!("frame '{f}' is fixed to the world"),
            })?;
        Ok((id, body))
    }

    /// The actuated DoFs of `joints` (every actuated DoF when empty).
    fn dofs(&self, name: &str, joints: &[String]) -> Result<Vec<usize>, ControlError> {
        if joints.is_empty() {
            return Ok(self.actuated.to_vec());
        }
        joints
            .iter()
            .map(|j| match self.model.dof_index(j) {
                Some(d) if self.actuated.contains(&d) => Ok(d),
                _ => Err(ControlError::UnknownJoint {
                    primitive: name.to_string(),
                    name: j.clone(),
                }),
            })
            .collect()
    }

    /// A finite 3-vector.
    fn check3(&self, name: &str, x: &[f64; 3], field: &'static str) -> Result<(), ControlError> {
        if finite(x) {
            Ok(())
        } else {
            Err(ControlError::NonFinite {
                primitive: name.to_string(),
                field,
            })
        }
    }

    /// The collision model, which this primitive needs.
    fn need_collision(&self, name: &str) -> Result<&RobotCollision, ControlError> {
        self.collision
            .ok_or_else(|| ControlError::NoCollisionModel {
                primitive: name.to_string(),
            })
    }

    /// A capsule's index by name.
    fn capsule_index(&self, name: &str, c: &str) -> Result<usize, ControlError> {
        self.capsule_names
            .iter()
            .position(|n| n == c)
            .ok_or_else(|| ControlError::UnknownGeometry {
                primitive: name.to_string(),
                name: c.to_string(),
            })
    }
}

/// At least one axis selected.
fn no_rows(name: &str, axes: &[bool]) -> Result<(), ControlError> {
    if axes.iter().any(|a| *a) {
        Ok(())
    } else {
        Err(ControlError::OutOfRange {
            primitive: name.to_string(),
            field: "axes",
            reason: "no axis selected".into(),
        })
    }
}

/// A rotation `body_from_sole` whose z axis is the sole normal (in the body)
/// and whose x axis follows the link frame's x as closely as possible.
fn sole_rotation(n: &Vec3, body_from_link: &Mat3) -> Mat3 {
    let z = n.scale(1.0 / n.norm());
    let lx = body_from_link.col(0);
    let mut x = lx - z.scale(lx.dot(&z));
    if x.norm() < PARALLEL_AXES {
        x = Vec3::new(0.0, 1.0, 0.0).cross(&z);
    }
    let x = x.scale(1.0 / x.norm());
    let y = z.cross(&x);
    Mat3([
        [x.x(), y.x(), z.x()],
        [x.y(), y.y(), z.y()],
        [x.z(), y.z(), z.z()],
    ])
}
