//! `strata fuzz`: structure-aware fuzzing of every decoder that takes
//! outside bytes (`strata_fuzz`: goals, gains, obstacles, behaviours,
//! robot states, commands, `collision.json`, URDF), each target for
//! `--minutes` or `--cases`, one after another for `all`.
//!
//! Prints progress on standard error every 10 s and a summary table on
//! standard output (target, cases, accepted, refused, failures, cases/s);
//! writes each kept failure under `--out` (default a new folder in the
//! temporary folder, printed), and each target's slowest case when it took
//! 100 ms or more (`<target>-slowest`: timing is not part of the oracle,
//! but a decoder that slow stalls the host); exits 1 on any failure.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;
use strata_fuzz::{Fuzzer, Input, Robot, Tally, Target};

use crate::error::CliError;
use crate::output::emit;
use crate::robots::RobotArgs;

/// How often progress is printed.
const PROGRESS_EVERY: Duration = Duration::from_secs(10);
/// A target's slowest case is written out when it took this long (a
/// decoder that holds the host this long stalls every other input).
const SLOW_CASE: Duration = Duration::from_millis(100);

/// `strata fuzz [--target NAME|all] [--minutes M | --cases N] [--seed S] [--out DIR]`.
#[derive(Debug, Args)]
pub struct FuzzArgs {
    #[command(flatten)]
    robot: RobotArgs,
    /// goal, gains, obstacles, behaviour, robot_state, command,
    /// collision_json, urdf, or all (one after another).
    #[arg(long, default_value = "all")]
    target: String,
    /// Run each target this long [default: 1].
    #[arg(long, value_name = "M", conflicts_with = "cases")]
    minutes: Option<f64>,
    /// Run each target this many cases.
    #[arg(long, value_name = "N")]
    cases: Option<u64>,
    /// The run's seed: the same seed replays the same cases.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
    /// Where failing inputs are written [default: a new folder in the temporary folder].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// When a target's run ends.
#[derive(Clone, Copy)]
enum Budget {
    Time(Duration),
    Cases(u64),
}

/// One target's result.
struct Row {
    target: Target,
    tally: Tally,
    seconds: f64,
    /// The longest case and its input.
    slowest: (Duration, Input),
}

/// Runs the command.
pub fn run(args: FuzzArgs) -> Result<(), CliError> {
    let targets = if args.target == "all" {
        Target::ALL.to_vec()
    } else {
        vec![
            args.target
                .parse::<Target>()
                .map_err(|e| CliError::Input(e.to_string()))?,
        ]
    };
    let budget = match (args.cases, args.minutes) {
        (Some(n), _) => Budget::Cases(n),
        (None, m) => {
            let m = m.unwrap_or(1.0);
            if !(m.is_finite() && m > 0.0) {
                return Err(CliError::Input(format!("--minutes {m}: must be > 0")));
            }
            Budget::Time(Duration::from_secs_f64(60.0 * m))
        }
    };
    let found = args.robot.find()?;
    let robot = Robot::load(&found.dir).map_err(|e| CliError::Input(e.to_string()))?;
    let out = args.out.clone().unwrap_or_else(|| {
        std::env::temp_dir().join(format!("strata-fuzz-{}-{}", std::process::id(), args.seed))
    });
    let mut rows = Vec::new();
    for target in targets {
        rows.push(fuzz(&robot, target, args.seed, budget));
    }
    let mut written = Vec::new();
    for row in &rows {
        for f in &row.tally.failures {
            let folder = f.write(&out).map_err(|e| CliError::WriteOutput {
                target: out.display().to_string(),
                message: e.to_string(),
            })?;
            written.push(format!("{}: {}", folder.display(), f.reason));
        }
    }
    for row in &rows {
        let (took, input) = &row.slowest;
        if *took >= SLOW_CASE {
            let path = out.join(format!("{}-slowest", row.target));
            std::fs::create_dir_all(&out)
                .and_then(|()| std::fs::write(&path, &input.bytes))
                .map_err(|e| CliError::WriteOutput {
                    target: path.display().to_string(),
                    message: e.to_string(),
                })?;
            written.push(format!(
                "{}: the slowest case ({:.0} ms)",
                path.display(),
                took.as_secs_f64() * 1e3
            ));
        }
    }
    emit(&summary(&rows, args.seed, &out, &written), None)?;
    let failed: u64 = rows.iter().map(|r| r.tally.failed).sum();
    if failed > 0 {
        // A failing fuzz run is a failed run, not bad input: exit 1.
        return Err(CliError::Service(format!(
            "{failed} fuzz case{} failed; inputs in {}",
            if failed == 1 { "" } else { "s" },
            out.display()
        )));
    }
    Ok(())
}

fn fuzz(robot: &Robot, target: Target, seed: u64, budget: Budget) -> Row {
    let mut fuzzer = Fuzzer::new(robot, target, seed);
    let start = Instant::now();
    let mut next_progress = start + PROGRESS_EVERY;
    let mut slowest = (
        Duration::ZERO,
        Input {
            primitive: None,
            bytes: Vec::new(),
        },
    );
    loop {
        let done = match budget {
            Budget::Cases(n) => fuzzer.tally().cases >= n,
            Budget::Time(d) => start.elapsed() >= d,
        };
        if done {
            break;
        }
        let case_start = Instant::now();
        fuzzer.step();
        let took = case_start.elapsed();
        if took > slowest.0 {
            slowest = (took, fuzzer.last_input().clone());
        }
        if Instant::now() >= next_progress {
            next_progress = Instant::now() + PROGRESS_EVERY;
            let t = fuzzer.tally();
            eprintln!(
                "{target}: {} cases, {} accepted, {} refused, {} failed ({:.0} cases/s)",
                t.cases,
                t.accepted,
                t.refused,
                t.failed,
                t.cases as f64 / start.elapsed().as_secs_f64()
            );
        }
    }
    Row {
        target,
        tally: fuzzer.tally().clone(),
        seconds: start.elapsed().as_secs_f64(),
        slowest,
    }
}

fn summary(rows: &[Row], seed: u64, out: &std::path::Path, written: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:>10} {:>10} {:>10} {:>9} {:>9} {:>12}",
        "target", "cases", "accepted", "refused", "failures", "cases/s", "slowest_ms"
    );
    for r in rows {
        let t = &r.tally;
        let _ = writeln!(
            s,
            "{:<15} {:>10} {:>10} {:>10} {:>9} {:>9.0} {:>12.1}",
            r.target.name(),
            t.cases,
            t.accepted,
            t.refused,
            t.failed,
            t.cases as f64 / r.seconds.max(1e-9),
            r.slowest.0.as_secs_f64() * 1e3
        );
    }
    let _ = writeln!(s, "seed {seed}; failing inputs go to {}", out.display());
    for w in written {
        let _ = writeln!(s, "  {w}");
    }
    s
}
