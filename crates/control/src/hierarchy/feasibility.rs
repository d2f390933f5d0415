//! The feasibility monitor: each primitive's margin, the smallest eigenvalue
//! of its normalised prioritized inverse inertia `S Ĵ_{k|prev} Ĵ_{k|prev}^T S`
//! (its diagonal block of the level's Gram, Eq. 7, rows scaled by `s`), the
//! number of its directions below the discard threshold `tau`, and its
//! feasibility flag with hysteresis. Reads `gram` and `row_scale` (after
//! [`super::gram`]), each primitive's last eigenvector; writes each
//! primitive's `margin`, `discarded`, `feasible` and eigenvector, the
//! block scratch and the feasibility events.

use strata_model::dense::{self, negative_pivots, smallest_eigenvalue};

use super::data::Workspace;
use super::{CycleEvents, FeasibilityFlip, Primitive};
use crate::spec::Options;
use strata_model::dense::{MAX_DIM, symmetric_eigen};

/// Largest block whose margin comes from inverse iteration (larger blocks
/// are eigen-decomposed).
const MAX_ITERATED_BLOCK: usize = 6;

/// Margins of the primitives `level` of a level of `rows` rows (supports
/// are rank-checked by the level solve and judged by their contact forces
/// instead, see [`super::torques`]).
pub(crate) fn primitive_feasibility(
    ws: &mut Workspace,
    rows: usize,
    level: &[usize],
    primitives: &mut [Primitive],
    opts: &Options,
    events: &mut CycleEvents,
) {
    for &pi in level {
        let p = &mut primitives[pi];
        let (start, count) = (p.row_start, p.row_count);
        if count == 0 {
            continue;
        }
        let n = count.min(MAX_DIM);
        let (margin, discarded) = block_margin(ws, rows, start, n, opts, &mut p.min_vector);
        p.state.margin = margin;
        p.state.discarded = discarded;
        let was = p.state.feasible;
        let now = if was {
            margin >= opts.feasibility_threshold
        } else {
            margin > opts.feasibility_threshold * (1.0 + opts.feasibility_hysteresis)
        };
        p.state.feasible = now;
        if now != was && events.feasibility.len() < events.feasibility.capacity() {
            events.feasibility.push(FeasibilityFlip {
                primitive: pi,
                feasible: now,
                margin,
            });
        }
    }
}

/// The margin and the damped directions of the `n` rows from `start`:
/// positive-definite blocks (one Cholesky factorization) by inverse
/// iteration, warm-started from last cycle's vector `x`, the damped
/// directions counted by the inertia of `Gn - tau I`; otherwise by a full
/// eigen-decomposition.
fn block_margin(
    ws: &mut Workspace,
    rows: usize,
    start: usize,
    n: usize,
    opts: &Options,
    x: &mut [f64; 6],
) -> (f64, usize) {
    for i in 0..n {
        for j in 0..n {
            let (si, sj) = (ws.row_scale[start + i], ws.row_scale[start + j]);
            ws.block_gram[i * n + j] = si * ws.gram[(start + i) * rows + start + j] * sj;
        }
    }
    let tau = opts.discard_threshold;
    ws.block_factor[..n * n].copy_from_slice(&ws.block_gram[..n * n]);
    if n <= MAX_ITERATED_BLOCK && dense::cholesky_in_place(&mut ws.block_factor, n) {
        let margin = smallest_eigenvalue(&ws.block_gram, &ws.block_factor, n, x);
        let discarded = negative_pivots(&ws.block_gram, n, tau, &mut ws.inertia_scratch);
        return (margin, discarded);
    }
    symmetric_eigen(
        n,
        &mut ws.block_gram,
        &mut ws.block_values,
        &mut ws.block_vectors,
    );
    for i in 0..n.min(MAX_ITERATED_BLOCK) {
        x[i] = ws.block_vectors[i * n];
    }
    (
        ws.block_values[0].max(0.0),
        ws.block_values[..n].iter().filter(|&&l| l < tau).count(),
    )
}
