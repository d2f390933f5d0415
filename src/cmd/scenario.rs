//! `strata scenario NAME`: a scripted scenario of the paper's behaviours on
//! the simulated humanoid, headless and faster than real time, with a
//! summary (text or `--json`) and a PNG plot.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::rc::Rc;

use clap::Args;
use strata_controller::{DirectRecorder, RecordConfig, RecordingMeta};
use strata_scenario::{CycleTap, Length, ScenarioInput, ScenarioOptions, TapCycle, TapStart};
use strata_schemas::keys::Id;

use crate::cmd::replay::GIT_REVISION;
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
    /// The controller balances on a base estimated from hardware-like
    /// sensors (noise, biases, a 2-step delay; `strata-estimate`), not on
    /// the simulator's; the summary adds the estimate's errors against the
    /// truth and checks them.
    #[arg(long)]
    pub estimate_base: bool,
    /// `stand` only: how long it stands before its push (default 10 s, 3 s
    /// with --short); with --estimate-base the estimate's drift over it.
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// A TrueType font for the plot's text (default: a system font if any).
    #[arg(long, value_name = "FILE")]
    pub font: Option<PathBuf>,
    /// The Rerun recording (`--rerun-save FILE.rrd`).
    #[command(flatten)]
    pub view: ViewArgs,
    /// Record the controller's side of the run to this MCAP file: the
    /// goals and obstacles it took, the state of every cycle and its
    /// outputs (`strata replay FILE` runs it again and compares).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
}

/// `--record`: the scenario's cycle tap, writing a direct recording.
struct Recording {
    path: PathBuf,
    config: RecordConfig,
    robot: Id,
    recorder: Option<DirectRecorder>,
    cycles: u64,
}

impl CycleTap for Recording {
    fn start(&mut self, start: &TapStart<'_>) -> Result<(), String> {
        self.config
            .options
            .insert("scenario".into(), start.scenario.to_string());
        self.config.behaviour_files = vec![strata_behaviours::behaviour_path(
            start.robot_dir,
            &start.behaviour.name,
        )];
        let meta = RecordingMeta::direct(
            &self.robot,
            start.robot_dir,
            start.behaviour,
            start.dt,
            &self.config,
        );
        let recorder = DirectRecorder::create(&self.path, &meta).map_err(|e| e.to_string())?;
        self.recorder = Some(recorder);
        Ok(())
    }

    fn cycle(&mut self, c: &TapCycle<'_>) {
        let Some(r) = &mut self.recorder else { return };
        for input in c.inputs {
            match input {
                ScenarioInput::Goal { primitive, goal } => r.goal(c.cycle, primitive, goal),
                ScenarioInput::Obstacles(shapes) => r.obstacles(c.cycle, shapes),
            }
        }
        r.cycle(c.cycle, c.stamp, c.q, c.v, c.controller);
        self.cycles = c.cycle + 1;
    }
}

/// Runs one scenario; exits 1 when its acceptance fails.
pub fn run(args: ScenarioArgs) -> Result<(), CliError> {
    if args.list {
        return emit(&(strata_scenario::list().join("\n") + "\n"), None);
    }
    let record = record_options(&args);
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
    options.estimate_base = args.estimate_base;
    if let Some(d) = args.duration {
        if name != "stand" {
            return Err(CliError::Input(format!(
                "--duration applies to scenario 'stand' only, not '{name}'"
            )));
        }
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Input(format!(
                "--duration must be a positive number of seconds, not {d}"
            )));
        }
        options.stand_duration = Some(d);
    }
    let recording = match &args.record {
        Some(path) => Some(Rc::new(RefCell::new(Recording {
            path: path.clone(),
            config: RecordConfig {
                path: path.clone(),
                behaviour_files: Vec::new(),
                options: record,
                git_revision: GIT_REVISION.to_string(),
            },
            robot: found.id.clone(),
            recorder: None,
            cycles: 0,
        }))),
        None => None,
    };
    if let Some(r) = &recording {
        options.tap = Some(r.clone());
    }
    let summary = with_recorder(&args.view, &found.dir, &mut options, |options| {
        strata_scenario::run(&name, options).map_err(|e| match e {
            strata_scenario::ScenarioError::UnknownScenario { .. } => {
                CliError::Input(e.to_string())
            }
            other => CliError::Service(other.to_string()),
        })
    })?;
    finish_recording(recording)?;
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

/// What a recording's metadata says of the run's options: the seed, the
/// length, and `estimate_base` when given.
fn record_options(args: &ScenarioArgs) -> BTreeMap<String, String> {
    let mut options = BTreeMap::from([
        ("seed".to_string(), args.seed.to_string()),
        (
            "length".to_string(),
            if args.short { "short" } else { "full" }.to_string(),
        ),
    ]);
    if args.estimate_base {
        options.insert("estimate_base".into(), "true".into());
    }
    options
}

/// Closes the recording, saying where it went (on stderr: stdout is the
/// summary's).
fn finish_recording(recording: Option<Rc<RefCell<Recording>>>) -> Result<(), CliError> {
    let Some(r) = recording else { return Ok(()) };
    let mut r = r.borrow_mut();
    let cycles = r.cycles;
    let path = r.path.display().to_string();
    if let Some(recorder) = r.recorder.take() {
        recorder
            .finish()
            .map_err(|e| CliError::Service(e.to_string()))?;
        eprintln!("recorded {cycles} cycles to {path} (strata replay {path} runs them again)");
    }
    Ok(())
}
