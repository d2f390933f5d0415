//! What a controller runs: robot, rates, backend, clock, watchdogs; and the
//! Zenoh session configuration.

use std::path::{Path, PathBuf};
use std::time::Duration;

use strata_schemas::BehaviourSpec;
use strata_schemas::keys::Id;
use strata_sim::SimConfig;

use crate::error::ControllerError;
use crate::limits::MAX_MESSAGE_SIZE;
use crate::record::RecordConfig;

/// Lowest and highest `SCHED_FIFO` priority accepted (it lives with the
/// configuration it bounds, so that the loop depends on the configuration
/// and not the other way round).
pub const PRIORITY_RANGE: std::ops::RangeInclusive<u8> = 1..=99;

/// Highest control rate accepted (Hz).
pub const MAX_RATE: f64 = 10_000.0;

/// A failure of the loop rehearsed on purpose
/// ([`ControllerConfig::fault_drill`]): the safe stop that follows (final
/// damping, `alive` withdrawn, down event, [`crate::ControllerHandle::failed`],
/// a non-zero exit of the CLI) is the one a real failure gets. For drills
/// with the robot on its stand, and for tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultDrill {
    /// Cycle `n` (counted from 0) panics.
    Panic(u64),
    /// Cycle `n` hangs until the loop is given up as stalled.
    Stall(u64),
}

impl std::str::FromStr for FaultDrill {
    type Err = String;

    /// `panic:N` or `stall:N`, N the cycle.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("'{s}' is not a fault drill: expected panic:CYCLE or stall:CYCLE");
        let (kind, cycle) = s.split_once(':').ok_or_else(bad)?;
        let cycle = cycle.parse::<u64>().map_err(|_| bad())?;
        match kind {
            "panic" => Ok(FaultDrill::Panic(cycle)),
            "stall" => Ok(FaultDrill::Stall(cycle)),
            _ => Err(bad()),
        }
    }
}

/// How the loop keeps time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Clock {
    /// Paced by the operating system's clock: one cycle per period.
    RealTime,
    /// In-process backend only: no pacing; each cycle advances the simulated
    /// time by one period, so the loop runs as fast as it computes
    /// (tests in a debug build do not depend on wall-clock speed).
    Simulated,
}

/// Where robot state comes from and torques go.
// Built once per controller: the size of the simulator settings does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Backend {
    /// `strata-sim` stepped by the loop itself (one step per cycle, the step
    /// being the control period; `sim.dt` is overridden). The robot starts
    /// standing in the collision model's `standing_posture`.
    InProcess {
        /// Simulation settings (contacts, noise, ...).
        sim: SimConfig,
        /// Pacing.
        clock: Clock,
    },
    /// A robot (or simulator) speaking the robot protocol on Zenoh:
    /// `strata/<robot>/state` in, `strata/<robot>/command` out. Real-time
    /// paced.
    External,
}

/// Everything [`crate::start`] needs.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// Robot id: the `<robot>` of every key.
    pub robot: Id,
    /// The robot's folder: `<id>.urdf` and `collision.json` beside it.
    pub robot_dir: PathBuf,
    /// Control rate (Hz), default 1000, at most [`MAX_RATE`].
    pub rate: f64,
    /// Rate of the primitive state publications (Hz), default 100.
    pub publish_rate: f64,
    /// Rate of the telemetry publication (Hz), default 10.
    pub telemetry_rate: f64,
    /// The behaviour the controller starts with.
    pub behaviour: BehaviourSpec,
    /// The robot.
    pub backend: Backend,
    /// A `continuous` goal stream silent for this long trips the goal
    /// watchdog: the primitive holds where it is. Default 100 ms.
    pub goal_timeout: Duration,
    /// Robot state silent for this long (external backend) trips the state
    /// watchdog: the controller commands `damping`. Default 20 ms.
    pub state_timeout: Duration,
    /// Blend time of a behaviour swap. Default 0.2 s.
    pub blend_time: Duration,
    /// Shutdown ramps the torques to the damping hold over this time.
    /// Default 0.2 s.
    pub shutdown_ramp: Duration,
    /// Joint damping of the shutdown hold (N m s/rad). Default 5.
    pub hold_damping: f64,
    /// At most one deadline-miss event per this interval (misses are all
    /// counted). Default 1 s.
    pub deadline_event_interval: Duration,
    /// Run the loop thread under `SCHED_FIFO` at this priority
    /// ([`crate::PRIORITY_RANGE`]); `None` (default) keeps the normal
    /// scheduler. Real-time pacing only: a simulated clock runs cycles back
    /// to back and would starve a core. A refusal (no `CAP_SYS_NICE`) is
    /// reported by [`crate::ControllerHandle::scheduling`], not an error.
    pub realtime_priority: Option<u8>,
    /// Slew limit: the most a commanded torque may change per second
    /// (N m/s, or N/s for a prismatic joint; every actuated joint),
    /// applied after saturation to every torque command, from the second
    /// one after start or after a damping command. `None` (default): no
    /// limit.
    pub max_torque_rate: Option<f64>,
    /// The loop is declared dead when it runs no cycle for this long (wall
    /// clock): a final `damping` command, the `alive` token withdrawn, a
    /// `controller` down event, [`crate::ControllerHandle::failed`].
    /// Default 250 ms (250 periods at 1 kHz). With the simulated clock at
    /// least [`crate::SIMULATED_STALL_TIMEOUT`], cycles having no deadline.
    pub stall_timeout: Duration,
    /// A loop failure to rehearse ([`FaultDrill`]); `None` (default) in
    /// normal running.
    pub fault_drill: Option<FaultDrill>,
    /// Record the run to an MCAP file (`--record`, [`crate::record`]);
    /// `None` (default): no recording.
    pub record: Option<RecordConfig>,
    /// Estimate the floating base from the joints, the base IMU and the
    /// sole forces (`--estimate-base`, `strata-estimate`): the external
    /// backend then takes hardware-shaped states (joints alone), and the
    /// in-process simulator is read as hardware would be, its base left as
    /// the ground truth. Default `false`.
    pub estimate_base: bool,
}

/// The loop's rates and timings in loop units (Hz, s): what the loop runs
/// with ([`ControllerConfig::timings`]) and what a recording says it ran
/// with.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LoopTimings {
    /// Loop rate (Hz).
    pub rate: f64,
    /// Primitive state publication rate (Hz).
    pub publish_rate: f64,
    /// Telemetry rate (Hz).
    pub telemetry_rate: f64,
    /// Goal watchdog timeout (s).
    pub goal_timeout: f64,
    /// Robot-state watchdog timeout (s).
    pub state_timeout: f64,
    /// Behaviour blend time (s).
    pub blend_time: f64,
    /// Shutdown ramp (s).
    pub shutdown_ramp: f64,
    /// Damping of the hold (N m s/rad).
    pub hold_damping: f64,
    /// Least time between deadline-miss events (s).
    pub deadline_event_interval: f64,
    /// Largest change of a commanded torque per second (N m/s), if limited.
    pub max_torque_rate: Option<f64>,
}

impl ControllerConfig {
    /// Defaults for `robot` in `robot_dir` running `behaviour` on the
    /// in-process simulator in real time.
    pub fn new(robot: Id, robot_dir: impl Into<PathBuf>, behaviour: BehaviourSpec) -> Self {
        ControllerConfig {
            robot,
            robot_dir: robot_dir.into(),
            rate: 1000.0,
            publish_rate: 100.0,
            telemetry_rate: 10.0,
            behaviour,
            backend: Backend::InProcess {
                sim: SimConfig::default(),
                clock: Clock::RealTime,
            },
            goal_timeout: Duration::from_millis(100),
            state_timeout: Duration::from_millis(20),
            blend_time: Duration::from_millis(200),
            shutdown_ramp: Duration::from_millis(200),
            hold_damping: 5.0,
            deadline_event_interval: Duration::from_secs(1),
            realtime_priority: None,
            max_torque_rate: None,
            stall_timeout: Duration::from_millis(250),
            fault_drill: None,
            record: None,
            estimate_base: false,
        }
    }

    /// The loop's rates and timings, in loop units.
    pub fn timings(&self) -> LoopTimings {
        LoopTimings {
            rate: self.rate,
            publish_rate: self.publish_rate,
            telemetry_rate: self.telemetry_rate,
            goal_timeout: self.goal_timeout.as_secs_f64(),
            state_timeout: self.state_timeout.as_secs_f64(),
            blend_time: self.blend_time.as_secs_f64(),
            shutdown_ramp: self.shutdown_ramp.as_secs_f64(),
            hold_damping: self.hold_damping,
            deadline_event_interval: self.deadline_event_interval.as_secs_f64(),
            max_torque_rate: self.max_torque_rate,
        }
    }

    /// Sets the loop's rates and timings ([`Self::timings`] back).
    pub fn set_timings(&mut self, t: &LoopTimings) {
        let secs = Duration::from_secs_f64;
        self.rate = t.rate;
        self.publish_rate = t.publish_rate;
        self.telemetry_rate = t.telemetry_rate;
        self.goal_timeout = secs(t.goal_timeout);
        self.state_timeout = secs(t.state_timeout);
        self.blend_time = secs(t.blend_time);
        self.shutdown_ramp = secs(t.shutdown_ramp);
        self.hold_damping = t.hold_damping;
        self.deadline_event_interval = secs(t.deadline_event_interval);
        self.max_torque_rate = t.max_torque_rate;
    }

    /// The URDF: `<robot_dir>/<robot>.urdf`.
    pub fn urdf_path(&self) -> PathBuf {
        strata_model::robot::urdf_path(&self.robot_dir, self.robot.as_str())
    }

    /// Checks rates and times.
    pub fn validate(&self) -> Result<(), ControllerError> {
        let bad = |field, reason: &str| ControllerError::Config {
            field,
            reason: reason.to_string(),
        };
        if !(self.rate.is_finite() && self.rate > 0.0 && self.rate <= MAX_RATE) {
            return Err(bad("rate", "must be in (0, 10000] Hz"));
        }
        for (field, r) in [
            ("publish_rate", self.publish_rate),
            ("telemetry_rate", self.telemetry_rate),
        ] {
            if !(r.is_finite() && r > 0.0 && r <= self.rate) {
                return Err(bad(field, "must be > 0 and at most the control rate"));
            }
        }
        if !(self.hold_damping.is_finite() && self.hold_damping >= 0.0) {
            return Err(bad("hold_damping", "must be finite and >= 0"));
        }
        if let Some(r) = self.max_torque_rate
            && !(r.is_finite() && r > 0.0)
        {
            return Err(bad("max_torque_rate", "must be finite and > 0"));
        }
        if self.stall_timeout.is_zero() {
            return Err(bad("stall_timeout", "must be > 0"));
        }
        if let Some(p) = self.realtime_priority {
            if !PRIORITY_RANGE.contains(&p) {
                return Err(bad("realtime_priority", "must be in 1..=99"));
            }
            if matches!(
                self.backend,
                Backend::InProcess {
                    clock: Clock::Simulated,
                    ..
                }
            ) {
                return Err(bad(
                    "realtime_priority",
                    "needs real-time pacing (the simulated clock runs cycles back to back)",
                ));
            }
        }
        Ok(())
    }
}

/// A Zenoh configuration for Strata: peer mode, multicast scouting off and
/// the explicit `listen` and `connect` endpoints (`tcp/127.0.0.1:7447`); or,
/// with `file`, the user's configuration file as it is (a router
/// deployment, other transports), the endpoints given here added to it.
/// Either way the largest message accepted
/// (`transport/link/rx/max_message_size`) is [`crate::MAX_MESSAGE_SIZE`]
/// instead of Zenoh's 1 GiB, unless the file sets another value.
pub fn zenoh_config(
    listen: &[String],
    connect: &[String],
    file: Option<&Path>,
) -> Result<zenoh::Config, ControllerError> {
    let zerr = |e: zenoh::Error| ControllerError::Zenoh(e.to_string());
    let mut config = match file {
        Some(path) => zenoh::Config::from_file(path).map_err(zerr)?,
        None => {
            let mut c = zenoh::Config::default();
            c.insert_json5("mode", "\"peer\"").map_err(zerr)?;
            c.insert_json5("scouting/multicast/enabled", "false")
                .map_err(zerr)?;
            c.insert_json5("listen/endpoints", &endpoints(listen))
                .map_err(zerr)?;
            c.insert_json5("connect/endpoints", &endpoints(connect))
                .map_err(zerr)?;
            c.insert_json5(MAX_MESSAGE_SIZE_KEY, &MAX_MESSAGE_SIZE.to_string())
                .map_err(zerr)?;
            return Ok(c);
        }
    };
    if !listen.is_empty() {
        config
            .insert_json5("listen/endpoints", &endpoints(listen))
            .map_err(zerr)?;
    }
    if !connect.is_empty() {
        config
            .insert_json5("connect/endpoints", &endpoints(connect))
            .map_err(zerr)?;
    }
    // A file that leaves it at Zenoh's default gets Strata's maximum.
    if config.get_json(MAX_MESSAGE_SIZE_KEY).ok().as_deref() == Some(ZENOH_MAX_MESSAGE_SIZE) {
        config
            .insert_json5(MAX_MESSAGE_SIZE_KEY, &MAX_MESSAGE_SIZE.to_string())
            .map_err(zerr)?;
    }
    Ok(config)
}

/// Zenoh 1.x's key of the largest message a link reassembles.
const MAX_MESSAGE_SIZE_KEY: &str = "transport/link/rx/max_message_size";
/// Its default (1 GiB), as `get_json` gives it.
const ZENOH_MAX_MESSAGE_SIZE: &str = "1073741824";

fn endpoints(list: &[String]) -> String {
    serde_json::to_string(list).unwrap_or_else(|_| "[]".to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> ControllerConfig {
        let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/reach.json");
        let behaviour = strata_schemas::from_json_slice(&std::fs::read(spec).unwrap()).unwrap();
        ControllerConfig::new(Id::new("jvrc1").unwrap(), "robots/jvrc1", behaviour)
    }

    fn refused_field(c: &ControllerConfig) -> Option<&'static str> {
        match c.validate() {
            Err(ControllerError::Config { field, .. }) => Some(field),
            _ => None,
        }
    }

    #[test]
    fn a_fault_drill_reads_as_kind_colon_cycle_and_nothing_else() {
        assert_eq!("panic:12".parse(), Ok(FaultDrill::Panic(12)));
        assert_eq!("stall:0".parse(), Ok(FaultDrill::Stall(0)));
        for bad in [
            "panic",
            "panic:",
            "panic:-1",
            "stall:1.5",
            "boom:3",
            ":3",
            "",
        ] {
            assert!(bad.parse::<FaultDrill>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_realtime_priority_outside_1_to_99_is_refused_by_name() {
        let mut c = config();
        for p in [0, 100, 255] {
            c.realtime_priority = Some(p);
            assert_eq!(refused_field(&c), Some("realtime_priority"), "{p}");
        }
        for p in [1, 80, 99] {
            c.realtime_priority = Some(p);
            assert!(c.validate().is_ok(), "{p}");
        }
    }

    #[test]
    fn a_realtime_priority_needs_real_time_pacing() {
        let mut c = config();
        c.realtime_priority = Some(80);
        c.backend = Backend::InProcess {
            sim: SimConfig::default(),
            clock: Clock::Simulated,
        };
        assert_eq!(refused_field(&c), Some("realtime_priority"));
        c.backend = Backend::External;
        assert!(c.validate().is_ok());
    }

    fn max_message_size(c: &zenoh::Config) -> String {
        c.get_json(MAX_MESSAGE_SIZE_KEY).unwrap()
    }

    #[test]
    fn zenoh_sessions_take_messages_up_to_strata_s_maximum_not_a_gibibyte() {
        let c = zenoh_config(&[], &[], None).unwrap();
        assert_eq!(max_message_size(&c), MAX_MESSAGE_SIZE.to_string());
        assert_eq!(
            max_message_size(&zenoh::Config::default()),
            ZENOH_MAX_MESSAGE_SIZE,
            "zenoh's default moved"
        );
        let dir = std::env::temp_dir().join(format!("strata-zenoh-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plain = dir.join("plain.json5");
        std::fs::write(&plain, r#"{ mode: "peer" }"#).unwrap();
        let c = zenoh_config(&[], &[], Some(&plain)).unwrap();
        assert_eq!(max_message_size(&c), MAX_MESSAGE_SIZE.to_string());
        let own = dir.join("own.json5");
        std::fs::write(
            &own,
            r#"{ transport: { link: { rx: { max_message_size: 1000000 } } } }"#,
        )
        .unwrap();
        let c = zenoh_config(&[], &[], Some(&own)).unwrap();
        assert_eq!(
            max_message_size(&c),
            "1000000",
            "the file's own value is kept"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_slew_limit_must_be_positive_and_finite() {
        let mut c = config();
        for r in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            c.max_torque_rate = Some(r);
            assert_eq!(refused_field(&c), Some("max_torque_rate"), "{r}");
        }
        c.max_torque_rate = Some(500.0);
        assert!(c.validate().is_ok());
    }

    #[test]
    fn bad_rates_are_refused_by_name() {
        let mut c = config();
        c.rate = f64::NAN;
        assert_eq!(refused_field(&c), Some("rate"));
        c.rate = 1000.0;
        c.publish_rate = 2000.0;
        assert_eq!(refused_field(&c), Some("publish_rate"));
    }
}
