//! Standing on both feet with contact-consistent gravity compensation, and
//! [`run_standing`], the headless run behind `strata sim`.
//!
//! The feed-forward solves the static equations of motion with the feet as
//! supports: find `tau` (actuated joints) and the sole wrenches `F` with
//! `g(q) = S^T tau + J_c^T F`. The six base rows fix `F` up to the internal
//! wrenches between the feet; the minimum-norm `F = J_b (J_b^T J_b)^-1 g_b`
//! is taken (`J_b` the base columns of the sole Jacobians), then
//! `tau = g_j - J_j^T F`. At every configuration with both feet flat, gravity
//! is then fully balanced, so the robot is in neutral equilibrium; a weak
//! joint PD around the reference posture only removes the drift.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use strata_model::dense;
use strata_model::spatial::Vec3;
use strata_model::{Data, FrameId, Model, Reference, RobotCollision};

use crate::config::SimConfig;
use crate::error::{SimError, StepError};
use crate::sim::{Against, Geometry, Simulator};
use crate::world::World;

/// Duration of a push given without one (`LINK:FX,FY,FZ@T`), s.
pub const DEFAULT_PUSH_DURATION: f64 = 0.1;

/// Contact-consistent gravity compensation with the soles as supports.
#[derive(Clone, Debug)]
pub struct GravityCompensation {
    data: Data,
    feet: Vec<(FrameId, Vec3)>,
    /// Sole-centre Jacobians, 6 x nv column-major each.
    jac: Vec<f64>,
    /// Planned sole wrenches `[f, m]` per foot (world axes, at the sole centre).
    wrenches: Vec<f64>,
    g: Vec<f64>,
}

impl GravityCompensation {
    /// With every sole of `collision` as a support. `model` is the
    /// controller's (nominal) model.
    pub fn new(model: &Model, collision: &RobotCollision) -> Result<Self, SimError> {
        let names: Vec<&str> = collision.soles.iter().map(|s| s.name.as_str()).collect();
        Self::with_feet(model, collision, &names)
    }

    /// With the named soles as supports.
    pub fn with_feet(
        model: &Model,
        collision: &RobotCollision,
        feet: &[&str],
    ) -> Result<Self, SimError> {
        collision.validate(model)?;
        let mut out = Vec::new();
        for name in feet {
            let s = collision.sole(name).ok_or_else(|| SimError::UnknownLink {
                name: name.to_string(),
            })?;
            out.push((
                model.frame(&s.link).map_err(|_| SimError::UnknownLink {
                    name: s.link.clone(),
                })?,
                Vec3(s.center),
            ));
        }
        let nv = model.nv;
        Ok(GravityCompensation {
            data: Data::new(model),
            jac: vec![0.0; 6 * nv * out.len()],
            wrenches: vec![0.0; 6 * out.len()],
            feet: out,
            g: vec![0.0; nv],
        })
    }

    /// The sole wrenches planned by the last [`GravityCompensation::torques`]
    /// call: per foot `[fx, fy, fz, mx, my, mz]` at the sole centre, world axes.
    pub fn planned_wrenches(&self) -> &[f64] {
        &self.wrenches
    }

    /// Feed-forward torques of the actuated joints (`tau`: `nv - 6` for a
    /// floating base, `nv` otherwise) at configuration `q`. A fixed-base
    /// robot (or one without supports) gets plain gravity compensation.
    /// Does not allocate.
    pub fn torques(&mut self, model: &Model, q: &[f64], tau: &mut [f64]) {
        let nv = model.nv;
        let off = nv - model.n_actuated();
        assert_eq!(tau.len(), nv - off, "tau has the wrong size");
        let g = strata_model::gravity_torques(model, &mut self.data, q);
        self.g.copy_from_slice(g);
        tau.copy_from_slice(&self.g[off..]);
        self.wrenches.fill(0.0);
        if off == 0 || self.feet.is_empty() {
            return;
        }
        strata_model::compute_joint_jacobians(model, &mut self.data, q);
        strata_model::update_frame_placements(model, &mut self.data);
        let nf = self.feet.len();
        for (i, &(frame, centre)) in self.feet.iter().enumerate() {
            let jac = &mut self.jac[6 * nv * i..6 * nv * (i + 1)];
            let view = faer::MatMut::from_column_major_slice_mut(jac, 6, nv);
            strata_model::frame_jacobian(
                model,
                &self.data,
                frame,
                Reference::LocalWorldAligned,
                view,
            );
            // Move the reference point from the frame origin to the sole centre.
            let r = self.data.world_from_frame[frame.0]
                .rotation
                .mul_vec(&centre);
            for c in 0..nv {
                let col = &mut jac[6 * c..6 * c + 6];
                let w = Vec3::new(col[3], col[4], col[5]);
                let d = r.cross(&w);
                for k in 0..3 {
                    col[k] -= d.0[k];
                }
            }
        }
        // G = J_b^T J_b (6 x 6), y = G^-1 g_b, F = J_b y.
        let mut gm = [[0.0; 6]; 6];
        for i in 0..nf {
            let jac = &self.jac[6 * nv * i..6 * nv * (i + 1)];
            for a in 0..6 {
                for b in 0..6 {
                    let mut s = 0.0;
                    for r in 0..6 {
                        s += jac[6 * a + r] * jac[6 * b + r];
                    }
                    gm[a][b] += s;
                }
            }
        }
        let gb = [
            self.g[0], self.g[1], self.g[2], self.g[3], self.g[4], self.g[5],
        ];
        let Some(y) = dense::solve6(&gm, gb) else {
            return;
        };
        for i in 0..nf {
            let jac = &self.jac[6 * nv * i..6 * nv * (i + 1)];
            for r in 0..6 {
                let mut s = 0.0;
                for (b, yb) in y.iter().enumerate() {
                    s += jac[6 * b + r] * yb;
                }
                self.wrenches[6 * i + r] = s;
            }
            // tau -= J_j^T F_i
            for c in off..nv {
                let mut s = 0.0;
                for r in 0..6 {
                    s += jac[6 * c + r] * self.wrenches[6 * i + r];
                }
                tau[c - off] -= s;
            }
        }
    }
}

/// Gains of the stabilizing joint PD of [`StandingController`], as the
/// closed-loop frequency and damping ratio of every mode of the robot
/// standing on its soles: `tau_pd = M* (w^2 (q_ref - q) - 2 zeta w qd)` over
/// the actuated joints, with `M* = (Phi*)^+` the support-consistent
/// joint-space inertia at the reference posture (`Phi* = U N_s A^-1 N_s^T U^T`,
/// DESIGN.md §4). Weighting by the inertia makes light joints (fingers) and
/// slow whole-body sway equally damped, and keeps the explicit 1 kHz loop
/// stable (`w dt << 1` for every mode).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StandingGains {
    /// Frequency `w` (rad/s).
    pub frequency: f64,
    /// Damping ratio `zeta`.
    pub damping_ratio: f64,
}

impl Default for StandingGains {
    /// `w = 10 rad/s`, critically damped: far too weak to hold JVRC-1 up
    /// without the gravity compensation (it would sag ~0.1 rad); it removes
    /// the drift of the neutral equilibrium and resists pushes.
    fn default() -> Self {
        StandingGains {
            frequency: 10.0,
            damping_ratio: 1.0,
        }
    }
}

/// The support-consistent inverse inertia of the actuated joints,
/// `Phi* = U (A^-1 - A^-1 J^T (J A^-1 J^T)^-1 J A^-1) U^T` at `q` (`J` the
/// sole-centre Jacobians; DESIGN.md §4), `n x n` row-major with `n` the
/// number of actuated DoFs. Set-up code: allocates.
fn support_inverse_inertia(model: &Model, feet: &[(FrameId, Vec3)], q: &[f64]) -> Vec<f64> {
    let nv = model.nv;
    let off = nv - model.n_actuated();
    let na = nv - off;
    let mut data = Data::new(model);
    strata_model::crba(model, &mut data, q);
    strata_model::cholesky_decompose(model, &mut data);
    strata_model::mass_matrix_inverse(model, &mut data);
    let ainv = data.mass_matrix_inv.clone();
    let mut out = vec![0.0; na * na];
    for r in 0..na {
        for c in 0..na {
            out[r * na + c] = ainv[(off + r) + (off + c) * nv];
        }
    }
    let m = 6 * feet.len();
    if m == 0 || off == 0 {
        return out;
    }
    strata_model::compute_joint_jacobians(model, &mut data, q);
    strata_model::update_frame_placements(model, &mut data);
    // Rows of J (m x nv, row-major), at the sole centres.
    let mut j = vec![0.0; m * nv];
    let mut buf = vec![0.0; 6 * nv];
    for (i, &(frame, centre)) in feet.iter().enumerate() {
        strata_model::frame_jacobian(
            model,
            &data,
            frame,
            Reference::LocalWorldAligned,
            faer::MatMut::from_column_major_slice_mut(&mut buf, 6, nv),
        );
        let r = data.world_from_frame[frame.0].rotation.mul_vec(&centre);
        for c in 0..nv {
            let col = &buf[6 * c..6 * c + 6];
            let d = r.cross(&Vec3::new(col[3], col[4], col[5]));
            for k in 0..6 {
                j[(6 * i + k) * nv + c] = col[k] - if k < 3 { d.0[k] } else { 0.0 };
            }
        }
    }
    // Y = A^-1 J^T (nv x m), L = J Y (m x m), both row-major.
    let mut y = vec![0.0; nv * m];
    for a in 0..nv {
        for r in 0..m {
            y[a * m + r] = (0..nv).map(|c| ainv[a + c * nv] * j[r * nv + c]).sum();
        }
    }
    let mut l = vec![0.0; m * m];
    for r in 0..m {
        for s in 0..m {
            l[r * m + s] = (0..nv).map(|c| j[r * nv + c] * y[c * m + s]).sum();
        }
    }
    // Cholesky L = C C^T; Z = C^-1 Y_act^T; Phi* = A^-1_act - Z^T Z.
    dense::cholesky_clamped_in_place(&mut l, m);
    let mut z = vec![0.0; na * m];
    for a in 0..na {
        let zr = &mut z[a * m..(a + 1) * m];
        zr.copy_from_slice(&y[(off + a) * m..(off + a + 1) * m]);
        dense::forward_substitute(&l, m, zr);
    }
    for a in 0..na {
        for b in 0..na {
            let d: f64 = (0..m).map(|k| z[a * m + k] * z[b * m + k]).sum();
            out[a * na + b] -= d;
        }
    }
    out
}

/// Gravity compensation with the soles as supports plus a joint PD around a
/// reference posture: the standing controller of [`run_standing`].
#[derive(Clone, Debug)]
pub struct StandingController {
    /// The feed-forward.
    pub compensation: GravityCompensation,
    q_ref: Vec<f64>,
    /// `M*`, actuated x actuated, row-major.
    inertia: Vec<f64>,
    gains: StandingGains,
    feedforward: bool,
    /// Scratch: `w^2 (q_ref - q) - 2 zeta w qd`.
    err: Vec<f64>,
}

impl StandingController {
    /// Holds `q_ref` (nq) with `gains`, on every sole of `collision`.
    pub fn new(
        model: &Model,
        collision: &RobotCollision,
        q_ref: &[f64],
        gains: StandingGains,
    ) -> Result<Self, SimError> {
        if q_ref.len() != model.nq {
            return Err(SimError::WrongSize {
                what: "q_ref",
                got: q_ref.len(),
                expected: model.nq,
            });
        }
        if !(gains.frequency.is_finite()
            && gains.frequency >= 0.0
            && gains.damping_ratio.is_finite()
            && gains.damping_ratio >= 0.0)
        {
            return Err(SimError::InvalidConfig {
                field: "gains",
                reason: "must be finite and non-negative".into(),
            });
        }
        let compensation = GravityCompensation::new(model, collision)?;
        let na = model.n_actuated();
        let mut phi = support_inverse_inertia(model, &compensation.feet, q_ref);
        let (mut values, mut vectors) = (vec![0.0; na], vec![0.0; na * na]);
        dense::jacobi_eigen(na, &mut phi, &mut values, &mut vectors);
        // Pseudo-inverse: directions the supports lock (zero eigenvalues) get no gain.
        let top = values.iter().fold(0.0f64, |a, b| a.max(*b));
        let mut inertia = vec![0.0; na * na];
        for (i, &lam) in values.iter().enumerate() {
            if lam > 1e-9 * top {
                for r in 0..na {
                    let vr = vectors[r * na + i] / lam;
                    for c in 0..na {
                        inertia[r * na + c] += vr * vectors[c * na + i];
                    }
                }
            }
        }
        Ok(StandingController {
            compensation,
            q_ref: q_ref.to_vec(),
            inertia,
            gains,
            feedforward: true,
            err: vec![0.0; na],
        })
    }

    /// Turns the gravity compensation off (PD only), to show what it does.
    pub fn without_feedforward(mut self) -> Self {
        self.feedforward = false;
        self
    }

    /// The support-consistent joint-space inertia `M*` the PD is weighted
    /// with (actuated x actuated, row-major).
    pub fn inertia(&self) -> &[f64] {
        &self.inertia
    }

    /// Steps `sim` `steps` times under this controller, on its true state:
    /// loads the soles of a robot just put on the ground
    /// ([`Simulator::stand`]) so that it stands at rest, as a base
    /// estimator's start assumes. Allocates the torques once.
    pub fn hold(&mut self, sim: &mut Simulator, steps: usize) -> Result<(), StepError> {
        let model = sim.model().clone();
        let mut tau = vec![0.0; sim.n_actuated()];
        for _ in 0..steps {
            let state = sim.state();
            self.compute(&model, state.q, state.v, &mut tau);
            sim.step(&tau)?;
        }
        Ok(())
    }

    /// Torques of the actuated joints for the measured `q` (nq) and `v` (nv).
    /// Does not allocate.
    pub fn compute(&mut self, model: &Model, q: &[f64], v: &[f64], tau: &mut [f64]) {
        let na = model.n_actuated();
        let off = model.nv - na;
        let qoff = model.nq - na;
        if self.feedforward {
            self.compensation.torques(model, q, tau);
        } else {
            tau.fill(0.0);
        }
        let (w, z) = (self.gains.frequency, self.gains.damping_ratio);
        for k in 0..na {
            self.err[k] = w * w * (self.q_ref[qoff + k] - q[qoff + k]) - 2.0 * z * w * v[off + k];
        }
        for (k, t) in tau.iter_mut().enumerate() {
            let row = &self.inertia[k * na..(k + 1) * na];
            *t += row.iter().zip(&self.err).map(|(a, b)| a * b).sum::<f64>();
        }
    }
}

/// A push for [`run_standing`]: a wrench (world axes) at a link's origin
/// during `[start, start + duration)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// The URDF link pushed.
    pub link: String,
    /// Force (N, world).
    pub force: [f64; 3],
    /// Torque (N m, world).
    #[serde(default)]
    pub torque: [f64; 3],
    /// Start time (s).
    pub start: f64,
    /// Duration (s).
    pub duration: f64,
}

impl FromStr for PushSpec {
    type Err = SimError;
    /// `LINK:FX,FY,FZ@T` or `LINK:FX,FY,FZ@T+DURATION` (N, s; duration
    /// [`DEFAULT_PUSH_DURATION`] when omitted), e.g. `WAIST_R_S:40,0,0@1.0+0.2`.
    fn from_str(s: &str) -> Result<Self, SimError> {
        let bad = |reason| SimError::InvalidPush {
            text: s.to_string(),
            reason,
        };
        let (link, rest) = s
            .split_once(':')
            .ok_or_else(|| bad("expected LINK:FX,FY,FZ@T"))?;
        let (force, time) = rest
            .split_once('@')
            .ok_or_else(|| bad("expected @T after the force"))?;
        let mut f = [0.0f64; 3];
        let parts: Vec<&str> = force.split(',').collect();
        if parts.len() != 3 {
            return Err(bad("the force needs three components FX,FY,FZ"));
        }
        for (x, p) in f.iter_mut().zip(&parts) {
            *x = p
                .trim()
                .parse()
                .map_err(|_| bad("a force component is not a number"))?;
        }
        let (start, duration) = match time.split_once('+') {
            Some((t, d)) => (t, Some(d)),
            None => (time, None),
        };
        let start: f64 = start
            .trim()
            .parse()
            .map_err(|_| bad("the start time is not a number"))?;
        let duration: f64 = match duration {
            Some(d) => d
                .trim()
                .parse()
                .map_err(|_| bad("the duration is not a number"))?,
            None => DEFAULT_PUSH_DURATION,
        };
        if link.is_empty() {
            return Err(bad("empty link name"));
        }
        if !f.iter().all(|x| x.is_finite()) || !start.is_finite() || !duration.is_finite() {
            return Err(bad("non-finite number"));
        }
        if start < 0.0 || duration < 0.0 {
            return Err(bad("negative start time or duration"));
        }
        Ok(PushSpec {
            link: link.to_string(),
            force: f,
            torque: [0.0; 3],
            start,
            duration,
        })
    }
}

/// Options of [`run_standing`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StandingOptions {
    /// Simulated duration (s).
    pub seconds: f64,
    /// Pushes to apply.
    pub pushes: Vec<PushSpec>,
    /// Seed (overrides `config.seed`).
    pub seed: u64,
    /// Simulator configuration.
    pub config: SimConfig,
    /// The world (flat ground at 0 by default).
    pub world: World,
    /// Posture to stand in (nq; its base height is recomputed). Default: the
    /// collision description's standing posture (neutral when it has none).
    pub posture: Option<Vec<f64>>,
    /// PD gains of the standing controller.
    pub gains: StandingGains,
}

impl Default for StandingOptions {
    fn default() -> Self {
        StandingOptions {
            seconds: 5.0,
            pushes: Vec::new(),
            seed: 0,
            config: SimConfig::default(),
            world: World::default(),
            posture: None,
            gains: StandingGains::default(),
        }
    }
}

/// Force on one foot at the end of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FootForce {
    /// The sole's name.
    pub name: String,
    /// Force (N, world).
    pub force: [f64; 3],
}

/// What [`run_standing`] measured. Everything but `wall_seconds` and
/// `real_time_factor` is deterministic for given inputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StandingSummary {
    /// The robot's name.
    pub robot: String,
    /// Simulated time (s).
    pub sim_seconds: f64,
    /// Steps taken.
    pub steps: u64,
    /// Time step (s).
    pub dt: f64,
    /// Wall-clock time of the loop (s), controller included.
    pub wall_seconds: f64,
    /// `sim_seconds / wall_seconds`.
    pub real_time_factor: f64,
    /// Base height at the start (m; 0 for a fixed base).
    pub initial_base_height: f64,
    /// Base height at the end (m; 0 for a fixed base).
    pub final_base_height: f64,
    /// Largest drop of the base below its start height (m).
    pub max_sink: f64,
    /// Largest penetration of any contact (m).
    pub max_penetration: f64,
    /// Whether the robot fell: base below half its start height, or a link
    /// other than a foot touching the ground.
    pub fell: bool,
    /// When it fell (s).
    pub fell_at: Option<f64>,
    /// Pushes applied.
    pub pushes: usize,
    /// Steps in which some commanded torque was clamped.
    pub clamped_steps: u64,
    /// Mean Gauss–Seidel sweeps per step.
    pub mean_solver_iterations: f64,
    /// Most contacts in one step.
    pub max_contacts: usize,
    /// Weight of the plant (N).
    pub weight: f64,
    /// Foot forces at the end.
    pub final_foot_forces: Vec<FootForce>,
}

impl fmt::Display for StandingSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{}: {:.3} s simulated in {:.3} s (real-time factor {:.1}x), {} steps of {} ms",
            self.robot,
            self.sim_seconds,
            self.wall_seconds,
            self.real_time_factor,
            self.steps,
            self.dt * 1e3
        )?;
        writeln!(
            f,
            "  base height   {:.4} m -> {:.4} m (max sink {:.3} mm)",
            self.initial_base_height,
            self.final_base_height,
            self.max_sink * 1e3
        )?;
        writeln!(
            f,
            "  penetration   max {:.3} mm",
            self.max_penetration * 1e3
        )?;
        match self.fell_at {
            Some(t) if self.fell => writeln!(f, "  fell          YES, at {t:.3} s")?,
            _ => writeln!(f, "  fell          no")?,
        }
        let feet: Vec<String> = self
            .final_foot_forces
            .iter()
            .map(|ff| format!("{} {:.1} N", ff.name, ff.force[2]))
            .collect();
        writeln!(
            f,
            "  feet (fz)     {} (weight {:.1} N)",
            feet.join(", "),
            self.weight
        )?;
        write!(
            f,
            "  pushes {}, solver sweeps {:.1} per step, at most {} contacts, torques clamped in {} steps",
            self.pushes, self.mean_solver_iterations, self.max_contacts, self.clamped_steps
        )
    }
}

/// Simulates the robot standing on the ground under [`StandingController`]
/// (contact-consistent gravity compensation of the nominal `model`, which
/// also sees the configured noise and delay) for `options.seconds`, with the
/// given pushes, and summarizes what happened.
pub fn run_standing(
    model: &Model,
    collision: &RobotCollision,
    options: &StandingOptions,
) -> Result<StandingSummary, SimError> {
    if !(options.seconds.is_finite() && options.seconds >= 0.0) {
        return Err(SimError::InvalidConfig {
            field: "seconds",
            reason: "must be finite and non-negative".into(),
        });
    }
    let mut config = options.config.clone();
    config.seed = options.seed;
    let dt = config.dt;
    let mut sim = Simulator::new(model, collision, options.world.clone(), config)?;
    let posture = match &options.posture {
        Some(p) => p.clone(),
        None => collision.standing_configuration(model)?,
    };
    let q0 = sim.stand(&posture)?;
    // A fixed base has no height: 0, so it neither sinks nor falls by it.
    let floating = model.is_floating();
    let base_height = |q: &[f64]| if floating { q[2] } else { 0.0 };
    let z0 = base_height(&q0);
    for p in &options.pushes {
        sim.schedule_push(&p.link, p.force, p.torque, None, p.start, p.duration)?;
    }
    let mut ctrl = StandingController::new(model, collision, &q0, options.gains)?;
    let n_steps = (options.seconds / dt).round() as u64;
    let mut tau = vec![0.0; sim.n_actuated()];
    let (mut max_sink, mut max_pen, mut fell_at, mut clamped, mut sweeps, mut max_contacts) =
        (0.0f64, 0.0f64, None, 0u64, 0u64, 0usize);
    let started = std::time::Instant::now();
    for _ in 0..n_steps {
        {
            let s = sim.sensors();
            ctrl.compute(model, &s.q, &s.v, &mut tau);
        }
        let report = sim.step(&tau)?;
        let z = base_height(sim.q());
        max_sink = max_sink.max(z0 - z);
        let mut touched = false;
        for c in sim.contacts() {
            max_pen = max_pen.max(c.penetration());
            if c.against == Against::Ground
                && !matches!(c.geometry, Geometry::SoleCorner { .. })
                && c.distance <= 0.0
            {
                touched = true;
            }
        }
        if fell_at.is_none() && (touched || z < 0.5 * z0) {
            fell_at = Some(sim.time());
        }
        clamped += (report.clamped_torques > 0) as u64;
        sweeps += report.solver_iterations as u64;
        max_contacts = max_contacts.max(report.contacts);
    }
    let wall = started.elapsed().as_secs_f64();
    let sim_seconds = sim.time();
    let truth = sim.ground_truth();
    let final_foot_forces = sim
        .foot_names()
        .iter()
        .zip(&truth.feet)
        .map(|(name, w)| FootForce {
            name: name.clone(),
            force: w.force,
        })
        .collect();
    Ok(StandingSummary {
        robot: model.name.clone(),
        sim_seconds,
        steps: n_steps,
        dt,
        wall_seconds: wall,
        real_time_factor: if wall > 0.0 {
            sim_seconds / wall
        } else {
            f64::INFINITY
        },
        initial_base_height: z0,
        final_base_height: base_height(sim.q()),
        max_sink: max_sink.max(0.0),
        max_penetration: max_pen,
        fell: fell_at.is_some(),
        fell_at,
        pushes: options.pushes.len(),
        clamped_steps: clamped,
        mean_solver_iterations: if n_steps > 0 {
            sweeps as f64 / n_steps as f64
        } else {
            0.0
        },
        max_contacts,
        weight: sim.model().total_mass() * sim.model().gravity.norm(),
        final_foot_forces,
    })
}
