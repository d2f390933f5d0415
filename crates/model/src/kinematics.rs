//! Forward kinematics, frame velocities and accelerations, Jacobians.

use faer::MatMut;

use crate::data::Data;
use crate::model::{Body, FrameId, JointKind, Model};
use crate::spatial::{Mat3, Motion, Se3, Vec3};

/// In which frame a frame-attached quantity is expressed (as Pinocchio's
/// `ReferenceFrame`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Reference {
    /// The frame's own axes, at the frame origin.
    Local,
    /// World axes, at the frame origin (the default for tasks; DESIGN.md §3).
    LocalWorldAligned,
    /// World axes, at the world origin (spatial twist).
    World,
}

#[inline(always)]
pub(crate) fn joint_position(b: &Body, q: &[f64]) -> f64 {
    let x = q[b.idx_q];
    match b.mimic {
        Some(m) => m.multiplier * x + m.offset,
        None => x,
    }
}

#[inline(always)]
pub(crate) fn joint_rate(b: &Body, v: &[f64]) -> f64 {
    let x = v[b.idx_v];
    match b.mimic {
        Some(m) => m.multiplier * x,
        None => x,
    }
}

/// `parent_from_body` of a joint at configuration `q`.
#[inline(always)]
pub(crate) fn joint_placement(b: &Body, q: &[f64]) -> Se3 {
    match b.kind {
        JointKind::Free => {
            let i = b.idx_q;
            let mut quat = [q[i + 3], q[i + 4], q[i + 5], q[i + 6]];
            let n = (quat[0] * quat[0] + quat[1] * quat[1] + quat[2] * quat[2] + quat[3] * quat[3])
                .sqrt();
            if n > 0.0 {
                for x in &mut quat {
                    *x /= n;
                }
            }
            Se3::new(
                Mat3::from_quaternion(&quat),
                Vec3::new(q[i], q[i + 1], q[i + 2]),
            )
        }
        JointKind::Revolute { axis } => {
            let p = &b.parent_from_joint;
            let th = joint_position(b, q);
            match b.aligned {
                Some((i, sign)) => {
                    let (s, c) = (sign * th).sin_cos();
                    Se3::new(
                        rotate_about_coordinate_axis(&p.rotation, i, c, s),
                        p.translation,
                    )
                }
                None => Se3::new(
                    p.rotation.mul_mat(&Mat3::from_axis_angle(&axis, th)),
                    p.translation,
                ),
            }
        }
        JointKind::Prismatic { axis } => {
            let d = axis.scale(joint_position(b, q));
            let p = &b.parent_from_joint;
            Se3::new(p.rotation, p.translation + p.rotation.mul_vec(&d))
        }
    }
}

/// `r * R_i(theta)` for a rotation about coordinate axis `i`, given
/// `c = cos theta`, `s = sin theta`: only two columns of `r` mix.
#[inline(always)]
fn rotate_about_coordinate_axis(r: &Mat3, i: usize, c: f64, s: f64) -> Mat3 {
    let (j, k) = ((i + 1) % 3, (i + 2) % 3);
    let mut out = *r;
    for row in 0..3 {
        let (a, b) = (r.0[row][j], r.0[row][k]);
        out.0[row][j] = c * a + s * b;
        out.0[row][k] = -s * a + c * b;
    }
    out
}

/// Spatial velocity contributed by the joint, `S qd`, in the body frame.
#[inline(always)]
pub(crate) fn joint_motion(b: &Body, v: &[f64]) -> Motion {
    match b.kind {
        JointKind::Free => {
            let i = b.idx_v;
            Motion::new(
                Vec3::new(v[i], v[i + 1], v[i + 2]),
                Vec3::new(v[i + 3], v[i + 4], v[i + 5]),
            )
        }
        k => k.axis_motion().scale(joint_rate(b, v)),
    }
}

fn check(model: &Model, q: &[f64], v: Option<&[f64]>, a: Option<&[f64]>) {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    if let Some(v) = v {
        assert_eq!(v.len(), model.nv, "v has the wrong size");
    }
    if let Some(a) = a {
        assert_eq!(a.len(), model.nv, "a has the wrong size");
    }
}

/// The first step of every forward pass for body `i` (`b`): writes
/// `data.parent_from_body[i]` (`^{λ(i)}M_i`) and `data.world_from_body[i]`
/// (`^oM_i = ^oM_{λ(i)} ^{λ(i)}M_i`) and returns `^{λ(i)}M_i` with the
/// parent's twist and acceleration (zero at a root). The parent must be placed.
#[inline(always)]
pub(crate) fn place_body(data: &mut Data, i: usize, b: &Body, q: &[f64]) -> (Se3, Motion, Motion) {
    let li_m_i = joint_placement(b, q);
    data.parent_from_body[i] = li_m_i;
    let (o_m_p, v_p, a_p) = match b.parent {
        Some(p) => (
            data.world_from_body[p.0],
            data.velocity[p.0],
            data.acceleration[p.0],
        ),
        None => (Se3::IDENTITY, Motion::ZERO, Motion::ZERO),
    };
    data.world_from_body[i] = o_m_p.compose(&li_m_i);
    (li_m_i, v_p, a_p)
}

/// One forward pass; `VEL`/`ACC` select which quantities are propagated.
#[inline(always)]
fn forward_pass<const VEL: bool, const ACC: bool>(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) {
    for (i, b) in model.bodies.iter().enumerate() {
        let (li_m_i, v_p, a_p) = place_body(data, i, b, q);
        if VEL {
            let sq = joint_motion(b, v);
            let vi = li_m_i.inv_act_motion(&v_p) + sq;
            data.velocity[i] = vi;
            if ACC {
                data.acceleration[i] =
                    li_m_i.inv_act_motion(&a_p) + joint_motion(b, a) + vi.cross_motion(&sq);
            }
        }
    }
}

/// Forward kinematics: placements of every body.
///
/// Input `q` (nq). Writes `data.parent_from_body` and `data.world_from_body`.
/// Frames are updated by [`update_frame_placements`] (or use
/// [`frames_forward_kinematics`]).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    check(model, q, None, None);
    forward_pass::<false, false>(model, data, q, &[], &[]);
}

/// Forward kinematics with velocities: also writes `data.velocity`
/// (body twists in body frames).
pub fn forward_velocity(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    check(model, q, Some(v), None);
    forward_pass::<true, false>(model, data, q, v, &[]);
}

/// Forward kinematics with velocities and accelerations: also writes
/// `data.acceleration` (body spatial accelerations, gravity excluded). With
/// `a = 0` the accelerations are the drift terms that make `Jdot v`.
pub fn forward_acceleration(model: &Model, data: &mut Data, q: &[f64], v: &[f64], a: &[f64]) {
    check(model, q, Some(v), Some(a));
    forward_pass::<true, true>(model, data, q, v, a);
}

/// Updates `data.world_from_frame` from `data.world_from_body`.
/// Requires [`forward_kinematics`] (or a pass that includes it) first.
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (f, out) in model.frames.iter().zip(data.world_from_frame.iter_mut()) {
        *out = match f.body {
            Some(b) => data.world_from_body[b.0].compose(&f.body_from_frame),
            None => f.body_from_frame,
        };
    }
}

/// [`forward_kinematics`] then [`update_frame_placements`].
pub fn frames_forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    update_frame_placements(model, data);
}

/// Re-expresses a twist or spatial acceleration given in a body frame at the
/// frame `f`, in the requested reference.
fn express_motion(
    model: &Model,
    data: &Data,
    f: FrameId,
    m_body: &Motion,
    reference: Reference,
) -> Motion {
    let frame = &model.frames[f.0];
    let Some(b) = frame.body else {
        return Motion::ZERO;
    };
    let local = frame.body_from_frame.inv_act_motion(m_body);
    let o_m_f = data.world_from_body[b.0].compose(&frame.body_from_frame);
    match reference {
        Reference::Local => local,
        Reference::LocalWorldAligned => Motion::new(
            o_m_f.rotation.mul_vec(&local.linear),
            o_m_f.rotation.mul_vec(&local.angular),
        ),
        Reference::World => o_m_f.act_motion(&local),
    }
}

/// Spatial velocity of frame `f`. Requires [`forward_velocity`].
pub fn frame_velocity(model: &Model, data: &Data, f: FrameId, reference: Reference) -> Motion {
    match model.frames[f.0].body {
        Some(b) => express_motion(model, data, f, &data.velocity[b.0], reference),
        None => Motion::ZERO,
    }
}

/// Spatial acceleration of frame `f`. Requires [`forward_acceleration`].
pub fn frame_acceleration(model: &Model, data: &Data, f: FrameId, reference: Reference) -> Motion {
    match model.frames[f.0].body {
        Some(b) => express_motion(model, data, f, &data.acceleration[b.0], reference),
        None => Motion::ZERO,
    }
}

/// Classical acceleration of frame `f`: the second time derivative of the
/// frame origin's position (linear part) and the angular acceleration.
/// Requires [`forward_acceleration`]. With `a = 0` and
/// [`Reference::LocalWorldAligned`] this is `Jdot v` for the world-aligned
/// frame Jacobian, the `mu` term a task needs. A classical acceleration is a
/// property of the frame's origin, so [`Reference::World`] gives the same
/// world-axes vector as `LocalWorldAligned` (unlike Pinocchio's `WORLD`,
/// which is a spatial quantity at the world origin).
pub fn frame_classical_acceleration(
    model: &Model,
    data: &Data,
    f: FrameId,
    reference: Reference,
) -> Motion {
    let frame = &model.frames[f.0];
    let Some(b) = frame.body else {
        return Motion::ZERO;
    };
    let x = &frame.body_from_frame;
    let v = x.inv_act_motion(&data.velocity[b.0]);
    let a = x.inv_act_motion(&data.acceleration[b.0]);
    let local = Motion::new(a.linear + v.angular.cross(&v.linear), a.angular);
    let r = data.world_from_body[b.0].rotation.mul_mat(&x.rotation);
    match reference {
        Reference::Local => local,
        Reference::LocalWorldAligned | Reference::World => {
            Motion::new(r.mul_vec(&local.linear), r.mul_vec(&local.angular))
        }
    }
}

/// Forward kinematics plus the world motion axis of every degree of freedom
/// (Pinocchio's `computeJointJacobians`). Writes `data.world_from_body` and
/// `data.axes_world`; frame Jacobians are then read with [`frame_jacobian`].
pub fn compute_joint_jacobians(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    update_axes(model, data);
}

/// Fills `data.axes_world` from `data.world_from_body`.
pub(crate) fn update_axes(model: &Model, data: &mut Data) {
    for (i, b) in model.bodies.iter().enumerate() {
        let o_m_i = &data.world_from_body[i];
        let k0 = model.body_axis[i];
        match b.kind {
            JointKind::Free => {
                let r = &o_m_i.rotation;
                let p = o_m_i.translation;
                for k in 0..3 {
                    let e = r.col(k);
                    data.axes_world[k0 + k] = Motion::new(e, Vec3::ZERO);
                    data.axes_world[k0 + 3 + k] = Motion::new(p.cross(&e), e);
                }
            }
            JointKind::Revolute { axis } => {
                let w = o_m_i.rotation.mul_vec(&axis);
                data.axes_world[k0] = Motion::new(o_m_i.translation.cross(&w), w);
            }
            JointKind::Prismatic { axis } => {
                data.axes_world[k0] = Motion::new(o_m_i.rotation.mul_vec(&axis), Vec3::ZERO);
            }
        }
    }
}

/// The Jacobian of frame `f` (6 x nv, linear rows first) in the requested
/// reference. Requires [`compute_joint_jacobians`] at the same `q`.
///
/// `out` must be 6 x nv; it is overwritten.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    f: FrameId,
    reference: Reference,
    mut out: MatMut<'_, f64>,
) {
    assert!(
        out.nrows() == 6 && out.ncols() == model.nv,
        "frame Jacobian output must be 6 x nv"
    );
    out.fill(0.0);
    let frame = &model.frames[f.0];
    let Some(mut body) = frame.body else { return };
    let o_m_f = data.world_from_body[body.0].compose(&frame.body_from_frame);
    let p = o_m_f.translation;
    let rt = o_m_f.rotation;
    loop {
        let k0 = model.body_axis[body.0];
        let n = model.bodies[body.0].kind.nv();
        for k in k0..k0 + n {
            let s = &data.axes_world[k];
            let (lin, ang) = match reference {
                Reference::World => (s.linear, s.angular),
                Reference::LocalWorldAligned => (s.linear + s.angular.cross(&p), s.angular),
                Reference::Local => {
                    let l = s.linear + s.angular.cross(&p);
                    (rt.tr_mul_vec(&l), rt.tr_mul_vec(&s.angular))
                }
            };
            let c = model.axis_dof[k];
            let g = model.axis_scale[k];
            let mut col = out.as_mut().col_mut(c);
            for r in 0..3 {
                col[r] += g * lin.0[r];
                col[3 + r] += g * ang.0[r];
            }
        }
        match model.bodies[body.0].parent {
            Some(pb) => body = pb,
            None => break,
        }
    }
}

/// One row of a point Jacobian: `direction^T J_p` where `J_p` is the
/// (world-aligned) linear Jacobian of the point `point_world` rigidly attached
/// to `body`. Used for distance constraints: with `direction` the unit
/// normal, this row maps `v` to the rate of change of the distance.
///
/// Requires [`compute_joint_jacobians`]; `out` (nv) is overwritten.
pub fn point_jacobian_row(
    model: &Model,
    data: &Data,
    body: crate::BodyId,
    point_world: &Vec3,
    direction: &Vec3,
    out: &mut [f64],
) {
    assert_eq!(out.len(), model.nv, "row has the wrong size");
    out.fill(0.0);
    let pxn = point_world.cross(direction);
    let mut b = Some(body);
    while let Some(bb) = b {
        let k0 = model.body_axis[bb.0];
        for k in k0..k0 + model.bodies[bb.0].kind.nv() {
            let s = &data.axes_world[k];
            // n . (S_lin + S_ang x p) = n . S_lin + S_ang . (p x n)
            out[model.axis_dof[k]] +=
                model.axis_scale[k] * (direction.dot(&s.linear) + s.angular.dot(&pxn));
        }
        b = model.bodies[bb.0].parent;
    }
}

/// Classical (world-frame) acceleration of a point given in `body`'s frame:
/// with `a = 0` in [`forward_acceleration`], the drift `Jdot_p v` of that point.
pub fn point_classical_acceleration(
    data: &Data,
    body: crate::BodyId,
    point_in_body: &Vec3,
) -> Vec3 {
    let v = &data.velocity[body.0];
    let a = &data.acceleration[body.0];
    let vp = v.linear + v.angular.cross(point_in_body);
    let ap = a.linear + a.angular.cross(point_in_body) + v.angular.cross(&vp);
    data.world_from_body[body.0].rotation.mul_vec(&ap)
}

/// World velocity of a point given in `body`'s frame. Requires [`forward_velocity`].
pub fn point_velocity(data: &Data, body: crate::BodyId, point_in_body: &Vec3) -> Vec3 {
    let v = &data.velocity[body.0];
    data.world_from_body[body.0]
        .rotation
        .mul_vec(&(v.linear + v.angular.cross(point_in_body)))
}
