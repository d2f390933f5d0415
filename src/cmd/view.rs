//! The Rerun view for `strata up` and `strata scenario`, present when the
//! CLI is built with the `rerun` feature (the default); a build with
//! `--no-default-features` refuses the flags with a clear error.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::CliError;

/// `--rerun` / `--rerun-save FILE`.
#[derive(Debug, Clone, Default, Args)]
pub struct ViewArgs {
    /// Stream the live view to a Rerun viewer (needs the default `rerun` feature).
    #[arg(long)]
    pub rerun: bool,
    /// Record the view to an `.rrd` file (needs the default `rerun` feature).
    #[arg(long, value_name = "FILE")]
    pub rerun_save: Option<PathBuf>,
    /// A folder where the view finds the meshes of `package://NAME/...` as
    /// `DIR/NAME/...` (repeatable; before `$STRATA_PACKAGE_PATH` and the
    /// layouts beside the URDF).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

#[cfg(feature = "rerun")]
impl ViewArgs {
    fn packages(&self) -> strata_model::PackagePath {
        strata_model::PackagePath::from_env(self.package_path.clone())
    }

    fn sink(&self) -> Option<strata_viz::Sink> {
        match (&self.rerun_save, self.rerun) {
            (Some(file), _) => Some(strata_viz::Sink::Save(file.clone())),
            (None, true) => Some(strata_viz::Sink::Connect(None)),
            (None, false) => None,
        }
    }
}

#[cfg(not(feature = "rerun"))]
impl ViewArgs {
    fn refuse(&self) -> Result<(), CliError> {
        if self.rerun || self.rerun_save.is_some() {
            return Err(CliError::Input(
                "this strata was built without the Rerun view (--no-default-features); \
                 rebuild with `cargo run --release -- ...`"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// A running live view (nothing without `--rerun`/`--rerun-save`).
pub struct LiveView {
    #[cfg(feature = "rerun")]
    handle: Option<strata_viz::VizHandle>,
}

impl LiveView {
    /// Starts the view of `robot` on `session` when asked for.
    pub async fn start(
        args: &ViewArgs,
        session: &zenoh::Session,
        robot: &strata_schemas::keys::Id,
        robot_dir: &Path,
    ) -> Result<LiveView, CliError> {
        #[cfg(feature = "rerun")]
        {
            let handle = match args.sink() {
                Some(sink) => Some(
                    strata_viz::start(
                        session.clone(),
                        robot.clone(),
                        robot_dir,
                        &args.packages(),
                        sink,
                    )
                    .await
                    .map_err(|e| CliError::Service(format!("rerun view: {e}")))?,
                ),
                None => None,
            };
            Ok(LiveView { handle })
        }
        #[cfg(not(feature = "rerun"))]
        {
            let _ = (session, robot, robot_dir);
            args.refuse()?;
            Ok(LiveView {})
        }
    }

    /// Feeds the robot state (the in-process backend keeps it in the
    /// controller rather than on Zenoh).
    pub fn robot_state(&self, state: Option<strata_schemas::RobotStateMsg>) {
        #[cfg(feature = "rerun")]
        if let (Some(h), Some(s)) = (&self.handle, state) {
            h.log_robot_state(s);
        }
        #[cfg(not(feature = "rerun"))]
        let _ = state;
    }

    /// Whether a view runs.
    pub fn active(&self) -> bool {
        #[cfg(feature = "rerun")]
        return self.handle.is_some();
        #[cfg(not(feature = "rerun"))]
        false
    }

    /// Flushes and stops.
    pub async fn shutdown(self) {
        #[cfg(feature = "rerun")]
        if let Some(h) = self.handle {
            match h.shutdown().await {
                Ok(stats) => eprintln!("rerun view: {stats:?}"),
                Err(e) => eprintln!("rerun view: {e}"),
            }
        }
    }
}

/// Runs `run` with a scenario recorder in `options` when `--rerun-save` (or
/// `--rerun`) is given, and flushes it afterwards.
pub fn with_recorder<T>(
    args: &ViewArgs,
    robot_dir: &Path,
    options: &mut strata_scenario::ScenarioOptions,
    run: impl FnOnce(&strata_scenario::ScenarioOptions) -> Result<T, CliError>,
) -> Result<T, CliError> {
    #[cfg(feature = "rerun")]
    {
        let Some(sink) = args.sink() else {
            return run(options);
        };
        let recorder = std::rc::Rc::new(std::cell::RefCell::new(
            strata_viz::RerunRecorder::new(&options.robot, robot_dir, &args.packages(), &sink)
                .map_err(|e| CliError::Service(format!("rerun recording: {e}")))?,
        ));
        options.recorder = Some(recorder.clone());
        let out = run(options)?;
        recorder
            .borrow()
            .flush()
            .map_err(|e| CliError::Service(format!("rerun recording: {e}")))?;
        Ok(out)
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = robot_dir;
        args.refuse()?;
        run(options)
    }
}
