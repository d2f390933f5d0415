//! The square-root factor `R = D^{1/2} L` of `A = R^T R`: its four products
//! are consistent with `A`, and whitened Jacobian rows turn `J A^-1 J^T` into
//! a Gram matrix; point-Jacobian rows agree with frame Jacobians.

mod common;

use common::{dot, mat_vec, random_q};
use strata_model::spatial::Vec3;
use strata_model::*;

fn jvrc1(honour_mimic: bool) -> Model {
    ModelBuilder::new()
        .floating(true)
        .honour_mimic(honour_mimic)
        .build_from_file(strata_testkit::robots::urdf("jvrc1"))
        .unwrap()
}

/// JVRC-1 at a random configuration `q` drawn from `SplitMix64(seed)`, with
/// fresh `Data` and the generator for the test's vectors.
fn jvrc1_at_random_q(honour_mimic: bool, seed: u64) -> (Model, Data, SplitMix64, Vec<f64>) {
    let m = jvrc1(honour_mimic);
    let d = Data::new(&m);
    let mut rng = SplitMix64(seed);
    let q = random_q(&m, &mut rng);
    (m, d, rng, q)
}

/// One in-place product or solve of the factor: `x <- op(x)`.
type FactorOp = fn(&Model, &Data, &mut [f64]);

/// `x` after each of `ops` in turn.
fn after(m: &Model, d: &Data, x: &[f64], ops: &[FactorOp]) -> Vec<f64> {
    let mut y = x.to_vec();
    for op in ops {
        op(m, d, &mut y);
    }
    y
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn square_root_factor_products_reproduce_the_mass_matrix() {
    for mimic in [false, true] {
        let (m, mut d, mut rng, q) = jvrc1_at_random_q(mimic, 11);
        crba(&m, &mut d, &q);
        cholesky_decompose(&m, &mut d);
        let x: Vec<f64> = (0..m.nv).map(|_| rng.range(-1.0, 1.0)).collect();
        let ax = mat_vec(d.mass_matrix(), &x);
        let y = after(&m, &d, &x, &[cholesky_r_mul, cholesky_rt_mul]);
        assert!(max_abs_diff(&y, &ax) < 1e-9, "R^T R x = A x");
        let z = after(&m, &d, &x, &[cholesky_r_mul, cholesky_r_solve]);
        assert!(max_abs_diff(&z, &x) < 1e-10, "R^-1 R x = x");
        let w = after(&m, &d, &x, &[cholesky_rt_mul, cholesky_rt_solve]);
        assert!(max_abs_diff(&w, &x) < 1e-10, "R^-T R^T x = x");
        // x^T A^-1 x = |R^-T x|^2
        let xainvx = dot(&x, &after(&m, &d, &x, &[cholesky_solve]));
        let t = after(&m, &d, &x, &[cholesky_rt_solve]);
        let n2 = dot(&t, &t);
        assert!((xainvx - n2).abs() < 1e-10 * xainvx.abs().max(1.0));
    }
}

#[test]
fn point_jacobian_row_is_the_normal_projection_of_the_shifted_frame_jacobian() {
    let (m, mut d, _, q) = jvrc1_at_random_q(false, 5);
    compute_joint_jacobians(&m, &mut d, &q);
    update_frame_placements(&m, &mut d);
    let f = m.frame("R_WRIST_Y_S").unwrap();
    let body = m.frames[f.0].body.unwrap();
    let o = d.world_from_frame[f.0];
    let offset = Vec3::new(0.03, -0.02, 0.05);
    let p = o.translation + offset;
    let n = Vec3::new(0.3, -0.5, 0.8).scale(1.0 / Vec3::new(0.3, -0.5, 0.8).norm());
    let mut row = vec![0.0; m.nv];
    point_jacobian_row(&m, &d, body, &p, &n, &mut row);
    let mut j = faer::Mat::<f64>::zeros(6, m.nv);
    frame_jacobian(&m, &d, f, Reference::LocalWorldAligned, j.as_mut());
    for c in 0..m.nv {
        let lin = Vec3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
        let ang = Vec3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        let expect = n.dot(&(lin + ang.cross(&offset)));
        assert!((row[c] - expect).abs() < 1e-12, "column {c}");
    }
}
