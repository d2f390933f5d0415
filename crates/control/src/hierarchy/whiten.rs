//! Whitening: each row `j` of the level becomes `ĵ = R^-T j^T` with the
//! tree-sparse factor `A = R^T R`, so that `J A^-1 J^T = Ĵ Ĵ^T` and the
//! paper's dynamically consistent projections (Eq. 4, 5, 25) become
//! orthogonal projections. Also the residual `F* - Jdot v - ĵ . u` each row
//! still needs after the higher levels. Reads the level's rows
//! ([`super::rows`] runs first), the factor `R` and `u`; writes `white`,
//! `white_hi`, `row_hi`, `unprioritized_diag`, `residual`, and starts
//! `proj` and `raw_proj` (for [`super::project`]) as the rows themselves.

use strata_model::{Data, Model, cholesky_rt_solve};

use super::data::Workspace;
use strata_model::dense::dot;

/// Whitens the level's first `rows` rows.
pub(crate) fn whiten_rows(m: &Model, d: &Data, ws: &mut Workspace, rows: usize) {
    let nv = m.nv;
    // Rows and basis vectors vanish past their last non-zero DoF (supports
    // only touch the base and legs): every product below works on that
    // prefix.
    for r in 0..rows {
        let w = &mut ws.white[r * nv..(r + 1) * nv];
        w.copy_from_slice(&ws.jac[r * nv..(r + 1) * nv]);
        cholesky_rt_solve(m, d, w);
        let mut hi = nv;
        while hi > 0 && w[hi - 1] == 0.0 {
            hi -= 1;
        }
        ws.white_hi[r] = hi;
        ws.row_hi[r] = hi;
        ws.unprioritized_diag[r] = dot(&w[..hi], &w[..hi]);
        // Residual: F* - Jdot v - J qdd_so_far (= ĵ . u).
        ws.residual[r] = ws.fstar[r] - ws.drift[r] - dot(&w[..hi], &ws.u[..hi]);
        ws.proj[r * nv..(r + 1) * nv].copy_from_slice(w);
        ws.raw_proj[r * nv..(r + 1) * nv].copy_from_slice(&ws.jac[r * nv..(r + 1) * nv]);
    }
}
