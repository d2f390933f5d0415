//! `effective_inertia` (paper Fig. 5): the hand's effective mass along a
//! forward reach (JVRC-1's scaled by `L / L_JVRC-1`), unconstrained (`Lambda = (J A^-1 J^T)^-1`) and under the
//! supports, constraints and balance above it
//! (`Lambda* = (J_{k|prev} A^-1 J_{k|prev}^T)^+`). Since the prioritized
//! inverse inertia is the unconstrained one minus a positive semi-definite
//! part, `Lambda* - Lambda` must be positive semi-definite: the constrained
//! hand is never lighter in any direction.

use serde::Serialize;
use strata_control::Goal;
use strata_model::dense::symmetric_eigen;
use strata_model::spatial::Vec3;
use strata_sim::World;

use super::{Outcome, Run};
use crate::options::ScenarioOptions;
use crate::plot::Panel;

/// The reach: from the hand's start, this far (m, world, JVRC-1) at
/// constant speed.
const REACH: [f64; 3] = [0.25, 0.0, 0.2];
/// Seconds between two reported samples.
const EVERY: f64 = 0.25;

/// One reported sample of the hand's effective masses.
#[derive(Clone, Debug, Serialize)]
struct MassSample {
    time: f64,
    hand: [f64; 3],
    /// `Lambda`, 3 x 3 row-major (kg).
    lambda: Vec<f64>,
    /// `Lambda*`, 3 x 3 row-major (kg).
    lambda_star: Vec<f64>,
    /// Eigenvalues of `Lambda` (kg, ascending): the ellipsoid's axes.
    lambda_eigenvalues: Vec<f64>,
    /// Eigenvalues of `Lambda*` (kg, ascending).
    lambda_star_eigenvalues: Vec<f64>,
    /// Smallest eigenvalue of `Lambda* - Lambda` (kg).
    min_gain: f64,
}

fn eigenvalues(n: usize, m: &[f64]) -> Vec<f64> {
    let mut a = m.to_vec();
    let mut vals = vec![0.0; n];
    let mut vecs = vec![0.0; n * n];
    symmetric_eigen(n, &mut a, &mut vals, &mut vecs);
    vals
}

pub(crate) fn run(options: &ScenarioOptions) -> Outcome {
    let mut run = Run::new("effective_inertia", options, "reach", World::default())?;
    let duration = run.seconds(3.0, 1.5);
    let name = run.hand()?;
    run.rig.step()?;
    let start = run.rig.position(&name);
    let hand = run.rig.index(&name)?;
    run.panels = vec![
        Panel::new(
            &format!("{name} effective mass (trace / 3)"),
            "kg",
            &[
                "Lambda (unconstrained)",
                "Lambda* (with supports and constraints)",
            ],
        ),
        Panel::new(
            "smallest eigenvalue of Lambda* - Lambda",
            "kg",
            &["min gain"],
        ),
        Panel::new(&format!("{name} error"), "m", &["error"]),
    ];
    let reach = Vec3(REACH).scale(run.rig.dims.scale());
    let velocity = reach.scale(1.0 / duration);
    let t0 = run.rig.time();
    let mut samples: Vec<MassSample> = Vec::new();
    let mut next = t0;
    let mut lambda = [0.0; 36];
    let mut lambda_star = [0.0; 36];
    while run.rig.time() < t0 + duration {
        let t = run.rig.time() - t0;
        let goal = Goal {
            position: Some((start + velocity.scale(t.min(duration))).0),
            velocity: Some([velocity.x(), velocity.y(), velocity.z(), 0.0, 0.0, 0.0]),
            ..Goal::default()
        };
        run.rig.set_goal(&name, &goal)?;
        run.until(run.rig.time() + 0.01, |_| Ok(()), |_, _| {})?;
        if run.rig.time() + 1e-9 < next {
            continue;
        }
        next += EVERY;
        let n = run
            .rig
            .controller
            .effective_masses(hand, &mut lambda, &mut lambda_star);
        let (l, ls) = (lambda[..n * n].to_vec(), lambda_star[..n * n].to_vec());
        let diff: Vec<f64> = ls.iter().zip(&l).map(|(a, b)| a - b).collect();
        let gain = eigenvalues(n, &diff);
        let sample = MassSample {
            time: run.rig.time(),
            hand: run.rig.position(&name).0,
            lambda_eigenvalues: eigenvalues(n, &l),
            lambda_star_eigenvalues: eigenvalues(n, &ls),
            min_gain: gain.first().copied().unwrap_or(f64::NAN),
            lambda: l,
            lambda_star: ls,
        };
        let trace = |m: &[f64]| (0..n).map(|i| m[i * n + i]).sum::<f64>() / n as f64;
        let t = sample.time;
        run.panels[0].push(t, &[trace(&sample.lambda), trace(&sample.lambda_star)]);
        run.panels[1].push(t, &[sample.min_gain]);
        let e = (run.rig.position(&name) - run.rig.goal(&name)).norm();
        run.panels[2].push(t, &[e]);
        samples.push(sample);
    }
    let finite = samples
        .iter()
        .all(|s| s.lambda.iter().chain(&s.lambda_star).all(|x| x.is_finite()));
    let scale = samples
        .iter()
        .flat_map(|s| s.lambda_star_eigenvalues.iter().copied())
        .fold(0.0, f64::max);
    let worst_gain = samples
        .iter()
        .map(|s| s.min_gain)
        .fold(f64::INFINITY, f64::min);
    let ratio = samples
        .iter()
        .map(|s| {
            let tr = |v: &[f64]| v.iter().sum::<f64>();
            tr(&s.lambda_star_eigenvalues) / tr(&s.lambda_eigenvalues)
        })
        .fold(0.0, f64::max);
    let errors = &run.panels[2].series[0].points;
    let max_error = run.panels[2].series[0].max_from_zero();
    let final_error = errors.last().map(|p| p.1);
    let s = &mut run.summary;
    s.final_task_error = final_error;
    s.max_task_error = Some(max_error);
    s.figure("largest_trace_ratio", ratio);
    s.figure("min_eigenvalue_of_lambda_star_minus_lambda", worst_gain);
    s.figure("samples", &samples);
    s.check(
        "effective masses finite",
        finite && !samples.is_empty(),
        format!("{} samples", samples.len()),
    );
    s.check(
        "constraints never make the hand lighter",
        worst_gain >= -1e-6 * scale.max(1.0),
        format!("smallest eigenvalue of Lambda* - Lambda {worst_gain:.3e} kg"),
    );
    Ok(run.finish())
}
