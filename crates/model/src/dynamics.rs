//! Joint-space dynamics: CRBA, the tree-sparse `L^T D L` factorization of
//! `A`, RNEA, ABA, and the centre of mass.

use crate::data::Data;
use crate::kinematics::{
    forward_kinematics, joint_motion, joint_placement, place_body, update_axes,
};
use crate::model::{JointKind, Model};
use crate::spatial::{Force, Motion, Se3, Vec3};

/// Composite-rigid-body algorithm: the joint-space inertia matrix `A(q)`.
///
/// Input `q` (nq). Writes `data.mass_matrix` (nv x nv, both triangles),
/// and as by-products `data.world_from_body` and `data.axes_world`.
///
/// Computed in the world frame: composite inertias are summed in world
/// coordinates, so that `A[k][l] = S_l^T (I^c_k S_k)` needs no transform along
/// the chain (Featherstone, RBDA §6.2, world-frame variant).
pub fn crba(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    update_axes(model, data);
    crba_from_kinematics(model, data);
}

/// CRBA from the current placements and motion axes (after
/// [`crate::compute_joint_jacobians`] or [`update_dynamics`]).
pub(crate) fn crba_from_kinematics(model: &Model, data: &mut Data) {
    let nv = model.nv;
    for i in 0..model.n_bodies() {
        data.composite[i] = model.bodies[i]
            .inertia
            .transformed(&data.world_from_body[i]);
    }
    for i in (0..model.n_bodies()).rev() {
        if let Some(p) = model.bodies[i].parent {
            let c = data.composite[i];
            data.composite[p.0] = data.composite[p.0].add(&c);
        }
    }
    let m = &mut data.mass_matrix;
    if !model.has_mimic {
        // Axis k is DoF k: row k of A is non-zero on k and its DoF ancestors.
        for k in 0..nv {
            let f = data.composite[model.axis_body[k]].mul_motion(&data.axes_world[k]);
            m[k + k * nv] = data.axes_world[k].dot_force(&f);
            for &j in model.dof_ancestors(k) {
                let val = data.axes_world[j].dot_force(&f);
                m[k + j * nv] = val;
                m[j + k * nv] = val;
            }
        }
        return;
    }
    m.fill(0.0);
    for i in 0..model.n_bodies() {
        let ic = data.composite[i];
        let k0 = model.body_axis[i];
        let nk = model.bodies[i].kind.nv();
        for k in k0..k0 + nk {
            let f = ic.mul_motion(&data.axes_world[k]);
            let (dk, gk) = (model.axis_dof[k], model.axis_scale[k]);
            // Same body: axes l <= k.
            for l in k0..=k {
                let val = gk * model.axis_scale[l] * data.axes_world[l].dot_force(&f);
                accumulate(m, nv, dk, model.axis_dof[l], val, k == l);
            }
            // Ancestors.
            let mut j = model.bodies[i].parent;
            while let Some(jb) = j {
                let l0 = model.body_axis[jb.0];
                for l in l0..l0 + model.bodies[jb.0].kind.nv() {
                    let val = gk * model.axis_scale[l] * data.axes_world[l].dot_force(&f);
                    accumulate(m, nv, dk, model.axis_dof[l], val, false);
                }
                j = model.bodies[jb.0].parent;
            }
        }
    }
}

/// Accumulates `A[a][b]` and its symmetric entry (`A = G^T A_full G` for
/// honoured mimic joints); `same_axis` marks a diagonal entry of `A_full`.
#[inline(always)]
fn accumulate(m: &mut [f64], nv: usize, a: usize, b: usize, val: f64, same_axis: bool) {
    m[a + b * nv] += val;
    if !same_axis {
        m[b + a * nv] += val;
    }
}

/// Factorizes `A = L^T D L` exploiting the tree's sparsity (Featherstone's
/// LTDL, RBDA §6.5: no fill-in outside the ancestor pattern).
///
/// Requires [`crba`]. Writes `data.mass_factor`, `data.factor_sqrt_d`,
/// `data.factor_inv_sqrt_d` and `data.factor_inv_d`.
pub fn cholesky_decompose(model: &Model, data: &mut Data) {
    factor_tree(model, data, None);
}

/// Factorizes `A + diag(shift)` like [`cholesky_decompose`] (`shift`: nv
/// entries, e.g. the simulator's implicit joint damping `h b`). Returns
/// false when a pivot of `D` is not positive (the matrix is not positive
/// definite); the factor is then meaningless.
///
/// Requires [`crba`]. Writes what [`cholesky_decompose`] writes; `data.mass_matrix`
/// is left as it is.
pub fn cholesky_decompose_shifted(model: &Model, data: &mut Data, shift: &[f64]) -> bool {
    assert_eq!(shift.len(), model.nv, "shift has the wrong size");
    factor_tree(model, data, Some(shift));
    let nv = model.nv;
    (0..nv).all(|k| data.mass_factor[k * nv + k] > 0.0)
}

/// The LTDL factorization of `A + diag(shift)` (no shift: `A`).
fn factor_tree(model: &Model, data: &mut Data, shift: Option<&[f64]>) {
    let nv = model.nv;
    let h = &mut data.mass_factor;
    // Row-major copy of the pattern (the diagonal and each row's ancestors;
    // A is symmetric, so the column-major layout reads the same): nothing
    // else of A is read, and nothing else of the factor is written, so the
    // rest of the lower triangle keeps the zeros of `Data::new`.
    for k in 0..nv {
        let row = k * nv;
        h[row + k] = match shift {
            Some(s) => data.mass_matrix[row + k] + s[k],
            None => data.mass_matrix[row + k],
        };
        for &j in model.dof_ancestors(k) {
            h[row + j] = data.mass_matrix[row + j];
        }
    }
    for k in (0..nv).rev() {
        let anc = model.dof_ancestors(k);
        let (upper, lower) = h.split_at_mut(k * nv);
        let row_k = &mut lower[..nv];
        let inv_dk = 1.0 / row_k[k];
        data.factor_inv_d[k] = inv_dk;
        for (idx, &i) in anc.iter().enumerate() {
            let a = row_k[i] * inv_dk;
            // Row i's pattern is i and its ancestors: the tail of k's list.
            let row_i = &mut upper[i * nv..(i + 1) * nv];
            for &j in &anc[idx..] {
                row_i[j] -= a * row_k[j];
            }
            row_k[i] = a;
        }
    }
    for k in 0..nv {
        let s = h[k * nv + k].sqrt();
        data.factor_sqrt_d[k] = s;
        data.factor_inv_sqrt_d[k] = 1.0 / s;
    }
}

/// Solves `A x = b` in place with the factor of [`cholesky_decompose`].
pub fn cholesky_solve(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "right-hand side has the wrong size");
    let h = &data.mass_factor;
    // L^T y = b
    cholesky_lt_solve(model, data, x);
    // D z = y, then L x = z
    l_substitute(model, data, x, |i, xi| xi / h[i * nv + i]);
}

/// Forward substitution through the unit factor `L` with the diagonal folded
/// in: for `i` in order, `x_i <- scale(i, x_i) - sum_j L_ij x_j` over the
/// ancestors `j` of `i`. With `scale` dividing by `D_i` it solves `D L x = y`;
/// multiplying by `D_i^{-1/2}`, `D^{1/2} L x = y`.
#[inline(always)]
fn l_substitute(model: &Model, data: &Data, x: &mut [f64], scale: impl Fn(usize, f64) -> f64) {
    let nv = model.nv;
    let h = &data.mass_factor;
    for i in 0..nv {
        let row = &h[i * nv..(i + 1) * nv];
        let mut acc = scale(i, x[i]);
        for &j in model.dof_ancestors(i) {
            acc -= row[j] * x[j];
        }
        x[i] = acc;
    }
}

/// `x <- L^-T x` (nv) for the unit factor `L` of `A = L^T D L`. Requires
/// [`cholesky_decompose`] or [`cholesky_decompose_shifted`].
///
/// With `X = L^-T J^T`, `J A^-1 J^T = X^T D^-1 X` (`D^-1` is
/// `data.factor_inv_d`), and `X` keeps the sparsity of `J` (a contact on a
/// foot touches only the base and that leg): the contact-space (Delassus)
/// matrix costs `O(m^2 depth)` instead of `m` full solves (RBDA §6.5, §8.3).
pub fn cholesky_lt_solve(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    for i in (0..nv).rev() {
        lt_solve_entry(model, data, i, x);
    }
}

/// [`cholesky_lt_solve`] for an `x` that is zero outside `support` (DoF
/// indices sorted ascending, closed under [`Model::dof_ancestors`]); the
/// result has the same support. O(`support.len()` depth).
pub fn cholesky_lt_solve_sparse(model: &Model, data: &Data, x: &mut [f64], support: &[usize]) {
    assert_eq!(x.len(), model.nv, "vector has the wrong size");
    for &i in support.iter().rev() {
        lt_solve_entry(model, data, i, x);
    }
}

/// [`cholesky_lt_solve_sparse`] on three vectors with the same support (the
/// three rows of a contact) in one pass.
pub fn cholesky_lt_solve_sparse3(
    model: &Model,
    data: &Data,
    x: [&mut [f64]; 3],
    support: &[usize],
) {
    let nv = model.nv;
    let [x0, x1, x2] = x;
    assert!(
        x0.len() == nv && x1.len() == nv && x2.len() == nv,
        "vector has the wrong size"
    );
    let h = &data.mass_factor;
    for &i in support.iter().rev() {
        let (a, b, c) = (x0[i], x1[i], x2[i]);
        let row = &h[i * nv..(i + 1) * nv];
        for &j in model.dof_ancestors(i) {
            let l = row[j];
            x0[j] -= l * a;
            x1[j] -= l * b;
            x2[j] -= l * c;
        }
    }
}

/// Step `i` of `x <- L^-T x`: moves `x[i]` onto `i`'s ancestors.
#[inline(always)]
fn lt_solve_entry(model: &Model, data: &Data, i: usize, x: &mut [f64]) {
    let xi = x[i];
    if xi != 0.0 {
        let nv = model.nv;
        let row = &data.mass_factor[i * nv..(i + 1) * nv];
        for &j in model.dof_ancestors(i) {
            x[j] -= row[j] * xi;
        }
    }
}

/// `x <- L^-1 x` (nv) for the unit factor `L` of `A = L^T D L`; with
/// [`cholesky_lt_solve`] and a scaling by `data.factor_inv_d` in between,
/// `x <- A^-1 x`. Requires [`cholesky_decompose`] or
/// [`cholesky_decompose_shifted`].
pub fn cholesky_l_solve(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    let h = &data.mass_factor;
    for i in 0..nv {
        let row = &h[i * nv..(i + 1) * nv];
        let mut acc = x[i];
        for &j in model.dof_ancestors(i) {
            acc -= row[j] * x[j];
        }
        x[i] = acc;
    }
}

/// `A^-1 B` in place for a column-major `nv x ncols` block `b`.
pub fn cholesky_solve_columns(model: &Model, data: &Data, b: faer::MatMut<'_, f64>) {
    let mut b = b;
    assert_eq!(
        b.nrows(),
        model.nv,
        "right-hand side has the wrong number of rows"
    );
    for c in 0..b.ncols() {
        let col = b.as_mut().col_mut(c);
        let col = col
            .try_as_col_major_mut()
            .expect("faer columns are contiguous");
        cholesky_solve(model, data, col.as_slice_mut());
    }
}

/// `A^-1`. Requires [`cholesky_decompose`]. Writes `data.mass_matrix_inv`.
///
/// With `A = L^T D L`, `A^-1 = X D^-1 X^T` for `X = L^-1`. Column `k` of
/// `X` is non-zero only on `k`'s descendants, which the depth-first DoF order
/// makes a contiguous range, so `A^-1 = sum_k x_k x_k^T / D_k` is a sum of
/// dense outer products on diagonal blocks: O(sum of squared subtree sizes).
pub fn mass_matrix_inverse(model: &Model, data: &mut Data) {
    let nv = model.nv;
    let h = &data.mass_factor;
    let x = &mut data.factor_inv;
    let inv = &mut data.mass_matrix_inv;
    inv.fill(0.0);
    for k in 0..nv {
        let end = model.dof_subtree_end[k];
        // x_k = L^-1 e_k on [k, end): x_i = -sum_{j in anc(i), j >= k} L_ij x_j.
        let col = &mut x[k * nv..(k + 1) * nv];
        col[k] = 1.0;
        for i in k + 1..end {
            let row = &h[i * nv..(i + 1) * nv];
            let mut s = 0.0;
            for &j in model.dof_ancestors(i) {
                if j < k {
                    break;
                }
                s -= row[j] * col[j];
            }
            col[i] = s;
        }
        let w = 1.0 / h[k * nv + k];
        for b in k..end {
            let xb = col[b] * w;
            if xb == 0.0 {
                continue;
            }
            let out = &mut inv[b * nv..(b + 1) * nv];
            for (o, xa) in out[k..end].iter_mut().zip(&col[k..end]) {
                *o += xb * xa;
            }
        }
    }
}

/// Recursive Newton-Euler: `tau = A(q) a + b(q, v) + g(q)`.
///
/// Inputs `q` (nq), `v` (nv), `a` (nv). Writes `data.tau` (and body
/// velocities, accelerations and forces). Returns `&data.tau`.
pub fn rnea<'d>(model: &Model, data: &'d mut Data, q: &[f64], v: &[f64], a: &[f64]) -> &'d [f64] {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    assert_eq!(v.len(), model.nv, "v has the wrong size");
    assert_eq!(a.len(), model.nv, "a has the wrong size");
    rnea_into(model, data, q, Some(v), Some(a), Target::Tau);
    &data.tau
}

/// `b(q, v) + g(q)`, the nonlinear effects (RNEA with `a = 0`).
/// Writes `data.nonlinear_effects`.
pub fn nonlinear_effects<'d>(model: &Model, data: &'d mut Data, q: &[f64], v: &[f64]) -> &'d [f64] {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    assert_eq!(v.len(), model.nv, "v has the wrong size");
    rnea_into(model, data, q, Some(v), None, Target::Nle);
    &data.nonlinear_effects
}

/// `g(q)`, the generalized gravity (RNEA with `v = a = 0`).
/// Writes `data.gravity_torque`.
pub fn gravity_torques<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> &'d [f64] {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    rnea_into(model, data, q, None, None, Target::Gravity);
    &data.gravity_torque
}

#[derive(Clone, Copy)]
enum Target {
    Tau,
    Nle,
    Gravity,
}

fn rnea_into(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: Option<&[f64]>,
    a: Option<&[f64]>,
    target: Target,
) {
    let minus_g = Motion::new(-model.gravity, Vec3::ZERO);
    for (i, b) in model.bodies.iter().enumerate() {
        let li_m_i = joint_placement(b, q);
        data.parent_from_body[i] = li_m_i;
        let (v_p, a_p) = match b.parent {
            Some(p) => (data.velocity[p.0], data.acceleration_gravity[p.0]),
            None => (Motion::ZERO, minus_g),
        };
        let mut ai = li_m_i.inv_act_motion(&a_p);
        let vi = match v {
            Some(v) => {
                let sq = joint_motion(b, v);
                let vi = li_m_i.inv_act_motion(&v_p) + sq;
                ai += vi.cross_motion(&sq);
                vi
            }
            None => Motion::ZERO,
        };
        if let Some(a) = a {
            ai += joint_motion(b, a);
        }
        data.velocity[i] = vi;
        data.acceleration_gravity[i] = ai;
        let inertia = &b.inertia;
        let mut f = inertia.mul_motion(&ai);
        if v.is_some() {
            f += vi.cross_force(&inertia.mul_motion(&vi));
        }
        data.force[i] = f;
    }
    let mut out = match target {
        Target::Tau => core::mem::take(&mut data.tau),
        Target::Nle => core::mem::take(&mut data.nonlinear_effects),
        Target::Gravity => core::mem::take(&mut data.gravity_torque),
    };
    backward_pass(model, data, &mut out);
    match target {
        Target::Tau => data.tau = out,
        Target::Nle => data.nonlinear_effects = out,
        Target::Gravity => data.gravity_torque = out,
    }
}

/// The RNEA backward pass: projects `data.force` (accumulated leaves to
/// root) onto each joint's motion subspace, writing generalized forces.
fn backward_pass(model: &Model, data: &mut Data, out: &mut [f64]) {
    if model.has_mimic {
        out.fill(0.0);
    }
    for i in (0..model.n_bodies()).rev() {
        let b = &model.bodies[i];
        let f = data.force[i];
        match b.kind {
            JointKind::Free => out[b.idx_v..b.idx_v + 6].copy_from_slice(&f.to_array()),
            k => {
                let t = k.axis_motion().dot_force(&f);
                // A master's entry also receives its mimic joints' torques,
                // which the backward pass may visit first: accumulate.
                match (b.mimic, model.has_mimic) {
                    (Some(m), _) => out[b.idx_v] += m.multiplier * t,
                    (None, true) => out[b.idx_v] += t,
                    (None, false) => out[b.idx_v] = t,
                }
            }
        }
        if let Some(p) = b.parent {
            let fp = data.parent_from_body[i].act_force(&f);
            data.force[p.0] += fp;
        }
    }
}

/// Forward dynamics `qdd = A^-1 (tau - b - g)` by the articulated-body
/// algorithm (Featherstone, RBDA §7.3), O(n).
///
/// Inputs `q` (nq), `v` (nv), `tau` (nv; for a floating base the first six
/// entries are a wrench on the base, usually zero). Writes `data.ddq` and
/// returns it. Models with honoured mimic joints (whose coupling ABA cannot
/// express) are solved by CRBA and the sparse factorization instead.
pub fn aba<'d>(model: &Model, data: &'d mut Data, q: &[f64], v: &[f64], tau: &[f64]) -> &'d [f64] {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    assert_eq!(v.len(), model.nv, "v has the wrong size");
    assert_eq!(tau.len(), model.nv, "tau has the wrong size");
    if model.has_mimic {
        return forward_dynamics_cholesky(model, data, q, v, tau);
    }
    let nb = model.n_bodies();
    // Pass 1: kinematics, bias accelerations c_i, rigid inertias, bias forces.
    for (i, b) in model.bodies.iter().enumerate() {
        let li_m_i = joint_placement(b, q);
        data.parent_from_body[i] = li_m_i;
        let v_p = match b.parent {
            Some(p) => data.velocity[p.0],
            None => Motion::ZERO,
        };
        let sq = joint_motion(b, v);
        let vi = li_m_i.inv_act_motion(&v_p) + sq;
        data.velocity[i] = vi;
        data.bias_acc[i] = vi.cross_motion(&sq);
        data.articulated[i] = b.inertia.to_matrix();
        data.bias_force[i] = vi.cross_force(&b.inertia.mul_motion(&vi));
    }
    // Pass 2: articulated inertias, leaves to root.
    for i in (0..nb).rev() {
        let b = &model.bodies[i];
        let ia = data.articulated[i];
        let pa = data.bias_force[i];
        match b.kind {
            JointKind::Free => {
                // The root's 6 DoF are solved in pass 3; nothing to propagate.
                let k = model.body_axis[i];
                data.aba_tau[k] = 0.0;
            }
            kind => {
                let k = model.body_axis[i];
                let s = kind.axis_motion();
                let u = ia.mul_motion(&s);
                let d = s.dot_force(&u);
                let uu = tau[b.idx_v] - s.dot_force(&pa);
                data.aba_u[k] = u;
                data.aba_d[k] = d;
                data.aba_tau[k] = uu;
                if let Some(p) = b.parent {
                    let ua = u.to_array();
                    let inv_d = 1.0 / d;
                    let mut ia2 = ia;
                    for r in 0..6 {
                        let ur = ua[r] * inv_d;
                        for c in 0..6 {
                            ia2.0[r][c] -= ur * ua[c];
                        }
                    }
                    let pa2 = pa
                        + ia2.mul_motion(&data.bias_acc[i])
                        + Force::new(u.linear.scale(uu * inv_d), u.angular.scale(uu * inv_d));
                    let x = &data.parent_from_body[i];
                    let ia_p = ia2.transformed(x);
                    data.articulated[p.0].add_assign(&ia_p);
                    let fp = x.act_force(&pa2);
                    data.bias_force[p.0] += fp;
                }
            }
        }
    }
    // Pass 3: accelerations, root to leaves.
    let minus_g = Motion::new(-model.gravity, Vec3::ZERO);
    for (i, b) in model.bodies.iter().enumerate() {
        let x = &data.parent_from_body[i];
        let a_p = match b.parent {
            Some(p) => data.acceleration_gravity[p.0],
            None => minus_g,
        };
        let a_pre = x.inv_act_motion(&a_p) + data.bias_acc[i];
        match b.kind {
            JointKind::Free => {
                // IA (a_pre + qdd) + pA = tau_base  =>  qdd = IA^-1 (tau - pA - IA a_pre)
                let ia = &data.articulated[i];
                let rhs_f = data.bias_force[i] + ia.mul_motion(&a_pre);
                let t = &tau[b.idx_v..b.idx_v + 6];
                let mut rhs = [0.0; 6];
                let rf = rhs_f.to_array();
                for r in 0..6 {
                    rhs[r] = t[r] - rf[r];
                }
                // NaN when IA is not positive definite.
                let qdd = crate::dense::solve6(&ia.0, rhs).unwrap_or([f64::NAN; 6]);
                data.ddq[b.idx_v..b.idx_v + 6].copy_from_slice(&qdd);
                data.acceleration_gravity[i] = a_pre + Motion::from_array(&qdd);
            }
            kind => {
                let k = model.body_axis[i];
                let u = data.aba_u[k];
                let qdd = (data.aba_tau[k] - a_pre.dot_force(&u)) / data.aba_d[k];
                data.ddq[b.idx_v] = qdd;
                data.acceleration_gravity[i] = a_pre + kind.axis_motion().scale(qdd);
            }
        }
    }
    &data.ddq
}

/// Forward dynamics by CRBA, RNEA and the sparse factorization:
/// `qdd = A^-1 (tau - nle)`. Writes `data.mass_matrix`, `data.mass_factor`,
/// `data.nonlinear_effects` and `data.ddq`.
pub fn forward_dynamics_cholesky<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> &'d [f64] {
    crba(model, data, q);
    cholesky_decompose(model, data);
    nonlinear_effects(model, data, q, v);
    let mut ddq = core::mem::take(&mut data.ddq);
    for ((d, t), n) in ddq.iter_mut().zip(tau).zip(&data.nonlinear_effects) {
        *d = t - n;
    }
    cholesky_solve(model, data, &mut ddq);
    data.ddq = ddq;
    &data.ddq
}

/// Forward dynamics; [`aba`] (the fastest path for a tree).
pub fn forward_dynamics<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> &'d [f64] {
    aba(model, data, q, v, tau)
}

/// Centre of mass (and, with `v`, its velocity) in the world.
///
/// Writes `data.com`, `data.com_velocity` (zero without `v`), `data.mass`,
/// and the body placements (and velocities).
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[f64], v: Option<&[f64]>) -> Vec3 {
    match v {
        Some(v) => crate::forward_velocity(model, data, q, v),
        None => forward_kinematics(model, data, q),
    }
    let mut h = Vec3::ZERO;
    let mut p = Vec3::ZERO;
    let mut m = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        let o = &data.world_from_body[i];
        let inertia = &b.inertia;
        m += inertia.mass;
        h += o.act_point(&inertia.com()).scale(inertia.mass);
        if v.is_some() {
            let vi = &data.velocity[i];
            let c = inertia.com();
            p += o
                .rotation
                .mul_vec(&(vi.linear + vi.angular.cross(&c)))
                .scale(inertia.mass);
        }
    }
    data.mass = m;
    data.com = h.scale(1.0 / m);
    data.com_velocity = p.scale(1.0 / m);
    data.com
}

/// The centre-of-mass Jacobian `J_com` (3 x nv) and the centre of mass.
///
/// Writes `data.com_jacobian`, `data.com`, `data.world_from_body`,
/// `data.axes_world`. Uses subtree masses: column `k` of a joint of body `i`
/// is `(m_i^sub S_lin + S_ang x h_i^sub) / M` with `h^sub` the subtree's
/// first moment of mass in the world.
pub fn com_jacobian(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    update_axes(model, data);
    com_jacobian_from_kinematics(model, data);
}

/// `Jdot_com v`: the centre-of-mass acceleration when `qdd = 0`.
///
/// Runs [`crate::forward_acceleration`] with `a = 0` on `data` and writes
/// `data.com_drift` (also `data.com`, `data.com_velocity`).
pub fn com_drift(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Vec3 {
    let mut zero = core::mem::take(&mut data.scratch_nv);
    zero.fill(0.0);
    crate::forward_acceleration(model, data, q, v, &zero);
    data.scratch_nv = zero;
    com_drift_from_kinematics(model, data)
}

/// Kinetic energy `1/2 v^T A v`. Requires [`crate::forward_velocity`].
pub fn kinetic_energy(model: &Model, data: &Data) -> f64 {
    model
        .bodies
        .iter()
        .zip(&data.velocity)
        .map(|(b, v)| 0.5 * v.dot_force(&b.inertia.mul_motion(v)))
        .sum()
}

/// Potential energy `-sum m g . c` (zero at the world origin).
/// Requires [`forward_kinematics`].
pub fn potential_energy(model: &Model, data: &Data) -> f64 {
    model
        .bodies
        .iter()
        .zip(&data.world_from_body)
        .map(|(b, o)| -b.inertia.mass * model.gravity.dot(&o.act_point(&b.inertia.com())))
        .sum()
}

/// `x <- R^-T x` for the square-root factor `R = D^{1/2} L` of `A = R^T R`.
///
/// Requires [`cholesky_decompose`]. A Jacobian row `j` becomes its
/// "whitened" form `R^-T j^T`, in which `J A^-1 J^T` is a plain Gram matrix;
/// for a row that only involves a frame's ancestors the result only involves
/// them too, so this costs O(depth) for a limb.
pub fn cholesky_rt_solve(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    let h = &data.mass_factor;
    // Only ancestors of non-zero entries change: start at the last one.
    let mut hi = nv;
    while hi > 0 && x[hi - 1] == 0.0 {
        hi -= 1;
    }
    for i in (0..hi).rev() {
        let xi = x[i];
        if xi != 0.0 {
            let row = &h[i * nv..(i + 1) * nv];
            for &j in model.dof_ancestors(i) {
                x[j] -= row[j] * xi;
            }
        }
    }
    for (xi, s) in x[..hi].iter_mut().zip(&data.factor_inv_sqrt_d) {
        *xi *= s;
    }
}

/// `x <- R^-1 x` for `R = D^{1/2} L` (maps whitened accelerations back to `qdd`).
/// Requires [`cholesky_decompose`].
pub fn cholesky_r_solve(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    l_substitute(model, data, x, |i, xi| xi * data.factor_inv_sqrt_d[i]);
}

/// `x <- R x = D^{1/2} L x` (whitens an acceleration). Requires [`cholesky_decompose`].
pub fn cholesky_r_mul(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    let h = &data.mass_factor;
    for i in (0..nv).rev() {
        let row = &h[i * nv..(i + 1) * nv];
        let mut acc = x[i];
        for &j in model.dof_ancestors(i) {
            acc += row[j] * x[j];
        }
        x[i] = acc * data.factor_sqrt_d[i];
    }
}

/// `x <- R^T x = L^T D^{1/2} x`; with `u = R qdd`, `A qdd = R^T u`.
/// Requires [`cholesky_decompose`].
pub fn cholesky_rt_mul(model: &Model, data: &Data, x: &mut [f64]) {
    let nv = model.nv;
    assert_eq!(x.len(), nv, "vector has the wrong size");
    let h = &data.mass_factor;
    for (xi, s) in x.iter_mut().zip(&data.factor_sqrt_d) {
        *xi *= s;
    }
    for i in 0..nv {
        let xi = x[i];
        if xi != 0.0 {
            let row = &h[i * nv..(i + 1) * nv];
            for &j in model.dof_ancestors(i) {
                x[j] += row[j] * xi;
            }
        }
    }
}

/// The CoM Jacobian from the current kinematics: like [`com_jacobian`]
/// without its forward-kinematics pass. Requires [`crate::compute_joint_jacobians`]
/// (or [`crba`]) at the same `q`.
pub fn com_jacobian_from_kinematics(model: &Model, data: &mut Data) {
    let nb = model.n_bodies();
    for i in 0..nb {
        let inertia = &model.bodies[i].inertia;
        let o = &data.world_from_body[i];
        data.composite[i].mass = inertia.mass;
        data.composite[i].first_moment = o.act_point(&inertia.com()).scale(inertia.mass);
    }
    for i in (0..nb).rev() {
        if let Some(p) = model.bodies[i].parent {
            let (m, h) = (data.composite[i].mass, data.composite[i].first_moment);
            data.composite[p.0].mass += m;
            data.composite[p.0].first_moment += h;
        }
    }
    let mut total = 0.0;
    let mut h_total = Vec3::ZERO;
    for i in (0..nb).filter(|&i| model.bodies[i].parent.is_none()) {
        total += data.composite[i].mass;
        h_total += data.composite[i].first_moment;
    }
    data.mass = total;
    data.com = h_total.scale(1.0 / total);
    let inv_m = 1.0 / total;
    if model.has_mimic {
        data.com_jacobian.fill(0.0);
    }
    for k in 0..model.axis_body.len() {
        let i = model.axis_body[k];
        let s = &data.axes_world[k];
        let c = &data.composite[i];
        let col = (s.linear.scale(c.mass) + s.angular.cross(&c.first_moment))
            .scale(inv_m * model.axis_scale[k]);
        let d = model.axis_dof[k];
        let out = &mut data.com_jacobian[3 * d..3 * d + 3];
        if model.has_mimic {
            for r in 0..3 {
                out[r] += col.0[r];
            }
        } else {
            out.copy_from_slice(&col.0);
        }
    }
}

/// `Jdot_com v` (and the CoM and its velocity) from the current body
/// velocities and drift accelerations. Requires [`crate::forward_acceleration`]
/// with `a = 0`. Writes `data.com`, `data.com_velocity`, `data.com_drift`.
pub fn com_drift_from_kinematics(model: &Model, data: &mut Data) -> Vec3 {
    let mut acc = Vec3::ZERO;
    let mut h = Vec3::ZERO;
    let mut p = Vec3::ZERO;
    let mut m = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        let inertia = &b.inertia;
        let c = inertia.com();
        let o: &Se3 = &data.world_from_body[i];
        let vi = &data.velocity[i];
        let ai = &data.acceleration[i];
        let vc = vi.linear + vi.angular.cross(&c);
        let ac = ai.linear + ai.angular.cross(&c) + vi.angular.cross(&vc);
        acc += o.rotation.mul_vec(&ac).scale(inertia.mass);
        p += o.rotation.mul_vec(&vc).scale(inertia.mass);
        h += o.act_point(&c).scale(inertia.mass);
        m += inertia.mass;
    }
    data.mass = m;
    data.com = h.scale(1.0 / m);
    data.com_velocity = p.scale(1.0 / m);
    data.com_drift = acc.scale(1.0 / m);
    data.com_drift
}

/// Everything a whole-body controller needs each cycle, in one pass over the
/// tree: body and frame placements, world motion axes (for frame and point
/// Jacobians), body velocities and drift accelerations (`qdd = 0`, for
/// `Jdot v`), `b + g`, the joint-space inertia `A` and its factor, the centre
/// of mass, its Jacobian and `Jdot_com v`.
///
/// Equivalent to `crba`, `update_frame_placements`, `cholesky_decompose`,
/// `nonlinear_effects`, `forward_acceleration(q, v, 0)`,
/// `com_jacobian_from_kinematics` and `com_drift_from_kinematics`, with the
/// shared forward pass done once.
pub fn update_dynamics(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    assert_eq!(q.len(), model.nq, "q has the wrong size");
    assert_eq!(v.len(), model.nv, "v has the wrong size");
    let g = model.gravity;
    for (i, b) in model.bodies.iter().enumerate() {
        let (li_m_i, v_p, a_p) = place_body(data, i, b, q);
        let o_m_i = data.world_from_body[i];
        let sq = joint_motion(b, v);
        let vi = li_m_i.inv_act_motion(&v_p) + sq;
        let ai = li_m_i.inv_act_motion(&a_p) + vi.cross_motion(&sq);
        data.velocity[i] = vi;
        data.acceleration[i] = ai;
        // Gravity enters as a fictitious upward acceleration of the world,
        // seen in the body frame: (R^T (-g), 0).
        let a_gf = ai + Motion::new(o_m_i.rotation.tr_mul_vec(&(-g)), Vec3::ZERO);
        data.acceleration_gravity[i] = a_gf;
        let inertia = &b.inertia;
        data.force[i] = inertia.mul_motion(&a_gf) + vi.cross_force(&inertia.mul_motion(&vi));
    }
    let mut out = core::mem::take(&mut data.nonlinear_effects);
    backward_pass(model, data, &mut out);
    data.nonlinear_effects = out;
    update_axes(model, data);
    crate::update_frame_placements(model, data);
    crba_from_kinematics(model, data);
    cholesky_decompose(model, data);
    com_jacobian_from_kinematics(model, data);
    com_drift_from_kinematics(model, data);
}
