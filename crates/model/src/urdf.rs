//! URDF -> [`Model`].
//!
//! What is read: links (`<inertial>`), joints (`type`, `<origin>`, `<axis>`,
//! `<limit>`, `<dynamics>`, `<mimic>`). What is ignored: visual and collision
//! geometry (other crates read it), materials, transmissions, Gazebo tags,
//! `<calibration>` and `<safety_controller>`. Mesh files are never opened.
//!
//! Every number must be finite and within the physical bounds of
//! [`crate::urdf_bounds`]. A mimic joint without an effort limit (no
//! `<limit>`, or `effort="0"`) takes its master's: the master's actuator
//! drives the coupled mechanism, so no joint has an infinite limit.

use std::collections::HashMap;

use crate::error::ModelError;
use crate::model::{Body, BodyId, Frame, JointKind, JointLimits, Mimic, Model};
use crate::spatial::{Inertia, Mat3, Se3, Vec3};
use crate::urdf_bounds::*;

/// Options for building a [`Model`] from URDF.
///
/// ```no_run
/// let model = strata_model::ModelBuilder::new()
///     .floating(true)
///     .lock_joint("R_UTHUMB", 0.0)
///     .build_from_file("robots/jvrc1/jvrc1.urdf")?;
/// # Ok::<(), strata_model::ModelError>(())
/// ```
#[derive(Clone, Debug, Default)]
pub struct ModelBuilder {
    floating: bool,
    honour_mimic: bool,
    locked: Vec<(String, f64)>,
    gravity: Option<Vec3>,
}

impl ModelBuilder {
    /// A fixed-base builder with mimic joints independent and nothing locked.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds a free-flyer joint between the world and the root link.
    pub fn floating(mut self, floating: bool) -> Self {
        self.floating = floating;
        self
    }
    /// Honours URDF `<mimic>` tags: a mimic joint follows its master and has
    /// no degree of freedom of its own. Off by default (as in Pinocchio,
    /// mimic joints are then independent DoFs).
    pub fn honour_mimic(mut self, honour: bool) -> Self {
        self.honour_mimic = honour;
        self
    }
    /// Locks a joint at a position: it becomes a fixed joint and the reduced
    /// model has one DoF less (as Pinocchio's `buildReducedModel`).
    pub fn lock_joint(mut self, name: impl Into<String>, position: f64) -> Self {
        self.locked.push((name.into(), position));
        self
    }
    /// Overrides gravity (world frame, m/s^2; default `[0, 0, -9.81]`).
    pub fn gravity(mut self, g: [f64; 3]) -> Self {
        self.gravity = Some(Vec3(g));
        self
    }
    /// Reads and builds a URDF file.
    pub fn build_from_file(&self, path: impl AsRef<std::path::Path>) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        self.build_named(&text, &path.display().to_string())
    }
    /// Builds from URDF text.
    pub fn build_from_str(&self, urdf: &str) -> Result<Model, ModelError> {
        self.build_named(urdf, "the input")
    }

    fn build_named(&self, text: &str, origin: &str) -> Result<Model, ModelError> {
        let markup = without_comments(text);
        if is_unexpanded_xacro(&markup) {
            return Err(ModelError::Xacro {
                path: origin.to_string(),
            });
        }
        check_joint_types(&markup)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Malformed {
            message: e.to_string(),
        })?;
        self.build(&robot)
    }

    fn build(&self, robot: &urdf_rs::Robot) -> Result<Model, ModelError> {
        validate_numbers(robot)?;
        validate_bounds(robot)?;
        if robot.links.is_empty() {
            return Err(ModelError::NoLinks);
        }
        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut joint_names = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), i).is_some() {
                return Err(ModelError::DuplicateName {
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
        }
        for (name, _) in &self.locked {
            if !joint_names.contains_key(name.as_str()) {
                return Err(ModelError::UnknownJoint { name: name.clone() });
            }
        }
        // Tree structure: children of each link in joint declaration order.
        let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let p =
                *link_index
                    .get(j.parent.link.as_str())
                    .ok_or_else(|| ModelError::UnknownLink {
                        joint: j.name.clone(),
                        link: j.parent.link.clone(),
                    })?;
            let c =
                *link_index
                    .get(j.child.link.as_str())
                    .ok_or_else(|| ModelError::UnknownLink {
                        joint: j.name.clone(),
                        link: j.child.link.clone(),
                    })?;
            if let Some(prev) = parent_joint[c] {
                return Err(ModelError::MultipleParents {
                    link: j.child.link.clone(),
                    first: robot.joints[prev].name.clone(),
                    second: j.name.clone(),
                });
            }
            parent_joint[c] = Some(ji);
            children[p].push(ji);
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        let root = match roots.as_slice() {
            [] => {
                return Err(ModelError::JointCycle {
                    link: robot.links[0].name.clone(),
                });
            }
            [r] => *r,
            _ => {
                return Err(ModelError::MultipleRoots {
                    roots: roots.iter().map(|&r| robot.links[r].name.clone()).collect(),
                });
            }
        };

        let mut st = State::default();
        // Where each link sits: (body or world, body_from_link).
        let mut placed: Vec<Option<(Option<usize>, Se3)>> = vec![None; robot.links.len()];
        let root_link = &robot.links[root];
        if self.floating {
            st.push_body(
                root_link.name.clone(),
                "root_joint".into(),
                None,
                JointKind::Free,
                Se3::IDENTITY,
                JointLimits::NONE,
                (0.0, 0.0),
            );
            placed[root] = Some((Some(0), Se3::IDENTITY));
        } else {
            placed[root] = Some((None, Se3::IDENTITY));
        }
        // Depth-first walk in declaration order with an explicit stack.
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        let mut mimic_of: Vec<(usize, String, f64, f64)> = Vec::new();
        while let Some(ji) = stack.pop() {
            let j = &robot.joints[ji];
            let p = link_index[j.parent.link.as_str()];
            let c = link_index[j.child.link.as_str()];
            let (pbody, body_from_parent_link) =
                placed[p].expect("parent placed before child in a DFS");
            let origin = pose(&j.origin);
            let body_from_joint = body_from_parent_link.compose(&origin);
            let locked = self
                .locked
                .iter()
                .find(|(n, _)| n == &j.name)
                .map(|(_, v)| *v);
            let axis = Vec3(j.axis.xyz.0);
            let moving = !matches!(j.joint_type, urdf_rs::JointType::Fixed) && locked.is_none();
            if matches!(
                j.joint_type,
                urdf_rs::JointType::Revolute
                    | urdf_rs::JointType::Continuous
                    | urdf_rs::JointType::Prismatic
            ) && axis.norm() < 1e-12
            {
                return Err(ModelError::ZeroAxis {
                    joint: j.name.clone(),
                });
            }
            let unit = if axis.norm() > 0.0 {
                axis.scale(1.0 / axis.norm())
            } else {
                axis
            };
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    JointKind::Revolute { axis: unit }
                }
                urdf_rs::JointType::Prismatic => JointKind::Prismatic { axis: unit },
                urdf_rs::JointType::Fixed => JointKind::Revolute {
                    axis: Vec3::new(0.0, 0.0, 1.0),
                },
                ref other => {
                    return Err(ModelError::UnsupportedJointType {
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                    });
                }
            };
            if moving {
                let limits = joint_limits(j, robot)?;
                let damping = j
                    .dynamics
                    .as_ref()
                    .map_or((0.0, 0.0), |d| (d.damping, d.friction));
                let b = st.push_body(
                    j.child.link.clone(),
                    j.name.clone(),
                    pbody,
                    kind,
                    body_from_joint,
                    limits,
                    damping,
                );
                if self.honour_mimic
                    && let Some(m) = &j.mimic
                {
                    mimic_of.push((
                        b,
                        m.joint.clone(),
                        m.multiplier.unwrap_or(1.0),
                        m.offset.unwrap_or(0.0),
                    ));
                }
                placed[c] = Some((Some(b), Se3::IDENTITY));
            } else {
                let at_value = match (locked, kind) {
                    (Some(v), JointKind::Revolute { axis })
                        if j.joint_type != urdf_rs::JointType::Fixed =>
                    {
                        Se3::new(Mat3::from_axis_angle(&axis, v), Vec3::ZERO)
                    }
                    (Some(v), JointKind::Prismatic { axis }) => {
                        Se3::new(Mat3::IDENTITY, axis.scale(v))
                    }
                    _ => Se3::IDENTITY,
                };
                placed[c] = Some((pbody, body_from_joint.compose(&at_value)));
            }
            stack.extend(children[c].iter().rev().copied());
        }
        if let Some(l) = placed.iter().position(|p| p.is_none()) {
            return Err(ModelError::JointCycle {
                link: robot.links[l].name.clone(),
            });
        }

        // Inertias of every link into its body; frames for every link.
        let mut frames = Vec::with_capacity(robot.links.len());
        for (li, link) in robot.links.iter().enumerate() {
            let (body, body_from_link) = placed[li].expect("all links placed");
            let welded = body.is_none_or(|b| st.bodies[b].name != link.name);
            let inertia = link_inertia(link, welded)?;
            if let Some(b) = body {
                st.bodies[b].inertia = st.bodies[b]
                    .inertia
                    .add(&inertia.transformed(&body_from_link));
            }
            frames.push(Frame {
                name: link.name.clone(),
                body: body.map(BodyId),
                body_from_frame: body_from_link,
            });
        }

        // Every moving joint must carry some mass in its subtree.
        let nb = st.bodies.len();
        let mut subtree_mass: Vec<f64> = st.bodies.iter().map(|b| b.inertia.mass).collect();
        for i in (0..nb).rev() {
            if let Some(BodyId(p)) = st.bodies[i].parent {
                subtree_mass[p] += subtree_mass[i];
            }
        }
        for (i, b) in st.bodies.iter().enumerate() {
            if subtree_mass[i] <= 0.0 {
                return Err(ModelError::MissingInertia {
                    link: b.name.clone(),
                    joint: b.joint_name.clone(),
                });
            }
        }

        // Degrees of freedom, in body order; honoured mimic joints take none.
        let mimic_bodies: HashMap<usize, (String, f64, f64)> = mimic_of
            .into_iter()
            .map(|(b, m, k, o)| (b, (m, k, o)))
            .collect();
        let mut nq = 0;
        let mut nv = 0;
        let mut dof_names = Vec::new();
        for (i, b) in st.bodies.iter_mut().enumerate() {
            if mimic_bodies.contains_key(&i) {
                continue;
            }
            b.idx_q = nq;
            b.idx_v = nv;
            nq += b.kind.nq();
            nv += b.kind.nv();
            if b.kind == JointKind::Free {
                dof_names.extend(
                    [
                        "base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz",
                    ]
                    .map(String::from),
                );
            } else {
                dof_names.push(b.joint_name.clone());
            }
        }
        for (&i, (master, k, o)) in &mimic_bodies {
            let m = st
                .bodies
                .iter()
                .position(|b| &b.joint_name == master)
                .ok_or_else(|| {
                    if joint_names.contains_key(master.as_str()) {
                        ModelError::InvalidMimic {
                            joint: st.bodies[i].joint_name.clone(),
                            master: master.clone(),
                        }
                    } else {
                        ModelError::UnknownJoint {
                            name: master.clone(),
                        }
                    }
                })?;
            if mimic_bodies.contains_key(&m) || st.bodies[m].kind == JointKind::Free {
                return Err(ModelError::InvalidMimic {
                    joint: st.bodies[i].joint_name.clone(),
                    master: master.clone(),
                });
            }
            let (iq, iv) = (st.bodies[m].idx_q, st.bodies[m].idx_v);
            let b = &mut st.bodies[i];
            b.idx_q = iq;
            b.idx_v = iv;
            b.mimic = Some(Mimic {
                multiplier: *k,
                offset: *o,
            });
        }
        // Motion axes and the DoF-level tree.
        let mut axis_body = Vec::new();
        let mut axis_dof = Vec::new();
        let mut axis_scale = Vec::new();
        let mut body_axis = Vec::with_capacity(nb);
        for (i, b) in st.bodies.iter().enumerate() {
            body_axis.push(axis_body.len());
            for k in 0..b.kind.nv() {
                axis_body.push(i);
                axis_dof.push(b.idx_v + k);
                axis_scale.push(b.mimic.map_or(1.0, |m| m.multiplier));
            }
        }
        let has_mimic = st.bodies.iter().any(|b| b.mimic.is_some());
        let mut dof_parent = vec![None; nv];
        if has_mimic {
            for (k, p) in dof_parent.iter_mut().enumerate() {
                *p = k.checked_sub(1);
            }
        } else {
            for b in &st.bodies {
                let n = b.kind.nv();
                for k in 0..n {
                    dof_parent[b.idx_v + k] = if k > 0 {
                        Some(b.idx_v + k - 1)
                    } else {
                        b.parent
                            .map(|BodyId(p)| st.bodies[p].idx_v + st.bodies[p].kind.nv() - 1)
                    };
                }
            }
        }

        let mut dof_ancestors = Vec::new();
        let mut dof_ancestors_start = vec![0];
        for k in 0..nv {
            let mut a = dof_parent[k];
            while let Some(i) = a {
                dof_ancestors.push(i);
                a = dof_parent[i];
            }
            dof_ancestors_start.push(dof_ancestors.len());
        }

        let mut dof_subtree_end: Vec<usize> = (0..nv).map(|k| k + 1).collect();
        for i in 0..nv {
            for &a in &dof_ancestors[dof_ancestors_start[i]..dof_ancestors_start[i + 1]] {
                dof_subtree_end[a] = dof_subtree_end[a].max(i + 1);
            }
        }

        Ok(Model {
            name: robot.name.clone(),
            limits: st.limits,
            bodies: st.bodies,
            frames,
            nq,
            nv,
            dof_names,
            gravity: self.gravity.unwrap_or(Vec3::new(0.0, 0.0, -9.81)),
            dof_ancestors,
            dof_ancestors_start,
            dof_subtree_end,
            axis_body,
            axis_dof,
            axis_scale,
            body_axis,
            has_mimic,
        })
    }
}

#[derive(Default)]
struct State {
    bodies: Vec<Body>,
    limits: Vec<JointLimits>,
}

impl State {
    #[allow(clippy::too_many_arguments)]
    fn push_body(
        &mut self,
        name: String,
        joint_name: String,
        parent: Option<usize>,
        kind: JointKind,
        parent_from_joint: Se3,
        limits: JointLimits,
        (damping, friction): (f64, f64),
    ) -> usize {
        self.bodies.push(Body {
            name,
            joint_name,
            parent: parent.map(BodyId),
            kind,
            parent_from_joint,
            inertia: Inertia::ZERO,
            idx_q: 0,
            idx_v: 0,
            mimic: None,
            damping,
            friction,
            aligned: aligned_axis(&kind),
        });
        self.limits.push(limits);
        self.bodies.len() - 1
    }
}

fn aligned_axis(kind: &JointKind) -> Option<(usize, f64)> {
    let axis = match kind {
        JointKind::Revolute { axis } | JointKind::Prismatic { axis } => axis,
        JointKind::Free => return None,
    };
    (0..3)
        .find(|&i| {
            axis.0[i].abs() == 1.0 && axis.0[(i + 1) % 3] == 0.0 && axis.0[(i + 2) % 3] == 0.0
        })
        .map(|i| (i, axis.0[i]))
}

fn pose(p: &urdf_rs::Pose) -> Se3 {
    let [r, pi, y] = p.rpy.0;
    Se3::new(Mat3::from_rpy(r, pi, y), Vec3(p.xyz.0))
}

/// A moving joint's limits. Its effort limit must be given, except a
/// mimic joint's, which is then its master's (the master's actuator drives
/// the coupled mechanism); a zero velocity limit means none.
fn joint_limits(j: &urdf_rs::Joint, robot: &urdf_rs::Robot) -> Result<JointLimits, ModelError> {
    let l = &j.limit;
    let effort = if l.effort > 0.0 {
        l.effort
    } else {
        j.mimic
            .as_ref()
            .and_then(|m| robot.joints.iter().find(|k| k.name == m.joint))
            .map(|master| master.limit.effort)
            .filter(|&e| e > 0.0)
            .ok_or_else(|| ModelError::NoEffortLimit {
                joint: j.name.clone(),
            })?
    };
    let inf_if_zero = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    match j.joint_type {
        urdf_rs::JointType::Continuous => Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort,
            velocity: inf_if_zero(l.velocity),
        }),
        _ => {
            if l.lower > l.upper {
                return Err(ModelError::InvalidLimits {
                    joint: j.name.clone(),
                    lower: l.lower,
                    upper: l.upper,
                });
            }
            // URDF 1.0: a revolute joint without <limit> has lower = upper = 0;
            // read that as "no position limit" rather than a locked joint.
            let (lower, upper) = if l.lower == 0.0 && l.upper == 0.0 {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (l.lower, l.upper)
            };
            Ok(JointLimits {
                lower,
                upper,
                effort,
                velocity: inf_if_zero(l.velocity),
            })
        }
    }
}

/// The link's spatial inertia at its frame. A point mass (a mass with a
/// zero rotational inertia, as sensor frames of published URDFs carry) is
/// accepted on a link `welded` by a fixed joint to a moving body, whose own
/// link gives the body its rotational inertia; a moving body's own link must
/// have a positive-definite tensor.
fn link_inertia(link: &urdf_rs::Link, welded: bool) -> Result<Inertia, ModelError> {
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let tensor = Mat3([
        [t.ixx, t.ixy, t.ixz],
        [t.ixy, t.iyy, t.iyz],
        [t.ixz, t.iyz, t.izz],
    ]);
    let bad = |reason: String| ModelError::InvalidInertia {
        link: link.name.clone(),
        reason,
    };
    if m < 0.0 {
        return Err(bad(format!("negative mass {m}")));
    }
    if m == 0.0 {
        if tensor.0.iter().flatten().any(|x| *x != 0.0) {
            return Err(bad("zero mass with a non-zero rotational inertia".into()));
        }
        return Ok(Inertia::ZERO);
    }
    if welded && tensor.0.iter().flatten().all(|x| *x == 0.0) {
        return Ok(Inertia::from_com(m, pose(&i.origin).translation, tensor));
    }
    // Positive definite: leading principal minors (Sylvester).
    let d1 = t.ixx;
    let d2 = t.ixx * t.iyy - t.ixy * t.ixy;
    let d3 = t.ixx * (t.iyy * t.izz - t.iyz * t.iyz) - t.ixy * (t.ixy * t.izz - t.iyz * t.ixz)
        + t.ixz * (t.ixy * t.iyz - t.iyy * t.ixz);
    if d1 <= 0.0 || d2 <= 0.0 || d3 <= 0.0 {
        return Err(bad(format!(
            "rotational inertia [ixx {} ixy {} ixz {} iyy {} iyz {} izz {}] is not positive definite",
            t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
        )));
    }
    let origin = pose(&i.origin);
    let at_com = origin
        .rotation
        .mul_mat(&tensor)
        .mul_mat_tr(&origin.rotation);
    Ok(Inertia::from_com(m, origin.translation, at_com))
}

fn validate_numbers(robot: &urdf_rs::Robot) -> Result<(), ModelError> {
    let nf = |element: String, field: &str| ModelError::NonFinite {
        element,
        field: field.to_string(),
    };
    for l in &robot.links {
        let i = &l.inertial;
        let el = || format!("link '{}'", l.name);
        if !pose_is_finite(&i.origin) {
            return Err(nf(el(), "inertial origin"));
        }
        if !i.mass.value.is_finite() {
            return Err(nf(el(), "inertial mass"));
        }
        let t = &i.inertia;
        if ![t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz]
            .iter()
            .all(|x| x.is_finite())
        {
            return Err(nf(el(), "inertial inertia"));
        }
    }
    for j in &robot.joints {
        let el = || format!("joint '{}'", j.name);
        if !pose_is_finite(&j.origin) {
            return Err(nf(el(), "origin"));
        }
        if !j.axis.xyz.0.iter().all(|x| x.is_finite()) {
            return Err(nf(el(), "axis"));
        }
        let l = &j.limit;
        if l.lower.is_nan() || l.upper.is_nan() || l.effort.is_nan() || l.velocity.is_nan() {
            return Err(nf(el(), "limit"));
        }
        if matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic
        ) && (l.lower.is_infinite() || l.upper.is_infinite())
            && !(l.lower == f64::NEG_INFINITY && l.upper == f64::INFINITY)
        {
            return Err(nf(el(), "limit lower/upper"));
        }
        if let Some(d) = &j.dynamics
            && (!d.damping.is_finite() || !d.friction.is_finite())
        {
            return Err(nf(el(), "dynamics"));
        }
        if let Some(m) = &j.mimic
            && (m.multiplier.is_some_and(|x| !x.is_finite())
                || m.offset.is_some_and(|x| !x.is_finite()))
        {
            return Err(nf(el(), "mimic"));
        }
    }
    Ok(())
}

/// Every number within the physical bounds of [`crate::urdf_bounds`]
/// (after [`validate_numbers`]: all are finite).
fn validate_bounds(robot: &urdf_rs::Robot) -> Result<(), ModelError> {
    let check = |element: &dyn Fn() -> String, field: &str, value: f64, bound: f64, unit: &str| {
        if value.abs() <= bound {
            Ok(())
        } else {
            Err(ModelError::OutOfBounds {
                element: element(),
                field: field.to_string(),
                value,
                bound: format!("|{field}| <= {bound:e} {unit}"),
            })
        }
    };
    let non_negative = |element: &dyn Fn() -> String, field: &str, value: f64| {
        if value >= 0.0 {
            Ok(())
        } else {
            Err(ModelError::OutOfBounds {
                element: element(),
                field: field.to_string(),
                value,
                bound: format!("{field} >= 0"),
            })
        }
    };
    for l in &robot.links {
        let el = || format!("link '{}'", l.name);
        let i = &l.inertial;
        for x in i.origin.xyz.0 {
            check(&el, "inertial origin xyz", x, MAX_LENGTH, "m (MAX_LENGTH)")?;
        }
        let m = i.mass.value;
        check(&el, "inertial mass", m, MAX_MASS, "kg (MAX_MASS)")?;
        let t = &i.inertia;
        // A massless link's tensor must be zero: link_inertia says so.
        let most = m * MAX_GYRATION * MAX_GYRATION;
        for x in [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz] {
            if m > 0.0 && x.abs() > most {
                return Err(ModelError::OutOfBounds {
                    element: el(),
                    field: "inertial inertia".into(),
                    value: x,
                    bound: format!(
                        "|I| <= mass * MAX_GYRATION^2 = {m} kg * ({MAX_GYRATION:e} m)^2 = {most:e} kg m^2"
                    ),
                });
            }
        }
    }
    for j in &robot.joints {
        let el = || format!("joint '{}'", j.name);
        for x in j.origin.xyz.0 {
            check(&el, "origin xyz", x, MAX_LENGTH, "m (MAX_LENGTH)")?;
        }
        let l = &j.limit;
        let range = match j.joint_type {
            urdf_rs::JointType::Prismatic => Some((MAX_LENGTH, "m (MAX_LENGTH)")),
            urdf_rs::JointType::Revolute => Some((MAX_ANGLE, "rad (MAX_ANGLE)")),
            _ => None,
        };
        // Both infinite (no position limit) was accepted by validate_numbers.
        if let Some((range, unit)) = range
            && (l.lower.is_finite() || l.upper.is_finite())
        {
            check(&el, "limit lower", l.lower, range, unit)?;
            check(&el, "limit upper", l.upper, range, unit)?;
        }
        if !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
            check(
                &el,
                "limit effort",
                l.effort,
                MAX_EFFORT,
                "N m or N (MAX_EFFORT)",
            )?;
            check(
                &el,
                "limit velocity",
                l.velocity,
                MAX_VELOCITY,
                "rad/s or m/s (MAX_VELOCITY)",
            )?;
            non_negative(&el, "limit velocity", l.velocity)?;
        }
        if let Some(d) = &j.dynamics {
            check(
                &el,
                "dynamics damping",
                d.damping,
                MAX_DAMPING,
                "N m s/rad or N s/m (MAX_DAMPING)",
            )?;
            non_negative(&el, "dynamics damping", d.damping)?;
            check(
                &el,
                "dynamics friction",
                d.friction,
                MAX_FRICTION,
                "N m or N (MAX_FRICTION)",
            )?;
            non_negative(&el, "dynamics friction", d.friction)?;
        }
        if let Some(m) = &j.mimic {
            check(
                &el,
                "mimic multiplier",
                m.multiplier.unwrap_or(1.0),
                MAX_MIMIC,
                "(MAX_MIMIC)",
            )?;
            check(
                &el,
                "mimic offset",
                m.offset.unwrap_or(0.0),
                MAX_MIMIC,
                "rad or m (MAX_MIMIC)",
            )?;
        }
    }
    Ok(())
}

/// Whether `markup` (comments blanked) is xacro source rather than its
/// output: a `<xacro:...>` element (`include`, `macro`, `property`, ...) or a
/// `${...}` / `$(...)` substitution inside a tag. The `xmlns:xacro`
/// declaration alone is not: xacro keeps it on the `<robot>` it writes.
fn is_unexpanded_xacro(markup: &str) -> bool {
    markup.contains("<xacro:")
        || markup
            .split('<')
            .skip(1)
            .filter_map(|rest| rest.split_once('>').map(|(tag, _)| tag))
            .any(|tag| tag.contains("${") || tag.contains("$("))
}

/// Whether every number of an `<origin xyz rpy>` is finite.
fn pose_is_finite(origin: &urdf_rs::Pose) -> bool {
    origin
        .xyz
        .0
        .iter()
        .chain(&origin.rpy.0)
        .all(|x| x.is_finite())
}

/// The text with XML comments and CDATA sections blanked out, so that tag
/// scans do not see commented-out elements.
fn without_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    loop {
        let c = rest.find("<!--");
        let d = rest.find("<![CDATA[");
        let (start, close) = match (c, d) {
            (Some(a), Some(b)) if b < a => (b, "]]>"),
            (Some(a), _) => (a, "-->"),
            (None, Some(b)) => (b, "]]>"),
            (None, None) => {
                out.push_str(rest);
                return out;
            }
        };
        out.push_str(&rest[..start]);
        match rest[start..].find(close) {
            Some(e) => rest = &rest[start + e + close.len()..],
            None => return out,
        }
    }
}

/// Scans `<joint ... type="...">` tags so that an unknown type is reported
/// with the joint's name (the XML deserializer's message would not name it).
fn check_joint_types(text: &str) -> Result<(), ModelError> {
    const KNOWN: [&str; 7] = [
        "revolute",
        "continuous",
        "prismatic",
        "fixed",
        "floating",
        "planar",
        "spherical",
    ];
    let mut rest = text;
    while let Some(pos) = rest.find("<joint") {
        rest = &rest[pos + 6..];
        let Some(end) = rest.find('>') else { break };
        let tag = &rest[..end];
        if !tag.starts_with(|c: char| c.is_whitespace()) {
            continue;
        }
        if let Some(kind) = attribute(tag, "type")
            && !KNOWN.contains(&kind)
        {
            let joint = attribute(tag, "name").unwrap_or("?").to_string();
            return Err(ModelError::UnknownJointType {
                joint,
                kind: kind.to_string(),
            });
        }
    }
    Ok(())
}

fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(pos) = rest.find(name) {
        let before_ok = pos == 0 || rest[..pos].ends_with(|c: char| c.is_whitespace());
        let after = rest[pos + name.len()..].trim_start();
        if before_ok && let Some(after_eq) = after.strip_prefix('=') {
            let after_eq = after_eq.trim_start();
            let quote = after_eq.chars().next()?;
            if quote == '"' || quote == '\'' {
                let body = &after_eq[1..];
                return body.find(quote).map(|e| &body[..e]);
            }
        }
        rest = &rest[pos + name.len()..];
    }
    None
}
