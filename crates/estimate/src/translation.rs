//! Position and linear velocity: a linear Kalman filter on the base and
//! the soles' world positions, driven by the IMU's acceleration and
//! corrected by the leg kinematics of the soles in contact.

use strata_model::spatial::Vec3;

use crate::error::MAX_FEET;

/// Largest state: `p`, `v` and one coordinate per sole.
const N: usize = 2 + MAX_FEET;
/// State index of the base position.
const P: usize = 0;
/// State index of the base velocity.
const V: usize = 1;

/// The filter on one world axis at a time: state `x = [p, v, c_1 .. c_n]`
/// (base position, base velocity, sole centres; world frame) with one
/// column per axis, and a covariance `Sigma` that all three axes share.
///
/// Sharing `Sigma` is exact because every noise is isotropic: the
/// process and measurement matrices are the same on each axis, so the
/// axes' covariances evolve identically. Orientation enters through
/// `R_wb` (from [`crate::attitude`]), taken as known, which makes the
/// filter linear.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Translation {
    /// Number of soles `n`.
    feet: usize,
    /// `x[k][axis]`, `k` in `p, v, c_1 .. c_n`.
    x: [[f64; 3]; N],
    /// `Sigma`, `(2 + n) x (2 + n)` used.
    sigma: [[f64; N]; N],
}

impl Translation {
    /// At rest at `p`, the soles at `c_i = p + R_wb r_i` (`world_offsets[i]`).
    pub(crate) fn new(
        feet: usize,
        p: Vec3,
        world_offsets: &[Vec3],
        position_var: f64,
        velocity_var: f64,
        kinematic_var: f64,
    ) -> Self {
        let mut t = Translation {
            feet,
            x: [[0.0; 3]; N],
            sigma: [[0.0; N]; N],
        };
        t.x[P] = p.0;
        t.sigma[P][P] = position_var;
        t.sigma[V][V] = velocity_var;
        for (i, r) in world_offsets.iter().enumerate().take(feet) {
            t.touchdown(i, r, kinematic_var);
        }
        t
    }

    /// Base position `p` (m, world).
    pub(crate) fn position(&self) -> Vec3 {
        Vec3(self.x[P])
    }
    /// Base velocity `v` (m/s, world).
    pub(crate) fn velocity(&self) -> Vec3 {
        Vec3(self.x[V])
    }
    /// Variances of `p` and `v` (each axis).
    pub(crate) fn variances(&self) -> (f64, f64) {
        (self.sigma[P][P], self.sigma[V][V])
    }

    /// Prediction over `dt` with the world acceleration `a = R_wb f_m + g`:
    /// `p <- p + dt v + dt^2/2 a`, `v <- v + dt a`, `c_i <- c_i`;
    /// `Sigma <- F Sigma F^T + Q` with `F = I + dt e_p e_v^T`,
    /// `Q_pv = sigma_a^2 [dt^4/4, dt^3/2; dt^3/2, dt^2]` and
    /// `Q_ii = sigma_c^2 dt` for each sole in `contact`.
    pub(crate) fn predict(
        &mut self,
        dt: f64,
        a: Vec3,
        sigma_a: f64,
        sigma_c: f64,
        contact: &[bool],
    ) {
        for k in 0..3 {
            self.x[P][k] += dt * self.x[V][k] + 0.5 * dt * dt * a.0[k];
            self.x[V][k] += dt * a.0[k];
        }
        let n = 2 + self.feet;
        for j in 0..n {
            self.sigma[P][j] += dt * self.sigma[V][j];
        }
        for i in 0..n {
            self.sigma[i][P] += dt * self.sigma[i][V];
        }
        let qa = sigma_a * sigma_a;
        self.sigma[P][P] += qa * dt.powi(4) / 4.0;
        self.sigma[P][V] += qa * dt.powi(3) / 2.0;
        self.sigma[V][P] += qa * dt.powi(3) / 2.0;
        self.sigma[V][V] += qa * dt * dt;
        for (i, _) in contact
            .iter()
            .enumerate()
            .take(self.feet)
            .filter(|(_, c)| **c)
        {
            self.sigma[2 + i][2 + i] += sigma_c * sigma_c * dt;
        }
    }

    /// Sole `i` touches down at `c_i = p + r` (`r = R_wb r_i`, world): its
    /// state restarts there, correlated with `p` as that definition says
    /// (`Sigma_{c_i, .} = Sigma_{p, .}`, `Sigma_{c_i c_i} = Sigma_pp + sigma_p^2`).
    pub(crate) fn touchdown(&mut self, i: usize, r: &Vec3, kinematic_var: f64) {
        let c = 2 + i;
        for k in 0..3 {
            self.x[c][k] = self.x[P][k] + r.0[k];
        }
        for j in 0..2 + self.feet {
            self.sigma[c][j] = self.sigma[P][j];
            self.sigma[j][c] = self.sigma[j][P];
        }
        self.sigma[c][c] = self.sigma[P][P] + kinematic_var;
    }

    /// Sole `i` in contact, at `r = R_wb r_i` (world axes) from the base:
    /// the measurement `y = c_i - p` (`H = e_{c_i}^T - e_p^T`, noise `sigma_p^2`).
    pub(crate) fn correct_position(&mut self, i: usize, r: &Vec3, var: f64) {
        self.correct(&[(2 + i, 1.0), (P, -1.0)], r, var);
    }

    /// The base velocity that keeps a stance sole still,
    /// `y = -R_wb (omega x r_i + dr_i/dt)` (`H = e_v^T`, noise `sigma_v^2`).
    pub(crate) fn correct_velocity(&mut self, y: &Vec3, var: f64) {
        self.correct(&[(V, 1.0)], y, var);
    }

    /// A scalar Kalman update per axis with the sparse row `h` (index,
    /// coefficient) and noise `var`: `s = h Sigma h^T + var`,
    /// `K = Sigma h^T / s`, `x <- x + K (y - h x)`, `Sigma <- Sigma - K h Sigma`.
    fn correct(&mut self, h: &[(usize, f64)], y: &Vec3, var: f64) {
        let n = 2 + self.feet;
        let mut sh = [0.0; N];
        for (i, s) in sh.iter_mut().enumerate().take(n) {
            *s = h.iter().map(|&(j, c)| c * self.sigma[i][j]).sum();
        }
        let s = h.iter().map(|&(j, c)| c * sh[j]).sum::<f64>() + var;
        for k in 0..3 {
            let innovation = y.0[k] - h.iter().map(|&(j, c)| c * self.x[j][k]).sum::<f64>();
            for i in 0..n {
                self.x[i][k] += sh[i] / s * innovation;
            }
        }
        for i in 0..n {
            for j in 0..n {
                self.sigma[i][j] -= sh[i] * sh[j] / s;
            }
        }
    }
}
