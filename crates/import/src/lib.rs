//! # strata-import
//!
//! Turns a URDF robot into a Strata robot folder in one call: what
//! `strata robot import --urdf FILE` runs. [`import`] reads the URDF and its
//! meshes, derives what the services need to make the robot stand and
//! reach, checks it with the services' own loaders and builders, and writes
//! `<out>/<id>/`:
//!
//! | file | what |
//! |---|---|
//! | `<id>.urdf` | the source URDF, byte for byte |
//! | `robot.json` | `{"base": "floating"}` or `{"base": "fixed"}` (`strata_model::robot::RobotManifest`) |
//! | `collision.json` | capsules, soles, self-collision pairs and standing posture (`strata_model::RobotCollision`) |
//! | `behaviours/stand.json`, `behaviours/reach.json` | the behaviours (`strata_schemas::BehaviourSpec`), in the layout of JVRC-1's |
//! | `README.md` | the source file and its sha256, the meshes read, every derived choice and why, the warnings |
//!
//! ## What is derived, from the neutral configuration and the geometry
//! - **Geometry**: each link's `<collision>` elements (its `<visual>` ones
//!   when it has none, or none can be read): boxes, cylinders, spheres,
//!   capsules, and STL, OBJ and COLLADA meshes (`mesh-loader`), with their
//!   `scale` and `origin`; `package://` names resolve through
//!   [`ImportOptions::package_path`] ([`strata_model::PackagePath`]).
//!   Links merged into a moving body by fixed joints add their geometry to
//!   that body's.
//! - **Capsules**: one per moving body, on the body's link, bounding all
//!   its points (the smallest of three principal-axis capsules; the README
//!   gives each one's volume against the points' bounding box). Feet get
//!   none: their contact geometry is the sole, and a bounding capsule would
//!   reach below the sole plane. A capsule that would come within 5 mm of
//!   the ground at the standing posture (a shin around the ankle; an arm's
//!   first link at its mount) is shortened at its lower end, so that only
//!   the soles touch the ground (nothing, for an arm).
//! - **Feet** (floating base): the lowest bodies of two limbs that reach
//!   far below the root and split well above the floor, left the one with
//!   larger y; or `--feet`. No such limb and no `--feet`: the robot is an
//!   arm and its base is fixed. **Soles**: the rectangle of the foot's
//!   points within 1 mm of its lowest point, in the foot frame.
//! - **Hands and head**: limb ends (a body whose branches are all short is
//!   a hand with fingers; a light last body is a gripper finger and the
//!   hand is its parent); of three limbs or more from the torso the highest
//!   is the head and the two longest others the arms; or `--hands`,
//!   `--head`.
//! - **Standing posture**: knees bent, elbows bent, shoulders rolled out,
//!   every other joint at zero moved inside its limits; the legs and base
//!   height solved so that the soles are flat and level on the ground and
//!   the centre of mass is over the middle of the support polygon.
//! - **Self-collision pairs**: every pair of capsules on bodies that are
//!   not the same or parent and child, less the pairs closer than the
//!   self-collision constraint's activation distance at the standing
//!   posture (overlapping, or active from the first cycle in the posture
//!   the robot stands in).
//! - **Behaviours**: `stand` and `reach` with every actuated joint in the
//!   joint-limit constraint, gains JVRC-1's scaled to the robot's size
//!   (Froude similarity), but the centre of mass's: capture-point control
//!   of the robot's own inverted pendulum, `g / l` and `2 sqrt(g / l)` for
//!   a leg `l` long (the `behaviours` module derives why).
//!
//! The same input (URDF, meshes, options) gives the same bytes: every
//! collection is ordered, numbers are rounded and written by `serde_json`,
//! nothing records a time or a machine path other than the URDF path given.
//!
//! ## Limits
//! - Conventions are read, not guessed: z up, x forward, y left at the
//!   neutral configuration (REP 103). A robot drawn otherwise needs
//!   `--feet`, `--hands` and `--head`, and its soles may be wrong.
//! - Only one capsule per body (no boxes); a body of two distant parts gets
//!   a long capsule. Every pair that passes the rules is kept: a robot with
//!   fingers gets hundreds of pairs (JVRC-1: 420, against the 36 of its
//!   hand-made file), which the controller checks every cycle.
//! - `--fixed-base` on a robot with legs finds its hands among all limb
//!   ends, legs included: pass `--hands` (and `--head`) for it. Links welded to the world of a fixed-base robot get no
//!   capsule (the controller and simulator ignore them).
//! - The inertias are the URDF's: a URDF without them is refused (a
//!   warning names each moving link without mass).
//! - A mesh parser that panics on a malformed file is caught and reported
//!   as a warning; the panic's own message still goes to the standard error.
#![warn(missing_docs)]

mod behaviours;
mod derive;
mod error;
mod fit;
mod geometry;
mod posture;
mod readme;
mod sole;
mod tree;
mod write;

use std::fmt;
use std::path::PathBuf;

pub use error::ImportError;

/// What to import and where (the options of `strata robot import`).
#[derive(Clone, Debug, Default)]
pub struct ImportOptions {
    /// The URDF file (`--urdf`).
    pub urdf: PathBuf,
    /// The robot id (`--id`); default the URDF file's name, lower-cased,
    /// with every character other than `a-z`, `0-9` and `_` made `_`.
    pub id: Option<String>,
    /// The folder of robot folders (`--out`); the robot goes to `out/<id>/`.
    pub out: PathBuf,
    /// Weld the base to the world (`--fixed-base`): an arm.
    pub fixed_base: bool,
    /// The foot links, left then right (`--feet L,R`).
    pub feet: Option<[String; 2]>,
    /// The hand links, left then right (`--hands L,R`); the same link twice
    /// for a single arm.
    pub hands: Option<[String; 2]>,
    /// The head link (`--head`).
    pub head: Option<String>,
    /// Where `package://` mesh names are found (`--package-path`,
    /// `STRATA_PACKAGE_PATH`, and the layouts beside the URDF).
    pub package_path: strata_model::PackagePath,
}

/// What an import found and wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ImportReport {
    /// The robot id.
    pub id: String,
    /// The robot folder written (`out/<id>`).
    pub dir: PathBuf,
    /// sha256 of the URDF file.
    pub urdf_sha256: String,
    /// Velocity coordinates of the model as the services build it (with
    /// the floating base's six when it floats).
    pub nv: usize,
    /// Total mass of the moving bodies (kg).
    pub mass: f64,
    /// Whether the base is welded to the world.
    pub fixed_base: bool,
    /// The foot links, left then right (floating base).
    pub feet: Option<[String; 2]>,
    /// The hand links: left then right for two arms, one for a single arm.
    pub hands: Vec<String>,
    /// The primitive name of each hand's task in `reach`, parallel to
    /// `hands`: `left_hand` and `right_hand`, or `hand`.
    pub hand_primitives: Vec<String>,
    /// The head link.
    pub head: Option<String>,
    /// The torso link (floating base).
    pub torso: Option<String>,
    /// Capsules written.
    pub capsules: usize,
    /// Self-collision pairs written.
    pub self_collision_pairs: usize,
    /// The robot's size relative to JVRC-1 (leg length for a humanoid, arm
    /// length for an arm), which scales the gains.
    pub scale: f64,
    /// Height of the root link above the ground in the standing posture (m).
    pub base_height: Option<f64>,
    /// Largest height of a sole corner above the ground in the standing
    /// posture placed as the simulator places it (m).
    pub sole_height_error: Option<f64>,
    /// Horizontal distance of the centre of mass from the centre of the
    /// support polygon in the standing posture (m).
    pub com_offset: Option<f64>,
    /// Median over the capsules of the capsule's volume over the volume of
    /// its points' bounding box along the capsule's axes.
    pub capsule_tightness: Option<f64>,
    /// Whether the folder already held exactly these files (nothing written).
    pub unchanged: bool,
    /// What was assumed where the URDF was incomplete (missing meshes,
    /// massless links, joints without limits, ...), each naming the link or
    /// joint.
    pub warnings: Vec<String>,
}

impl fmt::Display for ImportReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let verb = if self.unchanged {
            "unchanged"
        } else {
            "written"
        };
        writeln!(f, "robot '{}' {verb}: {}", self.id, self.dir.display())?;
        writeln!(
            f,
            "  base {}, nv {}, mass {:.2} kg, size {:.2} x JVRC-1",
            if self.fixed_base { "fixed" } else { "floating" },
            self.nv,
            self.mass,
            self.scale
        )?;
        if let Some([l, r]) = &self.feet {
            writeln!(f, "  feet: left {l}, right {r}")?;
        }
        let hands: Vec<String> = self
            .hand_primitives
            .iter()
            .zip(&self.hands)
            .map(|(p, h)| format!("{p} {h}"))
            .collect();
        writeln!(f, "  hands: {}", hands.join(", "))?;
        writeln!(f, "  head: {}", self.head.as_deref().unwrap_or("none"))?;
        if let Some(t) = &self.torso {
            writeln!(f, "  torso: {t}")?;
        }
        write!(f, "  capsules: {}", self.capsules)?;
        if let Some(t) = self.capsule_tightness {
            write!(f, " (median volume {t:.2} x their bounding box)")?;
        }
        writeln!(f, ", self-collision pairs: {}", self.self_collision_pairs)?;
        if let (Some(h), Some(e), Some(c)) =
            (self.base_height, self.sole_height_error, self.com_offset)
        {
            writeln!(
                f,
                "  standing: base {h:.3} m high, soles within {:.3} mm of the ground, centre of mass {:.3} mm from the support centre",
                e * 1e3,
                c * 1e3
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "  warning: {w}")?;
        }
        Ok(())
    }
}

/// Imports the robot of `opts.urdf` into `opts.out/<id>/` (see the crate
/// docs for what is derived and written). The folder is written all at
/// once, after the services' loaders and behaviour builder accepted it; an
/// existing folder is left alone unless it already holds exactly the files
/// this import writes (then the report says `unchanged`).
pub fn import(opts: &ImportOptions) -> Result<ImportReport, ImportError> {
    let (files, mut report) = derive::derive(opts)?;
    report.unchanged = write::write_folder(&opts.out, &report.id, &files, derive::check)?;
    Ok(report)
}
