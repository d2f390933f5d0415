//! Tree-sparse `A = L^T D L` factorization with the half solves that the
//! contact-space (Delassus) matrix needs.
//!
//! `strata_model::cholesky_decompose` computes the same factor, but only the
//! full solve `A^-1 b` is public. The contact solver needs `L^-T J^T` alone:
//! with `X = L^-T J^T`, the Delassus matrix is `W = J A^-1 J^T = X^T D^-1 X`,
//! and `X` keeps the sparsity of `J` (a contact on a foot touches only the
//! base and that leg), so `W` costs `O(m^2 depth)` instead of `m` full solves
//! and `m^2 nv` products (Featherstone, RBDA §6.5 and §8.3). The storage is
//! compact: for each degree of freedom, one entry per ancestor.

use strata_model::{JointKind, Model};

/// The factor and the DoF-level tree it follows.
#[derive(Clone, Debug)]
pub(crate) struct TreeFactor {
    nv: usize,
    /// `anc[anc_off[k]..anc_off[k + 1]]`: ancestors of DoF `k`, nearest first.
    anc_off: Vec<usize>,
    anc: Vec<usize>,
    /// `anc_off[anc[e]]` for every entry `e`: where the ancestor's own row starts.
    anc_row: Vec<usize>,
    /// `L[k][anc(k)[m]]` at `anc_off[k] + m` (unit diagonal not stored).
    l: Vec<f64>,
    /// `D`.
    d: Vec<f64>,
    /// `1 / D`.
    dinv: Vec<f64>,
}

/// Per velocity coordinate: the previous coordinate in the tree (the
/// DoF-level parent), as strata-model's factorization uses it: a free-flyer's
/// six coordinates form a chain; a joint's coordinate follows the last
/// coordinate of its parent body.
pub(crate) fn dof_parents(model: &Model) -> Vec<Option<usize>> {
    let mut parent = vec![None; model.nv];
    for b in &model.bodies {
        let n = b.kind.nv();
        for k in 0..n {
            parent[b.idx_v + k] = if k > 0 {
                Some(b.idx_v + k - 1)
            } else {
                b.parent.map(|p| {
                    let pb = &model.bodies[p.0];
                    pb.idx_v + pb.kind.nv() - 1
                })
            };
        }
    }
    parent
}

impl TreeFactor {
    /// Structure for `model` (whose bodies must each own their coordinates:
    /// no honoured mimic joints).
    pub(crate) fn new(model: &Model) -> Self {
        let nv = model.nv;
        let parent = dof_parents(model);
        let mut anc_off = Vec::with_capacity(nv + 1);
        let mut anc = Vec::new();
        for k in 0..nv {
            anc_off.push(anc.len());
            let mut j = parent[k];
            while let Some(jj) = j {
                anc.push(jj);
                j = parent[jj];
            }
        }
        anc_off.push(anc.len());
        debug_assert!(
            model
                .bodies
                .iter()
                .all(|b| b.kind == JointKind::Free || b.mimic.is_none())
        );
        let n_l = anc.len();
        let anc_row = anc.iter().map(|&j| anc_off[j]).collect();
        TreeFactor {
            nv,
            anc_off,
            anc,
            anc_row,
            l: vec![0.0; n_l],
            d: vec![0.0; nv],
            dinv: vec![0.0; nv],
        }
    }

    /// Ancestors of DoF `k`, nearest first.
    #[inline]
    pub(crate) fn ancestors(&self, k: usize) -> &[usize] {
        &self.anc[self.anc_off[k]..self.anc_off[k + 1]]
    }

    /// `1 / D`.
    #[inline]
    pub(crate) fn dinv(&self) -> &[f64] {
        &self.dinv
    }

    /// Factorizes `A + diag(extra)` where `A` is `nv x nv` column-major
    /// (strata-model's `Data::mass_matrix`). Returns `false` if a pivot is not
    /// positive (the matrix is not positive definite).
    pub(crate) fn factor(&mut self, a: &[f64], extra: &[f64]) -> bool {
        let nv = self.nv;
        for k in 0..nv {
            self.d[k] = a[k * nv + k] + extra[k];
            let off = self.anc_off[k];
            for (m, &j) in self.anc[off..self.anc_off[k + 1]].iter().enumerate() {
                self.l[off + m] = a[j * nv + k];
            }
        }
        // Featherstone's LTDL, leaves to root. Row k holds H[k][anc(k)];
        // the ancestors of anc(k)[m] are exactly anc(k)[m + 1..].
        for k in (0..nv).rev() {
            let dk = self.d[k];
            if dk.partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater) {
                return false;
            }
            let inv = 1.0 / dk;
            let (off, end) = (self.anc_off[k], self.anc_off[k + 1]);
            let anc_k = &self.anc[off..end];
            let rows_k = &self.anc_row[off..end];
            let (head, tail) = self.l.split_at_mut(off);
            let mut row_k = &mut tail[..end - off];
            for (&i, &off_i) in anc_k.iter().zip(rows_k) {
                let (first, rest) = row_k.split_first_mut().expect("one entry per ancestor");
                let hki = *first;
                let a = hki * inv;
                self.d[i] -= a * hki;
                let row_i = &mut head[off_i..off_i + rest.len()];
                for (x, y) in row_i.iter_mut().zip(rest.iter()) {
                    *x -= a * y;
                }
                *first = a;
                row_k = rest;
            }
            self.dinv[k] = inv;
        }
        true
    }

    /// `x <- L^-T x`.
    #[inline]
    pub(crate) fn solve_lt(&self, x: &mut [f64]) {
        for k in (0..self.nv).rev() {
            let xk = x[k];
            if xk != 0.0 {
                self.solve_lt_entry(k, xk, x);
            }
        }
    }

    /// `x <- L^-T x` for an `x` that is zero outside `support` (sorted
    /// ascending, closed under ancestors); the result has the same support.
    #[inline]
    pub(crate) fn solve_lt_sparse(&self, x: &mut [f64], support: &[usize]) {
        for &k in support.iter().rev() {
            let xk = x[k];
            if xk != 0.0 {
                self.solve_lt_entry(k, xk, x);
            }
        }
    }

    /// [`TreeFactor::solve_lt_sparse`] on three vectors with the same support
    /// (the three rows of a contact) in one pass.
    #[inline]
    pub(crate) fn solve_lt_sparse3(&self, x: [&mut [f64]; 3], support: &[usize]) {
        let [x0, x1, x2] = x;
        for &k in support.iter().rev() {
            let (a, b, c) = (x0[k], x1[k], x2[k]);
            let (off, end) = (self.anc_off[k], self.anc_off[k + 1]);
            for (&j, &l) in self.anc[off..end].iter().zip(&self.l[off..end]) {
                x0[j] -= l * a;
                x1[j] -= l * b;
                x2[j] -= l * c;
            }
        }
    }

    #[inline(always)]
    fn solve_lt_entry(&self, k: usize, xk: f64, x: &mut [f64]) {
        let (off, end) = (self.anc_off[k], self.anc_off[k + 1]);
        for (&j, &l) in self.anc[off..end].iter().zip(&self.l[off..end]) {
            x[j] -= l * xk;
        }
    }

    /// `x <- L^-1 x`.
    #[inline]
    pub(crate) fn solve_l(&self, x: &mut [f64]) {
        for k in 0..self.nv {
            let (off, end) = (self.anc_off[k], self.anc_off[k + 1]);
            let mut acc = x[k];
            for (&j, &l) in self.anc[off..end].iter().zip(&self.l[off..end]) {
                acc -= l * x[j];
            }
            x[k] = acc;
        }
    }

    /// `x <- (A + diag(extra))^-1 x`.
    pub(crate) fn solve(&self, x: &mut [f64]) {
        self.solve_lt(x);
        for (xi, di) in x.iter_mut().zip(&self.dinv) {
            *xi *= di;
        }
        self.solve_l(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strata_model::{ModelBuilder, SplitMix64};

    #[test]
    fn matches_strata_model_solve_and_delassus() {
        let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/jvrc1/jvrc1.urdf");
        let model = ModelBuilder::new()
            .floating(true)
            .build_from_file(urdf)
            .unwrap();
        let mut data = strata_model::Data::new(&model);
        let mut rng = SplitMix64(3);
        let q = strata_model::random_configuration(&model, &mut || rng.uniform());
        strata_model::crba(&model, &mut data, &q);
        strata_model::cholesky_decompose(&model, &mut data);
        let mut f = TreeFactor::new(&model);
        assert!(f.factor(&data.mass_matrix, &vec![0.0; model.nv]));
        let b: Vec<f64> = (0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut x1 = b.clone();
        strata_model::cholesky_solve(&model, &data, &mut x1);
        let mut x2 = b.clone();
        f.solve(&mut x2);
        for (a, c) in x1.iter().zip(&x2) {
            assert!((a - c).abs() < 1e-10 * a.abs().max(1.0), "{a} vs {c}");
        }
        // u^T A^-1 w = (L^-T u)^T D^-1 (L^-T w).
        let u: Vec<f64> = (0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut xu = u.clone();
        f.solve_lt(&mut xu);
        let mut xb = b.clone();
        f.solve_lt(&mut xb);
        let lhs: f64 = u.iter().zip(&x1).map(|(a, c)| a * c).sum();
        let rhs: f64 = (0..model.nv).map(|k| xu[k] * xb[k] * f.dinv()[k]).sum();
        assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0));
        // Extra diagonal terms.
        let extra: Vec<f64> = (0..model.nv)
            .map(|k| if k >= 6 { 0.5 } else { 0.0 })
            .collect();
        assert!(f.factor(&data.mass_matrix, &extra));
        let mut x3 = b.clone();
        f.solve(&mut x3);
        let nv = model.nv;
        for r in 0..nv {
            let ax: f64 = (0..nv)
                .map(|c| data.mass_matrix[r + c * nv] * x3[c])
                .sum::<f64>()
                + extra[r] * x3[r];
            assert!((ax - b[r]).abs() < 1e-9, "row {r}: {ax} vs {}", b[r]);
        }
    }
}
