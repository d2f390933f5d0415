//! `strata replay FILE.mcap`: runs a recorded controller again from its
//! recording (`--record`), with no clock and no network, and says whether
//! every output is bit for bit the recorded one; with `--rerun` or
//! `--rerun-save`, also plays the recording to the Rerun view.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;
use strata_controller::{ReplayReport, recording_meta};
use strata_schemas::keys::{self, Id};
use strata_schemas::{RobotStateMsg, from_json_slice};

use crate::cmd::net::{self, ZenohArgs};
use crate::cmd::view::{LiveView, ViewArgs};
use crate::error::CliError;
use crate::output::{emit, to_json_line};
use crate::robots::RobotArgs;

/// This build's git revision (`build.rs`).
pub const GIT_REVISION: &str = env!("STRATA_GIT_REVISION");

/// `strata replay run.mcap --json`
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Print the report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// A folder of robot folders to find the recorded robot in [default:
    /// the folder named in the recording if it is there, else the usual
    /// search (`$STRATA_ROBOTS`, `./robots`, ..., the shipped robots)].
    #[arg(long = "robots", value_name = "DIR")]
    pub robots: Vec<PathBuf>,
    /// Also play the recording to the Rerun view, at its own pace.
    #[command(flatten)]
    pub view: ViewArgs,
}

/// The report and how fast the replay ran.
#[derive(Serialize)]
struct Replayed {
    #[serde(flatten)]
    report: ReplayReport,
    /// Cycles replayed per second of wall-clock time.
    cycles_per_second: f64,
}

/// Replays; exits 1 when an output differs.
pub fn run(args: ReplayArgs) -> Result<(), CliError> {
    let input = |e: strata_controller::ReplayError| CliError::Input(e.to_string());
    let meta = recording_meta(&args.file).map_err(input)?;
    let recorded_dir = PathBuf::from(&meta.robot_dir);
    let robot_dir = if args.robots.is_empty() && recorded_dir.is_dir() {
        recorded_dir
    } else {
        RobotArgs {
            robot: meta.robot.clone(),
            robots: args.robots.clone(),
        }
        .find()?
        .dir
    };
    let start = Instant::now();
    let report =
        strata_controller::replay(&args.file, Some(&robot_dir), GIT_REVISION).map_err(input)?;
    let seconds = start.elapsed().as_secs_f64();
    let identical = report.identical;
    let replayed = Replayed {
        cycles_per_second: report.cycles as f64 / seconds.max(1e-9),
        report,
    };
    if args.json {
        emit(&to_json_line(&replayed), None)?;
    } else {
        for w in &replayed.report.warnings {
            eprintln!("warning: {w}");
        }
        emit(&summary(&replayed, &meta.robot), None)?;
    }
    if args.view.rerun || args.view.rerun_save.is_some() {
        let robot = net::robot_id(&meta.robot)?;
        show(&args, &robot, &robot_dir)?;
    }
    if identical {
        Ok(())
    } else {
        Err(CliError::Service(
            "the replay differs from the recording".into(),
        ))
    }
}

/// Plays the recording to the Rerun view at its own pace (log time): the
/// robot states to the view, every other message onto a Zenoh session of
/// its own on loopback, where the view reads them as it reads a live
/// controller's.
fn show(args: &ReplayArgs, robot: &Id, robot_dir: &Path) -> Result<(), CliError> {
    let bytes = std::fs::read(&args.file).map_err(|e| CliError::ReadInput {
        path: args.file.clone(),
        message: e.to_string(),
    })?;
    let bad = |e: mcap::McapError| CliError::Input(format!("{}: {e}", args.file.display()));
    net::block_on(async {
        let zenoh = ZenohArgs {
            listen: Vec::new(),
            connect: Vec::new(),
            config: None,
        };
        let session = zenoh.open(&[net::ANY_PORT], &[]).await?;
        let view = LiveView::start(&args.view, &session, robot, robot_dir).await?;
        let state_key = keys::state(robot);
        let start = Instant::now();
        for m in mcap::MessageStream::new(&bytes).map_err(bad)? {
            let m = m.map_err(bad)?;
            if let Some(wait) = Duration::from_nanos(m.log_time).checked_sub(start.elapsed()) {
                tokio::time::sleep(wait).await;
            }
            if m.channel.topic == state_key {
                view.robot_state(from_json_slice::<RobotStateMsg>(&m.data).ok());
            } else {
                let _ = session
                    .put(m.channel.topic.as_str(), m.data.into_owned())
                    .await;
            }
        }
        view.shutdown().await;
        Ok(())
    })
}

fn summary(r: &Replayed, robot: &str) -> String {
    let rep = &r.report;
    let mut text = format!(
        "replayed {} cycles of '{robot}' ({:.0} cycles/s), {} messages compared: ",
        rep.cycles, r.cycles_per_second, rep.compared
    );
    match &rep.first_divergence {
        None => text.push_str("identical, bit for bit\n"),
        Some(d) => text.push_str(&format!(
            "DIFFERENT from cycle {} on {} at '{}': recorded {}, replayed {} (largest torque difference {:.3e} N m)\n",
            d.cycle, d.channel, d.field, d.recorded, d.replayed, rep.max_abs_torque_difference
        )),
    }
    text
}
