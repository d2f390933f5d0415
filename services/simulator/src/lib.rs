//! # strata-simulator
//!
//! The simulated humanoid as a Zenoh node: [`start`] runs `strata-sim` in
//! real time on a thread of its own and speaks only the robot protocol of
//! `strata-schemas` (its crate docs), exactly as a hardware driver would:
//!
//! - every step it publishes a `RobotStateMsg` on `strata/<robot>/state`
//!   (`q`, `v`, the sole wrenches and the readings of the force sensors of
//!   the robot folder's `sensors.json` as `contact_forces`, the DoF names, the
//!   simulated time as `stamp`);
//! - it applies the torques of the latest `CommandMsg` received on
//!   `strata/<robot>/command` (validated against the model; a bad command is
//!   logged, counted and ignored);
//! - it holds safely on its own: before the first command, in `damping`
//!   mode, and when no command has arrived for
//!   [`SimulatorConfig::command_timeout`], it applies the simulator's standing
//!   controller (contact-consistent gravity compensation and a joint PD,
//!   `strata_sim::StandingController`) around the posture it had when the
//!   hold began, so a robot without a controller stays on its feet.
//!
//! The controller's `External` backend drives it; `strata simulator
//! --robot ID` runs it from the command line.
//!
//! ## Limits
//! - Real-time pacing uses the operating system's sleep: a late step is
//!   not made up, time stays the simulated time (counted in
//!   [`SimulatorStats::late_steps`]).
//! - Obstacles are the ones given at start ([`SimulatorConfig::world`]).
#![warn(missing_docs)]

mod driver;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use strata_model::{LoadedRobot, RobotSensors};
use strata_schemas::keys::Id;
use strata_sim::{SimConfig, Simulator, World};

/// What the simulator node runs.
#[derive(Clone, Debug)]
pub struct SimulatorConfig {
    /// Robot id: the `<robot>` of the keys.
    pub robot: Id,
    /// The robot's folder: `<id>.urdf` and `collision.json`.
    pub robot_dir: PathBuf,
    /// Simulation settings; `sim.dt` is the step and the state rate.
    pub sim: SimConfig,
    /// Obstacles.
    pub world: World,
    /// Without a command for this long the simulator holds safely.
    pub command_timeout: Duration,
    /// Step in real time (`true`) or as fast as possible (`false`).
    pub real_time: bool,
    /// Publish only what hardware measures (`--hardware-like`): the
    /// joints and their rates, the base IMU, and each sole's and force
    /// sensor's wrench in the sensor's own axes, with the simulator's
    /// sensor noise, bias and delay (`sim.sensor_noise`,
    /// `sim.sensor_delay_steps`); not the base, which a controller run
    /// with `--estimate-base` estimates. Default `false`.
    pub hardware_like: bool,
}

impl SimulatorConfig {
    /// Defaults for robot `robot` in `robot_dir`: 1 kHz, 20 ms command
    /// timeout, real time, no obstacles.
    pub fn new(robot: Id, robot_dir: impl Into<PathBuf>) -> Self {
        SimulatorConfig {
            robot,
            robot_dir: robot_dir.into(),
            sim: SimConfig::default(),
            world: World::default(),
            command_timeout: Duration::from_millis(20),
            real_time: true,
            hardware_like: false,
        }
    }
}

/// Why the simulator could not start.
#[derive(Debug, thiserror::Error)]
pub enum SimulatorError {
    /// The robot's URDF or its collision description did not load.
    #[error(transparent)]
    Robot(#[from] strata_model::RobotLoadError),
    /// The robot's collision description gives no standing posture for its
    /// model.
    #[error("collision model of {path}: {source}")]
    Collision {
        /// The robot's folder.
        path: PathBuf,
        /// Why.
        source: strata_model::CollisionError,
    },
    /// The simulator refused its configuration or the standing posture.
    #[error("simulator: {0}")]
    Sim(#[from] strata_sim::SimError),
    /// A Zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The simulator thread could not be started.
    #[error("cannot start the simulator thread: {0}")]
    Thread(std::io::Error),
}

/// Counters of a running simulator.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SimulatorStats {
    /// Steps taken.
    pub steps: u64,
    /// Commands applied (valid torque commands received).
    pub commands: u64,
    /// Commands refused (malformed, wrong size, non-finite).
    pub rejected_commands: u64,
    /// Steps taken under the safe hold.
    pub held_steps: u64,
    /// Steps that started after their real-time deadline.
    pub late_steps: u64,
}

#[derive(Default)]
struct Counters {
    steps: AtomicU64,
    commands: AtomicU64,
    rejected_commands: AtomicU64,
    held_steps: AtomicU64,
    late_steps: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> SimulatorStats {
        SimulatorStats {
            steps: self.steps.load(Ordering::Relaxed),
            commands: self.commands.load(Ordering::Relaxed),
            rejected_commands: self.rejected_commands.load(Ordering::Relaxed),
            held_steps: self.held_steps.load(Ordering::Relaxed),
            late_steps: self.late_steps.load(Ordering::Relaxed),
        }
    }
}

/// A running simulator node; [`SimulatorHandle::shutdown`] stops it.
pub struct SimulatorHandle {
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
    thread: Option<JoinHandle<Result<(), String>>>,
    // Kept alive for the node's lifetime: dropping them undeclares the key
    // and closes the session.
    _command_subscriber: zenoh::pubsub::Subscriber<()>,
    _session: zenoh::Session,
}

impl SimulatorHandle {
    /// Counters so far.
    pub fn stats(&self) -> SimulatorStats {
        self.counters.snapshot()
    }

    /// Stops stepping and returns the final counters, or why the simulation
    /// stopped early (it diverged).
    pub fn shutdown(mut self) -> Result<SimulatorStats, String> {
        self.stop.store(true, Ordering::Relaxed);
        let result = match self.thread.take() {
            Some(t) => t
                .join()
                .unwrap_or_else(|_| Err("simulator thread panicked".into())),
            None => Ok(()),
        };
        result.map(|()| self.counters.snapshot())
    }
}

impl Drop for SimulatorHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Starts the simulator node on `session`: the robot stands in its standing
/// posture, then steps on its own thread until [`SimulatorHandle::shutdown`].
pub async fn start(
    session: zenoh::Session,
    config: SimulatorConfig,
) -> Result<SimulatorHandle, SimulatorError> {
    let LoadedRobot {
        model, collision, ..
    } = LoadedRobot::load(&config.robot_dir, config.robot.as_str())?;
    let mut sim = Simulator::new(&model, &collision, config.world.clone(), config.sim.clone())?;
    let force_sensors = RobotSensors::in_dir(&config.robot_dir)?.force_sensors;
    sim.set_force_sensors(&force_sensors)?;
    let sensor_frames = force_sensors
        .iter()
        .filter_map(|s| model.frame_id(&s.frame))
        .collect();
    let frames = strata_model::Data::new(&model);
    let posture =
        collision
            .standing_configuration(&model)
            .map_err(|source| SimulatorError::Collision {
                path: config.robot_dir.clone(),
                source,
            })?;
    sim.stand(&posture)?;
    let model = Arc::new(model);
    let counters = Arc::new(Counters::default());
    let (inbox, commands) = driver::command_channel();
    let zerr = |e: zenoh::Error| SimulatorError::Zenoh(e.to_string());
    let command_subscriber = session
        .declare_subscriber(strata_schemas::keys::command(&config.robot))
        .callback(driver::command_callback(
            model.clone(),
            inbox,
            counters.clone(),
        ))
        .await
        .map_err(zerr)?;
    let publisher = session
        .declare_publisher(strata_schemas::keys::state(&config.robot))
        .await
        .map_err(zerr)?;
    let stop = Arc::new(AtomicBool::new(false));
    let driver = driver::Driver {
        model,
        collision,
        sim,
        commands,
        publisher,
        counters: counters.clone(),
        stop: stop.clone(),
        command_timeout: config.command_timeout,
        real_time: config.real_time,
        hardware_like: config.hardware_like,
        frames,
        sensor_frames,
    };
    let thread = std::thread::Builder::new()
        .name(format!("strata-sim-{}", config.robot.as_str()))
        .spawn(move || driver.run())
        .map_err(SimulatorError::Thread)?;
    Ok(SimulatorHandle {
        stop,
        counters,
        thread: Some(thread),
        _command_subscriber: command_subscriber,
        _session: session,
    })
}
