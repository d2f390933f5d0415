//! Contact inequalities of the support forces: unilaterality, a linearised
//! friction cone and the centre of pressure inside the sole, imposed on the
//! internal support forces (those that do not change the resultant, Eq. 21).
//!
//! The least-torque support forces solve the equality-constrained problem
//! `min 1/2 l^T H l - r^T l` s.t. `J_b^T l = f_b` (see the hierarchy's torque
//! computation). With inequalities `C l <= d` its solution is
//! `l(mu) = l0 - K C^T mu`, `K` the (positive semi-definite) reduced inverse
//! of the KKT matrix, and the multipliers `mu >= 0` maximise the concave
//! dual, solved here by projected Gauss-Seidel: each sweep moves one
//! multiplier to zero its constraint's violation, clamped at zero. Where the
//! internal forces cannot satisfy a constraint (the resultant itself needs a
//! pulling force) its diagonal `c K c^T` is zero and it is skipped, so the
//! result is the least-torque distribution that satisfies what the internal
//! forces can satisfy.
//!
//! Cost: when `l0` already meets every inequality (`mu = 0` is optimal)
//! nothing more is computed. Otherwise `K` is formed once from the KKT
//! matrix's `LDL^T` factor (`K = Y^T D^-1 Y`, `Y` the first `ns` columns of
//! `L^-1`), and each `K c_i^T` is a product with the few non-zero entries of
//! a row (one contact's force and torque columns).

use strata_model::spatial::{Mat3, Vec3};

/// Fraction of the sole's half extents the centre of pressure may use.
const COP_SCALE: f64 = 0.9;
/// Fraction of the friction coefficient the tangential forces may use
/// (pyramid inscribed in the cone, with margin).
const FRICTION_SCALE: f64 = 0.9 * core::f64::consts::FRAC_1_SQRT_2;
/// Smallest normal force, as a fraction of the mean normal force per support.
const MIN_NORMAL_FRACTION: f64 = 0.02;
/// Largest violation of an inequality after the sweeps, as a fraction of the
/// mean normal force per support, for the inequalities to count as met.
const FEASIBLE_VIOLATION: f64 = 1e-2;
/// Gauss-Seidel sweeps at most.
const SWEEPS: usize = 100;

/// The inequality rows `C l <= d` of the live supports (row-major, `ns`
/// columns), filled cycle by cycle, and the dual solver's scratch.
#[derive(Clone, Debug)]
pub(crate) struct ContactRows {
    c: Vec<f64>,
    d: Vec<f64>,
    kc: Vec<f64>,
    diag: Vec<f64>,
    mu: Vec<f64>,
    l0: Vec<f64>,
    /// First column and number of columns of each row's non-zero block.
    start: Vec<usize>,
    width: Vec<usize>,
    /// The reduced inverse `K` (`ns x ns`) and the columns of `L^-1` and
    /// `D^-1 L^-1` it is made of (`ns` rows of `ns + 6`).
    k: Vec<f64>,
    y: Vec<f64>,
    yd: Vec<f64>,
    /// The dual's Hessian `C K C^T` and the rows' violations `C l - d`.
    g: Vec<f64>,
    viol: Vec<f64>,
    rows: usize,
    ns: usize,
}

impl ContactRows {
    /// Most inequality rows over `support_rows` support rows: a foot (6
    /// rows) has 9 (unilaterality, 4 friction, 4 centre of pressure), a
    /// point contact (3 rows) 5.
    pub(crate) fn max_rows(support_rows: usize) -> usize {
        2 * support_rows
    }

    /// Room for `max_rows` inequality rows over `max_ns` support rows.
    pub(crate) fn new(max_rows: usize, max_ns: usize) -> Self {
        ContactRows {
            c: vec![0.0; max_rows * max_ns],
            d: vec![0.0; max_rows],
            kc: vec![0.0; max_rows * max_ns],
            diag: vec![0.0; max_rows],
            mu: vec![0.0; max_rows],
            l0: vec![0.0; max_ns],
            start: vec![0; max_rows],
            width: vec![0; max_rows],
            k: vec![0.0; max_ns * max_ns],
            y: vec![0.0; max_ns * (max_ns + 6)],
            yd: vec![0.0; max_ns * (max_ns + 6)],
            g: vec![0.0; max_rows * max_rows],
            viol: vec![0.0; max_rows],
            rows: 0,
            ns: 0,
        }
    }

    /// Starts a cycle with `ns` support rows.
    pub(crate) fn clear(&mut self, ns: usize) {
        self.rows = 0;
        self.ns = ns;
    }

    fn push(&mut self, col: usize, f: &[f64; 3], t: &[f64; 3], d: f64) {
        let (ns, i) = (self.ns, self.rows);
        if (i + 1) * ns > self.c.len() {
            return;
        }
        let row = &mut self.c[i * ns..(i + 1) * ns];
        row.fill(0.0);
        row[col..col + 3].copy_from_slice(f);
        let mut width = 3;
        if t.iter().any(|x| *x != 0.0) {
            row[col + 3..col + 6].copy_from_slice(t);
            width = 6;
        }
        self.start[i] = col;
        self.width[i] = width;
        self.d[i] = d;
        self.rows += 1;
    }

    /// The rows of a contact whose force (and, for a foot, torque) starts at
    /// support row `col`; `r` is world-from-sole, `f_min` the smallest normal
    /// force, `half` the sole's half extents (a foot) or `None` (a point).
    pub(crate) fn add_contact(
        &mut self,
        col: usize,
        r: &Mat3,
        friction: f64,
        half: Option<&[f64; 2]>,
        f_min: f64,
    ) {
        let axis = |k: usize| {
            let c = r.mul_vec(&Vec3(match k {
                0 => [1.0, 0.0, 0.0],
                1 => [0.0, 1.0, 0.0],
                _ => [0.0, 0.0, 1.0],
            }));
            c.0
        };
        let (x, y, z) = (axis(0), axis(1), axis(2));
        let zero = [0.0; 3];
        let lin = |a: &[f64; 3], s: f64, b: &[f64; 3], k: f64| {
            [
                s * a[0] - k * b[0],
                s * a[1] - k * b[1],
                s * a[2] - k * b[2],
            ]
        };
        // -f_z <= -f_min.
        self.push(col, &[-z[0], -z[1], -z[2]], &zero, -f_min);
        let mu = FRICTION_SCALE * friction;
        for s in [1.0, -1.0] {
            self.push(col, &lin(&x, s, &z, mu), &zero, 0.0);
            self.push(col, &lin(&y, s, &z, mu), &zero, 0.0);
        }
        if let Some(half) = half {
            // CoP: p_x = -t_y / f_z, p_y = t_x / f_z.
            let (hx, hy) = (COP_SCALE * half[0], COP_SCALE * half[1]);
            for s in [1.0, -1.0] {
                let fz_x = [-hx * z[0], -hx * z[1], -hx * z[2]];
                let fz_y = [-hy * z[0], -hy * z[1], -hy * z[2]];
                self.push(col, &fz_x, &[-s * y[0], -s * y[1], -s * y[2]], 0.0);
                self.push(col, &fz_y, &[s * x[0], s * x[1], s * x[2]], 0.0);
            }
        }
    }

    /// The smallest normal force per contact for `supports` live supports
    /// whose normal forces sum to `total_normal` (a figure the internal
    /// forces do not change).
    pub(crate) fn min_normal(total_normal: f64, supports: usize) -> f64 {
        if supports == 0 {
            return 0.0;
        }
        MIN_NORMAL_FRACTION * total_normal.max(0.0) / supports as f64
    }

    /// `c_i . lambda` over the non-zero block of row `i` (the same sum as
    /// over the whole row: the other terms are zeros).
    fn row_dot(&self, i: usize, lambda: &[f64]) -> f64 {
        let (a, b) = (self.start[i], self.start[i] + self.width[i]);
        dot(&self.c[i * self.ns + a..i * self.ns + b], &lambda[a..b])
    }

    /// Whether `lambda` meets every inequality row (then it is the
    /// constrained optimum as it is: every multiplier stays zero).
    pub(crate) fn satisfied(&self, lambda: &[f64]) -> bool {
        (0..self.rows).all(|i| self.row_dot(i, lambda) <= self.d[i])
    }

    /// The reduced inverse `K` (the top-left `ns x ns` block of the inverse
    /// of the KKT matrix) and every `K c_i^T`, from the matrix's `LDL^T`
    /// factor `f` (`nk x nk` row-major, unit `L` below the diagonal, `D` on
    /// it, `nk = ns + 6`): `K_ab = y_a^T D^-1 y_b` with `y_a = L^-1 e_a`,
    /// which is zero above entry `a`.
    pub(crate) fn set_reduced_inverse(&mut self, f: &[f64]) {
        let ns = self.ns;
        let nk = ns + 6;
        for a in 0..ns {
            let y = &mut self.y[a * nk..(a + 1) * nk];
            y[..a].fill(0.0);
            y[a] = 1.0;
            for r in a + 1..nk {
                y[r] = -dot(&f[r * nk + a..r * nk + r], &y[a..r]);
            }
            let yd = &mut self.yd[a * nk..(a + 1) * nk];
            for r in a..nk {
                yd[r] = y[r] / f[r * nk + r];
            }
        }
        for a in 0..ns {
            let ya = &self.y[a * nk..(a + 1) * nk];
            for b in a..ns {
                let v = dot(&ya[b..], &self.yd[b * nk + b..(b + 1) * nk]);
                self.k[a * ns + b] = v;
                self.k[b * ns + a] = v;
            }
        }
        for i in 0..self.rows {
            let kc = &mut self.kc[i * ns..(i + 1) * ns];
            kc.fill(0.0);
            let (a, b) = (self.start[i], self.start[i] + self.width[i]);
            for j in a..b {
                let cj = self.c[i * ns + j];
                for (x, k) in kc.iter_mut().zip(&self.k[j * ns..(j + 1) * ns]) {
                    *x += cj * k;
                }
            }
        }
    }

    /// Projected Gauss-Seidel on the dual: moves `lambda` (the least-torque
    /// forces `l0` on entry) to the inequality-constrained optimum. When the
    /// internal forces cannot satisfy every inequality at once (the
    /// resultant's centre of pressure outside the support polygon, a foot
    /// that would have to pull), the dual is unbounded and `lambda` is left
    /// at `l0`: no distribution is feasible, and the support monitor reports
    /// which contact fails. Requires [`ContactRows::set_reduced_inverse`].
    pub(crate) fn solve(&mut self, lambda: &mut [f64]) {
        let (ns, m) = (self.ns, self.rows);
        self.l0[..ns].copy_from_slice(&lambda[..ns]);
        // The dual's Hessian G = C K C^T (each entry over row i's block) and
        // the violations C l - d, kept up to date as the multipliers move:
        // a step on row i changes row j's violation by -step G_ji.
        let mut scale: f64 = 0.0;
        for i in 0..m {
            let (a, b) = (self.start[i], self.start[i] + self.width[i]);
            let c = &self.c[i * ns + a..i * ns + b];
            for j in i..m {
                let g = dot(c, &self.kc[j * ns + a..j * ns + b]);
                self.g[j * m + i] = g;
                self.g[i * m + j] = g;
            }
            self.diag[i] = self.g[i * m + i];
            scale = scale.max(self.diag[i]);
            self.mu[i] = 0.0;
            self.viol[i] = self.row_dot(i, lambda) - self.d[i];
        }
        let floor = 1e-9 * scale.max(1e-300);
        let force: f64 = lambda[..ns].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let tol = 1e-6 * force.max(1.0);
        let (diag, mu, viol) = (&self.diag[..m], &mut self.mu[..m], &mut self.viol[..m]);
        for _ in 0..SWEEPS {
            let mut worst: f64 = 0.0;
            for i in 0..m {
                if diag[i] <= floor {
                    continue;
                }
                let new = (mu[i] + viol[i] / diag[i]).max(0.0);
                let step = new - mu[i];
                if step == 0.0 {
                    continue;
                }
                mu[i] = new;
                worst = worst.max((step * diag[i]).abs());
                for (v, g) in viol.iter_mut().zip(&self.g[i * m..(i + 1) * m]) {
                    *v -= step * g;
                }
            }
            if worst < tol {
                break;
            }
        }
        // lambda = l0 - K C^T mu.
        for (i, &step) in mu.iter().enumerate() {
            if step != 0.0 {
                for (l, k) in lambda[..ns].iter_mut().zip(&self.kc[i * ns..(i + 1) * ns]) {
                    *l -= step * k;
                }
            }
        }
        let mut normal: f64 = 0.0;
        let mut violation: f64 = 0.0;
        for i in 0..m {
            normal = normal.max(self.d[i].abs());
            if self.diag[i] > floor {
                violation = violation.max(self.row_dot(i, lambda) - self.d[i]);
            }
        }
        if violation > FEASIBLE_VIOLATION * (normal / MIN_NORMAL_FRACTION).max(1.0) {
            lambda[..ns].copy_from_slice(&self.l0[..ns]);
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
