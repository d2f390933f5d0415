//! Projection onto the higher levels: the level's whitened rows projected
//! onto the complement of every higher level's directions,
//! `Ĵ_{k|prev} = Ĵ_k P_prev` with `P_prev = I - Q Q^T` (soft: each basis
//! direction removed by its weight `g`), the whitened form of the paper's
//! prioritized Jacobian `J_{k|prev} = J_k N_prev` (Eq. 4, 5, 25). The same
//! projection is carried out on the raw rows with the basis' joint-space
//! images, giving `J_{k|prev}` itself. Reads the basis (`basis`,
//! `basis_keep`, `basis_hi`, `held_jac`) of [`super::basis`]; reads and
//! writes `proj`, `raw_proj` and `row_hi` as [`super::whiten`] started them.

use super::data::Workspace;
use strata_model::dense::{dot, dot4, sub_scaled_pair};

/// Projects the level's first `rows` rows (`nv` entries each).
pub(crate) fn project_rows(ws: &mut Workspace, nv: usize, rows: usize) {
    // Modified Gram-Schmidt: one basis vector after the other, each row
    // seeing the previous removals, four rows at a time. Carrying the raw
    // rows along (R^T proj, with the joint-space images b = R^T q of the
    // basis) gives the posture its joint-space rows without a triangular
    // product each.
    for b in 0..ws.basis_rank {
        let hb = ws.basis_hi[b];
        let q = &ws.basis[b * nv..b * nv + hb];
        let keep = ws.basis_keep[b];
        let mut r0 = 0;
        while r0 < rows {
            let k = (rows - r0).min(4);
            let mut c = [0.0; 4];
            if k == 4 {
                let p = |r: usize| &ws.proj[r * nv..r * nv + hb];
                let g = dot4(q, [p(r0), p(r0 + 1), p(r0 + 2), p(r0 + 3)]);
                for (c, g) in c.iter_mut().zip(g) {
                    *c = keep * g;
                }
            } else {
                for (i, c) in c[..k].iter_mut().enumerate() {
                    let r = r0 + i;
                    *c = keep * dot(q, &ws.proj[r * nv..r * nv + hb]);
                }
            }
            for (i, &c) in c[..k].iter().enumerate() {
                if c == 0.0 {
                    continue;
                }
                let r = r0 + i;
                ws.row_hi[r] = ws.row_hi[r].max(hb);
                sub_scaled_pair(
                    &mut ws.proj[r * nv..r * nv + hb],
                    &mut ws.raw_proj[r * nv..r * nv + hb],
                    c,
                    q,
                    &ws.held_jac[b * nv..b * nv + hb],
                );
            }
            r0 += k;
        }
    }
}
