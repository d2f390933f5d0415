//! The square-root factor `R = D^{1/2} L` of `A = R^T R`: its four products
//! are consistent with `A`, and whitened Jacobian rows turn `J A^-1 J^T` into
//! a Gram matrix; point-Jacobian rows agree with frame Jacobians.

mod common;

use common::random_q;
use strata_model::spatial::Vec3;
use strata_model::*;

fn jvrc1(honour_mimic: bool) -> Model {
    ModelBuilder::new()
        .floating(true)
        .honour_mimic(honour_mimic)
        .build_from_file(strata_testkit::robots::urdf("jvrc1"))
        .unwrap()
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
        let m = jvrc1(mimic);
        let mut d = Data::new(&m);
        let mut rng = SplitMix64(11);
        let q = random_q(&m, &mut rng);
        crba(&m, &mut d, &q);
        cholesky_decompose(&m, &mut d);
        let x: Vec<f64> = (0..m.nv).map(|_| rng.range(-1.0, 1.0)).collect();
        let ax: Vec<f64> = (0..m.nv)
            .map(|i| (0..m.nv).map(|j| d.mass_matrix()[(i, j)] * x[j]).sum())
            .collect();
        let mut y = x.clone();
        cholesky_r_mul(&m, &d, &mut y);
        cholesky_rt_mul(&m, &d, &mut y);
        assert!(max_abs_diff(&y, &ax) < 1e-9, "R^T R x = A x");
        let mut z = x.clone();
        cholesky_r_mul(&m, &d, &mut z);
        cholesky_r_solve(&m, &d, &mut z);
        assert!(max_abs_diff(&z, &x) < 1e-10, "R^-1 R x = x");
        let mut w = x.clone();
        cholesky_rt_mul(&m, &d, &mut w);
        cholesky_rt_solve(&m, &d, &mut w);
        assert!(max_abs_diff(&w, &x) < 1e-10, "R^-T R^T x = x");
        // x^T A^-1 x = |R^-T x|^2
        let mut s = x.clone();
        cholesky_solve(&m, &d, &mut s);
        let xainvx: f64 = x.iter().zip(&s).map(|(a, b)| a * b).sum();
        let mut t = x.clone();
        cholesky_rt_solve(&m, &d, &mut t);
        let n2: f64 = t.iter().map(|a| a * a).sum();
        assert!((xainvx - n2).abs() < 1e-10 * xainvx.abs().max(1.0));
    }
}

#[test]
fn point_jacobian_row_is_the_normal_projection_of_the_shifted_frame_jacobian() {
    let m = jvrc1(false);
    let mut d = Data::new(&m);
    let mut rng = SplitMix64(5);
    let q = random_q(&m, &mut rng);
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
