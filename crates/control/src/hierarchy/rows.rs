//! The rows of each primitive kind: for one level, each live primitive's
//! raw Jacobian rows `J` (world-aligned, linear first), drifts `Jdot v`,
//! desired accelerations `F*` from its control law ([`super::laws`]),
//! blend weights `w`, normalisation blocks and hybrid force commands.
//! Reads the dynamics (frame placements, Jacobians, drifts, centre of
//! mass), `v`, each primitive's goals and gains and, for constraints, the
//! closest points found by [`super::activation`] (which must run first).
//! Writes the level's rows of the [`Workspace`], each primitive's
//! `row_start`/`row_count` and read-outs, and each live constraint row's
//! demand and direction index.

use strata_model::spatial::Vec3;
use strata_model::{
    BodyId, Data, FrameId, Model, Reference, frame_classical_acceleration, frame_jacobian,
    point_classical_acceleration, point_jacobian_row,
};

use super::data::{ConstraintRow, Workspace};
use super::laws::{constraint_law, hybrid_force, task_law};
use super::model::{CapsuleRef, LimitRow};
use super::{HierarchyData, HierarchyModel, MAX_OBSTACLES, Primitive, Resolved};
use crate::geometry::{Shape, obstacle_normal_velocity};
use crate::spec::{Category, Gains};
use strata_model::dense::dot;

/// What filling rows reads besides the primitive.
struct RowInputs<'a> {
    m: &'a Model,
    d: &'a Data,
    v: &'a [f64],
    capsules: &'a [CapsuleRef],
    obstacles: &'a [Shape],
    obstacle_velocity: &'a [Vec3],
    obstacle_angular_velocity: &'a [Vec3],
}

/// Where a primitive's rows go: the first free row of the level, and the
/// level's row cap (constraint rows past it are left out).
#[derive(Clone, Copy)]
struct RowSlot {
    pi: usize,
    row: usize,
    cap: usize,
    alpha_p: f64,
}

/// Fills the raw Jacobian rows, drifts and desired accelerations of level
/// `li` (constraint and support rows only when live). Returns the row count.
pub(crate) fn fill_level_rows(
    model: &HierarchyModel,
    data: &mut HierarchyData,
    li: usize,
) -> usize {
    let mut row = 0;
    let level = &model.levels[li];
    let x = RowInputs {
        m: &model.robot,
        d: &data.dynamics,
        v: &data.v,
        capsules: &model.capsules,
        obstacles: &data.obstacles,
        obstacle_velocity: &data.obstacle_velocity,
        obstacle_angular_velocity: &data.obstacle_angular_velocity,
    };
    for &pi in &level.primitives {
        let start = row;
        let p = &mut data.primitives[pi];
        let alpha_p = p.blend.weight();
        if !p.blend.live() {
            p.row_start = start;
            p.row_count = 0;
            p.state.rows = 0;
            p.state.activation = 0.0;
            p.state.distance_rate = 0.0;
            continue;
        }
        let slot = RowSlot {
            pi,
            row,
            cap: level.max_rows,
            alpha_p,
        };
        row = fill_primitive_rows(&x, &mut data.ws, p, &model.resolved[pi], slot);
        p.row_start = start;
        p.row_count = row - start;
        p.state.rows = row - start;
        p.state.activation = alpha_p;
        if matches!(p.kind.category(), Category::Constraint) {
            p.state.distance_rate = closest_live_rate(&p.rows);
        } else {
            p.state.active = p.blend.target;
        }
    }
    row
}

/// The distance rate of the closest of `rows` that is live this cycle, 0
/// when none is.
fn closest_live_rate(rows: &[ConstraintRow]) -> f64 {
    rows.iter()
        .filter(|r| r.row.is_some())
        .fold((f64::INFINITY, 0.0), |(d, rate), r| {
            if r.distance < d {
                (r.distance, r.rate)
            } else {
                (d, rate)
            }
        })
        .1
}

/// One primitive's rows from `slot.row` on; returns the next free row.
fn fill_primitive_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    resolved: &Resolved,
    slot: RowSlot,
) -> usize {
    match resolved {
        Resolved::Frame {
            frame,
            body,
            offset,
            sel,
            n,
        } => frame_rows(x, ws, p, slot, (*frame, *body, offset), &sel[..*n]),
        Resolved::Com { sel, n } => com_rows(x, ws, p, slot, &sel[..*n]),
        Resolved::JointLimits { rows } => limit_rows(x, ws, p, slot, rows),
        Resolved::Obstacles { capsules } => obstacle_rows(x, ws, p, slot, capsules),
        Resolved::SelfCollision { pairs } => self_collision_rows(x, ws, p, slot, pairs),
        Resolved::Foot {
            frame,
            body,
            offset,
            ..
        } => support_rows(x, ws, p, slot, (*frame, *body, offset), 6),
        Resolved::Point {
            frame,
            body,
            offset,
            ..
        } => support_rows(x, ws, p, slot, (*frame, *body, offset), 3),
        _ => slot.row,
    }
}

/// A frame task's selected rows `sel` of its point `offset` (Eq. 11 or 10).
fn frame_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    (frame, body, offset): (FrameId, BodyId, &Vec3),
    sel: &[usize],
) -> usize {
    let (m, d, v) = (x.m, x.d, x.v);
    let nv = m.nv;
    let row = slot.row;
    let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
    frame_jacobian(m, d, frame, Reference::LocalWorldAligned, fj);
    let o = d.world_from_frame[frame.0];
    shift_linear_rows(&mut ws.frame_j, nv, &o.rotation.mul_vec(offset));
    let acc = frame_classical_acceleration(m, d, frame, Reference::LocalWorldAligned);
    let pd = point_classical_acceleration(
        d,
        body,
        &(m.frames[frame.0].body_from_frame.act_point(offset)),
    );
    let drift6 = [
        pd.x(),
        pd.y(),
        pd.z(),
        acc.angular.x(),
        acc.angular.y(),
        acc.angular.z(),
    ];
    let pos = o.act_point(offset);
    let err_lin = p.goal_position - pos;
    let err_ang = p.goal_orientation.mul_mat_tr(&o.rotation).log();
    let err6 = [
        err_lin.x(),
        err_lin.y(),
        err_lin.z(),
        err_ang.x(),
        err_ang.y(),
        err_ang.z(),
    ];
    let x6 = [pos.x(), pos.y(), pos.z(), 0.0, 0.0, 0.0];
    let mut vel6 = [0.0; 6];
    for (r, out) in vel6.iter_mut().enumerate() {
        *out = dot(&ws.frame_j[r * nv..(r + 1) * nv], v);
    }
    for (i, &s) in sel.iter().enumerate() {
        ws.jac[(row + i) * nv..(row + i + 1) * nv]
            .copy_from_slice(&ws.frame_j[s * nv..(s + 1) * nv]);
    }
    let task = TaskState {
        drift: drift6,
        x: x6,
        vel: vel6,
        err: err6,
    };
    task_rows(ws, p, slot, sel, &task)
}

/// The centre of mass's selected rows `sel`.
fn com_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    sel: &[usize],
) -> usize {
    let (d, v) = (x.d, x.v);
    let nv = x.m.nv;
    let row = slot.row;
    let com = d.com;
    let err = p.goal_position - com;
    let mut vel = [0.0; 6];
    for (r, out) in vel.iter_mut().enumerate().take(3) {
        *out = (0..nv).map(|c| d.com_jacobian[3 * c + r] * v[c]).sum();
    }
    let err6 = [err.x(), err.y(), err.z(), 0.0, 0.0, 0.0];
    for (i, &s) in sel.iter().enumerate() {
        let out = &mut ws.jac[(row + i) * nv..(row + i + 1) * nv];
        for (c, o) in out.iter_mut().enumerate() {
            *o = d.com_jacobian[3 * c + s];
        }
    }
    let [cx, cy, cz] = d.com_drift.0;
    let task = TaskState {
        drift: [cx, cy, cz, 0.0, 0.0, 0.0],
        x: [com.x(), com.y(), com.z(), 0.0, 0.0, 0.0],
        vel,
        err: err6,
    };
    task_rows(ws, p, slot, sel, &task)
}

/// A task's kinematics at its controlled point (rows 0-2 linear, 3-5
/// angular).
struct TaskState {
    /// `Jdot v`.
    drift: [f64; 6],
    /// Operating coordinates (position; angular rows 0).
    x: [f64; 6],
    /// `J v`.
    vel: [f64; 6],
    /// Goal error (position, then orientation as a rotation vector).
    err: [f64; 6],
}

/// Everything of a task's selected rows `sel` but their Jacobian: `F*` from
/// its law (Eq. 11, 13), drift, weight, block, hybrid force command,
/// and the primitive's read-outs. Returns the next free row.
fn task_rows(
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    sel: &[usize],
    t: &TaskState,
) -> usize {
    let fstar = task_law(
        p.law,
        &p.gains,
        &t.err,
        &t.vel,
        &p.goal_velocity,
        &p.goal_acceleration,
        &p.measured_force,
    );
    let mut err2 = 0.0;
    for (i, &s) in sel.iter().enumerate() {
        let r = slot.row + i;
        ws.drift[r] = t.drift[s];
        ws.fstar[r] = fstar[s];
        ws.weight[r] = slot.alpha_p;
        ws.block[r] = 2 * slot.pi + usize::from(s >= 3);
        ws.force_row[r] = hybrid_force(&p.law, &p.gains, s, &p.goal_force, &p.measured_force);
        p.state.fstar[i] = fstar[s];
        p.state.x[i] = t.x[s];
        p.state.xdot[i] = t.vel[s];
        err2 += t.err[s] * t.err[s];
    }
    p.state.error = err2.sqrt();
    slot.row + sel.len()
}

/// Engaged joint-limit rows: `+-e_dof`, the constraint law (Eq. 14).
fn limit_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    limits: &[LimitRow],
) -> usize {
    let (nv, v) = (x.m.nv, x.v);
    let (mut row, cap, alpha_p) = (slot.row, slot.cap, slot.alpha_p);
    let g = p.gains;
    for (l, r) in limits.iter().zip(p.rows.iter_mut()) {
        r.row = None;
        if !r.engaged || row >= cap {
            continue;
        }
        let out = &mut ws.jac[row * nv..(row + 1) * nv];
        out.fill(0.0);
        out[l.dof] = l.side;
        let rate = l.side * v[l.dof];
        ws.drift[row] = 0.0;
        let distance = r.distance;
        constraint_row_law(ws, r, &g, alpha_p, row, (distance, rate));
        row += 1;
    }
    row
}

/// Engaged obstacle rows: the normal at each capsule's closest point.
fn obstacle_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    capsules: &[usize],
) -> usize {
    let (m, d, v, nv) = (x.m, x.d, x.v, x.m.nv);
    let (mut row, cap, alpha_p) = (slot.row, slot.cap, slot.alpha_p);
    let (g, rows) = (p.gains, &mut p.rows);
    for (ci, &c) in capsules.iter().enumerate() {
        let capr = &x.capsules[c];
        let o = d.world_from_body[capr.body.0];
        for oi in 0..x.obstacles.len() {
            let r = &mut rows[ci * MAX_OBSTACLES + oi];
            r.row = None;
            if !r.engaged || row >= cap {
                continue;
            }
            let prox = r.proximity;
            let out = &mut ws.jac[row * nv..(row + 1) * nv];
            point_jacobian_row(m, d, capr.body, &prox.point_robot, &prox.normal, out);
            let local = o.inv_act_point(&prox.point_robot);
            let rate = dot(out, v)
                - obstacle_normal_velocity(
                    &prox,
                    &x.obstacles[oi],
                    &x.obstacle_velocity[oi],
                    &x.obstacle_angular_velocity[oi],
                );
            ws.drift[row] = prox
                .normal
                .dot(&point_classical_acceleration(d, capr.body, &local));
            constraint_row_law(ws, r, &g, alpha_p, row, (prox.distance, rate));
            row += 1;
        }
    }
    row
}

/// Engaged self-collision rows: the normal between the two closest points.
fn self_collision_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    pairs: &[(usize, usize)],
) -> usize {
    let (m, d, v, nv) = (x.m, x.d, x.v, x.m.nv);
    let (mut row, cap, alpha_p) = (slot.row, slot.cap, slot.alpha_p);
    let (g, rows) = (p.gains, &mut p.rows);
    for (k, &(c1, c2)) in pairs.iter().enumerate() {
        let r = &mut rows[k];
        r.row = None;
        if !r.engaged || row >= cap {
            continue;
        }
        let (k1, k2) = (&x.capsules[c1], &x.capsules[c2]);
        let (o1, o2) = (d.world_from_body[k1.body.0], d.world_from_body[k2.body.0]);
        let prox = r.proximity;
        let (s1, s2, n) = (prox.point_robot, prox.point_other, prox.normal);
        let out = &mut ws.jac[row * nv..(row + 1) * nv];
        point_jacobian_row(m, d, k1.body, &s1, &n, out);
        point_jacobian_row(m, d, k2.body, &s2, &n, &mut ws.point_row);
        for (o, t) in out.iter_mut().zip(&ws.point_row) {
            *o -= t;
        }
        let rate = dot(out, v);
        let a1 = point_classical_acceleration(d, k1.body, &o1.inv_act_point(&s1));
        let a2 = point_classical_acceleration(d, k2.body, &o2.inv_act_point(&s2));
        ws.drift[row] = n.dot(&(a1 - a2));
        constraint_row_law(ws, r, &g, alpha_p, row, (prox.distance, rate));
        row += 1;
    }
    row
}

/// The rest of constraint row `row` (its Jacobian and drift filled): `F*`
/// from the constraint law (Eq. 14) at `(distance, rate)`, its weight (the
/// primitive's blend times the row's), its own normalisation block, no
/// force command; and the row's demand and direction index.
fn constraint_row_law(
    ws: &mut Workspace,
    r: &mut ConstraintRow,
    g: &Gains,
    alpha_p: f64,
    row: usize,
    (distance, rate): (f64, f64),
) {
    ws.fstar[row] = constraint_law(g, distance, rate);
    r.demand = ws.fstar[row];
    r.rate = rate;
    ws.weight[row] = alpha_p * r.weight(g);
    r.row = Some(ws.dir_base + row);
    ws.block[row] = usize::MAX - row;
    ws.force_row[row] = f64::NAN;
}

/// A support's `n` rows (6 for a foot, 3 for a point) at its contact
/// point, with `F* = 0` (contacts do not accelerate, Eq. 22).
fn support_rows(
    x: &RowInputs,
    ws: &mut Workspace,
    p: &mut Primitive,
    slot: RowSlot,
    (frame, body, offset): (FrameId, BodyId, &Vec3),
    n: usize,
) -> usize {
    let (m, d, v) = (x.m, x.d, x.v);
    let nv = m.nv;
    let RowSlot {
        pi, row, alpha_p, ..
    } = slot;
    let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
    frame_jacobian(m, d, frame, Reference::LocalWorldAligned, fj);
    let ob = d.world_from_body[body.0];
    let pw = ob.act_point(offset);
    let r_off = pw - d.world_from_frame[frame.0].translation;
    shift_linear_rows(&mut ws.frame_j, nv, &r_off);
    let lin_acc = point_classical_acceleration(d, body, offset);
    let ang_acc = ob.rotation.mul_vec(&d.acceleration[body.0].angular);
    let drift6 = [
        lin_acc.x(),
        lin_acc.y(),
        lin_acc.z(),
        ang_acc.x(),
        ang_acc.y(),
        ang_acc.z(),
    ];
    for i in 0..n {
        ws.jac[(row + i) * nv..(row + i + 1) * nv]
            .copy_from_slice(&ws.frame_j[i * nv..(i + 1) * nv]);
        ws.drift[row + i] = drift6[i];
        ws.fstar[row + i] = 0.0;
        ws.weight[row + i] = alpha_p;
        ws.block[row + i] = 2 * pi + usize::from(i >= 3);
        ws.force_row[row + i] = f64::NAN;
        p.state.xdot[i] = dot(&ws.frame_j[i * nv..(i + 1) * nv], v);
    }
    p.state.x[..3].copy_from_slice(&pw.0);
    row + n
}

/// Moves the linear rows of a 6 x nv world-aligned Jacobian (row-major) from
/// its frame origin to the point `origin + r`: `lin += ang x r`.
pub(crate) fn shift_linear_rows(j: &mut [f64], nv: usize, r: &Vec3) {
    for c in 0..nv {
        let ang = Vec3::new(j[3 * nv + c], j[4 * nv + c], j[5 * nv + c]);
        let add = ang.cross(r);
        for k in 0..3 {
            j[k * nv + c] += add.0[k];
        }
    }
}
