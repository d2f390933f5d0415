//! One module per command group; each has a clap `Args` type and
//! `pub fn run(args) -> Result<(), CliError>`.

pub mod bench;
pub mod deploy;
pub mod fuzz;
pub mod model;
pub mod net;
pub mod replay;
pub mod robot;
pub mod router;
pub mod scenario;
pub mod services;
pub mod sim;
pub mod simulator;
pub mod teleop;
pub mod view;
pub mod watch;

use std::path::{Path, PathBuf};

use clap::Args;
use strata_model::{Model, ModelBuilder};

use crate::error::CliError;

/// The model to load: `--urdf PATH [--floating]`.
#[derive(Debug, Clone, Args)]
pub struct UrdfArgs {
    /// The URDF file (plain URDF; expand xacro first).
    #[arg(long, value_name = "PATH")]
    pub urdf: PathBuf,
    /// Add a free-flyer (6-DoF floating base) joint above the root link.
    #[arg(long)]
    pub floating: bool,
}

impl UrdfArgs {
    /// Builds the model.
    pub fn load(&self) -> Result<Model, CliError> {
        load_model(&self.urdf, self.floating)
    }
}

/// Builds the model of the URDF at `path`, mimic joints as independent DoFs
/// (Pinocchio's default), gravity `[0, 0, -9.81]`.
pub fn load_model(path: &Path, floating: bool) -> Result<Model, CliError> {
    ModelBuilder::new()
        .floating(floating)
        .build_from_file(path)
        .map_err(|source| CliError::Urdf {
            path: path.to_path_buf(),
            source,
        })
}
