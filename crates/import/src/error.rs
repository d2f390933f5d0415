//! The error type of `strata-import`.

use std::path::PathBuf;

use thiserror::Error;

/// Why an import failed. Every variant names what is missing or wrong, and
/// the option that fixes it where there is one; nothing is written when an
/// import fails.
#[derive(Debug, Error)]
pub enum ImportError {
    /// The URDF file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The URDF does not build into a model (malformed XML, unexpanded
    /// xacro, a moving link without any inertia, ...).
    #[error("{path}: {source}")]
    Model {
        /// The URDF file.
        path: PathBuf,
        /// The model builder's error, which names the link or joint.
        source: strata_model::ModelError,
    },
    /// The URDF's geometry elements could not be parsed.
    #[error("{path}: malformed URDF: {message}")]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// `--id` (or the URDF file name it defaults to) is not a robot id.
    #[error(
        "robot id '{id}' is not valid: use 1 to 64 characters of a-z, 0-9 and _ (pass --id ID)"
    )]
    InvalidId {
        /// The id.
        id: String,
    },
    /// An option names a link that the URDF does not have.
    #[error("{option} names link '{link}', which the URDF does not have")]
    UnknownLink {
        /// The option (`--feet`, `--hands`, `--head`).
        option: &'static str,
        /// The link named.
        link: String,
    },
    /// An option names a link that cannot serve: welded to the world, or
    /// the two sides on one body.
    #[error("{option} link '{link}' cannot be used: {reason}")]
    UnusableLink {
        /// The option.
        option: &'static str,
        /// The link named.
        link: String,
        /// Why.
        reason: String,
    },
    /// Options that contradict each other.
    #[error("{0}")]
    Conflict(String),
    /// Exactly one leg chain was found.
    #[error(
        "found one leg chain, not two (ending at link '{foot}'): pass --feet L,R, or --fixed-base for a robot without legs"
    )]
    OneLeg {
        /// The foot of the leg found.
        foot: String,
    },
    /// Fewer arm chains than the behaviours need.
    #[error("found {found} arm chain(s), not {needed}: pass --hands L,R")]
    Hands {
        /// Arm chains found.
        found: usize,
        /// Arm chains needed (two for a humanoid, one for an arm).
        needed: usize,
    },
    /// A foot has no geometry to derive its sole from.
    #[error(
        "foot link '{link}' has no usable collision or visual geometry: cannot derive its sole{}",
        notes(.warnings)
    )]
    FootWithoutGeometry {
        /// The foot link.
        link: String,
        /// The warnings gathered so far (missing or malformed meshes).
        warnings: Vec<String>,
    },
    /// No link had geometry that could be read.
    #[error(
        "no link has usable collision or visual geometry (meshes missing? pass --package-path DIR){}",
        notes(.warnings)
    )]
    NoGeometry {
        /// The warnings gathered (missing or malformed meshes).
        warnings: Vec<String>,
    },
    /// The standing posture could not be found.
    #[error(
        "no standing posture found: soles {sole_error:.4} m off the ground or not level, centre of mass {com_offset:.4} m from the support centre (joint limits or too few leg joints?)"
    )]
    Posture {
        /// Worst sole-corner height (m) after the solve.
        sole_error: f64,
        /// Horizontal distance (m) of the centre of mass from the support centre.
        com_offset: f64,
    },
    /// A written behaviour or collision file is refused by the checks the
    /// services apply (a bug of the importer, reported rather than written).
    #[error("the derived {what} does not pass the services' checks: {message}")]
    Invalid {
        /// `collision.json`, `behaviours/stand.json`, ...
        what: String,
        /// The check's message (with the JSON path of the field).
        message: String,
    },
    /// `<out>/<id>` exists and differs from what this import writes.
    #[error(
        "{path} already exists and differs from this import: remove it or pass another --id / --out"
    )]
    Exists {
        /// The robot folder.
        path: PathBuf,
    },
    /// Writing the robot folder failed.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// `" (a; b)"`, or nothing without warnings.
fn notes(warnings: &[String]) -> String {
    if warnings.is_empty() {
        String::new()
    } else {
        format!(" ({})", warnings.join("; "))
    }
}
