//! `strata scenario NAME`: a scripted scenario of the paper's behaviours on
//! the simulated humanoid, headless and faster than real time, with a
//! summary (text or `--json`) and a PNG plot.

use std::path::PathBuf;

use clap::Args;
use strata_scenario::{Length, ScenarioOptions};

use crate::cmd::view::{ViewArgs, with_recorder};
use crate::error::CliError;
use crate::output::{emit, to_json_line};
use crate::robots::RobotArgs;

/// `strata scenario reach --json`
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// The scenario (`--list` names them).
    #[arg(required_unless_present = "list")]
    pub name: Option<String>,
    /// List the scenarios and exit.
    #[arg(long)]
    pub list: bool,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Where `<name>.json` and `<name>.png` are written.
    #[arg(long, default_value = "scenario-output", value_name = "DIR")]
    pub out: PathBuf,
    /// Which robot, and where its folder is.
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Seed of the simulator's noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The short variant (the tests' length; same acceptance).
    #[arg(long)]
    pub short: bool,
    /// A TrueType font for the plot's text (default: a system font if any).
    #[arg(long, value_name = "FILE")]
    pub font: Option<PathBuf>,
    /// The Rerun recording (`--rerun-save FILE.rrd`).
    #[command(flatten)]
    pub view: ViewArgs,
}

/// Runs one scenario; exits 1 when its acceptance fails.
pub fn run(args: ScenarioArgs) -> Result<(), CliError> {
    if args.list {
        return emit(&(strata_scenario::list().join("\n") + "\n"), None);
    }
    let name = args.name.unwrap_or_default();
    let found = args.robot.find()?;
    let mut options = ScenarioOptions::new(found.robots_dir());
    options.robot = found.id.as_str().to_string();
    options.output_dir = Some(args.out.clone());
    options.seed = args.seed;
    options.font = args.font;
    if args.short {
        options.length = Length::Short;
    }
    let summary = with_recorder(&args.view, &found.dir, &mut options, |options| {
        strata_scenario::run(&name, options).map_err(|e| match e {
            strata_scenario::ScenarioError::UnknownScenario { .. } => {
                CliError::Input(e.to_string())
            }
            other => CliError::Service(other.to_string()),
        })
    })?;
    let text = if args.json {
        to_json_line(&summary)
    } else {
        format!("{summary}\n")
    };
    emit(&text, None)?;
    if summary.passed {
        Ok(())
    } else {
        Err(CliError::Service(format!(
            "scenario '{name}' did not pass its acceptance (see {})",
            args.out.display()
        )))
    }
}
