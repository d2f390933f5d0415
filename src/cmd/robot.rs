//! `strata robot import`: a URDF robot (and its meshes) to a robot folder
//! that every service and scenario runs (`strata_import`).

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, Subcommand};
use strata_import::{ImportError, ImportOptions};
use strata_model::PackagePath;

use crate::error::CliError;

/// `strata robot <COMMAND>`.
#[derive(Debug, Args)]
pub struct RobotCmdArgs {
    #[command(subcommand)]
    command: RobotCommand,
}

#[derive(Debug, Subcommand)]
enum RobotCommand {
    /// Import a URDF: derive capsules, soles, self-collision pairs, a
    /// standing posture and `stand`/`reach` behaviours into `<out>/<id>/`.
    Import(ImportArgs),
}

/// `strata robot import --urdf FILE [...]`.
#[derive(Debug, Args)]
pub struct ImportArgs {
    /// The URDF file (plain URDF; xacro output loads as it is).
    #[arg(long, value_name = "FILE")]
    urdf: PathBuf,
    /// The robot id (its folder name and the `<robot>` of the Zenoh keys);
    /// default the URDF file's name, lower-cased, other characters than
    /// `a-z`, `0-9` and `_` made `_`.
    #[arg(long)]
    id: Option<String>,
    /// The folder of robot folders to write `<id>/` into.
    #[arg(long, value_name = "DIR", default_value = "robots")]
    out: PathBuf,
    /// Weld the base to the world (an arm); implied when the URDF has no legs.
    #[arg(long)]
    fixed_base: bool,
    /// The foot links, left then right, when the legs are not found.
    #[arg(long, value_name = "L,R", value_parser = pair)]
    feet: Option<[String; 2]>,
    /// The hand links, left then right (the same link twice for one arm).
    #[arg(long, value_name = "L,R", value_parser = pair)]
    hands: Option<[String; 2]>,
    /// The head link.
    #[arg(long, value_name = "LINK")]
    head: Option<String>,
    /// A folder where `package://NAME/...` mesh names are found as
    /// `DIR/NAME/...` (repeatable; searched before `$STRATA_PACKAGE_PATH`
    /// and the layouts beside the URDF).
    #[arg(long = "package-path", value_name = "DIR")]
    package_path: Vec<PathBuf>,
}

/// `L,R`: two non-empty link names.
fn pair(text: &str) -> Result<[String; 2], String> {
    match text.split(',').collect::<Vec<_>>()[..] {
        [l, r] if !l.trim().is_empty() && !r.trim().is_empty() => {
            Ok([l.trim().to_string(), r.trim().to_string()])
        }
        _ => Err(format!(
            "expected two link names `LEFT,RIGHT`, got '{text}'"
        )),
    }
}

/// Runs a `robot` subcommand.
pub fn run(args: RobotCmdArgs) -> Result<(), CliError> {
    match args.command {
        RobotCommand::Import(a) => import(a),
    }
}

fn import(args: ImportArgs) -> Result<(), CliError> {
    let opts = ImportOptions {
        urdf: args.urdf,
        id: args.id,
        out: args.out,
        fixed_base: args.fixed_base,
        feet: args.feet,
        hands: args.hands,
        head: args.head,
        package_path: PackagePath::from_env(args.package_path),
    };
    let start = Instant::now();
    let report = strata_import::import(&opts).map_err(import_error)?;
    print!("{report}");
    println!("  imported in {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// A write failure is the machine's (exit 1); anything else is the input's
/// (exit 2).
fn import_error(e: ImportError) -> CliError {
    match e {
        ImportError::Write { path, source } => CliError::WriteOutput {
            target: path.display().to_string(),
            message: source.to_string(),
        },
        e => CliError::Input(e.to_string()),
    }
}
