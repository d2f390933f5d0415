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
        if t.iter().any(|x| *x != 0.0) {
            row[col + 3..col + 6].copy_from_slice(t);
        }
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

    /// Row `i` of the inequality matrix `C` (`ns` entries).
    pub(crate) fn row(&self, i: usize) -> &[f64] {
        &self.c[i * self.ns..(i + 1) * self.ns]
    }

    /// Number of inequality rows this cycle.
    pub(crate) fn len(&self) -> usize {
        self.rows
    }

    /// Where the caller stores `K c_i^T` (length `ns`).
    pub(crate) fn kc_mut(&mut self, i: usize) -> &mut [f64] {
        let ns = self.ns;
        &mut self.kc[i * ns..(i + 1) * ns]
    }

    /// Projected Gauss-Seidel on the dual: moves `lambda` (the least-torque
    /// forces `l0` on entry) to the inequality-constrained optimum. When the
    /// internal forces cannot satisfy every inequality at once (the
    /// resultant's centre of pressure outside the support polygon, a foot
    /// that would have to pull), the dual is unbounded and `lambda` is left
    /// at `l0`: no distribution is feasible, and the support monitor reports
    /// which contact fails.
    pub(crate) fn solve(&mut self, lambda: &mut [f64]) {
        let (ns, m) = (self.ns, self.rows);
        self.l0[..ns].copy_from_slice(&lambda[..ns]);
        let mut scale: f64 = 0.0;
        for i in 0..m {
            let c = &self.c[i * ns..(i + 1) * ns];
            let kc = &self.kc[i * ns..(i + 1) * ns];
            self.diag[i] = dot(c, kc);
            scale = scale.max(self.diag[i]);
            self.mu[i] = 0.0;
        }
        let floor = 1e-9 * scale.max(1e-300);
        let force: f64 = lambda[..ns].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let tol = 1e-6 * force.max(1.0);
        for _ in 0..SWEEPS {
            let mut worst: f64 = 0.0;
            for i in 0..m {
                if self.diag[i] <= floor {
                    continue;
                }
                let c = &self.c[i * ns..(i + 1) * ns];
                let viol = dot(c, &lambda[..ns]) - self.d[i];
                let new = (self.mu[i] + viol / self.diag[i]).max(0.0);
                let step = new - self.mu[i];
                if step == 0.0 {
                    continue;
                }
                self.mu[i] = new;
                worst = worst.max((step * self.diag[i]).abs());
                let kc = &self.kc[i * ns..(i + 1) * ns];
                for (l, k) in lambda[..ns].iter_mut().zip(kc) {
                    *l -= step * k;
                }
            }
            if worst < tol {
                break;
            }
        }
        let mut normal: f64 = 0.0;
        let mut violation: f64 = 0.0;
        for i in 0..m {
            normal = normal.max(self.d[i].abs());
            if self.diag[i] > floor {
                let c = &self.c[i * ns..(i + 1) * ns];
                violation = violation.max(dot(c, &lambda[..ns]) - self.d[i]);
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
