//! The standing posture: which joints bend (knees, elbows, shoulders), and
//! the leg joints and base height that put both soles flat and level on the
//! ground with the centre of mass over the middle of the support polygon.
//!
//! The solve is a damped Gauss-Newton iteration on the leg joints and the
//! base height, base orientation fixed upright (as the simulator places a
//! robot: `Simulator::standing_configuration` keeps the base at the origin,
//! upright, and lifts it until the lowest sole corner touches the ground).
//! Its hard rows (solved exactly): each sole's orientation as at the
//! neutral configuration (level, by the sole's construction), each sole
//! centre's height at zero, the feet's horizontal offset from each other as
//! at the neutral configuration, and the centre of mass over the midpoint
//! of the sole centres. The knee bends are targets in the rows' null space.

use faer::Mat;
use strata_model::spatial::{Mat3, Vec3};
use strata_model::{
    Data, FrameId, JointKind, JointLimits, Model, Reference, compute_joint_jacobians,
    frame_jacobian, frames_forward_kinematics,
};

use crate::tree::Tree;

/// Knee bend of the standing posture (rad): knees slightly bent.
pub(crate) const KNEE_BEND: f64 = 0.6;
/// Elbow bend (rad): the forearm forward, away from the straight-arm singularity.
pub(crate) const ELBOW_BEND: f64 = 1.0;
/// Shoulder roll outward (rad), arms clear of the torso and thighs (JVRC-1's 0.25).
pub(crate) const SHOULDER_ROLL: f64 = 0.25;
/// A fixed-base arm's rest posture: the shoulder pitched forward and the
/// elbow bent about a right angle (rad), the hand ahead of the base, away
/// from the singularities of the arm held straight up (every joint at zero
/// for most arms), where reaching along the arm has little mobility.
pub(crate) const ARM_SHOULDER_PITCH: f64 = 0.5;
/// See [`ARM_SHOULDER_PITCH`].
pub(crate) const ARM_ELBOW_BEND: f64 = 1.2;
/// A joint's posture stays this far inside its limits (rad or m), or a
/// quarter of its range when that is smaller.
const LIMIT_MARGIN: f64 = 0.1;
/// Posture values are written with this many decimals (rad or m).
pub(crate) const POSTURE_DECIMALS: usize = 4;

/// A joint chosen to bend, and why.
#[derive(Clone, Debug)]
pub(crate) struct Bend {
    /// The body whose joint bends.
    pub(crate) body: usize,
    /// The target (rad), inside the joint's limits.
    pub(crate) target: f64,
}

/// The posture value of a joint at `x`, moved inside its limits.
pub(crate) fn inside_limits(lim: &JointLimits, x: f64) -> f64 {
    let range = lim.upper - lim.lower;
    let m = if range.is_finite() {
        LIMIT_MARGIN.min(range / 4.0)
    } else {
        LIMIT_MARGIN
    };
    let mut x = x;
    if lim.upper.is_finite() {
        x = x.min(lim.upper - m);
    }
    if lim.lower.is_finite() {
        x = x.max(lim.lower + m);
    }
    x
}

/// The world axis of body `b`'s revolute joint at the neutral configuration.
pub(crate) fn world_axis(tree: &Tree, b: usize) -> Option<Vec3> {
    match tree.model.bodies[b].kind {
        JointKind::Revolute { axis } if tree.model.bodies[b].mimic.is_none() => {
            Some(tree.world[b].rotation.mul_vec(&axis))
        }
        _ => None,
    }
}

/// The signed bend of `b` that moves `end` (world) along `towards`.
fn signed(tree: &Tree, b: usize, axis: &Vec3, end: &Vec3, towards: &Vec3, angle: f64) -> Bend {
    let motion = axis.cross(&(*end - tree.origin(b)));
    let s = if motion.dot(towards) >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let lim = tree.model.body_limits(strata_model::BodyId(b));
    Bend {
        body: b,
        target: inside_limits(&lim, s * angle),
    }
}

/// The middle pitch joint of `chain` (a knee or an elbow): of the joints
/// whose axis is within 25 degrees of the world y axis, the one farthest
/// from both the chain's first joint and `end`, at least a fifth of the
/// chain's length from each; bent by `angle` so that `end` moves along
/// `towards`.
pub(crate) fn middle_pitch(
    tree: &Tree,
    chain: &[usize],
    end: &Vec3,
    towards: &Vec3,
    angle: f64,
) -> Option<Bend> {
    let start = tree.origin(*chain.first()?);
    let length = (*end - start).norm();
    let mut best: Option<(f64, usize, Vec3)> = None;
    for &b in chain {
        let Some(a) = world_axis(tree, b) else {
            continue;
        };
        if a.0[1].abs() < 0.9 {
            continue;
        }
        let p = tree.origin(b);
        let d = (p - start).norm().min((*end - p).norm());
        if d > 0.2 * length && best.is_none_or(|(bd, _, _)| d > bd + 1e-9) {
            best = Some((d, b, a));
        }
    }
    best.map(|(_, b, a)| signed(tree, b, &a, end, towards, angle))
}

/// The first joint of `chain` whose axis is within 25 degrees of world
/// axis `axis` (0 = x: a shoulder roll; 1 = y: a shoulder pitch); turned by
/// `angle` so that `end` moves along `towards`.
pub(crate) fn first_about(
    tree: &Tree,
    chain: &[usize],
    axis: usize,
    end: &Vec3,
    towards: &Vec3,
    angle: f64,
) -> Option<Bend> {
    chain.iter().find_map(|&b| {
        let a = world_axis(tree, b)?;
        (a.0[axis].abs() >= 0.9).then(|| signed(tree, b, &a, end, towards, angle))
    })
}

/// A foot as the solve sees it.
pub(crate) struct Foot {
    /// The sole's link frame.
    pub(crate) frame: FrameId,
    /// The sole centre in that frame.
    pub(crate) centre: Vec3,
}

/// The solve's result.
pub(crate) struct Solved {
    /// The configuration (nq): base upright at `(0, 0, h)`, legs solved.
    pub(crate) q: Vec<f64>,
    /// Iterations run.
    pub(crate) iterations: usize,
}

/// Solves the legs (velocity indices `leg_dofs`, with their configuration
/// indices `leg_q`) and the base height from `q_init` (see the module
/// docs); `targets` are `(q index, v index, value)` soft targets (knees).
pub(crate) fn solve_standing(
    model: &Model,
    feet: &[Foot; 2],
    leg_dofs: &[(usize, usize)],
    q_init: &[f64],
    targets: &[(usize, usize, f64)],
) -> Solved {
    let nv = model.nv;
    let mut data = Data::new(model);
    let mut jac = Mat::<f64>::zeros(6, nv);
    // Targets: each sole's orientation and the feet's offset as at neutral.
    frames_forward_kinematics(model, &mut data, &model.neutral());
    let level: Vec<Mat3> = feet
        .iter()
        .map(|f| data.world_from_frame[f.frame.0].rotation)
        .collect();
    let centre = |data: &Data, f: &Foot| data.world_from_frame[f.frame.0].act_point(&f.centre);
    let offset0 = centre(&data, &feet[0]) - centre(&data, &feet[1]);
    // Variables: base z (v index 2), then the leg joints.
    let vars: Vec<usize> = std::iter::once(2)
        .chain(leg_dofs.iter().map(|d| d.1))
        .collect();
    let m = vars.len();
    let mut q = q_init.to_vec();
    let mut iterations = 0;
    const ROWS: usize = 12;
    for it in 0..400 {
        iterations = it + 1;
        frames_forward_kinematics(model, &mut data, &q);
        compute_joint_jacobians(model, &mut data, &q);
        let mut r = [0.0; ROWS];
        let mut jr = vec![0.0; ROWS * m];
        let mut point_rows: Vec<[Vec<f64>; 3]> = Vec::with_capacity(2);
        let mut centres = [Vec3::ZERO; 2];
        for (k, f) in feet.iter().enumerate() {
            let x = data.world_from_frame[f.frame.0];
            let c = x.act_point(&f.centre);
            centres[k] = c;
            let arm = c - x.translation;
            frame_jacobian(
                model,
                &data,
                f.frame,
                Reference::LocalWorldAligned,
                jac.as_mut(),
            );
            let e = x.rotation.mul_mat(&level[k].transpose()).log();
            let mut rows: [Vec<f64>; 3] = [vec![0.0; m], vec![0.0; m], vec![0.0; m]];
            for (j, &col) in vars.iter().enumerate() {
                let w = Vec3::new(jac[(3, col)], jac[(4, col)], jac[(5, col)]);
                let v = Vec3::new(jac[(0, col)], jac[(1, col)], jac[(2, col)]) + w.cross(&arm);
                for i in 0..3 {
                    jr[(k * 3 + i) * m + j] = w.0[i];
                    rows[i][j] = v.0[i];
                }
            }
            for i in 0..3 {
                r[k * 3 + i] = e.0[i];
            }
            point_rows.push(rows);
        }
        // Sole heights.
        for k in 0..2 {
            r[6 + k] = centres[k].z();
            for j in 0..m {
                jr[(6 + k) * m + j] = point_rows[k][2][j];
            }
        }
        // The feet's horizontal offset.
        let offset = centres[0] - centres[1];
        for i in 0..2 {
            r[8 + i] = offset.0[i] - offset0.0[i];
            for j in 0..m {
                jr[(8 + i) * m + j] = point_rows[0][i][j] - point_rows[1][i][j];
            }
        }
        // The centre of mass over the midpoint of the sole centres.
        strata_model::com_jacobian(model, &mut data, &q);
        let com = data.com;
        let jcom = data.com_jacobian();
        let mid = (centres[0] + centres[1]).scale(0.5);
        for i in 0..2 {
            r[10 + i] = com.0[i] - mid.0[i];
            for (j, &col) in vars.iter().enumerate() {
                jr[(10 + i) * m + j] =
                    jcom[(i, col)] - 0.5 * (point_rows[0][i][j] + point_rows[1][i][j]);
            }
        }
        // The knee targets, in the null space of the rows.
        let mut dq0 = vec![0.0; m];
        for &(iq, iv, t) in targets {
            if let Some(j) = vars.iter().position(|&c| c == iv) {
                dq0[j] = t - q[iq];
            }
        }
        let mut rhs = [0.0; ROWS];
        for i in 0..ROWS {
            rhs[i] = -r[i] - (0..m).map(|j| jr[i * m + j] * dq0[j]).sum::<f64>();
        }
        let mut jjt = vec![0.0; ROWS * ROWS];
        for i in 0..ROWS {
            for k in 0..ROWS {
                jjt[i * ROWS + k] = (0..m).map(|j| jr[i * m + j] * jr[k * m + j]).sum();
            }
            jjt[i * ROWS + i] += 1e-10;
        }
        if !strata_model::dense::cholesky_in_place(&mut jjt, ROWS) {
            break;
        }
        strata_model::dense::solve(&jjt, ROWS, &mut rhs);
        let mut dq = dq0;
        for (j, d) in dq.iter_mut().enumerate() {
            *d += (0..ROWS).map(|i| jr[i * m + j] * rhs[i]).sum::<f64>();
        }
        let big = dq.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        if big > 0.2 {
            dq.iter_mut().for_each(|d| *d *= 0.2 / big);
        }
        let residual = r.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if !big.is_finite() {
            break;
        }
        let mut v = vec![0.0; nv];
        for (j, &col) in vars.iter().enumerate() {
            v[col] = dq[j];
        }
        let mut next = q.clone();
        strata_model::integrate(model, &q, &v, &mut next);
        q = next;
        for &(iq, iv) in leg_dofs {
            let b = model
                .bodies
                .iter()
                .position(|b| b.idx_v == iv && b.mimic.is_none());
            if let Some(b) = b {
                let lim = model.limits[b];
                q[iq] = q[iq].clamp(lim.lower, lim.upper);
            }
        }
        if residual < 1e-11 && big < 1e-10 {
            break;
        }
    }
    Solved { q, iterations }
}
