//! Control laws: the desired task acceleration `F*` of each row. Pure
//! functions of a primitive's gains, error and velocity; run by
//! [`super::rows`] as it fills a level's rows.

use super::tolerances::MIN_BRAKING_ROOM;
use crate::spec::{Gains, Law};

/// The potential-field law of a distance constraint (Eq. 14), as a desired
/// acceleration of the distance `d`: inside the safety distance, a spring
/// back to it; everywhere, damping of the motion; and braking, at least the
/// deceleration that stops an approach before the safety distance
/// (`-d' |d'| / 2 room`, continuous in `d'`, so the law never jumps).
pub(crate) fn constraint_law(g: &Gains, distance: f64, rate: f64) -> f64 {
    let (kp, kd) = (g.stiffness[0], g.damping[0]);
    let s = g.safety_distance;
    let spring = if distance < s {
        kp * (s - distance)
    } else {
        0.0
    };
    let room = (distance - s)
        .max(0.5 * distance)
        .max(0.2 * s)
        .max(MIN_BRAKING_ROOM);
    let braking = -rate * rate.abs() / (2.0 * room);
    (spring - kd * rate).max(braking)
}

/// PD (with velocity saturation: Eq. 11 with unit inertia and no contact
/// force), impedance (Eq. 11) or hybrid (Eq. 13, motion rows) law for 6 task rows: `F*` from the error `err`,
/// the velocity `vel`, the goal's velocity, acceleration and the measured
/// interaction force `f_int`.
pub(crate) fn task_law(
    law: Law,
    g: &Gains,
    err: &[f64; 6],
    vel: &[f64; 6],
    v_goal: &[f64; 6],
    a_goal: &[f64; 6],
    f_int: &[f64; 6],
) -> [f64; 6] {
    let mut out = [0.0; 6];
    match law {
        Law::Impedance => {
            for i in 0..6 {
                out[i] = a_goal[i]
                    + (g.damping[i] * (v_goal[i] - vel[i]) + g.stiffness[i] * err[i] + f_int[i])
                        / g.inertia[i];
            }
        }
        Law::Pd | Law::Hybrid { .. } => {
            for (block, vmax) in [(0usize, g.max_velocity), (3usize, g.max_angular_velocity)] {
                let mut vdes = [0.0; 3];
                let mut norm2 = 0.0;
                for i in 0..3 {
                    let k = block + i;
                    vdes[i] = if g.damping[k] > 0.0 {
                        g.stiffness[k] / g.damping[k] * err[k]
                    } else {
                        0.0
                    };
                    norm2 += vdes[i] * vdes[i];
                }
                let norm = norm2.sqrt();
                let nu = if norm > vmax { vmax / norm } else { 1.0 };
                for i in 0..3 {
                    let k = block + i;
                    out[k] = if g.damping[k] > 0.0 {
                        a_goal[k] + g.damping[k] * (nu * vdes[i] + v_goal[k] - vel[k])
                    } else {
                        a_goal[k] + g.stiffness[k] * err[k]
                    };
                }
            }
            if let Law::Hybrid { force_axes } = law {
                for i in 0..6 {
                    if force_axes[i] {
                        // Force rows: F* is filled with the force itself; the
                        // level solve scales by the task inverse inertia.
                        out[i] = 0.0;
                    }
                }
            }
        }
    }
    out
}

/// The commanded force of row `s` of a hybrid task, `f_d + k_f (f_d - f_m)`,
/// or NaN when the row is motion-controlled (or the law is not hybrid).
pub(crate) fn hybrid_force(
    law: &Law,
    g: &Gains,
    s: usize,
    goal: &[f64; 6],
    measured: &[f64; 6],
) -> f64 {
    match law {
        Law::Hybrid { force_axes } if force_axes[s] => {
            goal[s] + g.force_gain * (goal[s] - measured[s])
        }
        _ => f64::NAN,
    }
}
