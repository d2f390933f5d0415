//! `update_dynamics` (one fused pass) gives exactly what the separate
//! algorithms give.
use strata_model::*;

#[test]
fn fused_update_matches_the_separate_algorithms() {
    let urdf = strata_testkit::robots::urdf("jvrc1");
    for mimic in [false, true] {
        let m = ModelBuilder::new()
            .floating(true)
            .honour_mimic(mimic)
            .build_from_file(&urdf)
            .unwrap();
        let (mut a, mut b) = (Data::new(&m), Data::new(&m));
        let mut rng = SplitMix64(21);
        let q = random_configuration(&m, &mut || rng.uniform());
        let v: Vec<f64> = (0..m.nv).map(|_| rng.range(-1.0, 1.0)).collect();
        update_dynamics(&m, &mut a, &q, &v);
        crba(&m, &mut b, &q);
        update_frame_placements(&m, &mut b);
        cholesky_decompose(&m, &mut b);
        nonlinear_effects(&m, &mut b, &q, &v);
        forward_acceleration(&m, &mut b, &q, &v, &vec![0.0; m.nv]);
        com_jacobian_from_kinematics(&m, &mut b);
        com_drift_from_kinematics(&m, &mut b);
        let close = |x: &[f64], y: &[f64], what: &str| {
            for (i, (p, r)) in x.iter().zip(y).enumerate() {
                assert!(
                    (p - r).abs() <= 1e-12 * r.abs().max(1.0),
                    "{what}[{i}]: {p} vs {r}"
                );
            }
        };
        close(&a.mass_matrix, &b.mass_matrix, "A");
        close(&a.mass_factor, &b.mass_factor, "factor");
        close(&a.nonlinear_effects, &b.nonlinear_effects, "b + g");
        close(&a.com_jacobian, &b.com_jacobian, "J_com");
        close(&a.com_drift.0, &b.com_drift.0, "com drift");
        for (x, y) in a.acceleration.iter().zip(&b.acceleration) {
            close(&x.to_array(), &y.to_array(), "drift acceleration");
        }
        for (x, y) in a.world_from_frame.iter().zip(&b.world_from_frame) {
            close(&x.translation.0, &y.translation.0, "frame position");
        }
        for (x, y) in a.axes_world.iter().zip(&b.axes_world) {
            close(&x.to_array(), &y.to_array(), "axes");
        }
    }
}
