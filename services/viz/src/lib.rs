//! # strata-viz
//!
//! Strata's Rerun view (issue #5, "Rerun"): the robot, its frames, each
//! task's goal and point, obstacles and clearance, support forces, the
//! effective-inertia ellipsoids of each operational task with and without
//! constraints (paper Fig. 5), and time series of feasibility margins,
//! constraint activations and the control loop's cycle time.
//!
//! Two ways in:
//! - [`start`]: live, as a Zenoh client of a running controller
//!   (`strata up --rerun`, `--rerun-save FILE`). Logging happens off the
//!   control loop and never slows it: subscriber callbacks only copy the
//!   payload into a bounded channel (a full channel drops and counts, see
//!   [`VizStats::dropped`]); one thread parses and logs; a tokio task queries
//!   the primitive listing (1 Hz) and the effective masses of the positional
//!   tasks ([`MASS_QUERY_PERIOD`], 4 Hz).
//! - [`RerunRecorder`]: a `strata_scenario::Recorder` for
//!   `strata scenario NAME --rerun-save FILE`, decimated to 30 Hz (robot),
//!   100 Hz (series) and 10 Hz (ellipsoids) of simulated time, with the
//!   overlaid ellipsoid sequence of Fig. 5 every [`SEQUENCE_PERIOD`].
//!
//! ```no_run
//! # async fn run(session: zenoh::Session) -> Result<(), Box<dyn std::error::Error>> {
//! use strata_schemas::keys::Id;
//! use strata_viz::{Sink, start};
//! let view = start(
//!     session,
//!     Id::new("jvrc1")?,
//!     std::path::Path::new("robots/jvrc1"),
//!     &strata_model::PackagePath::from_env([]),
//!     Sink::Save("live.rrd".into()),
//! )
//! .await?;
//! // ... run ...
//! println!("{:?}", view.shutdown().await?);
//! # Ok(()) }
//! ```
//!
//! ## What is read (DESIGN.md §5, keys under `strata/<robot>/`)
//! | key | use |
//! |---|---|
//! | `state` (sub) | `RobotStateMsg`: the robot posed by forward kinematics of `q` (30 Hz at most) |
//! | `primitives/*/state` (sub) | points of positional tasks, support forces (`wrench` at `position`), margins, feasibility, activation, distances, errors |
//! | `primitives/*/goal` (sub) and `primitives` (query) | task goals |
//! | `primitives/<p>/effective_mass` (query) | `Lambda`, `Lambda*` ellipsoids at the task's point |
//! | `obstacles` (sub) | obstacle shapes and the clearance to the robot's capsules |
//! | `events` (sub) | the event log |
//! | `telemetry` (sub) | cycle compute time (median, p99, max), jitter, deadline misses; the base estimate (`--estimate-base`), its confidence and contacts, and, with the in-process simulator, the true base and the estimate's errors ([`estimate`]) |
//!
//! The controller's in-process backend does not publish `state` (only an
//! external robot or `strata simulator` does): feed
//! `ControllerHandle::robot_state()` to [`VizHandle::log_robot_state`].
//! A hardware-shaped state (joints only, a controller run with
//! `--estimate-base`) is drawn on the base of the latest estimate in the
//! telemetry (10 Hz, so up to 0.1 s older than the joints), and not drawn
//! before the first estimate.
//!
//! Rerun's timeline is [`TIMELINE`] (`stamp`): the controller's stamp, or
//! the scenario's simulated time. The scene's entities are listed in
//! [`scene`]; the ellipsoid convention is in [`ellipsoid`].
//!
//! ## Link geometry
//! Each link is drawn with the URDF's `<visual>` meshes where Rerun can
//! load them ([`mesh`]: `.glb`, `.gltf`, `.obj`, `.stl`; `package://<pkg>/<rest>`
//! through `$STRATA_PACKAGE_PATH` and the layouts beside the URDF, as
//! [`strata_model::PackagePath`] finds it; `file://` and plain paths as given,
//! relative ones against the URDF's folder), logged
//! once as static `Asset3D`s with the visual's origin and scale. Every other
//! link, and every link with a visual primitive shape or a mesh that is
//! missing or in another format (JVRC-1's `.dae` files are not shipped), is
//! drawn with its collision geometry (capsules, boxes of
//! `robots/<id>/collision.json`, or the URDF's `<collision>` primitives);
//! soles are always drawn. One `info` log line per robot says how many
//! meshes were drawn and skipped ([`RecordCounts::meshes`] in recordings).
//!
//! ## Limits
//! - Visual primitive shapes (`<box>`, `<cylinder>`, `<sphere>`) are not
//!   drawn; the collision geometry stands in for them.
//! - COLLADA (`.dae`), the ROS default, is not in `Asset3D`'s documented
//!   formats and is skipped; a `.gltf` must embed its buffers; an `.obj`'s
//!   `.mtl` is ignored by the viewer.
//! - Live support forces are the planned wrenches (the primitive state); the
//!   measured ones are drawn in scenario recordings.
//! - A task's point is drawn when its first three rows are x, y, z (all
//!   linear axes controlled).
//! - Effective masses are queried, so they lag the loop by one query.
#![warn(missing_docs)]

pub mod body;
pub mod ellipsoid;
mod error;
pub mod estimate;
mod live;
pub mod mesh;
mod record;
pub mod scene;

use std::path::{Path, PathBuf};

use rerun::{RecordingStream, RecordingStreamBuilder};
use strata_schemas::keys::Id;

pub use error::VizError;
pub use live::{CHANNEL_CAPACITY, LISTING_PERIOD, MASS_QUERY_PERIOD, VizHandle, VizStats};
pub use record::{
    MASS_PERIOD, POSE_PERIOD, RecordCounts, RerunRecorder, SEQUENCE_PERIOD, SERIES_PERIOD,
};
pub use scene::{MeshCounts, TIMELINE};

/// The Rerun application id of Strata's recordings.
pub const APPLICATION_ID: &str = "strata";

/// Where the recording goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Sink {
    /// Stream to a running viewer (`rerun`), at this gRPC URL or, by
    /// default, Rerun's (`rerun+http://127.0.0.1:9876/proxy`).
    Connect(Option<String>),
    /// Write an `.rrd` file (open it with `rerun FILE`).
    Save(PathBuf),
}

impl Sink {
    /// Opens a recording named `name` on this sink.
    pub fn open(&self, name: &str) -> Result<RecordingStream, VizError> {
        let builder = RecordingStreamBuilder::new(APPLICATION_ID).recording_name(name);
        let rec = match self {
            Sink::Connect(url) => builder.connect_grpc_opts(
                url.clone()
                    .unwrap_or_else(|| rerun::DEFAULT_CONNECT_URL.to_string()),
            ),
            Sink::Save(path) => builder.save(path),
        };
        rec.map_err(|e| VizError::Recording(e.to_string()))
    }
}

/// Starts the live view of robot `robot` (model `<robot_dir>/<robot>.urdf`)
/// on `session`: declares its subscriptions, starts its logging thread and
/// its queries. Call from a multi-thread tokio runtime.
pub async fn start(
    session: zenoh::Session,
    robot: Id,
    robot_dir: &Path,
    packages: &strata_model::PackagePath,
    sink: Sink,
) -> Result<VizHandle, VizError> {
    let body = body::RobotBody::load(robot.as_str(), robot_dir, packages)?;
    let rec = sink.open(robot.as_str())?;
    live::run(session, robot, scene::Scene::new(rec, body)).await
}
