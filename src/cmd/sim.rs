//! `strata sim`: a headless simulation of a humanoid standing under
//! contact-consistent gravity compensation, with optional pushes, and a
//! summary (real-time factor, base height, sinking, penetration, fall).

use std::path::PathBuf;

use clap::Args;
use strata_model::robot::{self, urdf_path};
use strata_model::{RobotCollision, RobotLoadError};
use strata_sim::{PushSpec, StandingOptions, run_standing};

use crate::error::CliError;
use crate::output::{emit, to_json_line};
use crate::robots::RobotArgs;

/// `strata sim [--robot ID | --urdf PATH] --seconds S [--push LINK:FX,FY,FZ@T[+DURATION]] [--seed N] [--json]`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The robot's URDF (a floating base is added unless `robot.json` beside
    /// it says `{"base": "fixed"}`); its collision model is
    /// `collision.json` beside it, or the URDF's collision tags [default: the
    /// URDF of `--robot`].
    #[arg(long, value_name = "PATH", conflicts_with = "robot")]
    urdf: Option<PathBuf>,
    /// Which robot, and where its folder is (when `--urdf` is not given).
    #[command(flatten)]
    robot: RobotArgs,
    /// Simulated time (s).
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    seconds: f64,
    /// A push: a force (N, world axes) on a link at time T for DURATION s (default 0.1).
    #[arg(long, value_name = "LINK:FX,FY,FZ@T[+DURATION]")]
    push: Vec<String>,
    /// Seed of the sensor noise and of anything random.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `sim`.
pub fn run(args: SimArgs) -> Result<(), CliError> {
    if !args.seconds.is_finite() || args.seconds < 0.0 {
        return Err(CliError::Input(format!(
            "--seconds must be a non-negative number, got {}",
            args.seconds
        )));
    }
    let urdf = match args.urdf {
        Some(urdf) => urdf,
        None => {
            let found = args.robot.find()?;
            urdf_path(&found.dir, found.id.as_str())
        }
    };
    // Floating unless the robot folder's `robot.json` welds the base.
    let model = robot::load_model(&urdf).map_err(|e| match e {
        RobotLoadError::Model { path, source } => CliError::Urdf { path, source },
        e => CliError::Input(e.to_string()),
    })?;
    let collision = RobotCollision::for_urdf_file(&urdf)
        .map_err(|e| CliError::Input(format!("{}: collision model: {e}", urdf.display())))?;
    let pushes = args
        .push
        .iter()
        .map(|p| {
            p.parse::<PushSpec>()
                .map_err(|e| CliError::Input(format!("--push {p}: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let options = StandingOptions {
        seconds: args.seconds,
        pushes,
        seed: args.seed,
        ..StandingOptions::default()
    };
    let summary = run_standing(&model, &collision, &options)
        .map_err(|e| CliError::Input(format!("simulation: {e}")))?;
    let text = if args.json {
        to_json_line(&summary)
    } else {
        format!("{summary}\n")
    };
    emit(&text, None)
}
