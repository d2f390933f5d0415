//! Postures: a posture level's desired joint-acceleration change `D`
//! (joint posture: PD toward its goal; effort posture: down the gradient of
//! the gravity torques; symmetry: PD on `q_l - s q_r`), projected onto the
//! null space of every higher level's directions *in joint space* (their
//! images `R^T q_k`, so that each free joint tracks its own goal; light
//! links would absorb the error in the kinetic-energy metric), then added
//! to `u`. Either projection leaves the higher levels' accelerations
//! untouched. Reads `u`, the basis and its joint-space images
//! ([`super::basis`] of every higher level), the dynamics, `q`, `v` and
//! the postures' goals and gains; writes `u`, `CycleOutput::qdd` (then
//! current), the posture buffers and each posture's error and activation.

use strata_model::dense::{dot, dot4, weighted_semidefinite_solve};
use strata_model::spatial::Vec3;
use strata_model::{Data, JointKind, Model, cholesky_r_mul, cholesky_r_solve};

use super::data::Workspace;
use super::tolerances::EFFORT_DAMPING_FLOOR;
use super::{HierarchyData, HierarchyModel, Resolved};

/// Solves posture level `li`.
pub(crate) fn solve_postures(model: &HierarchyModel, data: &mut HierarchyData, li: usize) {
    let level = &model.levels[li].primitives;
    if level
        .iter()
        .any(|&p| matches!(model.resolved[p], Resolved::EffortPosture { .. }))
    {
        compute_subtree_moments(&model.robot, &data.dynamics, &mut data.ws);
    }
    let m = &*model.robot;
    let d = &data.dynamics;
    // Current qdd of the higher levels.
    data.ws.qdd_higher.copy_from_slice(&data.ws.u);
    cholesky_r_solve(m, d, &mut data.ws.qdd_higher);
    data.ws.posture_change.fill(0.0);
    for &pi in level {
        let p = &mut data.primitives[pi];
        let alpha = p.blend.weight();
        if alpha <= 0.0 {
            continue;
        }
        let x = PostureInputs {
            m,
            d,
            q: &data.q,
            v: &data.v,
            kp: p.gains.stiffness[0],
            kd: p.gains.damping[0],
            vmax: p.gains.max_velocity,
            alpha,
        };
        let err2 = add_posture_change(&x, &mut data.ws, &model.resolved[pi], &p.goal_posture);
        p.state.error = err2.sqrt();
        p.state.activation = alpha;
        p.state.active = p.blend.target;
    }
    let ws = &mut data.ws;
    ws.posture_desired.copy_from_slice(&ws.posture_change);
    ws.posture_white_pending = true;
    project_posture_change(ws, m.nv);
    // qdd = R^-1 u is now the higher levels' qdd plus the projected
    // change: no triangular solve for it unless a later level moves u.
    for ((q, a), b) in data
        .output
        .qdd
        .iter_mut()
        .zip(&ws.qdd_higher)
        .zip(&ws.posture_change)
    {
        *q = a + b;
    }
    ws.qdd_current = true;
    ws.posture_change_white.copy_from_slice(&ws.posture_change);
    cholesky_r_mul(m, d, &mut ws.posture_change_white);
    for (x, y) in ws.u.iter_mut().zip(&ws.posture_change_white) {
        *x += y;
    }
}

/// What one posture's change reads.
struct PostureInputs<'a> {
    m: &'a Model,
    d: &'a Data,
    q: &'a [f64],
    v: &'a [f64],
    kp: f64,
    kd: f64,
    vmax: f64,
    /// The posture's blend weight.
    alpha: f64,
}

/// Adds one posture's weighted desired change to `posture_change`; returns
/// its squared error.
fn add_posture_change(
    x: &PostureInputs,
    ws: &mut Workspace,
    resolved: &Resolved,
    goal_posture: &[f64],
) -> f64 {
    let qoff = usize::from(x.m.is_floating());
    let (kp, kd, vmax, alpha) = (x.kp, x.kd, x.vmax, x.alpha);
    let mut err2 = 0.0;
    match resolved {
        Resolved::JointPosture { dofs } => {
            for (i, &dof) in dofs.iter().enumerate() {
                let e = goal_posture[i] - x.q[dof + qoff];
                err2 += e * e;
                let vdes = if kd > 0.0 {
                    (kp / kd * e).clamp(-vmax, vmax)
                } else {
                    0.0
                };
                let acc = if kd > 0.0 {
                    kd * (vdes - x.v[dof])
                } else {
                    kp * e
                };
                ws.posture_change[dof] += alpha * (acc - ws.qdd_higher[dof]);
            }
        }
        Resolved::EffortPosture { dofs } => {
            effort_gradient(
                x.m,
                x.d,
                dofs,
                &ws.subtree_mass,
                &ws.subtree_moment,
                &mut ws.grad,
            );
            for &dof in dofs.iter() {
                let gr = ws.grad[dof];
                err2 += gr * gr;
                let vdes = (-kp * gr / kd.max(EFFORT_DAMPING_FLOOR)).clamp(-vmax, vmax);
                let acc = kd * (vdes - x.v[dof]);
                ws.posture_change[dof] += alpha * (acc - ws.qdd_higher[dof]);
            }
        }
        Resolved::Symmetry { pairs } => {
            for &(l, r, s) in pairs.iter() {
                let e = x.q[l + qoff] - s * x.q[r + qoff];
                let ed = x.v[l] - s * x.v[r];
                err2 += e * e;
                // Desired change of (qdd_l - s qdd_r), split between the two joints.
                let change = -(kp * e + kd * ed) - (ws.qdd_higher[l] - s * ws.qdd_higher[r]);
                ws.posture_change[l] += alpha * 0.5 * change;
                ws.posture_change[r] -= alpha * 0.5 * s * change;
            }
        }
        _ => {}
    }
    err2
}

/// `D' = D - B^T L^-T G L^-1 B D` in place on `posture_change`.
fn project_posture_change(ws: &mut Workspace, nv: usize) {
    // Project the desired joint-acceleration change onto the null space
    // of every higher level's directions, Euclidean in joint space (so
    // that each free joint tracks its own goal; any such change leaves
    // the higher levels' accelerations untouched). The directions are the
    // whitened basis mapped back to joint-space rows, b_k = R^T q_k, with
    // their projection weights g_k in [0, 1] (what the higher levels hold
    // of each direction: 1 once settled, fading to 0 with a blend weight
    // or a damped direction). The projection is the average over a
    // threshold t in [0, 1] of the exact projection onto the null space
    // of the directions with g_k >= t:
    //   D' = integral_0^1 N({k : g_k >= t}) D dt
    //      = D - sum_k g_(k) (c_k . D) c_k,
    // with c_k the Gram-Schmidt orthonormalisation (Euclidean, joint
    // space) of the b_k sorted by decreasing weight: as
    // D - B^T L^-T G L^-1 B D with M = B B^T = L L^T in that order.
    // Exact where every g = 1; a direction fades out continuously as its
    // g goes to 0; settled directions are never disturbed (every term
    // projects them out); directions of equal weight enter together,
    // so neither ties nor the basis spanning them matter.
    let nh = ws.basis_rank;
    let order = &mut ws.held_order[..nh];
    for (i, o) in order.iter_mut().enumerate() {
        *o = i;
    }
    // Stable insertion sort by decreasing weight (a few dozen entries).
    for i in 1..nh {
        let mut j = i;
        while j > 0 && ws.basis_keep[order[j - 1]] < ws.basis_keep[order[j]] {
            order.swap(j - 1, j);
            j -= 1;
        }
    }
    // Rows are zero past their `basis_hi`: each dot runs over row i's
    // prefix, four rows j at a time.
    for (i, &oi) in order.iter().enumerate() {
        ws.held_weight[i] = ws.basis_keep[oi];
        let hi = ws.basis_hi[oi];
        let bi = &ws.held_jac[oi * nv..oi * nv + hi];
        ws.held_coef[i] = dot(bi, &ws.posture_change[..hi]);
        let row = |j: usize| &ws.held_jac[order[j] * nv..order[j] * nv + hi];
        let mut j = i;
        while j + 4 <= nh {
            let g = dot4(bi, [row(j), row(j + 1), row(j + 2), row(j + 3)]);
            for (r, g) in g.into_iter().enumerate() {
                ws.held_gram[i * nh + j + r] = g;
                ws.held_gram[(j + r) * nh + i] = g;
            }
            j += 4;
        }
        for j in j..nh {
            let g = dot(bi, row(j));
            ws.held_gram[i * nh + j] = g;
            ws.held_gram[j * nh + i] = g;
        }
    }
    weighted_semidefinite_solve(&mut ws.held_gram, nh, &mut ws.held_coef, &ws.held_weight);
    for (i, &oi) in order.iter().enumerate() {
        let c = ws.held_coef[i];
        let hi = ws.basis_hi[oi];
        if c != 0.0 {
            for (x, y) in ws.posture_change[..hi]
                .iter_mut()
                .zip(&ws.held_jac[oi * nv..oi * nv + hi])
            {
                *x -= c * y;
            }
        }
    }
}

/// Subtree masses and first moments (world) for the effort posture.
fn compute_subtree_moments(m: &Model, d: &Data, ws: &mut Workspace) {
    for (i, b) in m.bodies.iter().enumerate() {
        ws.subtree_mass[i] = b.inertia.mass;
        ws.subtree_moment[i] = d.world_from_body[i]
            .act_point(&b.inertia.com())
            .scale(b.inertia.mass);
    }
    for i in (0..m.n_bodies()).rev() {
        if let Some(p) = m.bodies[i].parent {
            let (mm, h) = (ws.subtree_mass[i], ws.subtree_moment[i]);
            ws.subtree_mass[p.0] += mm;
            ws.subtree_moment[p.0] += h;
        }
    }
}

/// Gradient of `1/2 sum_j g_j^2` over the selected revolute joints, with
/// `g_j = -a_j . (r_j x g)`, `r_j = h_j - m_j o_j` the subtree's first
/// moment about the joint (see the crate docs for the derivative).
fn effort_gradient(
    m: &Model,
    d: &Data,
    dofs: &[usize],
    mass: &[f64],
    moment: &[Vec3],
    grad: &mut [f64],
) {
    grad.fill(0.0);
    let g = m.gravity;
    let axis_of = |b: usize| -> Option<(Vec3, Vec3)> {
        match m.bodies[b].kind {
            JointKind::Revolute { axis } => {
                let o = &d.world_from_body[b];
                Some((o.rotation.mul_vec(&axis), o.translation))
            }
            _ => None,
        }
    };
    let body_of_dof = |dof: usize| {
        m.bodies
            .iter()
            .position(|b| b.idx_v == dof && b.mimic.is_none())
    };
    for &j in dofs {
        let Some(bj) = body_of_dof(j) else { continue };
        let Some((aj, oj)) = axis_of(bj) else {
            continue;
        };
        let rj = moment[bj] - oj.scale(mass[bj]);
        let gj = -aj.dot(&rj.cross(&g));
        for &i in dofs {
            let Some(bi) = body_of_dof(i) else { continue };
            let Some((ai, oi)) = axis_of(bi) else {
                continue;
            };
            let dg = if is_ancestor_or_self(m, bi, bj) {
                -((ai.cross(&aj)).dot(&rj.cross(&g)) + aj.dot(&(ai.cross(&rj)).cross(&g)))
            } else if is_ancestor_or_self(m, bj, bi) {
                let ri = moment[bi] - oi.scale(mass[bi]);
                -aj.dot(&(ai.cross(&ri)).cross(&g))
            } else {
                0.0
            };
            grad[i] += gj * dg;
        }
    }
}

fn is_ancestor_or_self(m: &Model, a: usize, mut b: usize) -> bool {
    loop {
        if a == b {
            return true;
        }
        match m.bodies[b].parent {
            Some(p) => b = p.0,
            None => return false,
        }
    }
}
