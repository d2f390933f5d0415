//! Basis extension: after a level's solve, the whitened acceleration takes
//! the level's correction, `u += Ĵ_{k|prev}^T c` (whose inverse dynamics
//! realise `Gamma = J*^T Lambda* F*`, Eq. 21), and the level's kept
//! directions join the basis `Q` of the higher levels that every lower
//! level is projected against ([`super::project`]): `q_k = sum_i T[k][i]
//! omega_i proj_i / sqrt(g_k)` with weight `g_k`, and its joint-space image
//! `R^T q_k` carried along. Force rows are task directions too and join it
//! as well. For the release test it also keeps each constraint row's
//! normalised direction and each lower level's own acceleration. Reads
//! `row_force`, `directions`, `keep`, `omega`, `proj`, `raw_proj`,
//! `row_hi` (after [`super::solve`]); writes `u`, the basis, `dirs` and
//! `lower_u`.

use super::data::Workspace;
use super::tolerances::{FREE_GRAM_REGULARISATION, MIN_DIRECTION_WEIGHT, MIN_FORCE_DIRECTION_NORM};
use strata_model::dense::{dot, ldlt_solve, sub_scaled_pair};

/// `u += Ĵ_{k|prev}^T c` over the level's `n` solved rows.
pub(crate) fn add_level_acceleration(ws: &mut Workspace, nv: usize, n: usize) {
    for i in 0..n {
        let c = ws.row_force[i];
        if c != 0.0 {
            let h = ws.row_hi[i];
            let p = &ws.proj[i * nv..i * nv + h];
            for (x, y) in ws.u[..h].iter_mut().zip(p) {
                *x += c * y;
            }
        }
    }
}

/// Adds the level's kept directions (weight at least
/// [`MIN_DIRECTION_WEIGHT`]) to the basis, then its force rows when it
/// has some.
pub(crate) fn extend_basis(ws: &mut Workspace, nv: usize, n: usize, any_force: bool) {
    let level_rank0 = ws.basis_rank;
    for k in 0..n {
        let keep = ws.keep[k];
        if keep < MIN_DIRECTION_WEIGHT || ws.basis_rank * nv >= ws.basis.len() {
            continue;
        }
        let b0 = ws.basis_rank * nv;
        ws.basis[b0..b0 + nv].fill(0.0);
        ws.held_jac[b0..b0 + nv].fill(0.0);
        // Unit direction; its projection weight is kept apart.
        let unit = 1.0 / keep.sqrt();
        let mut hb = 0;
        for i in 0..n {
            let c = unit * ws.directions[k * n + i] * ws.omega[i];
            if c != 0.0 {
                let h = ws.row_hi[i];
                hb = hb.max(h);
                sub_scaled_pair(
                    &mut ws.basis[b0..b0 + h],
                    &mut ws.held_jac[b0..b0 + h],
                    -c,
                    &ws.proj[i * nv..i * nv + h],
                    &ws.raw_proj[i * nv..i * nv + h],
                );
            }
        }
        ws.basis_hi[ws.basis_rank] = hb;
        ws.basis_keep[ws.basis_rank] = keep;
        ws.basis_rank += 1;
    }
    if any_force {
        add_force_directions(ws, nv, n, level_rank0);
    }
}

/// Force rows are task directions too: lower levels must not move along
/// them. Adds their projected rows to the basis (Gram-Schmidt against the
/// level's directions from `level_rank0`, in both whitened and joint space).
fn add_force_directions(ws: &mut Workspace, nv: usize, n: usize, level_rank0: usize) {
    for i in 0..n {
        if ws.force_row[i].is_nan() || ws.basis_rank * nv >= ws.basis.len() {
            continue;
        }
        let b0 = ws.basis_rank * nv;
        for c in 0..nv {
            ws.basis[b0 + c] = ws.proj[i * nv + c];
            ws.held_jac[b0 + c] = ws.raw_proj[i * nv + c];
        }
        for b in level_rank0..ws.basis_rank {
            let (head, tail) = ws.basis.split_at_mut(b0);
            let q = &head[b * nv..(b + 1) * nv];
            let c = ws.basis_keep[b] * dot(q, &tail[..nv]);
            for (x, y) in tail[..nv].iter_mut().zip(q) {
                *x -= c * y;
            }
            let (hh, ht) = ws.held_jac.split_at_mut(b0);
            for (x, y) in ht[..nv].iter_mut().zip(&hh[b * nv..(b + 1) * nv]) {
                *x -= c * y;
            }
        }
        let norm = dot(&ws.basis[b0..b0 + nv], &ws.basis[b0..b0 + nv]).sqrt();
        if norm < MIN_FORCE_DIRECTION_NORM {
            continue;
        }
        for c in 0..nv {
            ws.basis[b0 + c] /= norm;
            ws.held_jac[b0 + c] /= norm;
        }
        ws.basis_keep[ws.basis_rank] = 1.0;
        ws.basis_hi[ws.basis_rank] = nv;
        ws.basis_rank += 1;
    }
}

/// A constraint level's `rows` normalised projected directions, for the
/// release test ([`super::activation::update_constraint_pressure`]).
pub(crate) fn keep_constraint_directions(ws: &mut Workspace, nv: usize, rows: usize) {
    let base = ws.dir_base;
    for r in 0..rows {
        let p = &ws.proj[r * nv..(r + 1) * nv];
        let norm = dot(p, p).sqrt();
        let out = &mut ws.dirs[(base + r) * nv..(base + r + 1) * nv];
        if norm > 0.0 {
            for (o, x) in out.iter_mut().zip(p) {
                *o = x / norm;
            }
        } else {
            out.fill(0.0);
        }
    }
    ws.dir_base += rows;
}

/// For the release test of live constraint rows: what a lower level of
/// `rows` rows would do on its own, its minimum-norm whitened acceleration
/// `u_l = Ĵ^T (Ĵ Ĵ^T)^-1 (F* - Jdot v)`, ignoring every higher level.
/// Reads `white`, `white_hi`, `fstar`, `drift`; writes the next `lower_u`.
pub(crate) fn keep_lower_acceleration(ws: &mut Workspace, nv: usize, rows: usize) {
    let slot = ws.lower_levels;
    if slot >= ws.lower_u.len() / nv {
        return;
    }
    let n = rows.min(super::MAX_LEVEL_ROWS);
    let mut dmax: f64 = 0.0;
    for i in 0..n {
        let hi = ws.white_hi[i];
        let wi = &ws.white[i * nv..i * nv + hi];
        for j in i..n {
            let h = hi.min(ws.white_hi[j]);
            let g = dot(&wi[..h], &ws.white[j * nv..j * nv + h]);
            ws.free_gram[i * n + j] = g;
            ws.free_gram[j * n + i] = g;
        }
        dmax = dmax.max(ws.free_gram[i * n + i]);
        ws.free_coef[i] = ws.fstar[i] - ws.drift[i];
    }
    for i in 0..n {
        ws.free_gram[i * n + i] += FREE_GRAM_REGULARISATION * dmax;
    }
    ldlt_solve(&mut ws.free_gram, n, &mut ws.free_coef, &mut ws.ldl);
    let out = &mut ws.lower_u[slot * nv..(slot + 1) * nv];
    out.fill(0.0);
    for i in 0..n {
        let (y, hi) = (ws.free_coef[i], ws.white_hi[i]);
        for (o, w) in out[..hi].iter_mut().zip(&ws.white[i * nv..i * nv + hi]) {
            *o += y * w;
        }
    }
    ws.lower_levels += 1;
}
