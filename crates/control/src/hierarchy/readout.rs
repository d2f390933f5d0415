//! Read-outs: each primitive's rows of the last cycle (`J`, `J_{k|prev}`,
//! their whitened forms, `Jdot v`) kept after its level's projection, and
//! what [`crate::Controller::jacobians`] and
//! [`crate::Controller::effective_masses`] compute from them.

use super::data::{RowsReadout, Workspace};
use super::tolerances::PSEUDO_INVERSE_CUTOFF;
use super::{Primitive, PrimitiveJacobians};
use strata_model::dense::{MAX_DIM, dot, symmetric_eigen};

/// Keeps the rows of each primitive of a level for the read-out API. Reads
/// `jac`, `raw_proj`, `white`, `proj`, `drift`, `row_hi` (after
/// [`super::project`]) and each primitive's `row_start`/`row_count`; writes
/// each primitive's [`RowsReadout`].
pub(crate) fn keep_level_readouts(
    ws: &Workspace,
    nv: usize,
    level: &[usize],
    primitives: &mut [Primitive],
) {
    for &pi in level {
        let p = &mut primitives[pi];
        let (start, count) = (p.row_start, p.row_count.min(p.readout.drift.len()));
        let r = &mut p.readout;
        r.rows = count;
        // Rows are zero past their last non-zero DoF: copy that prefix
        // and clear what a longer row of an earlier cycle left.
        for i in 0..count {
            let (h, old) = (ws.row_hi[start + i], r.hi[i]);
            let (dst, src) = (i * nv, (start + i) * nv);
            for (out, from) in [
                (&mut r.jacobian, &ws.jac),
                (&mut r.prioritized, &ws.raw_proj),
                (&mut r.white, &ws.white),
                (&mut r.white_prioritized, &ws.proj),
            ] {
                out[dst..dst + h].copy_from_slice(&from[src..src + h]);
                if old > h {
                    out[dst + h..dst + old].fill(0.0);
                }
            }
            r.hi[i] = h;
        }
        r.drift[..count].copy_from_slice(&ws.drift[start..start + count]);
    }
}

/// The Jacobians kept in `r` (`nv` columns).
pub(crate) fn jacobians(r: &RowsReadout, nv: usize) -> PrimitiveJacobians<'_> {
    PrimitiveJacobians {
        rows: r.rows,
        jacobian: &r.jacobian[..r.rows * nv],
        prioritized: &r.prioritized[..r.rows * nv],
        drift: &r.drift[..r.rows],
    }
}

/// `Lambda = (Ĵ Ĵ^T)^-1` and `Lambda* = (Ĵ_{k|prev} Ĵ_{k|prev}^T)^+`
/// (Eq. 7) of the rows kept in `r`, into `lambda` and `lambda_star`
/// (row-major); returns the row count.
pub(crate) fn effective_masses(
    r: &RowsReadout,
    nv: usize,
    lambda: &mut [f64],
    lambda_star: &mut [f64],
) -> usize {
    let n = r.rows.min(MAX_DIM);
    for (rows, out) in [
        (&r.white, &mut *lambda),
        (&r.white_prioritized, &mut *lambda_star),
    ] {
        let mut a = [0.0; MAX_DIM * MAX_DIM];
        let mut vals = [0.0; MAX_DIM];
        let mut vecs = [0.0; MAX_DIM * MAX_DIM];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] = dot(&rows[i * nv..(i + 1) * nv], &rows[j * nv..(j + 1) * nv]);
            }
        }
        symmetric_eigen(n, &mut a, &mut vals, &mut vecs);
        let top = vals[..n].iter().cloned().fold(0.0, f64::max);
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    if vals[k] > PSEUDO_INVERSE_CUTOFF * top {
                        s += vecs[i * n + k] * vecs[j * n + k] / vals[k];
                    }
                }
                out[i * n + j] = s;
            }
        }
    }
    n
}
