//! The CLI's error type: every failure a command can report, each message
//! naming the file, field or name at fault.

use std::path::PathBuf;

use strata_model::ModelError;
use thiserror::Error;

/// A failure of a `strata` command. `main` prints it as `error: <message>`
/// and exits with [`CliError::exit_code`].
#[derive(Debug, Error)]
pub enum CliError {
    /// The URDF could not be read or built into a model.
    #[error("{}", urdf_message(path, source))]
    Urdf {
        /// The path given.
        path: PathBuf,
        /// What the model builder said.
        source: ModelError,
    },
    /// `--urdf` was omitted and the default model is not where it should be.
    #[error(
        "no --urdf given and the default model {} is not found under the current directory ({}); \
         run from the repository root or pass --urdf PATH",
        default.display(),
        cwd.display()
    )]
    DefaultUrdfMissing {
        /// The default path, relative to the current directory.
        default: PathBuf,
        /// The current directory.
        cwd: PathBuf,
    },
    /// An input file could not be read.
    #[error("cannot read {}: {message}", path.display())]
    ReadInput {
        /// The path given.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// An input file is not valid JSON, or does not have the expected shape
    /// (unknown field, wrong type, wrong array length, number out of range).
    #[error("{}: {}: {message}", path.display(), at_field(field))]
    InvalidJson {
        /// The input file.
        path: PathBuf,
        /// Where in the document, e.g. `samples[2].base.position` (empty for the root).
        field: String,
        /// The parser's message.
        message: String,
    },
    /// A value parsed but is not acceptable (non-finite, non-unit
    /// quaternion, a base for a fixed-base model).
    #[error("{}: {field}: {message}", path.display())]
    InvalidValue {
        /// The input file.
        path: PathBuf,
        /// Where in the document, e.g. `samples[0].base.orientation_xyzw`.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Joint names in the input that are not degrees of freedom of the model.
    #[error(
        "{}: unknown joint name{} {} (not degrees of freedom of '{robot}'; `strata model info` lists them)",
        path.display(),
        if names.len() == 1 { "" } else { "s" },
        names.join(", ")
    )]
    UnknownJoints {
        /// The input file.
        path: PathBuf,
        /// The robot's name.
        robot: String,
        /// Every unknown name, quoted, with the samples it appears in.
        names: Vec<String>,
    },
    /// A computed result is not finite (inputs too large for the model).
    #[error("samples[{sample}]: the result is not finite ({what}); are the inputs far too large?")]
    NonFiniteResult {
        /// The sample index.
        sample: usize,
        /// Which output.
        what: &'static str,
    },
    /// A command's input is unusable for a reason the message states (a
    /// missing collision model, a hierarchy that does not fit the robot).
    #[error("{0}")]
    Input(String),
    /// `--robot ID` is in none of the folders searched.
    #[error(
        "unknown robot '{id}': no {id}/{id}.urdf in {}; robots found there: {}",
        searched.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", "),
        if found.is_empty() { "none".to_string() } else { found.join(", ") }
    )]
    UnknownRobot {
        /// The id asked for.
        id: String,
        /// Every folder searched, in order.
        searched: Vec<PathBuf>,
        /// The robot ids found in them.
        found: Vec<String>,
    },
    /// A service (Zenoh session, controller, supervisor) failed to start or
    /// stopped with an error.
    #[error("{0}")]
    Service(String),
    /// Writing the output failed.
    #[error("cannot write {target}: {message}")]
    WriteOutput {
        /// The output file, or `standard output`.
        target: String,
        /// The operating system's message.
        message: String,
    },
}

impl CliError {
    /// 2 for bad input (the user can fix it by changing the command or its
    /// files), 1 for any other failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Urdf { .. }
            | CliError::DefaultUrdfMissing { .. }
            | CliError::ReadInput { .. }
            | CliError::InvalidJson { .. }
            | CliError::InvalidValue { .. }
            | CliError::UnknownJoints { .. }
            | CliError::NonFiniteResult { .. }
            | CliError::UnknownRobot { .. }
            | CliError::Input(_) => 2,
            CliError::WriteOutput { .. } | CliError::Service(_) => 1,
        }
    }
}

fn urdf_message(path: &std::path::Path, source: &ModelError) -> String {
    match source {
        // The builder's message already names the path.
        ModelError::Io { .. } | ModelError::Xacro { .. } => source.to_string(),
        _ => format!("{}: {source}", path.display()),
    }
}

fn at_field(field: &str) -> &str {
    if field.is_empty() || field == "." {
        "document"
    } else {
        field
    }
}
