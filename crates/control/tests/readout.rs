//! Each primitive's read-out (paper Fig. 2): its Jacobian `J`, prioritized
//! Jacobian `J_{k|prev}` and effective masses `Lambda`, `Lambda*` agree with
//! what the model gives directly, and `J_{k|prev}` lies in the dynamically
//! consistent null space of the supports (`J_s A^-1 J_{k|prev}^T = 0`).
mod common;
use common::*;
use faer::linalg::solvers::DenseSolveCore;
use strata_model::*;

fn mat(rows: usize, cols: usize, x: &[f64]) -> faer::Mat<f64> {
    faer::Mat::from_fn(rows, cols, |r, c| x[r * cols + c])
}

#[test]
fn jacobians_and_effective_masses_match_the_model_and_respect_priority() {
    let (model, collision) = jvrc1();
    let (q, v) = reference::state(&model, &collision, 3);
    let mut c = reference::controller(model.clone(), &collision, &q).unwrap();
    c.update(&q, &v, 0.001).unwrap();
    let nv = model.nv;
    let mut d = Data::new(&model);
    crba(&model, &mut d, &q);
    let ainv = d
        .mass_matrix()
        .to_owned()
        .llt(faer::Side::Lower)
        .unwrap()
        .inverse();
    // The hand's raw Jacobian is the frame Jacobian of r_wrist.
    let hand = c.primitive_index("right_hand").unwrap();
    let jh = c.jacobians(hand);
    assert_eq!(jh.rows, 6);
    update_frame_placements(&model, &mut d);
    let mut fj = faer::Mat::<f64>::zeros(6, nv);
    frame_jacobian(
        &model,
        &d,
        model.frame("r_wrist").unwrap(),
        Reference::LocalWorldAligned,
        fj.as_mut(),
    );
    for r in 0..6 {
        for k in 0..nv {
            assert!((jh.jacobian[r * nv + k] - fj[(r, k)]).abs() < 1e-12);
        }
    }
    let mut lambda = vec![0.0; 36];
    let mut lambda_star = vec![0.0; 36];
    assert_eq!(c.effective_masses(hand, &mut lambda, &mut lambda_star), 6);
    let j = mat(6, nv, jh.jacobian);
    let expect = (&j * &ainv * j.transpose())
        .llt(faer::Side::Lower)
        .unwrap()
        .inverse();
    for r in 0..6 {
        for k in 0..6 {
            let e = expect[(r, k)];
            assert!(
                (lambda[r * 6 + k] - e).abs() < 1e-8 * e.abs().max(1.0),
                "Lambda[{r}][{k}]"
            );
        }
    }
    // Lambda* is the pseudo-inverse of J_p A^-1 J_p^T: Lambda* G Lambda* = Lambda*.
    let jp = mat(6, nv, jh.prioritized);
    let g = &jp * &ainv * jp.transpose();
    let ls = mat(6, 6, &lambda_star);
    let back = &ls * &g * &ls;
    for r in 0..6 {
        for k in 0..6 {
            assert!(
                (back[(r, k)] - ls[(r, k)]).abs() < 1e-6 * ls[(r, k)].abs().max(1.0),
                "Lambda* G Lambda*"
            );
        }
    }
    // Priority: the supports do not feel the hand's prioritized directions.
    for foot in ["left_foot", "right_foot"] {
        let s = c.jacobians(c.primitive_index(foot).unwrap());
        let js = mat(s.rows, nv, s.jacobian);
        let coupling = &js * &ainv * jp.transpose();
        let worst = (0..s.rows)
            .flat_map(|r| (0..6).map(move |k| (r, k)))
            .map(|(r, k)| coupling[(r, k)].abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "{foot} couples with the hand's prioritized rows: {worst:e}"
        );
    }
}
