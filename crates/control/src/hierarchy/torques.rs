//! Torques and support forces: the inverse dynamics of the commanded
//! acceleration `qdd = R^-1 u`, `A qdd + b + g = R^T u + b + g
//! = U^T Gamma + J_s^T f_s` (Eq. 21), whose six base rows fix the support
//! forces' resultant and whose actuated rows give `Gamma`. Among the
//! support-force distributions that realise the same motion, the one of
//! least torque norm is chosen, within the contact inequalities when the
//! internal forces can meet them (`crate::contact`). Then each support's
//! wrench and contact margin. Reads `u` (after every level), the support
//! rows kept by [`record_support_rows`], the dynamics and the impedance
//! tasks' measured forces; writes the [`super::CycleOutput`], the support buffers,
//! each support's wrench, margin and flag, and the feasibility events.

use strata_model::dense::{ldlt_solve, short_dot};
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{Data, Reference, cholesky_r_solve, cholesky_rt_mul, frame_jacobian};

use super::data::Workspace;
use super::tolerances::{
    MIN_SUPPORT_WEIGHT, SUPPORT_FORCE_REGULARISATION, SUPPORT_MOMENT_REGULARISATION,
    SUPPORT_RECOVERY_MARGIN,
};
use super::{FeasibilityFlip, HierarchyData, HierarchyModel, Primitive, Resolved};
use crate::contact::ContactRows;
use crate::error::CycleError;
use crate::probe::{CyclePhase, CycleProbe};
use crate::spec::Law;

/// Appends a support level's `rows` raw rows and blend weights to the
/// support rows of the cycle (after [`super::rows`]).
pub(crate) fn record_support_rows(ws: &mut Workspace, nv: usize, rows: usize) {
    let n0 = ws.support_rows;
    ws.support_jac[n0 * nv..(n0 + rows) * nv].copy_from_slice(&ws.jac[..rows * nv]);
    ws.support_weight[n0..n0 + rows].copy_from_slice(&ws.weight[..rows]);
    ws.support_rows += rows;
}

/// Inverse dynamics of the commanded acceleration and the support forces.
pub(crate) fn compute_torques(
    model: &HierarchyModel,
    data: &mut HierarchyData,
    have_support: bool,
    probe: &mut dyn CycleProbe,
) -> Result<(), CycleError> {
    generalized_force(model, data);
    let m = &*model.robot;
    let nv = m.nv;
    let d = &data.dynamics;
    let ws = &mut data.ws;
    let out = &mut data.output;
    let floating = m.is_floating();
    let ns = ws.support_rows;
    out.support_forces.fill(0.0);
    out.unsupported = floating && !have_support;
    if floating && have_support && ns > 0 {
        probe.enter(CyclePhase::SupportForces);
        solve_support_forces(ws, &out.generalized_force, nv, ns);
        fill_contact_rows(
            &model.resolved,
            &data.primitives,
            d,
            &mut ws.contact,
            &ws.support_force,
            ns,
        );
        constrain_support_forces(ws, ns);
        out.support_forces[..ns].copy_from_slice(&ws.support_force[..ns]);
        probe.enter(CyclePhase::Projections);
    }
    // Gamma = f_act - J_s,act^T lambda.
    out.saturated = false;
    for (i, &dof) in model.actuated.iter().enumerate() {
        let mut t = out.generalized_force[dof];
        if floating && have_support {
            for r in 0..ns {
                t -= ws.support_jac[r * nv + dof] * ws.support_force[r];
            }
        }
        if !t.is_finite() {
            return Err(CycleError::NonFiniteTorque);
        }
        if model.options.saturate_torques && t.abs() > model.effort[i] {
            t = t.signum() * model.effort[i];
            out.saturated = true;
        }
        out.torque[i] = t;
    }
    support_feasibility(model, data);
    Ok(())
}

/// `qdd = R^-1 u` (unless a posture level left it current) and the
/// generalized force `A qdd + b + g = R^T u + b + g`, less the measured
/// interaction forces of impedance tasks (Eq. 10: the measured force acts
/// on the robot, `A qdd + b + g = Gamma + J^T f`, so cancelling it takes
/// `-J^T f`).
fn generalized_force(model: &HierarchyModel, data: &mut HierarchyData) {
    let m = &*model.robot;
    let nv = m.nv;
    let d = &data.dynamics;
    let ws = &mut data.ws;
    let out = &mut data.output;
    if !ws.qdd_current {
        out.qdd.copy_from_slice(&ws.u);
        cholesky_r_solve(m, d, &mut out.qdd);
    }
    out.generalized_force.copy_from_slice(&ws.u);
    cholesky_rt_mul(m, d, &mut out.generalized_force);
    for (f, n) in out.generalized_force.iter_mut().zip(&d.nonlinear_effects) {
        *f += n;
    }
    for (p, resolved) in data.primitives.iter().zip(&model.resolved) {
        if let (Law::Impedance, Resolved::Frame { frame, .. }) = (&p.law, resolved)
            && p.measured_force.iter().any(|x| *x != 0.0)
        {
            let fj = faer::MatMut::from_row_major_slice_mut(&mut ws.frame_j, 6, nv);
            frame_jacobian(m, d, *frame, Reference::LocalWorldAligned, fj);
            for c in 0..nv {
                let mut s = 0.0;
                for r in 0..6 {
                    s += ws.frame_j[r * nv + c] * p.measured_force[r];
                }
                out.generalized_force[c] -= p.blend.weight() * s;
            }
        }
    }
}

/// Each live support's wrench and contact margin, and its feasibility flag
/// with hysteresis.
fn support_feasibility(model: &HierarchyModel, data: &mut HierarchyData) {
    let d = &data.dynamics;
    let ws = &data.ws;
    let events = &mut data.events;
    // Support feasibility and wrenches.
    let mut row = 0;
    for (pi, p) in data.primitives.iter_mut().enumerate() {
        match &model.resolved[pi] {
            Resolved::Foot {
                sole_from_body,
                half,
                friction,
                body,
                ..
            } => {
                if p.row_count == 0 {
                    continue;
                }
                let l = &ws.support_force[row..row + 6];
                p.state.wrench.copy_from_slice(l);
                let r = d.world_from_body[body.0]
                    .rotation
                    .mul_mat(&sole_from_body.transpose());
                let f = r.tr_mul_vec(&Vec3::new(l[0], l[1], l[2]));
                let t = r.tr_mul_vec(&Vec3::new(l[3], l[4], l[5]));
                p.state.margin = contact_margin(&f, Some((&t, half)), *friction);
                row += 6;
            }
            Resolved::Point { friction, .. } => {
                if p.row_count == 0 {
                    continue;
                }
                let l = &ws.support_force[row..row + 3];
                p.state.wrench[..3].copy_from_slice(l);
                p.state.margin = contact_margin(&Vec3::new(l[0], l[1], l[2]), None, *friction);
                row += 3;
            }
            _ => continue,
        }
        let was = p.state.feasible;
        let now = if was {
            p.state.margin > 0.0
        } else {
            p.state.margin > SUPPORT_RECOVERY_MARGIN
        };
        p.state.feasible = now;
        p.state.active = p.row_count > 0;
        if now != was && events.feasibility.len() < events.feasibility.capacity() {
            events.feasibility.push(FeasibilityFlip {
                primitive: pi,
                feasible: now,
                margin: p.state.margin,
            });
        }
    }
}

/// Support forces `lambda` of least torque norm that balance the base rows:
/// minimize `|f_a - J_a^T lambda|^2 + eps |lambda|_W^2` s.t. `J_b^T lambda = f_b`.
pub(crate) fn solve_support_forces(ws: &mut Workspace, f: &[f64], nv: usize, ns: usize) {
    let nk = ns + 6;
    let h = &mut ws.kkt;
    h[..nk * nk].fill(0.0);
    let rhs = &mut ws.support_force;
    // Support rows end at their limb's last DoF: dot over that prefix.
    for i in 0..ns {
        let r = &ws.support_jac[i * nv..(i + 1) * nv];
        ws.support_end[i] = r
            .iter()
            .rposition(|x| *x != 0.0)
            .map_or(6, |k| (k + 1).max(6));
    }
    for i in 0..ns {
        let ji = &ws.support_jac[i * nv..(i + 1) * nv];
        let hi = ws.support_end[i];
        for j in i..ns {
            let jj = &ws.support_jac[j * nv..(j + 1) * nv];
            let h_ij = hi.min(ws.support_end[j]);
            let s = short_dot(&ji[6..h_ij], &jj[6..h_ij]);
            h[i * nk + j] = s;
            h[j * nk + i] = s;
        }
        let w = ws.support_weight[i].max(MIN_SUPPORT_WEIGHT);
        let eps = if i % 6 < 3 {
            SUPPORT_FORCE_REGULARISATION
        } else {
            SUPPORT_MOMENT_REGULARISATION
        };
        h[i * nk + i] += eps / (w * w);
        rhs[i] = short_dot(&ji[6..hi], &f[6..hi]);
        for b in 0..6 {
            h[i * nk + ns + b] = ji[b];
            h[(ns + b) * nk + i] = ji[b];
        }
    }
    rhs[ns..ns + 6].copy_from_slice(&f[..6]);
    // Solve the symmetric indefinite KKT system by LDL^T without pivoting on
    // the (positive definite) H block first: Schur complement on the
    // multipliers.
    let factor = &mut ws.kkt_factor;
    factor[..nk * nk].copy_from_slice(&h[..nk * nk]);
    ldlt_solve(factor, nk, rhs, &mut ws.ldl);
}

/// The contact inequalities of the live supports, in their row order, for
/// the least-torque forces `lambda` (their resultant's normal force sets the
/// smallest normal force per contact).
fn fill_contact_rows(
    resolved: &[Resolved],
    primitives: &[Primitive],
    d: &Data,
    contact: &mut ContactRows,
    lambda: &[f64],
    ns: usize,
) {
    let sole = |(p, resolved): (&Primitive, &Resolved)| match resolved {
        Resolved::Foot {
            sole_from_body,
            half,
            friction,
            body,
            ..
        } if p.row_count > 0 => Some((
            d.world_from_body[body.0]
                .rotation
                .mul_mat(&sole_from_body.transpose()),
            *friction,
            Some(*half),
            6,
        )),
        Resolved::Point { friction, .. } if p.row_count > 0 => {
            Some((Mat3::IDENTITY, *friction, None, 3))
        }
        _ => None,
    };
    let (mut normal, mut count, mut col) = (0.0, 0, 0);
    for p in primitives.iter().zip(resolved) {
        if let Some((r, _, _, n)) = sole(p) {
            let z = r.mul_vec(&Vec3::new(0.0, 0.0, 1.0));
            normal += z.dot(&Vec3::new(lambda[col], lambda[col + 1], lambda[col + 2]));
            count += 1;
            col += n;
        }
    }
    let f_min = ContactRows::min_normal(normal, count);
    contact.clear(ns);
    col = 0;
    for p in primitives.iter().zip(resolved) {
        if let Some((r, friction, half, n)) = sole(p) {
            let w = p.0.blend.weight();
            contact.add_contact(col, &r, friction, half.as_ref(), w * f_min);
            col += n;
        }
    }
}

/// Imposes the contact inequalities on the least-torque support forces of
/// [`solve_support_forces`] (whose KKT factor `ws.kkt_factor` it reuses): nothing to
/// do when they already hold; otherwise the reduced inverse `K` and the
/// dual solve.
fn constrain_support_forces(ws: &mut Workspace, ns: usize) {
    if ws.contact.satisfied(&ws.support_force[..ns]) {
        return;
    }
    ws.contact.set_reduced_inverse(&ws.kkt_factor);
    ws.contact.solve(&mut ws.support_force[..ns]);
}

/// Smallest normalised slack of a contact wrench: normal force, friction
/// cone and (for feet) centre of pressure. `f`, `t` in the sole frame
/// (z normal, pointing from the ground into the foot).
fn contact_margin(f: &Vec3, torque: Option<(&Vec3, &[f64; 2])>, mu: f64) -> f64 {
    let fz = f.z();
    if fz <= 0.0 {
        return fz.min(0.0) / (1.0 + f.norm());
    }
    let ft = (f.x() * f.x() + f.y() * f.y()).sqrt();
    let mut margin = (mu * fz - ft) / (mu * fz);
    if let Some((t, half)) = torque {
        // CoP: p_x = -t_y / f_z, p_y = t_x / f_z.
        let cx = -t.y() / fz;
        let cy = t.x() / fz;
        margin = margin
            .min(1.0 - cx.abs() / half[0])
            .min(1.0 - cy.abs() / half[1]);
    }
    margin
}
