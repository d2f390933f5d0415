//! The dynamics algorithms agree with one another and with physics:
//!
//! - `A(q)` from CRBA is symmetric positive definite, its `LᵀDL` factor has a
//!   positive `D` and reproduces `A`, and `xᵀ A x > 0`;
//! - CRBA columns are RNEA differences, `A e_k = rnea(q, 0, e_k) - rnea(q, 0, 0)`,
//!   and `rnea(q, v, a) = A a + nle(q, v)`;
//! - `nonlinear_effects(q, v) = rnea(q, v, 0)`, `gravity_torques(q) = rnea(q, 0, 0)`;
//! - forward dynamics inverts inverse dynamics: `aba(q, v, rnea(q, v, a)) = a`,
//!   also through `forward_dynamics_cholesky` and `forward_dynamics`;
//! - `cholesky_solve` and `cholesky_solve_columns` solve `A x = b`;
//!   `mass_matrix_inverse` times `A` is the identity;
//! - the kinetic energy is `½ vᵀ A v`; for a floating base the linear base
//!   rows of `A` are `M Rᵀ J_com`, and a free rigid body at rest falls with `g`;
//!
//! as property tests over random `q, v, a` on JVRC-1 (floating), xArm 7 and
//! the oblique-axis test robot of `common` (floating);
//! and on planar3, `A(q)`, `g(q)` and `tau(q, v, a)` equal the closed form
//! derived by hand from `robots/planar3/README.md` (not with the library).

mod common;

use std::sync::OnceLock;

use common::*;
use faer::Mat;
use proptest::prelude::*;
use strata_model::*;

/// Tolerance of identities that hold to rounding (relative, see `close`).
const TOL: f64 = 1e-9;

fn jvrc1_model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(jvrc1)
}

fn xarm7_model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(xarm7)
}

fn oblique_model() -> &'static Model {
    static M: OnceLock<Model> = OnceLock::new();
    M.get_or_init(|| oblique(true))
}

fn robots() -> [(&'static str, &'static Model); 3] {
    [
        ("jvrc1", jvrc1_model()),
        ("xarm7", xarm7_model()),
        ("oblique floating", oblique_model()),
    ]
}

/// A random state `(q, v, a)`, with `v` and `a` uniform in `[-1, 1]`.
fn state(model: &Model, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = SplitMix64(seed);
    let q = random_q(model, &mut rng);
    let v = random_vec(model.nv, &mut rng, 1.0);
    let a = random_vec(model.nv, &mut rng, 1.0);
    (q, v, a)
}

fn config() -> ProptestConfig {
    // A few dozen cases: CI runs debug builds on two cores. No regression
    // files are written into the source tree; a failing seed is printed.
    ProptestConfig {
        cases: 24,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// The unit lower `L` and the diagonal `D` of `data.mass_factor` (row-major,
/// `L` strictly below the diagonal, `D` on it), rebuilt as `LᵀDL`.
fn factor_product(nv: usize, h: &[f64]) -> (Mat<f64>, Vec<f64>) {
    let l = Mat::from_fn(nv, nv, |r, c| {
        if r == c {
            1.0
        } else if c < r {
            h[r * nv + c]
        } else {
            0.0
        }
    });
    let d: Vec<f64> = (0..nv).map(|k| h[k * nv + k]).collect();
    let ltdl = Mat::from_fn(nv, nv, |i, j| {
        (0..nv).map(|k| l[(k, i)] * d[k] * l[(k, j)]).sum()
    });
    (ltdl, d)
}

/// The mass matrix `A(q)` of `model`, by CRBA into `data`.
fn mass_matrix(model: &Model, data: &mut Data, q: &[f64]) -> Mat<f64> {
    crba(model, data, q);
    data.mass_matrix().to_owned()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite(seed in any::<u64>()) {
        for (name, model) in robots() {
            let ((q, x, _), mut data) = (state(model, seed), Data::new(model));
            let a = mass_matrix(model, &mut data, &q);
            for r in 0..model.nv {
                for c in 0..r {
                    prop_assert!(close(a[(r, c)], a[(c, r)], 1e-12), "{name}: A[{r}][{c}] {} != A[{c}][{r}] {}", a[(r, c)], a[(c, r)]);
                }
            }
            cholesky_decompose(model, &mut data);
            let (ltdl, d) = factor_product(model.nv, &data.mass_factor);
            for (k, dk) in d.iter().enumerate() {
                prop_assert!(*dk > 0.0, "{name}: D[{k}] = {dk} is not positive");
            }
            assert_mat_close(&format!("{name}: LᵀDL"), ltdl.as_ref(), a.as_ref(), TOL);
            let xax = dot(&x, &mat_vec(a.as_ref(), &x));
            prop_assert!(xax > 0.0, "{name}: xᵀAx = {xax}");
        }
    }

    #[test]
    fn crba_columns_equal_rnea_differences(seed in any::<u64>()) {
        for (name, model) in robots() {
            let ((q, _, _), mut data) = (state(model, seed), Data::new(model));
            let a = mass_matrix(model, &mut data, &q);
            let zero = vec![0.0; model.nv];
            let g = rnea(model, &mut data, &q, &zero, &zero).to_vec();
            for k in 0..model.nv {
                let col = sub(rnea(model, &mut data, &q, &zero, &unit(model.nv, k)), &g);
                let want: Vec<f64> = (0..model.nv).map(|r| a[(r, k)]).collect();
                assert_vec_close(&format!("{name}: A e_{k} ({})", model.dof_names[k]), &col, &want, TOL);
            }
        }
    }

    #[test]
    fn rnea_is_mass_matrix_times_acceleration_plus_nonlinear_effects(seed in any::<u64>()) {
        for (name, model) in robots() {
            let ((q, v, a), mut data) = (state(model, seed), Data::new(model));
            let tau = rnea(model, &mut data, &q, &v, &a).to_vec();
            let zero = vec![0.0; model.nv];
            let rnea_v0 = rnea(model, &mut data, &q, &v, &zero).to_vec();
            let rnea_00 = rnea(model, &mut data, &q, &zero, &zero).to_vec();
            let nle = nonlinear_effects(model, &mut data, &q, &v).to_vec();
            assert_vec_close(&format!("{name}: nonlinear_effects(q, v) vs rnea(q, v, 0)"), &nle, &rnea_v0, TOL);
            let g = gravity_torques(model, &mut data, &q).to_vec();
            assert_vec_close(&format!("{name}: gravity_torques(q) vs rnea(q, 0, 0)"), &g, &rnea_00, TOL);
            crba(model, &mut data, &q);
            let aa = mat_vec(data.mass_matrix(), &a);
            let want: Vec<f64> = aa.iter().zip(&nle).map(|(x, y)| x + y).collect();
            assert_vec_close(&format!("{name}: rnea(q, v, a) vs A a + nle"), &tau, &want, TOL);
        }
    }

    #[test]
    fn forward_dynamics_inverts_rnea(seed in any::<u64>()) {
        for (name, model) in robots() {
            let ((q, v, a), mut data) = (state(model, seed), Data::new(model));
            let tau = rnea(model, &mut data, &q, &v, &a).to_vec();
            // Observed worst case over 3000 states: 2e-11 (JVRC-1, Cholesky path).
            let qdd = aba(model, &mut data, &q, &v, &tau).to_vec();
            assert_vec_close(&format!("{name}: aba(q, v, rnea(q, v, a))"), &qdd, &a, 1e-9);
            let qdd = forward_dynamics_cholesky(model, &mut data, &q, &v, &tau).to_vec();
            assert_vec_close(&format!("{name}: forward_dynamics_cholesky(q, v, rnea(q, v, a))"), &qdd, &a, 1e-9);
            let qdd = forward_dynamics(model, &mut data, &q, &v, &tau).to_vec();
            assert_vec_close(&format!("{name}: forward_dynamics(q, v, rnea(q, v, a))"), &qdd, &a, 1e-9);
        }
    }

    #[test]
    fn cholesky_solve_and_mass_matrix_inverse_invert_the_mass_matrix(seed in any::<u64>()) {
        for (name, model) in robots() {
            let (q, b, _) = state(model, seed);
            let nv = model.nv;
            let mut data = Data::new(model);
            crba(model, &mut data, &q);
            cholesky_decompose(model, &mut data);
            let a = data.mass_matrix().to_owned();
            let mut x = b.clone();
            cholesky_solve(model, &data, &mut x);
            assert_vec_close(&format!("{name}: A (A⁻¹ b)"), &mat_vec(a.as_ref(), &x), &b, 1e-10);
            // Several right-hand sides at once.
            let mut bs = Mat::from_fn(nv, 3, |r, c| b[(r + 7 * c) % nv] * (c as f64 + 1.0));
            let want = bs.clone();
            cholesky_solve_columns(model, &data, bs.as_mut());
            assert_mat_close(&format!("{name}: A (A⁻¹ B)"), mat_mul(a.as_ref(), bs.as_ref()).as_ref(), want.as_ref(), 1e-10);
            mass_matrix_inverse(model, &mut data);
            let inv = data.mass_matrix_inv().to_owned();
            let eye = Mat::<f64>::identity(nv, nv);
            assert_mat_close(&format!("{name}: A⁻¹ A"), mat_mul(inv.as_ref(), a.as_ref()).as_ref(), eye.as_ref(), 1e-10);
            assert_mat_close(&format!("{name}: A A⁻¹"), mat_mul(a.as_ref(), inv.as_ref()).as_ref(), eye.as_ref(), 1e-10);
        }
    }

    #[test]
    fn kinetic_energy_is_half_v_transpose_a_v(seed in any::<u64>()) {
        for (name, model) in robots() {
            let ((q, v, _), mut data) = (state(model, seed), Data::new(model));
            crba(model, &mut data, &q);
            let want = 0.5 * dot(&v, &mat_vec(data.mass_matrix(), &v));
            forward_velocity(model, &mut data, &q, &v);
            let got = kinetic_energy(model, &data);
            prop_assert!(close(got, want, TOL), "{name}: kinetic energy {got} vs ½vᵀAv {want}");
        }
    }
}

proptest! {
    #![proptest_config(config())]

    /// For a floating base, the linear base rows of `A v` are the total
    /// momentum in base axes: `A[0..3, :] = M Rᵀ J_com` (CRBA against the CoM Jacobian).
    #[test]
    fn floating_base_rows_of_a_are_the_mass_times_the_com_jacobian(seed in any::<u64>()) {
        for (name, model) in [("jvrc1", jvrc1_model()), ("oblique floating", oblique_model())] {
            let ((q, _, _), mut data) = (state(model, seed), Data::new(model));
            let a = mass_matrix(model, &mut data, &q);
            com_jacobian(model, &mut data, &q);
            let r = data.world_from_body[0].rotation;
            let m = model.total_mass();
            for k in 0..model.nv {
                let col = r.tr_mul_vec(&strata_model::spatial::Vec3::new(
                    data.com_jacobian()[(0, k)], data.com_jacobian()[(1, k)], data.com_jacobian()[(2, k)],
                )).scale(m);
                let got = [a[(0, k)], a[(1, k)], a[(2, k)]];
                assert_vec_close(&format!("{name}: A[0..3][{}]", model.dof_names[k]), &got, &col.0, TOL);
            }
        }
    }
}

/// A single free rigid body at rest (a floating robot with no joints, its
/// CoM off the base origin) falls: every point accelerates with `g` and it
/// does not spin, so `qdd = [Rᵀ g, 0]` and `rnea(q, 0, [Rᵀ g, 0]) = 0`.
#[test]
fn a_free_rigid_body_at_rest_falls_with_gravity() {
    let text = r#"<robot name="brick">
  <link name="brick"><inertial><origin xyz="0.2 -0.1 0.3" rpy="0.4 0.1 -0.2"/><mass value="3"/>
    <inertia ixx="0.05" ixy="0.01" ixz="0" iyy="0.04" iyz="0.005" izz="0.03"/></inertial></link>
</robot>"#;
    let model = ModelBuilder::new()
        .floating(true)
        .build_from_str(text)
        .unwrap();
    assert_eq!((model.nq, model.nv), (7, 6));
    let mut data = Data::new(&model);
    let mut rng = SplitMix64(104);
    for s in 0..5 {
        let q = random_q(&model, &mut rng);
        forward_kinematics(&model, &mut data, &q);
        let g = data.world_from_body[0].rotation.tr_mul_vec(&model.gravity);
        let want = [g.0[0], g.0[1], g.0[2], 0.0, 0.0, 0.0];
        let qdd = aba(&model, &mut data, &q, &[0.0; 6], &[0.0; 6]);
        assert_vec_close(&format!("state {s}: aba"), qdd, &want, 1e-12);
        let tau = rnea(&model, &mut data, &q, &[0.0; 6], &want);
        assert_vec_close(&format!("state {s}: rnea"), tau, &[0.0; 6], 1e-12);
    }
}

// ---------------------------------------------------------------------------
// planar3 in closed form (robots/planar3/README.md).
//
// In the world x-z plane, with φ_k = q_1 + … + q_k, link k points along
// u(φ) = (cos φ, -sin φ) (a positive rotation about +y turns +x towards -z).
// Its CoM is p_k = Σ_{j<k} l_j u(φ_j) + c_k u(φ_k), c_k = l_k / 2, so
//   ṗ_k = Σ_{j<k} l_j u'(φ_j) φ̇_j + c_k u'(φ_k) φ̇_k,     u' = (-sin, -cos), u'' = -u,
//   p̈_k = Σ_{j<k} l_j (u'(φ_j) φ̈_j - u(φ_j) φ̇_j²) + c_k (u'(φ_k) φ̈_k - u(φ_k) φ̇_k²),
//   ∂p_k/∂q_i = Σ_{i≤j<k} l_j u'(φ_j) + c_k u'(φ_k)   (i ≤ k; zero otherwise).
// Every link spins about y, a principal axis, at φ̇_k, so the only rotational
// term is I_k φ̈_k with I_k = m_k l_k² / 12 (no gyroscopic torque). By
// d'Alembert (virtual work along each q_i),
//   tau_i = Σ_{k≥i} [ m_k ∂p_k/∂q_i · (p̈_k - g) + I_k φ̈_k ],   g = (0, -9.81),
// which gives M(q) (the φ̈ terms), g(q) (v = a = 0) and the Coriolis terms.
// ---------------------------------------------------------------------------

const L: [f64; 3] = [1.0, 0.8, 0.6];
const MASS: [f64; 3] = [1.0, 0.8, 0.6];
const GRAVITY: f64 = 9.81;

fn u(phi: f64) -> [f64; 2] {
    [phi.cos(), -phi.sin()]
}

fn du(phi: f64) -> [f64; 2] {
    [-phi.sin(), -phi.cos()]
}

/// `∂p_k/∂q_i` (x, z).
fn com_jacobian_column(phi: &[f64; 3], k: usize, i: usize) -> [f64; 2] {
    if i > k {
        return [0.0; 2];
    }
    let mut col = [0.0; 2];
    for j in i..k {
        let d = du(phi[j]);
        col[0] += L[j] * d[0];
        col[1] += L[j] * d[1];
    }
    let d = du(phi[k]);
    col[0] += 0.5 * L[k] * d[0];
    col[1] += 0.5 * L[k] * d[1];
    col
}

fn angles(x: &[f64]) -> [f64; 3] {
    [x[0], x[0] + x[1], x[0] + x[1] + x[2]]
}

/// Closed-form inverse dynamics of planar3.
fn planar3_tau(q: &[f64], v: &[f64], a: &[f64]) -> [f64; 3] {
    let (phi, dphi, ddphi) = (angles(q), angles(v), angles(a));
    let mut tau = [0.0; 3];
    for k in 0..3 {
        // p̈_k - g.
        let mut acc = [0.0, GRAVITY];
        for j in 0..=k {
            let c = if j < k { L[j] } else { 0.5 * L[k] };
            let (d, uu) = (du(phi[j]), u(phi[j]));
            for r in 0..2 {
                acc[r] += c * (d[r] * ddphi[j] - uu[r] * dphi[j] * dphi[j]);
            }
        }
        let inertia = MASS[k] * L[k] * L[k] / 12.0;
        for (i, t) in tau.iter_mut().enumerate().take(k + 1) {
            let col = com_jacobian_column(&phi, k, i);
            *t += MASS[k] * (col[0] * acc[0] + col[1] * acc[1]) + inertia * ddphi[k];
        }
    }
    tau
}

/// Closed-form `M(q) = Σ_k m_k J_kᵀ J_k + I_k s_k s_kᵀ`.
#[allow(clippy::needless_range_loop)] // indices are the formula's
fn planar3_mass_matrix(q: &[f64]) -> [[f64; 3]; 3] {
    let phi = angles(q);
    let mut m = [[0.0; 3]; 3];
    for k in 0..3 {
        let inertia = MASS[k] * L[k] * L[k] / 12.0;
        for i in 0..=k {
            for j in 0..=k {
                let (ci, cj) = (
                    com_jacobian_column(&phi, k, i),
                    com_jacobian_column(&phi, k, j),
                );
                m[i][j] += MASS[k] * (ci[0] * cj[0] + ci[1] * cj[1]) + inertia;
            }
        }
    }
    m
}

/// Closed-form `g_i(q) = -9.81 Σ_{k≥i} m_k (Σ_{i≤j<k} l_j cos φ_j + c_k cos φ_k)` (README).
fn planar3_gravity(q: &[f64]) -> [f64; 3] {
    let phi = angles(q);
    let mut g = [0.0; 3];
    for (i, gi) in g.iter_mut().enumerate() {
        for k in i..3 {
            let mut s = 0.5 * L[k] * phi[k].cos();
            for j in i..k {
                s += L[j] * phi[j].cos();
            }
            *gi -= GRAVITY * MASS[k] * s;
        }
    }
    g
}

/// planar3, fresh `Data` for it and the generator `SplitMix64(seed)`.
fn planar3_with_rng(seed: u64) -> (Model, Data, SplitMix64) {
    let model = planar3();
    let data = Data::new(&model);
    (model, data, SplitMix64(seed))
}

#[test]
fn planar3_closed_form_reproduces_the_readme_values_at_zero() {
    // Guards the hand derivation itself against the README's numbers.
    let m = planar3_mass_matrix(&[0.0; 3]);
    let want = [
        [4.608, 1.8946667, 0.396],
        [1.8946667, 0.9146667, 0.216],
        [0.396, 0.216, 0.072],
    ];
    for r in 0..3 {
        assert_vec_close(&format!("closed-form M(0) row {r}"), &m[r], &want[r], 1e-7);
    }
    assert_vec_close(
        "closed-form g(0)",
        &planar3_gravity(&[0.0; 3]),
        &[-28.2528, -9.6138, -1.7658],
        1e-12,
    );
    assert_vec_close(
        "closed-form tau(0, 0, 0) = g(0)",
        &planar3_tau(&[0.0; 3], &[0.0; 3], &[0.0; 3]),
        &planar3_gravity(&[0.0; 3]),
        1e-12,
    );
}

#[test]
fn planar3_mass_matrix_and_gravity_match_closed_form() {
    let (model, mut data, mut rng) = planar3_with_rng(101);
    for s in 0..20 {
        let q = random_q(&model, &mut rng);
        crba(&model, &mut data, &q);
        let m = planar3_mass_matrix(&q);
        for (r, want) in m.iter().enumerate() {
            let row: Vec<f64> = (0..3).map(|c| data.mass_matrix()[(r, c)]).collect();
            assert_vec_close(&format!("state {s} A row {r}"), &row, want, 1e-12);
        }
        let g = gravity_torques(&model, &mut data, &q).to_vec();
        assert_vec_close(&format!("state {s} g"), &g, &planar3_gravity(&q), 1e-12);
    }
}

#[test]
fn planar3_inverse_dynamics_matches_closed_form() {
    let (model, mut data, mut rng) = planar3_with_rng(102);
    for s in 0..20 {
        let q = random_q(&model, &mut rng);
        let v = random_vec(3, &mut rng, 3.0);
        let a = random_vec(3, &mut rng, 3.0);
        let want = planar3_tau(&q, &v, &a);
        let tau = rnea(&model, &mut data, &q, &v, &a);
        assert_vec_close(&format!("state {s} rnea"), tau, &want, 1e-12);
        let nle = planar3_tau(&q, &v, &[0.0; 3]);
        let got = nonlinear_effects(&model, &mut data, &q, &v);
        assert_vec_close(&format!("state {s} nle"), got, &nle, 1e-12);
        // And forward dynamics recovers a from the closed-form torques.
        let qdd = aba(&model, &mut data, &q, &v, &want);
        assert_vec_close(&format!("state {s} aba"), qdd, &a, 1e-10);
    }
}

#[test]
fn planar3_tool_frame_and_com_match_closed_form() {
    let (model, mut data, mut rng) = planar3_with_rng(103);
    let tool = model.frame("tool").unwrap();
    for s in 0..10 {
        let q = random_q(&model, &mut rng);
        let phi = angles(&q);
        frames_forward_kinematics(&model, &mut data, &q);
        let tip: [f64; 2] = (0..3).fold([0.0; 2], |acc, j| {
            [acc[0] + L[j] * u(phi[j])[0], acc[1] + L[j] * u(phi[j])[1]]
        });
        let p = data.world_from_frame[tool.0].translation;
        assert_vec_close(
            &format!("state {s} tool position"),
            &p.0,
            &[tip[0], 0.0, tip[1]],
            1e-12,
        );
        let mut com = [0.0; 2];
        for k in 0..3 {
            let mut pk = [0.0; 2];
            for j in 0..=k {
                let c = if j < k { L[j] } else { 0.5 * L[k] };
                pk[0] += c * u(phi[j])[0];
                pk[1] += c * u(phi[j])[1];
            }
            com[0] += MASS[k] * pk[0] / 2.4;
            com[1] += MASS[k] * pk[1] / 2.4;
        }
        let c = center_of_mass(&model, &mut data, &q, None);
        assert_vec_close(
            &format!("state {s} centre of mass"),
            &c.0,
            &[com[0], 0.0, com[1]],
            1e-12,
        );
    }
    assert!(close(model.total_mass(), 2.4, 1e-12));
}
