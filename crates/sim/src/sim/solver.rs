//! Constraint rows and their solve: the sparse `X = L^-T J^T`, the Delassus
//! matrix, projected Gauss–Seidel with an exact active-set step, and the
//! velocity update.

use strata_model::spatial::Vec3;

use super::{JOINT_LIMIT_MARGIN, Simulator};

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum RowKind {
    Contact,
    LimitLower(usize),
    LimitUpper(usize),
    Friction(usize),
}

/// Constraint rows of one step: `x_r = L^-T J_r^T`, the Delassus matrix and the impulses.
#[derive(Clone, Debug)]
pub(super) struct Rows {
    pub(super) n: usize,
    pub(super) n_contact: usize,
    pub(super) x: Vec<f64>,
    /// `x_r` along its support, and scaled by `D^-1`.
    pub(super) xc: Vec<f64>,
    pub(super) xdc: Vec<f64>,
    /// Whether the support is a single chain root -> body.
    pub(super) path: Vec<bool>,
    pub(super) sup_start: Vec<usize>,
    pub(super) sup_len: Vec<usize>,
    pub(super) sup: Vec<usize>,
    pub(super) sup_fill: usize,
    pub(super) b: Vec<f64>,
    pub(super) lo: Vec<f64>,
    pub(super) hi: Vec<f64>,
    pub(super) lambda: Vec<f64>,
    pub(super) w: Vec<f64>,
    pub(super) kind: Vec<RowKind>,
}

impl Rows {
    pub(super) fn new(cap: usize, nv: usize) -> Self {
        Rows {
            n: 0,
            n_contact: 0,
            x: vec![0.0; cap * nv],
            xc: vec![0.0; cap * nv],
            xdc: vec![0.0; cap * nv],
            path: vec![true; cap],
            sup_start: vec![0; cap],
            sup_len: vec![0; cap],
            sup: vec![0; cap * nv],
            sup_fill: 0,
            b: vec![0.0; cap],
            lo: vec![0.0; cap],
            hi: vec![0.0; cap],
            lambda: vec![0.0; cap],
            w: vec![0.0; cap * cap],
            kind: vec![RowKind::Contact; cap],
        }
    }
}

/// Role of a row in the direct active-set solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum RowState {
    /// Equality (zero relative velocity).
    Active,
    /// Released (zero impulse).
    Free,
    /// Held at its bound (joint friction).
    Fixed,
}

/// Scratch of the direct active-set solve.
#[derive(Clone, Debug)]
pub(super) struct Direct {
    pub(super) state: Vec<RowState>,
    pub(super) active: Vec<usize>,
    pub(super) candidate: Vec<f64>,
    pub(super) matrix: Vec<f64>,
    pub(super) rhs: Vec<f64>,
    pub(super) residual: Vec<f64>,
}

/// `sum a_i b_i` with four accumulators (a fixed order: deterministic).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let chunks = n / 4;
    for i in 0..chunks {
        for j in 0..4 {
            acc[j] += a[4 * i + j] * b[4 * i + j];
        }
    }
    let mut tail = 0.0;
    for i in 4 * chunks..n {
        tail += a[i] * b[i];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

impl Simulator {
    /// Adds one row on the single DoF `k` (`sign` +1 or -1).
    #[allow(clippy::too_many_arguments)]
    fn add_dof_row(
        &mut self,
        k: usize,
        sign: f64,
        kind: RowKind,
        lo: f64,
        hi: f64,
        target: f64,
        warm: f64,
    ) {
        let nv = self.model.nv;
        let rows = &mut self.rows;
        let r = rows.n;
        let start = rows.sup_fill;
        let anc = self.model.dof_ancestors(k);
        let len = anc.len() + 1;
        for (i, &j) in anc.iter().rev().enumerate() {
            rows.sup[start + i] = j;
        }
        rows.sup[start + len - 1] = k;
        rows.sup_fill += len;
        rows.sup_start[r] = start;
        rows.sup_len[r] = len;
        rows.x[r * nv + k] = sign;
        rows.b[r] = sign * self.v_free[k] - target;
        rows.lo[r] = lo;
        rows.hi[r] = hi;
        rows.lambda[r] = if self.config.solver.warm_start {
            warm.clamp(lo, hi)
        } else {
            0.0
        };
        rows.kind[r] = kind;
        rows.path[r] = true;
        strata_model::cholesky_lt_solve_sparse(
            &self.model,
            &self.data,
            &mut rows.x[r * nv..(r + 1) * nv],
            &rows.sup[start..start + len],
        );
        rows.n += 1;
    }

    /// Contact, joint-limit and joint-friction rows: `x_r = L^-T J_r^T`, the
    /// free residual `b_r = J_r v_free - target_r`, bounds and warm start.
    pub(super) fn build_rows(&mut self, h: f64) {
        let nv = self.model.nv;
        // Clear the previous rows' entries (x is kept zero outside each support).
        {
            let rows = &mut self.rows;
            for r in 0..rows.n {
                let (s, l) = (rows.sup_start[r], rows.sup_len[r]);
                for idx in s..s + l {
                    rows.x[r * nv + rows.sup[idx]] = 0.0;
                }
            }
            rows.n = 0;
            rows.sup_fill = 0;
        }
        let cp = self.config.contact;
        let warm = self.config.solver.warm_start;
        let n_prev = self.prev_keys.len();
        let mut cursor = 0;
        for c in 0..self.contacts.len() {
            let cw = self.work[c];
            let con = self.contacts[c];
            let p = Vec3(con.point);
            let body = con.body.0;
            let r0 = self.rows.n;
            // Support: the body's chain, or the union of both chains.
            let start = self.rows.sup_fill;
            let len = {
                let ca = &self.chain[self.chain_off[body]..self.chain_off[body + 1]];
                match cw.body_b {
                    None => {
                        self.rows.sup[start..start + ca.len()].copy_from_slice(ca);
                        ca.len()
                    }
                    Some(bb) => {
                        let cb = &self.chain[self.chain_off[bb]..self.chain_off[bb + 1]];
                        let (mut i, mut j, mut n) = (0, 0, 0);
                        while i < ca.len() || j < cb.len() {
                            let next = if j >= cb.len() || (i < ca.len() && ca[i] < cb[j]) {
                                i += 1;
                                ca[i - 1]
                            } else if i >= ca.len() || cb[j] < ca[i] {
                                j += 1;
                                cb[j - 1]
                            } else {
                                i += 1;
                                j += 1;
                                ca[i - 1]
                            };
                            self.rows.sup[start + n] = next;
                            n += 1;
                        }
                        n
                    }
                }
            };
            self.rows.sup_fill += len;
            // Jacobian rows n, t1, t2 at p; for a self-collision the other
            // body's columns enter with a minus sign (relative velocity).
            let mut jv = [0.0; 3];
            for idx in start..start + len {
                let k = self.rows.sup[idx];
                let coef = match cw.body_b {
                    None => 1.0,
                    Some(bb) => {
                        let in_a = self.chain(body).binary_search(&k).is_ok();
                        let in_b = self.chain(bb).binary_search(&k).is_ok();
                        (in_a as i32 - in_b as i32) as f64
                    }
                };
                let col = self.point_column(k, &p).scale(coef);
                let e = [cw.n.dot(&col), cw.t1.dot(&col), cw.t2.dot(&col)];
                for d in 0..3 {
                    self.rows.x[(r0 + d) * nv + k] = e[d];
                    jv[d] += e[d] * self.v_free[k];
                }
            }
            let phi = con.distance;
            let bias = if phi >= 0.0 {
                -phi / h
            } else if cw.pinched {
                0.0
            } else {
                (cp.baumgarte * (-phi - cp.slop).max(0.0) / h).min(cp.max_correction_velocity)
            };
            let target = [
                cw.n.dot(&cw.v_other) + bias,
                cw.t1.dot(&cw.v_other),
                cw.t2.dot(&cw.v_other),
            ];
            // Warm start: the previous impulse of the same feature, its
            // friction part re-projected on the new tangents.
            let mut lam = [0.0; 3];
            if warm && n_prev > 0 {
                for s in 0..n_prev {
                    let i = (cursor + s) % n_prev;
                    if self.prev_keys[i] == cw.key {
                        let ft = self.prev_tangent[i];
                        lam = [self.prev_normal[i], ft.dot(&cw.t1), ft.dot(&cw.t2)];
                        cursor = i + 1;
                        break;
                    }
                }
            }
            for d in 0..3 {
                let r = r0 + d;
                self.rows.sup_start[r] = start;
                self.rows.sup_len[r] = len;
                self.rows.b[r] = jv[d] - target[d];
                self.rows.lo[r] = if d == 0 { 0.0 } else { f64::NEG_INFINITY };
                self.rows.hi[r] = f64::INFINITY;
                self.rows.lambda[r] = lam[d];
                self.rows.kind[r] = RowKind::Contact;
                self.rows.path[r] = cw.body_b.is_none();
            }
            {
                let rows = &mut self.rows;
                let (x0, rest) = rows.x[r0 * nv..(r0 + 3) * nv].split_at_mut(nv);
                let (x1, x2) = rest.split_at_mut(nv);
                strata_model::cholesky_lt_solve_sparse3(
                    &self.model,
                    &self.data,
                    [x0, x1, x2],
                    &rows.sup[start..start + len],
                );
            }
            self.rows.n += 3;
        }
        self.rows.n_contact = self.rows.n;
        if self.config.joint_limits {
            for k in 0..nv {
                let Some(iq) = self.dof_q(k) else { continue };
                let qk = self.q[iq];
                let bias = |phi: f64| {
                    if phi >= 0.0 {
                        -phi / h
                    } else {
                        cp.baumgarte * (-phi - cp.slop).max(0.0) / h
                    }
                };
                if self.lower[k].is_finite() {
                    let phi = qk - self.lower[k];
                    if phi + h * self.v_free[k] < JOINT_LIMIT_MARGIN {
                        let w = self.prev_limit[k][0];
                        self.add_dof_row(
                            k,
                            1.0,
                            RowKind::LimitLower(k),
                            0.0,
                            f64::INFINITY,
                            bias(phi),
                            w,
                        );
                    }
                }
                if self.upper[k].is_finite() {
                    let phi = self.upper[k] - qk;
                    if phi - h * self.v_free[k] < JOINT_LIMIT_MARGIN {
                        let w = self.prev_limit[k][1];
                        self.add_dof_row(
                            k,
                            -1.0,
                            RowKind::LimitUpper(k),
                            0.0,
                            f64::INFINITY,
                            bias(phi),
                            w,
                        );
                    }
                }
            }
        }
        for k in 0..nv {
            let f = self.friction[k];
            if f > 0.0 {
                let w = self.prev_friction[k];
                self.add_dof_row(k, 1.0, RowKind::Friction(k), -h * f, h * f, 0.0, w);
            }
        }
        // Delassus matrix W = X^T D^-1 X (+ regularization on the diagonal).
        // Each x_r is also kept compact along its support (`xc`, scaled by
        // D^-1 in `xdc`). A support that is one chain (every row but a
        // self-collision's) is the path root -> body in ascending order, so
        // two such supports share exactly their common prefix (the path to
        // the common ancestor) and W_rs is a contiguous dot product on it.
        let n = self.rows.n;
        let reg = cp.regularization;
        let dinv = &self.data.factor_inv_d;
        let rows = &mut self.rows;
        for r in 0..n {
            let (s0, l) = (rows.sup_start[r], rows.sup_len[r]);
            for i in 0..l {
                let k = rows.sup[s0 + i];
                let x = rows.x[r * nv + k];
                rows.xc[r * nv + i] = x;
                rows.xdc[r * nv + i] = x * dinv[k];
            }
        }
        // Rows come in groups sharing one support (a contact's three rows,
        // or one joint row): the common prefix is found once per pair of groups.
        let mut a0 = 0;
        while a0 < n {
            let (sa, la) = (rows.sup_start[a0], rows.sup_len[a0]);
            let na = if a0 < rows.n_contact { 3 } else { 1 };
            let mut b0 = a0;
            while b0 < n {
                let (sb, lb) = (rows.sup_start[b0], rows.sup_len[b0]);
                let nb = if b0 < rows.n_contact { 3 } else { 1 };
                let both_paths = rows.path[a0] && rows.path[b0];
                let p = if sa == sb {
                    la
                } else if both_paths {
                    let m = la.min(lb);
                    rows.sup[sa..sa + m]
                        .iter()
                        .zip(&rows.sup[sb..sb + m])
                        .take_while(|(x, y)| x == y)
                        .count()
                } else {
                    0
                };
                if both_paths || sa == sb {
                    // na x nb dot products over the common prefix, in one pass.
                    let mut acc = [[0.0f64; 3]; 3];
                    let xa = |i: usize| &rows.xdc[(a0 + i) * nv..(a0 + i) * nv + p];
                    let xb = |j: usize| &rows.xc[(b0 + j) * nv..(b0 + j) * nv + p];
                    match (na, nb) {
                        (3, 3) => {
                            let (a_0, a_1, a_2, b_0, b_1, b_2) =
                                (xa(0), xa(1), xa(2), xb(0), xb(1), xb(2));
                            for t in 0..p {
                                let (u0, u1, u2, w0, w1, w2) =
                                    (a_0[t], a_1[t], a_2[t], b_0[t], b_1[t], b_2[t]);
                                acc[0][0] += u0 * w0;
                                acc[0][1] += u0 * w1;
                                acc[0][2] += u0 * w2;
                                acc[1][0] += u1 * w0;
                                acc[1][1] += u1 * w1;
                                acc[1][2] += u1 * w2;
                                acc[2][0] += u2 * w0;
                                acc[2][1] += u2 * w1;
                                acc[2][2] += u2 * w2;
                            }
                        }
                        (3, 1) => {
                            let (a_0, a_1, a_2, b_0) = (xa(0), xa(1), xa(2), xb(0));
                            for t in 0..p {
                                let w0 = b_0[t];
                                acc[0][0] += a_0[t] * w0;
                                acc[1][0] += a_1[t] * w0;
                                acc[2][0] += a_2[t] * w0;
                            }
                        }
                        _ => acc[0][0] = dot(xa(0), xb(0)),
                    }
                    for i in 0..na {
                        for j in 0..nb {
                            let (r, s) = (a0 + i, b0 + j);
                            rows.w[r * n + s] = acc[i][j];
                            rows.w[s * n + r] = acc[i][j];
                        }
                    }
                } else {
                    for r in a0..a0 + na {
                        let xdc_r = &rows.xdc[r * nv..r * nv + la];
                        for s in b0..b0 + nb {
                            let xs = &rows.x[s * nv..(s + 1) * nv];
                            let acc = rows.sup[sa..sa + la]
                                .iter()
                                .zip(xdc_r)
                                .map(|(&k, a)| a * xs[k])
                                .sum::<f64>();
                            rows.w[r * n + s] = acc;
                            rows.w[s * n + r] = acc;
                        }
                    }
                }
                b0 += nb;
            }
            a0 += na;
        }
        for r in 0..n {
            rows.w[r * n + r] *= 1.0 + reg;
        }
    }

    /// Projected Gauss–Seidel on `W lambda + b`, with a circular friction
    /// cone per contact and boxes on the joint rows. After the first sweep,
    /// when it has not converged, the active set it reached is solved exactly
    /// ([`Simulator::try_direct`]); a solution that satisfies every
    /// complementarity condition ends the solve. Returns the sweeps used (a
    /// direct solve counts as one) and whether the direct solve ended it.
    pub(super) fn solve_rows(&mut self) -> (usize, bool) {
        if self.rows.n == 0 {
            return (0, false);
        }
        let max_it = self.config.solver.max_iterations;
        let tol = self.config.solver.tolerance;
        let mut it = 0;
        while it < max_it {
            it += 1;
            if self.pgs_sweep() <= tol {
                break;
            }
            if it == 1 && self.config.solver.direct && self.try_direct() {
                return (it + 1, true);
            }
        }
        (it, false)
    }

    /// One Gauss–Seidel sweep; returns the largest velocity change a single
    /// update made.
    fn pgs_sweep(&mut self) -> f64 {
        let rows = &mut self.rows;
        let n = rows.n;
        let nc = rows.n_contact / 3;
        let w = &rows.w;
        let lam = &mut rows.lambda;
        let dot = |r: usize, lam: &[f64]| -> f64 { dot(&w[r * n..r * n + n], &lam[..n]) };
        let mut delta = 0.0f64;
        for c in 0..nc {
            let r = 3 * c;
            let mu = self.work[c].mu;
            let wnn = w[r * n + r];
            if wnn <= 0.0 {
                continue;
            }
            let un = rows.b[r] + dot(r, lam);
            let ln = (lam[r] - un / wnn).max(0.0);
            delta = delta.max(wnn * (ln - lam[r]).abs());
            lam[r] = ln;
            let (a, bb, cc) = (
                w[(r + 1) * n + r + 1],
                w[(r + 1) * n + r + 2],
                w[(r + 2) * n + r + 2],
            );
            let det = a * cc - bb * bb;
            let u1 = rows.b[r + 1] + dot(r + 1, lam);
            let u2 = rows.b[r + 2] + dot(r + 2, lam);
            let (mut t1, mut t2) = if det > 0.0 {
                (
                    lam[r + 1] - (cc * u1 - bb * u2) / det,
                    lam[r + 2] - (a * u2 - bb * u1) / det,
                )
            } else {
                (0.0, 0.0)
            };
            let lim = mu * ln;
            if t1 * t1 + t2 * t2 > lim * lim {
                // Sliding: a projected gradient step with the block's
                // largest eigenvalue, whose fixed point has the friction
                // opposite to the slip (maximal dissipation). Projecting
                // the block (Newton) step instead would bend the friction
                // towards the stiff tangent direction.
                let wmax = 0.5 * (a + cc) + (0.25 * (a - cc) * (a - cc) + bb * bb).sqrt();
                t1 = lam[r + 1] - u1 / wmax;
                t2 = lam[r + 2] - u2 / wmax;
                let norm = (t1 * t1 + t2 * t2).sqrt();
                if norm > lim {
                    let s = if norm > 0.0 { lim / norm } else { 0.0 };
                    t1 *= s;
                    t2 *= s;
                }
            }
            delta = delta
                .max(a * (t1 - lam[r + 1]).abs())
                .max(cc * (t2 - lam[r + 2]).abs());
            lam[r + 1] = t1;
            lam[r + 2] = t2;
        }
        for r in rows.n_contact..n {
            let wrr = w[r * n + r];
            if wrr <= 0.0 {
                continue;
            }
            let u = rows.b[r] + dot(r, lam);
            let l = (lam[r] - u / wrr).clamp(rows.lo[r], rows.hi[r]);
            delta = delta.max(wrr * (l - lam[r]).abs());
            lam[r] = l;
        }
        delta
    }

    /// Solves the active set of the current impulses exactly: contacts with
    /// a positive normal impulse as sticking (three equality rows), joint
    /// limits with a positive impulse as equalities, joint friction inside its
    /// box as an equality and at a bound as fixed. Rows whose solution has
    /// the wrong sign leave the set and the set is solved again (at most
    /// four times). Accepts the solution, and returns `true`, only if it
    /// satisfies every condition of the problem: normal impulses
    /// non-negative, friction inside the cones and boxes, released rows not
    /// approaching.
    fn try_direct(&mut self) -> bool {
        let tol = self.config.solver.tolerance;
        let rows = &mut self.rows;
        let n = rows.n;
        let nc = rows.n_contact / 3;
        let d = &mut self.direct;
        // Initial set; `fixed` rows keep their (bound) value.
        for r in 0..n {
            let l = rows.lambda[r];
            d.state[r] = if r < rows.n_contact {
                if rows.lambda[r - r % 3] > 0.0 {
                    RowState::Active
                } else {
                    RowState::Free
                }
            } else {
                match rows.kind[r] {
                    RowKind::Friction(_) if l <= rows.lo[r] || l >= rows.hi[r] => RowState::Fixed,
                    RowKind::Friction(_) => RowState::Active,
                    _ if l > 0.0 => RowState::Active,
                    _ => RowState::Free,
                }
            };
        }
        let cand = &mut d.candidate;
        let mut solved = false;
        for _attempt in 0..4 {
            d.active.clear();
            for r in 0..n {
                cand[r] = if d.state[r] == RowState::Fixed {
                    rows.lambda[r]
                } else {
                    0.0
                };
                if d.state[r] == RowState::Active {
                    d.active.push(r);
                }
            }
            let act = &d.active;
            let na = act.len();
            if na == 0 {
                return false;
            }
            // M = W_AA (lower Cholesky in place), rhs = -(b_A + W_AF lambda_F).
            let m = &mut d.matrix;
            let rhs = &mut d.rhs;
            for (i, &r) in act.iter().enumerate() {
                for (j, &s) in act.iter().enumerate().take(i + 1) {
                    m[i * na + j] = rows.w[r * n + s];
                }
                rhs[i] = -rows.b[r] - dot(&rows.w[r * n..r * n + n], &cand[..n]);
            }
            if !strata_model::dense::cholesky_in_place(&mut m[..na * na], na) {
                return false;
            }
            strata_model::dense::solve(&m[..na * na], na, &mut rhs[..na]);
            for (i, &r) in act.iter().enumerate() {
                cand[r] = rhs[i];
            }
            // Unilateral rows pulling instead of pushing leave the set.
            let mut dropped = false;
            for c in 0..nc {
                if d.state[3 * c] == RowState::Active && cand[3 * c] < 0.0 {
                    d.state[3 * c..3 * c + 3].fill(RowState::Free);
                    dropped = true;
                }
            }
            for r in rows.n_contact..n {
                if d.state[r] == RowState::Active
                    && !matches!(rows.kind[r], RowKind::Friction(_))
                    && cand[r] < 0.0
                {
                    d.state[r] = RowState::Free;
                    dropped = true;
                }
            }
            if !dropped {
                solved = true;
                break;
            }
        }
        if !solved {
            return false;
        }
        for r in 0..n {
            if d.state[r] == RowState::Free {
                cand[r] = 0.0;
            }
        }
        // Verify every condition.
        let u = &mut d.residual;
        for r in 0..n {
            u[r] = rows.b[r] + dot(&rows.w[r * n..r * n + n], &cand[..n]);
        }
        let eps = 1e-12;
        for c in 0..nc {
            let r = 3 * c;
            let (ln, l1, l2) = (cand[r], cand[r + 1], cand[r + 2]);
            if ln > 0.0 {
                let lim = self.work[c].mu * ln;
                if l1 * l1 + l2 * l2 > lim * lim * (1.0 + eps) {
                    return false;
                }
            } else if ln < 0.0 || u[r] < -tol {
                return false;
            }
        }
        for r in rows.n_contact..n {
            let l = cand[r];
            let ok = match rows.kind[r] {
                RowKind::Friction(_) => {
                    (l >= rows.lo[r] && l <= rows.hi[r])
                        && (l > rows.lo[r] || u[r] >= -tol)
                        && (l < rows.hi[r] || u[r] <= tol)
                }
                _ => l >= 0.0 && (l > 0.0 || u[r] >= -tol),
            };
            if !ok {
                return false;
            }
        }
        rows.lambda[..n].copy_from_slice(&cand[..n]);
        true
    }

    /// `v+ = v_free + A^-1 J^T lambda`; contact forces; warm-start memory.
    pub(super) fn apply_impulses(&mut self, h: f64) {
        let nv = self.model.nv;
        self.dv.fill(0.0);
        let rows = &self.rows;
        for r in 0..rows.n {
            let l = rows.lambda[r];
            if l == 0.0 {
                continue;
            }
            let (s, len) = (rows.sup_start[r], rows.sup_len[r]);
            for &k in &rows.sup[s..s + len] {
                self.dv[k] += l * rows.x[r * nv + k];
            }
        }
        for (d, di) in self.dv.iter_mut().zip(&self.data.factor_inv_d) {
            *d *= di;
        }
        strata_model::cholesky_l_solve(&self.model, &self.data, &mut self.dv);
        for k in 0..nv {
            self.v_next[k] = self.v_free[k] + self.dv[k];
        }
        self.prev_keys.clear();
        self.prev_normal.clear();
        self.prev_tangent.clear();
        for c in 0..self.contacts.len() {
            let cw = &self.work[c];
            let (ln, l1, l2) = (
                rows.lambda[3 * c],
                rows.lambda[3 * c + 1],
                rows.lambda[3 * c + 2],
            );
            let ft = cw.t1.scale(l1) + cw.t2.scale(l2);
            let f = cw.n.scale(ln) + ft;
            self.contacts[c].force = f.scale(1.0 / h).0;
            self.prev_keys.push(cw.key);
            self.prev_normal.push(ln);
            self.prev_tangent.push(ft);
        }
        self.prev_limit.fill([0.0; 2]);
        self.prev_friction.fill(0.0);
        for r in rows.n_contact..rows.n {
            match rows.kind[r] {
                RowKind::LimitLower(k) => self.prev_limit[k][0] = rows.lambda[r],
                RowKind::LimitUpper(k) => self.prev_limit[k][1] = rows.lambda[r],
                RowKind::Friction(k) => self.prev_friction[k] = rows.lambda[r],
                RowKind::Contact => {}
            }
        }
    }
}
