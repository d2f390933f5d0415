//! The half solves of the tree-sparse factor `A = L^T D L`: composed with
//! `D^-1` they are `A^-1`, they give the contact-space matrix as
//! `u^T A^-1 w = (L^-T u)^T D^-1 (L^-T w)`, their sparse forms agree with the
//! dense one, and the shifted factor solves `A + diag(shift)`.

use strata_model::*;

/// JVRC-1 and its mass matrix `A` (CRBA) at a random configuration drawn
/// from `seed`, with the generator for the test's vectors.
fn jvrc1_mass_matrix(seed: u64) -> (Model, Data, SplitMix64) {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/jvrc1/jvrc1.urdf");
    let model = ModelBuilder::new()
        .floating(true)
        .build_from_file(urdf)
        .unwrap();
    let mut data = Data::new(&model);
    let mut rng = SplitMix64(seed);
    let q = random_configuration(&model, &mut || rng.uniform());
    crba(&model, &mut data, &q);
    (model, data, rng)
}

/// `x <- L^-1 D^-1 L^-T x`.
fn half_solves(model: &Model, data: &Data, x: &mut [f64]) {
    cholesky_lt_solve(model, data, x);
    for (xi, di) in x.iter_mut().zip(&data.factor_inv_d) {
        *xi *= di;
    }
    cholesky_l_solve(model, data, x);
}

#[test]
fn half_solves_match_the_full_solve_and_the_contact_space_matrix() {
    let (model, mut data, mut rng) = jvrc1_mass_matrix(3);
    cholesky_decompose(&model, &mut data);
    let b: Vec<f64> = (0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut x1 = b.clone();
    cholesky_solve(&model, &data, &mut x1);
    let mut x2 = b.clone();
    half_solves(&model, &data, &mut x2);
    for (a, c) in x1.iter().zip(&x2) {
        assert!((a - c).abs() < 1e-10 * a.abs().max(1.0), "{a} vs {c}");
    }
    // u^T A^-1 w = (L^-T u)^T D^-1 (L^-T w).
    let u: Vec<f64> = (0..model.nv).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut xu = u.clone();
    cholesky_lt_solve(&model, &data, &mut xu);
    let mut xb = b.clone();
    cholesky_lt_solve(&model, &data, &mut xb);
    let lhs: f64 = u.iter().zip(&x1).map(|(a, c)| a * c).sum();
    let rhs: f64 = (0..model.nv)
        .map(|k| xu[k] * xb[k] * data.factor_inv_d[k])
        .sum();
    assert!((lhs - rhs).abs() < 1e-10 * lhs.abs().max(1.0));
}

#[test]
fn sparse_half_solves_equal_the_dense_one_on_a_limb() {
    let (model, mut data, mut rng) = jvrc1_mass_matrix(5);
    cholesky_decompose(&model, &mut data);
    // The last DoF and its ancestors, ascending.
    let k = model.nv - 1;
    let mut support: Vec<usize> = model.dof_ancestors(k).to_vec();
    support.reverse();
    support.push(k);
    let mut rows = [
        vec![0.0; model.nv],
        vec![0.0; model.nv],
        vec![0.0; model.nv],
    ];
    for row in &mut rows {
        for &i in &support {
            row[i] = rng.range(-1.0, 1.0);
        }
    }
    let mut dense = rows.clone();
    for row in &mut dense {
        cholesky_lt_solve(&model, &data, row);
    }
    let mut sparse = rows.clone();
    cholesky_lt_solve_sparse(&model, &data, &mut sparse[0], &support);
    assert_eq!(sparse[0], dense[0]);
    let mut three = rows.clone();
    let [a, b, c] = &mut three;
    cholesky_lt_solve_sparse3(&model, &data, [a, b, c], &support);
    assert_eq!(three, dense);
    for (i, x) in dense[0].iter().enumerate() {
        assert!(
            support.contains(&i) || *x == 0.0,
            "entry {i} left the support"
        );
    }
}

#[test]
fn shifted_factor_solves_the_shifted_matrix_and_refuses_an_indefinite_one() {
    let (model, mut data, mut rng) = jvrc1_mass_matrix(3);
    let nv = model.nv;
    let shift: Vec<f64> = (0..nv).map(|k| if k >= 6 { 0.5 } else { 0.0 }).collect();
    assert!(cholesky_decompose_shifted(&model, &mut data, &shift));
    let b: Vec<f64> = (0..nv).map(|_| rng.range(-1.0, 1.0)).collect();
    let mut x = b.clone();
    half_solves(&model, &data, &mut x);
    for r in 0..nv {
        let ax: f64 = (0..nv)
            .map(|c| data.mass_matrix[r + c * nv] * x[c])
            .sum::<f64>()
            + shift[r] * x[r];
        assert!((ax - b[r]).abs() < 1e-9, "row {r}: {ax} vs {}", b[r]);
    }
    let mut negative = vec![0.0; nv];
    negative[nv - 1] = -10.0 * data.mass_matrix[nv * nv - 1];
    assert!(!cholesky_decompose_shifted(&model, &mut data, &negative));
}
