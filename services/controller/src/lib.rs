//! # strata-controller
//!
//! Strata's control service (DESIGN.md §2 and §5): a real-time loop that
//! runs a `strata-control` hierarchy against a robot — the in-process
//! `strata-sim` or an external robot speaking the robot protocol — and the
//! Zenoh API that exposes every primitive.
//!
//! ```no_run
//! # async fn run(behaviour: strata_schemas::BehaviourSpec) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
//! use strata_controller::{ControllerConfig, start, zenoh_config};
//! use strata_schemas::keys::Id;
//! let session = zenoh::open(zenoh_config(&["tcp/127.0.0.1:7447".into()], &[], None)?).await?;
//! let config = ControllerConfig::new(Id::new("jvrc1")?, "robots/jvrc1", behaviour);
//! let controller = start(session, config).await?;
//! println!("{}", controller.stats());
//! println!("{}", controller.shutdown().await);
//! # Ok(()) }
//! ```
//!
//! ## The loop ([`realtime`])
//! One dedicated thread per controller ([`realtime::RtLoop`]), at a fixed
//! rate (1 kHz by default, up to [`MAX_RATE`]). Each cycle: read the robot
//! state, apply the queued inputs, run the hierarchy (two of them, their
//! torques blended over [`ControllerConfig::blend_time`] by
//! [`strata_control::Switcher`], while a behaviour swap is in progress),
//! write the torques (step the simulator or queue a command), send the
//! outputs. The cycle allocates and frees nothing, takes
//! no lock, formats nothing and never waits on the network: inputs arrive
//! through preallocated SPSC rings (`rtrb`) already validated and converted
//! by the off-loop [`realtime::Host`]; a new behaviour arrives fully built,
//! with its obstacle buffers grown; whatever owns heap memory (a goal's
//! posture vector, a retired hierarchy, a filled read-out buffer) goes back
//! out through a returns ring and is freed off the loop. A full ring refuses
//! and the refusal is counted. `tests/no_alloc.rs` proves it with a counting
//! allocator around the cycle while every input kind is in flight.
//!
//! Clocks: [`Clock::RealTime`] sleeps to each deadline; [`Clock::Simulated`]
//! (in-process simulator only) runs cycles back to back, each advancing the
//! simulated time by one period, so tests do not depend on wall-clock speed.
//! Stamps are the robot's time: the simulator's, or the `stamp` of the
//! external robot's state.
//!
//! The loop measures itself ([`LoopStats`]): compute time (median, p99,
//! max, 1 us bins), period jitter (real-time pacing), deadline misses (an
//! event at most once per [`ControllerConfig::deadline_event_interval`]),
//! dropped inputs and outputs, and the latency from a goal's arrival at the
//! subscriber to the first torques computed with it.
//!
//! ## Watchdogs and safe hold
//! - A goal with `"continuous": true` (teleoperation) whose stream is silent
//!   for [`ControllerConfig::goal_timeout`] (controller time): the primitive
//!   holds the position (and orientation) it had in that cycle, at rest;
//!   event `{"type":"watchdog","tripped":"goal_stream","primitive":..}`.
//! - External backend, no robot state for [`ControllerConfig::state_timeout`]:
//!   the controller commands `damping` every cycle and reports
//!   `{"type":"watchdog","tripped":"robot_state"}`; a `controller` `up` event
//!   when states resume.
//! - A failed cycle (non-finite state or torque): damping hold
//!   (`tau = -hold_damping * qdot`) and a `controller` `down` event.
//! - [`ControllerHandle::shutdown`] ramps the torques to the damping hold
//!   over [`ControllerConfig::shutdown_ramp`], sends a final `damping`
//!   command (external backend), stops, and reports ([`LoopReport`]).
//!
//! ## Zenoh contract (DESIGN.md §5; payloads of `strata-schemas`)
//! | key (`strata/<robot>/...`) | | |
//! |---|---|---|
//! | `primitives/<p>/state` | pub | `PrimitiveStateMsg` of every primitive of the active behaviour at [`ControllerConfig::publish_rate`] |
//! | `primitives` | query | JSON array of `PrimitiveInfo` |
//! | `primitives/<p>/jacobian` | query | `JacobianMsg` of the last cycle (`J`, `J*`, DoF names, row labels) |
//! | `primitives/<p>/effective_mass` | query | `EffectiveMassMsg` (`Lambda`, `Lambda*`) |
//! | `primitives/<p>/goal` | sub | `GoalMsg` |
//! | `primitives/<p>/gains` | sub | `GainsMsg` (merged into the current gains) |
//! | `obstacles` | sub | JSON array of `ShapeMsg`: replaces the world obstacles of the controller and of the in-process simulator |
//! | `behaviour` | query | see below |
//! | `events` | pub | `EventMsg`: feasibility flips, activations, rejected inputs, watchdogs, deadline misses, controller up/down |
//! | `telemetry` | pub | `TelemetryMsg` at [`ControllerConfig::telemetry_rate`] |
//! | `state` / `command` | sub / pub | the robot protocol (external backend; see `strata-schemas`) |
//! | `alive` | liveliness | declared last by [`start`]: when it is seen, every subscriber and queryable is |
//!
//! Behaviour: a get on `strata/<robot>/behaviour` without payload replies the
//! active `BehaviourSpec`. A get with a `BehaviourSpec` payload validates it
//! and builds it off the loop (`strata_behaviours::build_controller`:
//! `to_spec`, `obstacles`, `Controller::new`, paths by `locate`), swaps it in with blending and replies the accepted spec;
//! its `obstacles` replace the world's. On failure the reply is a
//! `reply_err` carrying an `ErrorMsg` (`code`, `message`, `path`) and a
//! `rejected_input` event is published.
//!
//! Bad input on any key — malformed JSON, non-finite numbers, wrong sizes,
//! out-of-range values, a primitive not in the active behaviour
//! (`unknown_primitive`), a field the primitive's kind does not have
//! (`not_applicable`) — is refused with a `rejected_input` event (and an
//! error reply on queries) and never reaches the loop. Goals and gains are
//! checked against a copy of the active hierarchy that never runs. A goal
//! that reaches the loop after its behaviour was replaced is dropped with a
//! `rejected_input` event.
//!
//! Sessions: [`zenoh_config`] gives peer mode, multicast scouting off and
//! explicit endpoints, or a user's configuration file.
//!
//! ## Limits
//! - The in-process simulator has [`strata_control::MAX_OBSTACLES`]
//!   obstacle slots, parked far below the ground when unused (the obstacle
//!   update then never allocates); obstacles are static.
//! - Real-time pacing uses the operating system's sleep; a cycle later than
//!   a period is not made up.
//! - Read-outs (Jacobian, effective mass) are of the last cycle and are
//!   answered within one cycle; a read before the first cycle has 0 rows.
//! - Publications leave through a drain thread polling every 250 us, so a
//!   command of the external backend leaves up to that much after its cycle.
//! - With the shipped gains, JVRC-1 in strata-sim keeps standing for small
//!   hand steps (a few cm) but falls for a 10 cm step of the right hand.
#![warn(missing_docs)]

mod config;
mod error;
pub mod realtime;
mod service;
mod stats;

pub use config::{Backend, Clock, ControllerConfig, MAX_RATE, PRIORITY_RANGE, zenoh_config};
pub use error::ControllerError;
pub use realtime::Scheduling;
pub use service::{ControllerHandle, start};
pub use stats::{LoopReport, LoopStats};
