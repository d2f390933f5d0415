//! The one adapter onto `strata-controller`: a controller built by
//! `strata_controller::realtime::split`, its host's entry points as the
//! service calls them, and the loop run after each accepted input with the
//! oracle checked on what the cycles produce. Kept small so that a change
//! of the host's API is a change here only.

use std::time::{Duration, Instant};

use strata_controller::realtime::{self, Parts, Sink};
use strata_controller::{Backend, Clock, ControllerConfig};
use strata_schemas::{
    BehaviourSpec, CommandMode, CommandMsg, ControllerStatus, EventMsg, PrimitiveInfo,
    RobotStateMsg, WireError, from_json_slice, keys,
};
use strata_sim::SimConfig;

use crate::FuzzError;
use crate::check;
use crate::robot::Robot;

/// What the drain publishes, kept for the oracle: commands and events.
struct Recorder {
    command: String,
    events: String,
    commands: Vec<Vec<u8>>,
    event_log: Vec<Vec<u8>>,
}

impl Sink for Recorder {
    fn put(&mut self, key: &str, payload: Vec<u8>) {
        if key == self.command {
            self.commands.push(payload);
        } else if key == self.events {
            self.event_log.push(payload);
        }
    }
}

/// Where the controller's robot is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Plant {
    /// The in-process simulator on the simulated clock.
    Simulated,
    /// The external backend: states in, commands out.
    External,
}

/// A controller under fuzzing.
pub(crate) struct Controller {
    parts: Parts,
    sink: Recorder,
    /// Effort limit of each actuated joint.
    effort: Vec<f64>,
    plant: Plant,
}

/// Cycles a behaviour blend takes at the fuzzing rate (1 kHz, 10 ms blend).
pub(crate) const BLEND_CYCLES: usize = 10;

impl Controller {
    /// JVRC-1 (or `robot`) running `behaviour` on `plant`, at 1 kHz with
    /// a primitive state publication every 4 cycles and a 10 ms blend.
    pub(crate) fn new(
        robot: &Robot,
        behaviour: BehaviourSpec,
        plant: Plant,
    ) -> Result<Controller, FuzzError> {
        let mut config = ControllerConfig::new(robot.id.clone(), &robot.dir, behaviour);
        config.backend = match plant {
            Plant::Simulated => Backend::InProcess {
                sim: SimConfig::default(),
                clock: Clock::Simulated,
            },
            Plant::External => Backend::External,
        };
        config.publish_rate = 250.0;
        config.blend_time = Duration::from_millis(BLEND_CYCLES as u64);
        let parts = realtime::split(&config).map_err(|e| FuzzError::Controller(e.to_string()))?;
        let effort = robot.effort();
        Ok(Controller {
            sink: Recorder {
                command: keys::command(&robot.id),
                events: keys::events(&robot.id),
                commands: Vec::new(),
                event_log: Vec::new(),
            },
            parts,
            effort,
            plant,
        })
    }

    /// The active behaviour's primitives.
    pub(crate) fn primitives(&self) -> Vec<PrimitiveInfo> {
        self.parts.host.primitives()
    }

    /// `strata/<robot>/primitives/<primitive>/goal`.
    pub(crate) fn goal(&mut self, primitive: &str, payload: &[u8]) -> Result<(), WireError> {
        self.parts.host.goal(primitive, payload, Instant::now())
    }

    /// `strata/<robot>/primitives/<primitive>/gains`.
    pub(crate) fn gains(&mut self, primitive: &str, payload: &[u8]) -> Result<(), WireError> {
        self.parts.host.gains(primitive, payload)
    }

    /// `strata/<robot>/obstacles`.
    pub(crate) fn obstacles(&mut self, payload: &[u8]) -> Result<(), WireError> {
        self.parts.host.obstacles(payload)
    }

    /// `strata/<robot>/state` (external backend).
    pub(crate) fn robot_state(&mut self, payload: &[u8]) -> Result<(), WireError> {
        self.parts.host.robot_state_in(payload)
    }

    /// A behaviour query's payload: prepared off the host, then installed.
    pub(crate) fn behaviour(&mut self, payload: &[u8]) -> Result<(), WireError> {
        let prepared = self.parts.host.preparer().prepare(payload)?;
        self.parts.host.install(prepared).map(drop)
    }

    /// The robot's state as the loop last published it.
    pub(crate) fn published_state(&self) -> Option<RobotStateMsg> {
        self.parts.host.robot_state()
    }

    /// Runs `n` cycles, draining the host after each, and checks the
    /// oracle: the loop keeps running, every torque it commands is finite
    /// and within its actuator's limit (the loop's own torques and, on the
    /// external backend, each published command), the simulated robot's
    /// state stays finite, and, when `cycle_must_hold`, no cycle fails
    /// (a `controller` `down` event).
    pub(crate) fn cycles(&mut self, n: usize, cycle_must_hold: bool) -> Result<(), String> {
        for _ in 0..n {
            let status = self.parts.rt.cycle();
            check::torques("the loop's torque", self.parts.rt.torque(), &self.effort)?;
            self.parts.host.drain(&mut self.sink);
            for payload in std::mem::take(&mut self.sink.commands) {
                let c: CommandMsg = from_json_slice(&payload)
                    .map_err(|e| format!("a published command does not parse: {e}"))?;
                if c.mode == CommandMode::Torque {
                    if c.tau.len() != self.effort.len() {
                        return Err(format!(
                            "a published command has {} torques for {} actuators",
                            c.tau.len(),
                            self.effort.len()
                        ));
                    }
                    check::torques("a published command", &c.tau, &self.effort)?;
                }
            }
            let events = std::mem::take(&mut self.sink.event_log);
            let down =
                events
                    .iter()
                    .find_map(|payload| match from_json_slice::<EventMsg>(payload) {
                        Ok(EventMsg::Controller {
                            status: ControllerStatus::Down,
                            reason,
                            ..
                        }) => Some(reason.unwrap_or_default()),
                        _ => None,
                    });
            if status == realtime::CycleStatus::Stopped {
                return Err(format!(
                    "the loop stopped: {}",
                    down.unwrap_or_else(|| "no event".into())
                ));
            }
            if let (true, Some(reason)) = (cycle_must_hold, down) {
                return Err(format!("a cycle failed after an accepted input: {reason}"));
            }
        }
        if self.plant == Plant::Simulated
            && let Some(s) = self.published_state()
            && !(check::finite(&s.q) && check::finite(&s.v))
        {
            return Err("the simulated robot's state is not finite".into());
        }
        for p in self.primitives() {
            check::primitive(&p)?;
        }
        Ok(())
    }
}
