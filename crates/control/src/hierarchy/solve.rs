//! The level solve: the weighted, damped minimum-norm correction that makes
//! the level's rows reach `F*` in their feasible directions, as row forces
//! `c = Lambda* r` (Eq. 7, 11), and the level's directions `T` with their
//! projection weights `g` for [`super::basis`]. With `omega_i = w'_i s_i`
//! and `Gn = Omega G Omega + diag(1 - w')` (exact when every weight is 1):
//! if `Gn - tau I` is positive definite every direction is solved exactly
//! by Cholesky; otherwise by singular-value filtering (damped least
//! squares: `lambda >= tau` exact, below it the gain `lambda / tau^2` fades
//! to zero, so nothing jumps when a direction becomes infeasible). Rows in
//! transit (`w < 1`) turn `T` into orthonormal directions with soft
//! weights. Reads `gram`, `row_scale`, `solve_weight`, `residual` (after
//! [`super::gram`]); writes the solve's buffers, `directions`, `keep` and
//! `row_force`.

use strata_model::dense;

use super::data::Workspace;
use super::tolerances::SUPPORT_RANK_THRESHOLD;
use super::{MAX_LEVEL_ROWS, Primitive};
use crate::probe::{CyclePhase, CycleProbe};
use strata_model::dense::symmetric_eigen;

/// Solves a level of `rows` rows; returns the number of rows solved
/// (`rows`, at most [`MAX_LEVEL_ROWS`]).
pub(crate) fn solve_level_rows(
    ws: &mut Workspace,
    rows: usize,
    is_support: bool,
    discard_threshold: f64,
    probe: &mut dyn CycleProbe,
) -> usize {
    let n = rows.min(MAX_LEVEL_ROWS);
    for i in 0..n {
        ws.omega[i] = ws.solve_weight[i] * ws.row_scale[i];
    }
    for i in 0..n {
        for j in 0..n {
            let g = ws.omega[i] * ws.gram[i * rows + j] * ws.omega[j];
            ws.level_gram[i * n + j] = g + if i == j {
                1.0 - ws.solve_weight[i]
            } else {
                0.0
            };
        }
    }
    // Supports are physical: they are never damped, only rank-checked.
    let tau = if is_support {
        SUPPORT_RANK_THRESHOLD
    } else {
        discard_threshold
    };
    for i in 0..n {
        ws.weighted_residual[i] = ws.omega[i] * ws.residual[i];
    }
    // Either way `directions` ends as T (basis row k =
    // sum_i T[k][i] omega_i proj_i) and `keep` as the projection weights.
    ws.shifted_factor[..n * n].copy_from_slice(&ws.level_gram[..n * n]);
    for i in 0..n {
        ws.shifted_factor[i * n + i] -= tau;
    }
    if dense::cholesky_in_place(&mut ws.shifted_factor, n) {
        exact_solve(ws, n);
    } else {
        probe.enter(CyclePhase::Feasibility);
        filtered_solve(ws, n, tau);
        probe.enter(CyclePhase::Projections);
    }
    // Rows in transit (weight w < 1): the directions T Omega proj are
    // neither orthonormal nor fully removed from the lower levels. (Force
    // rows, weight 0 in the solve, are not in transit: they reach the basis
    // by themselves.)
    let in_transit = (0..n).any(|i| ws.solve_weight[i] < 1.0 && ws.force_row[i].is_nan());
    if in_transit {
        probe.enter(CyclePhase::Feasibility);
        transit_basis(ws, n);
        probe.enter(CyclePhase::Projections);
    }
    n
}

/// `Gn` positive definite beyond `tau`: `y = Gn^-1 Omega r` by Cholesky
/// (`Gn = L L^T`), `T = L^-1`, every weight 1.
fn exact_solve(ws: &mut Workspace, n: usize) {
    ws.level_factor[..n * n].copy_from_slice(&ws.level_gram[..n * n]);
    dense::cholesky_in_place(&mut ws.level_factor, n);
    ws.solution[..n].copy_from_slice(&ws.weighted_residual[..n]);
    dense::solve(&ws.level_factor, n, &mut ws.solution);
    // T = L^-1 (lower triangular): column k is the forward substitution of
    // e_k, zero above entry k (so it starts there); it is built in row k and
    // transposed after.
    let l = &ws.level_factor;
    for k in 0..n {
        let x = &mut ws.directions[k * n..(k + 1) * n];
        x[..k].fill(0.0);
        x[k] = 1.0 / l[k * n + k];
        for i in k + 1..n {
            let li = &l[i * n + k..i * n + i];
            let s = li.iter().zip(&x[k..i]).fold(0.0, |s, (a, b)| s - a * b);
            x[i] = s / l[i * n + i];
        }
        ws.keep[k] = 1.0;
    }
    for k in 0..n {
        for i in 0..k {
            ws.directions.swap(k * n + i, i * n + k);
        }
    }
}

/// Singular-value filtering by eigen-decomposition `Gn = V diag(lambda) V^T`:
/// `y = sum_k v_k f(lambda_k) (v_k . Omega r)` with `f = 1 / lambda` at and
/// above `tau` and `lambda / tau^2` below; `T[k][i] = v_ik sqrt(g_k /
/// lambda_k)`, `g_k = min(1, (lambda_k / tau)^2)`.
fn filtered_solve(ws: &mut Workspace, n: usize, tau: f64) {
    symmetric_eigen(
        n,
        &mut ws.level_gram,
        &mut ws.level_values,
        &mut ws.level_vectors,
    );
    ws.solution[..n].fill(0.0);
    let v = &ws.level_vectors;
    for k in 0..n {
        let lam = ws.level_values[k];
        if lam <= 0.0 {
            continue;
        }
        let mut s = 0.0;
        for i in 0..n {
            s += v[i * n + k] * ws.weighted_residual[i];
        }
        s *= if lam >= tau {
            1.0 / lam
        } else {
            lam / (tau * tau)
        };
        for i in 0..n {
            ws.solution[i] += v[i * n + k] * s;
        }
    }
    for k in 0..n {
        let lam = ws.level_values[k];
        let keep = if lam >= tau {
            1.0
        } else {
            (lam / tau) * (lam / tau)
        };
        let (f, keep) = if lam > 0.0 {
            ((keep / lam).sqrt(), keep)
        } else {
            (0.0, 0.0)
        };
        for i in 0..n {
            ws.directions[k * n + i] = v[i * n + k] * f;
        }
        ws.keep[k] = keep;
    }
}

/// The orthonormal directions of a level with rows in transit and their
/// projection weights: what the level takes from its rows is the soft
/// projector `S = (T Z)^T (T Z)`, `Z = Omega proj`, whose eigenvalues in
/// [0, 1] fade with `w` (0 at `w = 0`) and with the damping weights. Its
/// `n x n` image `C = T Z Z^T T^T = diag(g) - T (I - W) T^T`
/// (`T Gn T^T = diag(g)`) is eigen-decomposed, `C = U Gamma U^T`; the
/// directions become the orthonormal eigenvectors (rows `U^T T`) with
/// `Gamma` (clamped to [0, 1]) as their weights.
fn transit_basis(ws: &mut Workspace, n: usize) {
    let (w, t) = (&ws.solve_weight[..n], &ws.directions);
    let c = &mut ws.transit_image;
    for k in 0..n {
        for l in k..n {
            let mut s = 0.0;
            for (i, &wi) in w.iter().enumerate() {
                if wi < 1.0 {
                    s += (1.0 - wi) * t[k * n + i] * t[l * n + i];
                }
            }
            let diag = if k == l { ws.keep[k] } else { 0.0 };
            c[k * n + l] = diag - s;
            c[l * n + k] = diag - s;
        }
    }
    symmetric_eigen(n, c, &mut ws.keep, &mut ws.transit_vectors);
    for g in ws.keep[..n].iter_mut() {
        *g = g.clamp(0.0, 1.0);
    }
    let u = &ws.transit_vectors;
    for j in 0..n {
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += u[k * n + j] * t[k * n + i];
            }
            ws.transit_directions[j * n + i] = s;
        }
    }
    ws.directions[..n * n].copy_from_slice(&ws.transit_directions[..n * n]);
}

/// The level's row forces `c_i`: `omega_i y_i` (= `Lambda* r`) for a motion
/// row, the blend-weighted commanded force `f_i w_i` for a force row; then
/// each primitive's share reported and, for a task, limited to its
/// `max_force`. Reads `solution`, `omega`, `force_row`, `weight`; writes
/// `row_force` and each primitive's `force`.
pub(crate) fn row_forces(
    ws: &mut Workspace,
    n: usize,
    any_force: bool,
    is_support: bool,
    level: &[usize],
    primitives: &mut [Primitive],
) {
    for i in 0..n {
        ws.row_force[i] = ws.solution[i] * ws.omega[i];
    }
    if any_force {
        for i in 0..n {
            if !ws.force_row[i].is_nan() {
                ws.row_force[i] = ws.force_row[i] * ws.weight[i];
            }
        }
    }
    for &pi in level {
        let p = &mut primitives[pi];
        let (start, count) = (p.row_start, p.row_count);
        if count == 0 {
            continue;
        }
        let mut norm2 = 0.0;
        for i in 0..count.min(6) {
            p.state.force[i] = ws.row_force[start + i];
            norm2 += ws.row_force[start + i] * ws.row_force[start + i];
        }
        let norm = norm2.sqrt();
        if norm > p.gains.max_force && !is_support {
            let s = p.gains.max_force / norm;
            for i in start..start + count {
                ws.row_force[i] *= s;
            }
            for f in p.state.force.iter_mut().take(count.min(6)) {
                *f *= s;
            }
        }
    }
}
