//! The real-time loop and its off-loop host, wired by lock-free SPSC rings
//! (`rtrb`), for the service ([`crate::start`]), the tests and the
//! benchmark.
//!
//! ```text
//!   Host ──slots───▶ RtLoop      goals and gains: the latest value per primitive
//!   Host ──lane────▶ RtLoop      behaviours, obstacles, read-outs, policy actions
//!   Host ──states──▶ RtLoop      robot states (external backend)
//!   Host ◀─returns── RtLoop      whatever owns heap memory, to be freed here
//!   Host ◀─outputs── RtLoop      primitive states, events, statistics, robot state
//!   Host ◀─commands─ RtLoop      torques or damping (external backend; recorded sim torques)
//!   Host ◀─taps───── RtLoop      what each cycle consumed (`--record` only)
//! ```
//!
//! Every ring is allocated by [`split`]; a full ring refuses and the refusal
//! is counted (`dropped_inputs`, `dropped_outputs`), nothing grows. Goals
//! and gains never queue: each primitive of a behaviour has a latest-value
//! slot for each, and a newer value replaces one the loop has not taken yet
//! (counted as coalesced), so a flood of them cannot fill the lane.
//! Obstacles leave [`LANE_RESERVE`] places of the lane free, so that a
//! flood of them cannot block a behaviour install or a policy action.

mod built;
mod estimation;
mod host;
mod messages;
mod moving;
mod rt;
mod sched;
mod sensing;
mod slots;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use strata_model::{LoadedRobot, Model, RobotLoadError, RobotSensors};
use strata_sim::{Obstacle, Simulator, World};

pub use built::Built;
use estimation::BaseEstimation;
#[cfg(test)]
pub(crate) use host::PanicIn;
pub use host::{
    Host, MAX_REJECTION_REASONS, ParsedAction, ParsedGains, ParsedGoal, ParsedObstacles,
    ParsedState, Prepared, Preparer, REJECTION_INTERVAL, ReadKind, ReadReply, Sink,
};
pub(crate) use messages::{Back, Consumed, Tap};
pub use messages::{MAX_NV, StateSample};
pub(crate) use rt::panic_message;
pub use rt::{CycleStatus, LoopEnd, LoopOutcome, RtLoop};
pub use sched::Scheduling;
pub(crate) use sensing::SensorTable;
pub use sensing::{MAX_FORCE_SENSORS, WrenchSample};

use crate::config::{Backend, Clock, ControllerConfig};
use crate::error::ControllerError;
use crate::record::{FileRecorder, Recorder, RecordingMeta};
use host::HostRings;
use rt::{LoopRings, LoopSettings, Robot};

/// Capacity of the reserved lane (behaviours, obstacles, reads, actions).
pub const INPUT_CAPACITY: usize = 256;
/// Places of the lane that obstacles leave free for behaviours, read-outs
/// and policy actions.
pub const LANE_RESERVE: usize = 64;
/// Capacity of the output ring.
pub const OUTPUT_CAPACITY: usize = 8192;
/// Capacity of the robot state and command rings.
pub const ROBOT_CAPACITY: usize = 64;
/// Capacity of the recording's ring (what each cycle consumed): a second
/// of states at 1 kHz and the inputs of the same cycles.
pub const TAP_CAPACITY: usize = 2048;

/// What the loop and the rest share: flags and counters, atomics only.
#[derive(Debug, Default)]
pub struct Shared {
    /// Set: the loop ramps its torques to the hold and stops.
    shutdown: AtomicBool,
    /// Set: the loop commands the damping hold at once and stops (it was
    /// declared stalled).
    abort: AtomicBool,
    /// Cycles run: the stall watchdog's measure of progress.
    cycles: AtomicU64,
    /// Inputs refused because a queue was full.
    dropped_inputs: AtomicU64,
    /// Goals and gains replaced in their slot before the loop took them.
    coalesced: AtomicU64,
    /// Inputs refused at the boundary.
    rejected: AtomicU64,
    /// Inputs the recording missed (its ring was full).
    unrecorded: AtomicU64,
}

impl Shared {
    /// Asks the loop to ramp its torques to the damping hold and stop.
    pub fn request_shutdown(&self) {
        self.shutdown.store(true, Ordering::Release);
    }
    /// Whether a shutdown was asked for.
    pub fn shutdown_requested(&self) -> bool {
        self.shutdown.load(Ordering::Acquire)
    }
    /// Makes the loop command the damping hold at once and stop, at its next
    /// cycle (or at the end of the one it is stuck in).
    pub fn abort(&self) {
        self.abort.store(true, Ordering::Release);
    }
    /// Cycles the loop has run.
    pub fn cycles(&self) -> u64 {
        self.cycles.load(Ordering::Relaxed)
    }
}

/// A controller's two halves and what they share.
pub struct Parts {
    /// The off-loop side.
    pub host: Host,
    /// The loop.
    pub rt: RtLoop,
    /// Shutdown and abort flags, progress and input counters.
    pub shared: Arc<Shared>,
}

/// Loads the robot, builds the initial behaviour and the backend, and
/// allocates every ring: nothing runs yet. With `config.record`, the
/// recording file is created here.
pub fn split(config: &ControllerConfig) -> Result<Parts, ControllerError> {
    split_with(config, Wiring::Run)
}

/// How [`split_with`] wires the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Wiring {
    /// For a run of `config.backend`.
    Run,
    /// To replay a recording of it: states in and commands out through
    /// rings whatever the backend was, the outputs kept in memory.
    Replay,
}

/// The robot end of the loop: the robot, the host's ends of its rings,
/// the clock, and whether commands go to the robot.
type RobotWiring = (
    Robot,
    Option<rtrb::Producer<StateSample>>,
    Option<rtrb::Consumer<messages::CommandOut>>,
    Clock,
    bool,
);

fn wire_robot(
    config: &ControllerConfig,
    loaded: &LoadedRobot,
    wiring: Wiring,
) -> Result<RobotWiring, ControllerError> {
    let recording = wiring == Wiring::Run && config.record.is_some();
    let rings = || {
        let (states_tx, states_rx) = rtrb::RingBuffer::new(ROBOT_CAPACITY);
        let (commands_tx, commands_rx) = rtrb::RingBuffer::new(ROBOT_CAPACITY);
        (states_tx, states_rx, commands_tx, commands_rx)
    };
    Ok(match (&config.backend, wiring) {
        (Backend::InProcess { sim, clock }, Wiring::Run) => {
            let simulator = in_process(config, loaded, sim.clone())?;
            let (recorded, commands) = if recording {
                let (tx, rx) = rtrb::RingBuffer::new(ROBOT_CAPACITY);
                (Some(tx), Some(rx))
            } else {
                (None, None)
            };
            let sim = Box::new(simulator);
            (Robot::Sim { sim, recorded }, None, commands, *clock, false)
        }
        (Backend::InProcess { .. }, Wiring::Replay) => {
            let (states_tx, states, commands, commands_rx) = rings();
            let robot = Robot::Replayed { states, commands };
            (
                robot,
                Some(states_tx),
                Some(commands_rx),
                Clock::Simulated,
                false,
            )
        }
        (Backend::External, _) => {
            let (states_tx, states, commands, commands_rx) = rings();
            let robot = Robot::External { states, commands };
            (
                robot,
                Some(states_tx),
                Some(commands_rx),
                Clock::RealTime,
                true,
            )
        }
    })
}

/// The in-process simulator, standing in the collision model's posture,
/// with a parked slot for every world obstacle.
fn in_process(
    config: &ControllerConfig,
    loaded: &LoadedRobot,
    mut sim_config: strata_sim::SimConfig,
) -> Result<Simulator, ControllerError> {
    let LoadedRobot {
        model,
        collision,
        urdf,
    } = loaded;
    sim_config.dt = 1.0 / config.rate;
    let mut world = World::default();
    for i in 0..strata_control::MAX_OBSTACLES {
        let mut o = Obstacle::new(
            format!("slot{i}"),
            strata_sim::Shape::Sphere { radius: 0.01 },
            rt::PARKED,
        );
        rt::park(&mut o);
        world = world.with(o);
    }
    let mut simulator = Simulator::new(model, collision, world, sim_config)?;
    simulator.set_force_sensors(&RobotSensors::in_dir(&config.robot_dir)?.force_sensors)?;
    let posture = collision.standing_configuration(model).map_err(|source| {
        ControllerError::Robot(RobotLoadError::Mismatch {
            path: urdf.clone(),
            source,
        })
    })?;
    simulator.stand(&posture)?;
    if config.estimate_base {
        settle(&mut simulator, model, collision, &posture)?;
    }
    Ok(simulator)
}

/// Steps the simulator that many times (at 1 kHz, 0.1 s) under its own
/// standing controller before the loop starts.
const SETTLE_STEPS: usize = 100;

/// Loads the soles before a base estimator reads the simulator: it starts
/// with no contact force, and an estimate starts standing on the ground,
/// at rest.
fn settle(
    sim: &mut Simulator,
    model: &strata_model::Model,
    collision: &strata_model::RobotCollision,
    posture: &[f64],
) -> Result<(), ControllerError> {
    let gains = strata_sim::StandingGains::default();
    strata_sim::StandingController::new(model, collision, posture, gains)?
        .hold(sim, SETTLE_STEPS)
        .map_err(|e| ControllerError::Estimator(format!("settling the simulator: {e}")))
}

/// The force sensors of the robot folder (its `sensors.json`; none without one).
fn sensor_table(config: &ControllerConfig, model: &Model) -> Result<SensorTable, ControllerError> {
    SensorTable::new(model, RobotSensors::in_dir(&config.robot_dir)?)
}

fn settings(config: &ControllerConfig, clock: Clock) -> LoopSettings {
    LoopSettings {
        clock,
        timings: config.timings(),
    }
}

/// [`split`], wired for a run or a replay.
pub(crate) fn split_with(
    config: &ControllerConfig,
    wiring: Wiring,
) -> Result<Parts, ControllerError> {
    config.validate()?;
    let loaded = LoadedRobot::from_urdf(config.urdf_path())?;
    if loaded.model.nv > MAX_NV {
        return Err(ControllerError::TooManyDofs {
            path: loaded.urdf.clone(),
            nv: loaded.model.nv,
            max: MAX_NV,
        });
    }
    let (robot, states, commands, clock, publish_commands) = wire_robot(config, &loaded, wiring)?;
    let LoadedRobot {
        model, collision, ..
    } = loaded;
    let model = Arc::new(model);
    let sensors = Arc::new(sensor_table(config, &model)?);
    let period = 1.0 / config.rate;
    let prepared = host::prepare_spec(
        &model,
        Some(&collision),
        &sensors,
        config.behaviour.clone(),
        period,
    )
    .map_err(ControllerError::Behaviour)?;
    let built = Box::new(prepared.built(0));
    let slots = built.slots.clone();
    let recorder = match (&config.record, wiring) {
        (Some(record), Wiring::Run) => {
            let meta = RecordingMeta::of(config, record);
            Some(Recorder::File(FileRecorder::create(
                &config.robot,
                sensors.clone(),
                &meta,
                record,
            )?))
        }
        (_, Wiring::Replay) => Some(Recorder::Memory(Vec::new())),
        (None, Wiring::Run) => None,
    };

    let (inputs_tx, inputs_rx) = rtrb::RingBuffer::new(INPUT_CAPACITY);
    let (returns_tx, returns_rx) = rtrb::RingBuffer::new(2 * INPUT_CAPACITY);
    let (outputs_tx, outputs_rx) = rtrb::RingBuffer::new(OUTPUT_CAPACITY);
    let (taps_tx, taps_rx) = match recorder {
        Some(Recorder::File(_)) => {
            let (tx, rx) = rtrb::RingBuffer::new(TAP_CAPACITY);
            (Some(tx), Some(rx))
        }
        _ => (None, None),
    };
    let shared = Arc::new(Shared::default());
    let mut rt = RtLoop::new(
        robot,
        LoopRings {
            inputs: inputs_rx,
            returns: returns_tx,
            outputs: outputs_tx,
            taps: taps_tx,
        },
        built,
        settings(config, clock),
        shared.clone(),
    );
    rt.fault_drill = config.fault_drill;
    if config.estimate_base {
        rt.estimation = Some(Box::new(BaseEstimation::new(&model, &collision)?));
    }
    rt.init_obstacles(prepared.obstacles());
    let mut host = Host::new(
        config.robot.clone(),
        host::Preparer::new(
            model,
            Some(Arc::new(collision)),
            sensors,
            period,
            config.estimate_base,
        ),
        HostRings {
            inputs: inputs_tx,
            returns: returns_rx,
            outputs: outputs_rx,
            states,
            commands,
            publish_commands,
            taps: taps_rx,
        },
        prepared,
        slots,
        shared.clone(),
    );
    if let Some(recorder) = recorder {
        host.record_to(recorder);
    }
    Ok(Parts { host, rt, shared })
}
