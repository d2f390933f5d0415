//! `strata bench`: times the kinematics and dynamics kernels in-process on
//! one model, as a quick check on a given machine (the criterion benches in
//! `crates/model/benches` are the reference measurements).
//!
//! Method: a pool of [`POOL_SIZE`] random states (seeded [`SplitMix64`], so
//! every run times the same states); for each kernel a warm-up that also
//! sizes a batch to about [`Plan::batch`] of work, then `--samples` timed
//! batches cycling through the pool. Each batch gives one time per call
//! (batch time / calls); the report is the median and the 99th percentile of
//! those. Batching keeps `Instant::now` (tens of ns) out of sub-microsecond
//! kernels.
//!
//! `--cycle` also times the reference control cycle of
//! `strata_testkit::reference` (two feet, joint limits live on three joints,
//! an obstacle, CoM, right-hand 6D, head orientation, whole-body posture) on
//! that humanoid, with the collision model `collision.json` beside the URDF,
//! and adds `"control_cycle": {"median_ns", "p99_ns", "breakdown": {..}}` to
//! the report. The total is timed with `Controller::update` as above. The
//! breakdown comes from a second, probed run (`Controller::update_probed`
//! with a probe that reads `Instant::now` at each stage change, about a
//! dozen per cycle, and adds the time since the previous change to the stage
//! left): per batch, each stage's time per cycle, then the median and p99 of
//! those over the batches, for
//! - `dynamics`: the model update (one fused pass, CRBA, factorization,
//!   `b + g`, drifts, CoM);
//! - `projections`: primitive rows, whitening, projections, level solves,
//!   postures, inverse dynamics;
//! - `feasibility`: the feasibility monitor and the eigen-decompositions
//!   (per-primitive margins, filtered level solves, rows in transit);
//! - `support_forces`: least-torque support forces and contact inequalities;
//!
//! and `hierarchy`, the total minus `dynamics` (difference of medians). The
//! probed parts include the timer reads, so they add up to a little more
//! than the total.

use std::fmt::Write as _;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;
use strata_control::{CyclePhase, CycleProbe};
use strata_model::{
    Data, Model, SplitMix64, aba, com_jacobian, compute_joint_jacobians, crba, forward_kinematics,
    random_configuration, rnea,
};

use crate::cmd::load_model;
use crate::error::CliError;
use crate::json::OrderedMap;
use crate::output::{emit, to_json_line};

/// The model timed when `--urdf` is omitted (with a floating base),
/// relative to the current directory.
pub const DEFAULT_URDF: &str = "robots/jvrc1/jvrc1.urdf";

/// Number of random states the kernels cycle through.
pub const POOL_SIZE: usize = 256;

/// Seed of the state pool.
const SEED: u64 = 0x5354_5241_5441; // "STRATA"

/// `strata bench [--urdf PATH] [--floating] [--json] [--samples N]`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The URDF to time [default: robots/jvrc1/jvrc1.urdf with a floating base].
    #[arg(long, value_name = "PATH")]
    urdf: Option<PathBuf>,
    /// Add a floating base (implied when --urdf is omitted).
    #[arg(long)]
    floating: bool,
    /// Print JSON: `{"nv": N, "kernels": {"<name>": {"median_ns": .., "p99_ns": ..}, ..}}`.
    #[arg(long)]
    json: bool,
    /// Also time the reference control cycle (needs `collision.json` beside the URDF).
    #[arg(long)]
    cycle: bool,
    /// Timed batches per kernel.
    #[arg(long, value_name = "N", default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..))]
    samples: u32,
}

/// Runs `bench`.
pub fn run(args: BenchArgs) -> Result<(), CliError> {
    let (path, floating) = match &args.urdf {
        Some(p) => (p.clone(), args.floating),
        None => (default_urdf()?, true),
    };
    let model = load_model(&path, floating)?;
    let plan = Plan {
        samples: args.samples as usize,
        ..Plan::default()
    };
    let mut report = bench_kernels(&model, &plan);
    if args.cycle {
        report.control_cycle = Some(bench_cycle(model.clone(), &path, &plan)?);
    }
    let text = if args.json {
        to_json_line(&report)
    } else {
        render_text(&model, &path, &plan, &report)
    };
    emit(&text, None)
}

fn default_urdf() -> Result<PathBuf, CliError> {
    let p = Path::new(DEFAULT_URDF);
    if p.is_file() {
        Ok(p.to_path_buf())
    } else {
        let cwd = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("?"));
        Err(CliError::DefaultUrdfMissing {
            default: p.to_path_buf(),
            cwd,
        })
    }
}

// ---------------------------------------------------------------- timing

/// How to time one thing.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Untimed calls before timing; also sizes the batch.
    pub warmup: Duration,
    /// Target duration of one timed batch.
    pub batch: Duration,
    /// Number of timed batches.
    pub samples: usize,
}

impl Default for Plan {
    /// About 0.2 s per kernel.
    fn default() -> Self {
        Plan {
            warmup: Duration::from_millis(100),
            batch: Duration::from_micros(100),
            samples: 1000,
        }
    }
}

/// Per-call time of one timed thing, in nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// Median over the batches.
    pub median_ns: f64,
    /// 99th percentile over the batches.
    pub p99_ns: f64,
}

/// A [`Timing`] and the batch length it was measured with.
#[derive(Debug, Clone, Copy)]
pub struct Measured {
    /// The timing.
    pub timing: Timing,
    /// Calls per timed batch.
    pub calls_per_batch: usize,
}

/// Times `call(i)`, `i` counting calls from 0 (index a state pool with
/// `i % len`), following `plan`.
pub fn time_per_call(plan: &Plan, mut call: impl FnMut(usize)) -> Measured {
    let mut i = 0;
    let start = Instant::now();
    while i == 0 || start.elapsed() < plan.warmup {
        call(i);
        i += 1;
    }
    let per_call = start.elapsed().as_secs_f64() / i as f64;
    let calls_per_batch =
        ((plan.batch.as_secs_f64() / per_call.max(1e-12)).round() as usize).clamp(1, 1 << 24);

    let mut ns_per_call = Vec::with_capacity(plan.samples);
    for _ in 0..plan.samples.max(1) {
        let t0 = Instant::now();
        for _ in 0..calls_per_batch {
            call(i);
            i += 1;
        }
        ns_per_call.push(t0.elapsed().as_nanos() as f64 / calls_per_batch as f64);
    }
    ns_per_call.sort_by(f64::total_cmp);
    let timing = Timing {
        median_ns: percentile(&ns_per_call, 0.5),
        p99_ns: percentile(&ns_per_call, 0.99),
    };
    Measured {
        timing,
        calls_per_batch,
    }
}

/// The stages of the cycle breakdown, in report order, with their names.
const PHASES: [(CyclePhase, &str); 4] = [
    (CyclePhase::Dynamics, "dynamics"),
    (CyclePhase::Projections, "projections"),
    (CyclePhase::Feasibility, "feasibility"),
    (CyclePhase::SupportForces, "support_forces"),
];

/// A [`CycleProbe`] that adds the time between stage changes to the stage
/// being left.
struct PhaseClock {
    phase: usize,
    since: Instant,
    spent: [Duration; PHASES.len()],
}

impl PhaseClock {
    fn new() -> Self {
        PhaseClock {
            phase: 0,
            since: Instant::now(),
            spent: [Duration::ZERO; PHASES.len()],
        }
    }

    /// Adds the time since the last change to the current stage.
    fn settle(&mut self) {
        let now = Instant::now();
        self.spent[self.phase] += now - self.since;
        self.since = now;
    }
}

impl CycleProbe for PhaseClock {
    fn enter(&mut self, phase: CyclePhase) {
        self.settle();
        self.phase = PHASES.iter().position(|(p, _)| *p == phase).unwrap_or(0);
    }
}

/// Times the stages of `cycle(i, probe)` (one probed cycle) following
/// `plan`, with `calls_per_batch` cycles a batch: per stage of [`PHASES`],
/// the median and p99 over the batches of its time per cycle.
fn time_phases(
    plan: &Plan,
    calls_per_batch: usize,
    mut cycle: impl FnMut(usize, &mut PhaseClock),
) -> [Timing; PHASES.len()] {
    let mut clock = PhaseClock::new();
    let mut i = 0;
    let start = Instant::now();
    while i == 0 || start.elapsed() < plan.warmup {
        cycle(i, &mut clock);
        i += 1;
    }
    let samples = plan.samples.max(1);
    let mut per_phase: [Vec<f64>; PHASES.len()] =
        core::array::from_fn(|_| Vec::with_capacity(samples));
    for _ in 0..samples {
        clock.spent = [Duration::ZERO; PHASES.len()];
        for _ in 0..calls_per_batch {
            clock.phase = 0;
            clock.since = Instant::now();
            cycle(i, &mut clock);
            clock.settle();
            i += 1;
        }
        for (v, t) in per_phase.iter_mut().zip(&clock.spent) {
            v.push(t.as_nanos() as f64 / calls_per_batch as f64);
        }
    }
    per_phase.map(|mut v| {
        v.sort_by(f64::total_cmp);
        Timing {
            median_ns: percentile(&v, 0.5),
            p99_ns: percentile(&v, 0.99),
        }
    })
}

/// Linear interpolation between the closest ranks of a sorted, non-empty slice.
fn percentile(sorted: &[f64], p: f64) -> f64 {
    let pos = p * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

// ---------------------------------------------------------------- kernels

/// One random state: `q` (nq); `v`, `a`, `tau` (nv).
pub struct State {
    /// Configuration.
    pub q: Vec<f64>,
    /// Velocity.
    pub v: Vec<f64>,
    /// Acceleration.
    pub a: Vec<f64>,
    /// Generalized force.
    pub tau: Vec<f64>,
}

/// `n` random states: `q` from [`random_configuration`], `v`, `a` and `tau`
/// uniform in `[-1, 1)`.
pub fn random_states(model: &Model, n: usize, seed: u64) -> Vec<State> {
    let mut rng = SplitMix64(seed);
    let vector = |rng: &mut SplitMix64| {
        (0..model.nv)
            .map(|_| rng.range(-1.0, 1.0))
            .collect::<Vec<_>>()
    };
    (0..n)
        .map(|_| {
            let q = random_configuration(model, &mut || rng.uniform());
            State {
                q,
                v: vector(&mut rng),
                a: vector(&mut rng),
                tau: vector(&mut rng),
            }
        })
        .collect()
}

/// A timed kernel: its report name and one call on one state.
pub struct Kernel {
    /// Name in the report (the JSON key).
    pub name: &'static str,
    /// One call.
    pub call: fn(&Model, &mut Data, &State),
}

/// Every kernel, in report order.
pub const KERNELS: [Kernel; 6] = [
    Kernel {
        name: "forward_kinematics",
        call: |m, d, s| forward_kinematics(m, d, &s.q),
    },
    // FK plus the world motion axis of every joint (Pinocchio's computeJointJacobians).
    Kernel {
        name: "jacobians",
        call: |m, d, s| compute_joint_jacobians(m, d, &s.q),
    },
    Kernel {
        name: "crba",
        call: |m, d, s| crba(m, d, &s.q),
    },
    Kernel {
        name: "rnea",
        call: |m, d, s| {
            rnea(m, d, &s.q, &s.v, &s.a);
        },
    },
    Kernel {
        name: "forward_dynamics",
        call: |m, d, s| {
            aba(m, d, &s.q, &s.v, &s.tau);
        },
    },
    // The centre of mass and its Jacobian.
    Kernel {
        name: "com_jacobian",
        call: |m, d, s| com_jacobian(m, d, &s.q),
    },
];

/// The result of `strata bench` (`--json` prints it as is).
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// Degrees of freedom of the model.
    pub nv: usize,
    /// Per kernel, in [`KERNELS`] order.
    pub kernels: OrderedMap<&'static str, Timing>,
    /// Calls per batch of each kernel (text report only).
    #[serde(skip)]
    pub calls_per_batch: Vec<usize>,
    /// The reference control cycle, with `--cycle`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_cycle: Option<CycleTiming>,
}

/// Timing of the reference control cycle and its parts.
#[derive(Debug, Serialize)]
pub struct CycleTiming {
    /// The whole cycle.
    #[serde(flatten)]
    pub total: Timing,
    /// `dynamics`, `projections`, `feasibility`, `support_forces` (probed
    /// run) and `hierarchy` (the total minus `dynamics`); see the module doc.
    pub breakdown: OrderedMap<&'static str, Timing>,
}

/// Times the reference control cycle on `model` (a humanoid with the
/// reference primitive set and a `collision.json` beside its URDF).
pub fn bench_cycle(model: Model, urdf: &Path, plan: &Plan) -> Result<CycleTiming, CliError> {
    let collision_path = urdf.with_file_name("collision.json");
    let collision = strata_model::RobotCollision::from_json_file(&collision_path)
        .map_err(|e| CliError::Input(format!("{}: {e}", collision_path.display())))?;
    if !model.is_floating() {
        return Err(CliError::Input(
            "--cycle needs a floating-base humanoid (add --floating)".into(),
        ));
    }
    let model = std::sync::Arc::new(model);
    let mut ctrl = strata_control::Controller::new(
        model.clone(),
        Some(&collision),
        &strata_testkit::reference::hierarchy(),
    )
    .map_err(|e| {
        CliError::Input(format!(
            "the reference hierarchy does not fit this robot: {e}"
        ))
    })?;
    let states = strata_testkit::reference::states(&model, &collision);
    ctrl.set_obstacles(
        &[strata_testkit::reference::obstacle(&model, &states[0].0)],
        &[],
    )
    .map_err(|e| CliError::Input(e.to_string()))?;
    let mut failure = None;
    let total = time_per_call(plan, |i| {
        let (q, v) = &states[i % states.len()];
        if let Err(e) = ctrl.update(black_box(q), black_box(v), 0.001) {
            failure = Some(e);
        }
    });
    if let Some(e) = failure {
        return Err(CliError::Input(format!("the reference cycle failed: {e}")));
    }
    let parts = time_phases(plan, total.calls_per_batch, |i, clock| {
        let (q, v) = &states[i % states.len()];
        if let Err(e) = ctrl.update_probed(black_box(q), black_box(v), 0.001, clock) {
            failure = Some(e);
        }
    });
    if let Some(e) = failure {
        return Err(CliError::Input(format!("the reference cycle failed: {e}")));
    }
    let mut breakdown = OrderedMap::default();
    for ((_, name), t) in PHASES.iter().zip(parts) {
        breakdown.push(*name, t);
    }
    let dynamics = parts[0];
    breakdown.push(
        "hierarchy",
        Timing {
            median_ns: (total.timing.median_ns - dynamics.median_ns).max(0.0),
            p99_ns: (total.timing.p99_ns - dynamics.p99_ns).max(0.0),
        },
    );
    Ok(CycleTiming {
        total: total.timing,
        breakdown,
    })
}

/// Times every kernel of [`KERNELS`] on `model`.
pub fn bench_kernels(model: &Model, plan: &Plan) -> BenchReport {
    let pool = random_states(model, POOL_SIZE, SEED);
    let mut data = Data::new(model);
    let mut report = BenchReport {
        nv: model.nv,
        kernels: OrderedMap::default(),
        calls_per_batch: Vec::new(),
        control_cycle: None,
    };
    for k in &KERNELS {
        let m = time_per_call(plan, |i| {
            (k.call)(model, &mut data, black_box(&pool[i % pool.len()]));
            black_box(&data);
        });
        report.kernels.push(k.name, m.timing);
        report.calls_per_batch.push(m.calls_per_batch);
    }
    report
}

fn render_text(model: &Model, path: &Path, plan: &Plan, report: &BenchReport) -> String {
    let mut s = String::new();
    let base = if model.is_floating() {
        "floating base"
    } else {
        "fixed base"
    };
    // Writing into a String cannot fail.
    let _ = writeln!(
        s,
        "{} ({}): {base}, nq {}, nv {}",
        model.name,
        path.display(),
        model.nq,
        model.nv
    );
    let _ = writeln!(
        s,
        "{POOL_SIZE} random states; per kernel {} ms warm-up, then {} batches of ~{} us; ns per call",
        plan.warmup.as_millis(),
        plan.samples,
        plan.batch.as_micros()
    );
    let _ = writeln!(
        s,
        "{:<20} {:>12} {:>12} {:>12}",
        "kernel", "median ns", "p99 ns", "calls/batch"
    );
    for ((name, t), calls) in report.kernels.0.iter().zip(&report.calls_per_batch) {
        let _ = writeln!(
            s,
            "{name:<20} {:>12.1} {:>12.1} {calls:>12}",
            t.median_ns, t.p99_ns
        );
    }
    if let Some(c) = &report.control_cycle {
        let _ = writeln!(
            s,
            "{:<20} {:>12.1} {:>12.1}",
            "control_cycle", c.total.median_ns, c.total.p99_ns
        );
        for (name, t) in &c.breakdown.0 {
            let _ = writeln!(s, "  {name:<18} {:>12.1} {:>12.1}", t.median_ns, t.p99_ns);
        }
    }
    s
}
