//! `strata model ...`: inspect a URDF model (`info`) and evaluate its
//! kinematics and dynamics on given states (`eval`).

mod eval;
mod info;

use clap::{Args, Subcommand};

use crate::error::CliError;

/// `strata model <COMMAND>`.
#[derive(Debug, Args)]
pub struct ModelArgs {
    #[command(subcommand)]
    command: ModelCommand,
}

#[derive(Debug, Subcommand)]
enum ModelCommand {
    /// Print the robot's name, sizes, mass, kinematic tree, degrees of freedom and frames.
    Info(info::InfoArgs),
    /// Evaluate mass matrix, dynamics terms, CoM and frame Jacobians on states read from JSON.
    Eval(eval::EvalArgs),
}

/// Runs a `model` subcommand.
pub fn run(args: ModelArgs) -> Result<(), CliError> {
    match args.command {
        ModelCommand::Info(a) => info::run(a),
        ModelCommand::Eval(a) => eval::run(a),
    }
}
