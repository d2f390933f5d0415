//! The level's Gram: the prioritized inverse inertia
//! `Lambda*_{k|prev}^-1 = Ĵ_{k|prev} Ĵ_{k|prev}^T` of the projected rows
//! (Eq. 7), the hybrid position/force split of its rows (Eq. 13) and the
//! row scales that make its eigenvalues dimensionless. Reads `proj`,
//! `row_hi` (after [`super::project`]), `weight`, `force_row`, `block` and
//! `unprioritized_diag`; writes `gram`, `solve_weight`, `row_scale` and the
//! motion rows' `residual`.

use super::data::Workspace;
use super::tolerances::MIN_UNPRIORITIZED_DIAGONAL;
use strata_model::dense::{dot, dot4};

/// `gram = Ĵ_{k|prev} Ĵ_{k|prev}^T` of the first `rows` projected rows.
pub(crate) fn level_gram(ws: &mut Workspace, nv: usize, rows: usize) {
    // Rows are zero past their `row_hi`, so row i's prefix covers each dot;
    // four rows j at a time.
    for i in 0..rows {
        let hi = ws.row_hi[i];
        let pi = &ws.proj[i * nv..i * nv + hi];
        let row = |j: usize| &ws.proj[j * nv..j * nv + hi];
        let mut j = i;
        while j + 4 <= rows {
            let g = dot4(pi, [row(j), row(j + 1), row(j + 2), row(j + 3)]);
            for (r, g) in g.into_iter().enumerate() {
                ws.gram[i * rows + j + r] = g;
                ws.gram[(j + r) * rows + i] = g;
            }
            j += 4;
        }
        for j in j..rows {
            let g = dot(pi, row(j));
            ws.gram[i * rows + j] = g;
            ws.gram[j * rows + i] = g;
        }
    }
}

/// Hybrid position/force (Eq. 13): a force row's task force is the
/// commanded one, `c_f = w f`, and the motion rows solve for what is left,
/// `G_mm c_m = r_m - G_mf c_f`; force rows drop out of the level solve
/// (`solve_weight` 0) and are added back after it. Returns whether the
/// level has a force row.
pub(crate) fn split_force_rows(ws: &mut Workspace, rows: usize) -> bool {
    let mut any_force = false;
    for i in 0..rows {
        let f = ws.force_row[i];
        if f.is_nan() {
            continue;
        }
        any_force = true;
        for j in 0..rows {
            if ws.force_row[j].is_nan() {
                ws.residual[j] -= ws.gram[j * rows + i] * ws.weight[i] * f;
            }
        }
    }
    ws.solve_weight[..rows].copy_from_slice(&ws.weight[..rows]);
    for i in 0..rows {
        if !ws.force_row[i].is_nan() {
            ws.solve_weight[i] = 0.0;
        }
    }
    any_force
}

/// Row scales `s_i = max_block diag(Ĵ Ĵ^T)^-1/2`: rows are normalised by
/// their unprioritized inverse inertia so that eigenvalues are
/// dimensionless, the fraction of a row's mobility that the higher levels
/// leave it. Scale per block (a primitive's linear or angular rows): the
/// largest unprioritized diagonal, so that a row whose own mobility
/// collapses (a stretched arm) shows up as a small eigenvalue.
pub(crate) fn row_scales(ws: &mut Workspace, rows: usize) {
    for i in 0..rows {
        let mut g0: f64 = 0.0;
        for j in 0..rows {
            if ws.block[j] == ws.block[i] {
                g0 = g0.max(ws.unprioritized_diag[j]);
            }
        }
        ws.row_scale[i] = if g0 > MIN_UNPRIORITIZED_DIAGONAL {
            1.0 / g0.sqrt()
        } else {
            0.0
        };
    }
}
