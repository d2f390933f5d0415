//! Shared fixtures for the control tests: the robots, the reference
//! hierarchy and the level builders of `strata-testkit`, and a
//! model-matched plant that imposes the support constraints exactly.
// Each test file uses part of what is here (and of what it re-exports).
#![allow(dead_code, unused_imports)]

use std::sync::Arc;

use strata_control::*;
use strata_model::spatial::Vec3;
use strata_model::*;

pub use strata_testkit::levels::*;
pub use strata_testkit::robots::{WAIST, arm};
pub use strata_testkit::{reference, standing};

/// JVRC-1 (floating base) and its collision model, the model shared as the
/// controller takes it.
pub fn jvrc1() -> (Arc<Model>, RobotCollision) {
    let (model, collision) = strata_testkit::jvrc1();
    (Arc::new(model), collision)
}

/// planar3, fixed base.
pub fn planar3() -> Arc<Model> {
    Arc::new(strata_testkit::planar3())
}

/// xArm 7, fixed base.
pub fn xarm7() -> Arc<Model> {
    Arc::new(strata_testkit::xarm7())
}

/// Stacked support Jacobian (rows) and drift of the controller's supports,
/// taken from its primitives' contact points.
pub struct SupportSet {
    pub frames: Vec<(FrameId, Vec3, usize)>,
}

impl SupportSet {
    /// The soles of the collision model, as 6D contacts.
    pub fn feet(model: &Model, c: &RobotCollision) -> Self {
        let mut frames = Vec::new();
        for name in ["left_foot", "right_foot"] {
            let s = c.sole(name).unwrap();
            frames.push((model.frame(&s.link).unwrap(), Vec3(s.center), 6));
        }
        SupportSet { frames }
    }
    pub fn rows(&self) -> usize {
        self.frames.iter().map(|f| f.2).sum()
    }
    /// J_s (rows x nv, row-major) and Jdot_s v, from `data` after
    /// `compute_joint_jacobians` + `update_frame_placements` + `forward_acceleration(a = 0)`.
    pub fn jacobian(&self, m: &Model, d: &Data) -> (Vec<f64>, Vec<f64>) {
        let nv = m.nv;
        let mut j = vec![0.0; self.rows() * nv];
        let mut drift = vec![0.0; self.rows()];
        let mut row = 0;
        for &(f, offset, n) in &self.frames {
            let mut fj = faer::Mat::<f64>::zeros(6, nv);
            frame_jacobian(m, d, f, Reference::LocalWorldAligned, fj.as_mut());
            let o = d.world_from_frame[f.0];
            let r = o.rotation.mul_vec(&offset);
            let body = m.frames[f.0].body.unwrap();
            let in_body = m.frames[f.0].body_from_frame.act_point(&offset);
            let lin = point_classical_acceleration(d, body, &in_body);
            let ang = frame_classical_acceleration(m, d, f, Reference::LocalWorldAligned).angular;
            let dr = [lin.x(), lin.y(), lin.z(), ang.x(), ang.y(), ang.z()];
            for i in 0..n {
                for c in 0..nv {
                    let mut x = fj[(i, c)];
                    if i < 3 {
                        let a = Vec3::new(fj[(3, c)], fj[(4, c)], fj[(5, c)]);
                        x += a.cross(&r).0[i];
                    }
                    j[(row + i) * nv + c] = x;
                }
                drift[row + i] = dr[i];
            }
            row += n;
        }
        (j, drift)
    }
}

/// Model-matched forward dynamics with the supports imposed exactly:
/// `A qdd + b + g = U^T tau + J_s^T lambda`, `J_s qdd + Jdot_s v = 0`.
/// Returns `(qdd, lambda)`.
pub fn constrained_qdd(
    m: &Model,
    d: &mut Data,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    s: &SupportSet,
) -> (Vec<f64>, Vec<f64>) {
    let nv = m.nv;
    crba(m, d, q);
    update_frame_placements(m, d);
    cholesky_decompose(m, d);
    let zero = vec![0.0; nv];
    forward_acceleration(m, d, q, v, &zero);
    let (j, drift) = s.jacobian(m, d);
    let nle = nonlinear_effects(m, d, q, v).to_vec();
    // Need placements again after RNEA (it does not touch them).
    let mut f = vec![0.0; nv];
    let off = nv - tau.len();
    for i in 0..nv {
        f[i] = -nle[i] + if i >= off { tau[i - off] } else { 0.0 };
    }
    let mut a0 = f.clone();
    cholesky_solve(m, d, &mut a0);
    let ns = s.rows();
    // Y = A^-1 J^T
    let mut y = vec![0.0; ns * nv];
    for r in 0..ns {
        let col = &mut y[r * nv..(r + 1) * nv];
        col.copy_from_slice(&j[r * nv..(r + 1) * nv]);
        cholesky_solve(m, d, col);
    }
    let mut g = faer::Mat::<f64>::zeros(ns, ns);
    let mut rhs = faer::Mat::<f64>::zeros(ns, 1);
    for a in 0..ns {
        for b in 0..ns {
            g[(a, b)] = (0..nv).map(|c| j[a * nv + c] * y[b * nv + c]).sum();
        }
        rhs[(a, 0)] = -drift[a] - (0..nv).map(|c| j[a * nv + c] * a0[c]).sum::<f64>();
    }
    let lambda = faer::linalg::solvers::Solve::solve(&g.llt(faer::Side::Lower).unwrap(), &rhs);
    let mut qdd = a0;
    for r in 0..ns {
        for c in 0..nv {
            qdd[c] += y[r * nv + c] * lambda[(r, 0)];
        }
    }
    (qdd, (0..ns).map(|r| lambda[(r, 0)]).collect())
}

/// Semi-implicit Euler on the manifold.
pub fn step(m: &Model, q: &mut Vec<f64>, v: &mut [f64], qdd: &[f64], dt: f64) {
    for (vi, a) in v.iter_mut().zip(qdd) {
        *vi += dt * a;
    }
    let dq: Vec<f64> = v.iter().map(|x| x * dt).collect();
    let mut out = q.clone();
    integrate(m, q, &dq, &mut out);
    *q = out;
}

/// Task acceleration of a controller primitive's rows given qdd: J qdd + Jdot v,
/// recomputed independently from the model.
pub fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Generalized force `J_p^T f` of a world-frame force `f` applied at the
/// point `offset` (frame coordinates) of frame `f_id`, from `data` after
/// `crba` (or `compute_joint_jacobians`) and `update_frame_placements`.
pub fn point_force_generalized(
    m: &Model,
    d: &Data,
    f_id: FrameId,
    offset: Vec3,
    f: Vec3,
) -> Vec<f64> {
    let nv = m.nv;
    let mut fj = faer::Mat::<f64>::zeros(6, nv);
    frame_jacobian(m, d, f_id, Reference::LocalWorldAligned, fj.as_mut());
    let r = d.world_from_frame[f_id.0].rotation.mul_vec(&offset);
    (0..nv)
        .map(|c| {
            let ang = Vec3::new(fj[(3, c)], fj[(4, c)], fj[(5, c)]);
            let lin = Vec3::new(fj[(0, c)], fj[(1, c)], fj[(2, c)]) + ang.cross(&r);
            lin.dot(&f)
        })
        .collect()
}

/// The generalized force `sum J_p^T f_p` of external world-frame point
/// forces on the robot (`(frame, offset in the frame, force)`) at `q`
/// (runs `crba` and `update_frame_placements` on `d` first).
pub fn point_forces_generalized(
    m: &Model,
    d: &mut Data,
    q: &[f64],
    forces: &[(FrameId, Vec3, Vec3)],
) -> Vec<f64> {
    crba(m, d, q);
    update_frame_placements(m, d);
    let mut ext = vec![0.0; m.nv];
    for &(f, offset, force) in forces {
        for (e, x) in ext
            .iter_mut()
            .zip(point_force_generalized(m, d, f, offset, force))
        {
            *e += x;
        }
    }
    ext
}

/// A model-matched JVRC-1 with exact foot supports (the plant of
/// [`constrained_qdd`]) driven by a controller; optional external point
/// forces act on the robot.
pub struct ExactSim {
    pub c: Controller,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub supports: SupportSet,
    pub d: Data,
    pub t: f64,
    pub dt: f64,
    /// External world-frame point forces on the robot: (frame, offset, force).
    pub forces: Vec<(FrameId, Vec3, Vec3)>,
    /// The torques of the last step.
    pub tau: Vec<f64>,
    /// The plant's support forces of the last step.
    pub lambda: Vec<f64>,
}

impl ExactSim {
    /// JVRC-1 at `q0` (at rest) under `spec`, stepping by `dt`.
    pub fn new(spec: &HierarchySpec, q0: Vec<f64>, dt: f64) -> ExactSim {
        let (model, collision) = jvrc1();
        let c = Controller::new(model.clone(), Some(&collision), spec).unwrap();
        ExactSim {
            supports: SupportSet::feet(&model, &collision),
            d: Data::new(&model),
            v: vec![0.0; model.nv],
            q: q0,
            c,
            t: 0.0,
            dt,
            forces: Vec::new(),
            tau: Vec::new(),
            lambda: Vec::new(),
        }
    }
    /// One control cycle and one plant step; returns the torques applied.
    pub fn step(&mut self) -> &[f64] {
        let tau = match self.c.update(&self.q, &self.v, self.dt) {
            Ok(o) => o.torque.clone(),
            Err(e) => panic!("{e} at t = {:.3} s", self.t),
        };
        let m = self.c.model().clone();
        let (qdd, lambda) = if self.forces.is_empty() {
            constrained_qdd(&m, &mut self.d, &self.q, &self.v, &tau, &self.supports)
        } else {
            // `A qdd + b + g = U^T tau + J_s^T lambda + sum J_p^T f_p`: the
            // external force enters like actuation on every DoF, folded into
            // a full-size (nv) "torque" that `constrained_qdd` applies to
            // all rows.
            let mut full = point_forces_generalized(&m, &mut self.d, &self.q, &self.forces);
            let off = m.nv - tau.len();
            for (i, t) in tau.iter().enumerate() {
                full[off + i] += t;
            }
            constrained_qdd(&m, &mut self.d, &self.q, &self.v, &full, &self.supports)
        };
        step(&m, &mut self.q, &mut self.v, &qdd, self.dt);
        self.t += self.dt;
        self.tau = tau;
        self.lambda = lambda;
        &self.tau
    }
    /// Runs until `t_end` (s).
    pub fn run_until(&mut self, t_end: f64) {
        while self.t < t_end - 0.5 * self.dt {
            self.step();
        }
    }
    /// `q` index of an actuated joint by name.
    pub fn qi(&self, joint: &str) -> usize {
        self.c.model().dof_index(joint).unwrap() + 1
    }
}

/// Standing JVRC-1 with some joints changed (`(name, value)`).
pub fn standing_with(joints: &[(&str, f64)]) -> Vec<f64> {
    let (model, collision) = jvrc1();
    let mut q = standing(&model, &collision);
    for (name, x) in joints {
        q[model.dof_index(name).unwrap() + 1] = *x;
    }
    q
}

/// Largest per-joint change between two torque vectors.
pub fn max_change(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}
