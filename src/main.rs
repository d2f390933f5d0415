//! `strata`: the command-line front end of the Strata whole-body controller.
//!
//! Thin by design: argument parsing (clap derive) and input/output live here,
//! every computation lives in the library crates. One module per command
//! group under `cmd/`, each exposing `pub fn run(args) -> Result<(), CliError>`.
//!
//! Adding a command group (`sim`, `up`, `controller`, ...):
//! 1. write `src/cmd/<group>.rs` with a clap `Args` struct and `run`;
//! 2. add `pub mod <group>;` to `src/cmd/mod.rs`;
//! 3. add a variant to [`Command`] and one arm to [`run`].
//!
//! Exit codes: 0 success, 2 bad input (bad file, bad JSON, unknown names,
//! bad arguments — clap uses 2 as well), 1 any other failure.

mod cmd;
mod error;
mod json;
mod output;
mod robots;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::error::CliError;

/// Strata: prioritized whole-body control for humanoids.
#[derive(Debug, Parser)]
#[command(name = "strata", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// One variant per command group.
#[derive(Debug, Subcommand)]
enum Command {
    /// Run the simulated robot, its controller and the supervisor in one process.
    Up(cmd::services::UpCmd),
    /// Run the control service (in-process simulated robot, or an external robot).
    Controller(cmd::services::ControllerCmd),
    /// Run the HTTP supervisor (behaviours, policies) for the controllers on Zenoh.
    Supervisor(cmd::services::SupervisorCmd),
    /// Run a scripted scenario on the simulated robot and summarize it.
    Scenario(cmd::scenario::ScenarioArgs),
    /// Inspect a URDF model and evaluate its kinematics and dynamics.
    Model(cmd::model::ModelArgs),
    /// Import a URDF robot into a robot folder every command runs.
    Robot(cmd::robot::RobotCmdArgs),
    /// Time the kinematics and dynamics kernels on a model.
    Bench(cmd::bench::BenchArgs),
    /// Fuzz every decoder that takes outside bytes; report cases and failures.
    Fuzz(cmd::fuzz::FuzzArgs),
    /// Simulate a humanoid standing (gravity compensation), with pushes.
    Sim(cmd::sim::SimArgs),
    /// Run the simulated robot as a Zenoh node (the robot protocol).
    Simulator(cmd::simulator::SimulatorArgs),
    /// Send hand targets to a primitive over Zenoh (keyboard or script).
    Teleop(cmd::teleop::TeleopArgs),
    /// Print live events, feasibility flags and margins from Zenoh.
    Watch(cmd::watch::WatchArgs),
    /// Write a deployment across hosts: certificates, router and role configurations.
    Deploy(cmd::deploy::DeployArgs),
    /// Run a Zenoh router from a configuration file (e.g. a deployment's router.json5).
    Router(cmd::router::RouterArgs),
    /// Run a recorded controller again (`--record FILE.mcap`) and compare every output.
    Replay(cmd::replay::ReplayArgs),
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Up(args) => cmd::services::run_up(args),
        Command::Controller(args) => cmd::services::run_controller(args),
        Command::Supervisor(args) => cmd::services::run_supervisor(args),
        Command::Scenario(args) => cmd::scenario::run(args),
        Command::Model(args) => cmd::model::run(args),
        Command::Robot(args) => cmd::robot::run(args),
        Command::Bench(args) => cmd::bench::run(args),
        Command::Fuzz(args) => cmd::fuzz::run(args),
        Command::Sim(args) => cmd::sim::run(args),
        Command::Simulator(args) => cmd::simulator::run(args),
        Command::Teleop(args) => cmd::teleop::run(args),
        Command::Watch(args) => cmd::watch::run(args),
        Command::Deploy(args) => cmd::deploy::run(args),
        Command::Router(args) => cmd::router::run(args),
        Command::Replay(args) => cmd::replay::run(args),
    }
}

/// What is logged on standard error unless `RUST_LOG` says otherwise: the
/// warnings and errors of Strata's services (a control loop that died and
/// why, a policy event that could not be published, a dropped sample) and
/// Zenoh's errors.
const DEFAULT_LOG: &str = "error,strata=warn,strata_controller=warn,strata_supervisor=warn,\
                           strata_simulator=warn,strata_viz=warn,strata_deploy=warn";

/// Logs to standard error, filtered by `RUST_LOG` or [`DEFAULT_LOG`],
/// coloured on a terminal only.
fn init_logging() {
    use std::io::IsTerminal;
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(DEFAULT_LOG));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
