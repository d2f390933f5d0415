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
//! already validated and converted by the off-loop [`realtime::Host`].
//! Goals and gains go through latest-value slots, one per primitive and
//! behaviour: a newer value replaces one the loop has not taken yet (its
//! fields that the newer one leaves unset are kept; counted as
//! `inputs_coalesced`), so a flood never blocks and never fills a queue.
//! Behaviours, obstacles, read-outs and policy actions go through a
//! reserved lane, a preallocated SPSC ring (`rtrb`) that goals and gains do
//! not use, and of which obstacles leave [`realtime::LANE_RESERVE`] places
//! free. A new behaviour arrives fully built, with its obstacle buffers
//! grown; whatever owns heap memory (a goal, a retired hierarchy, a filled
//! read-out buffer, an action) goes back out through a returns ring and is
//! freed off the loop. A full ring refuses and the refusal is counted.
//! `tests/no_alloc.rs` proves it with a counting allocator around the cycle
//! while every input kind is in flight.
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
//! dropped inputs and outputs, the latency from a goal's arrival at the
//! subscriber to the first torques computed with it, and the inputs
//! applied, coalesced and rejected.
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
//! - Loop death: a cycle that panics (caught, the loop then commands the
//!   damping hold), a simulator step that fails, or no cycle for
//!   [`ControllerConfig::stall_timeout`] (wall clock; with the simulated
//!   clock at least [`SIMULATED_STALL_TIMEOUT`], as its cycles have no
//!   deadline; a stalled loop is aborted to damping if it ever resumes):
//!   a final `damping` command (external backend), a `controller` `down`
//!   event with the reason, the `alive` token withdrawn, and
//!   [`ControllerHandle::failed`] resolves with the reason (`strata
//!   controller` and `strata up` then exit non-zero with it).
//! - A panic in a subscriber callback, a query handler or the drain thread
//!   is caught and logged; that subscriber, queryable or thread goes on.
//! - Slew limit: with [`ControllerConfig::max_torque_rate`] (off by
//!   default), no commanded torque changes by more than that rate times the
//!   period from one cycle to the next (after saturation; the first torque
//!   command, and the first after a damping command, start the limit).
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
//! | `obstacles` | sub | JSON array of `ShapeMsg`: replaces the world obstacles of the controller and of the in-process simulator; a shape's optional `velocity` (of its centre, a capsule's midpoint) and `angular_velocity` (about that point) enter the obstacle constraint's distance rate and move and turn it between updates, and one without a velocity gets an estimate (`realtime/moving.rs`; angular velocities are never estimated) |
//! | `behaviour` | query | see below |
//! | `body` | query | `BodyMsg`: link frames and collision capsules placed from the latest robot state, and the world obstacles; an `ErrorMsg` (`not_applicable`) before the first state |
//! | `actions` | query | `ActionMsg`: a policy's goals, checked all or nothing, applied together in one cycle from the reserved lane; replies the accepted `ActionMsg` or an `ErrorMsg` |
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
//! Bad input on any key — a payload over its key's maximum (`too_large`,
//! checked before a byte is parsed: [`MAX_GOAL_PAYLOAD`] for goals and
//! gains, [`MAX_OBSTACLES_PAYLOAD`], [`MAX_STATE_PAYLOAD`],
//! [`MAX_ACTION_PAYLOAD`], [`MAX_BEHAVIOUR_PAYLOAD`]), malformed JSON,
//! non-finite numbers, wrong sizes, out-of-range values, a primitive not in
//! the active behaviour (`unknown_primitive`), a field the primitive's kind
//! does not have (`not_applicable`) — is refused with a `rejected_input`
//! event (and an error reply on queries) and never reaches the loop.
//! Payloads are parsed and converted before the host's lock is taken; only
//! the check against a copy of the active hierarchy that never runs, and
//! the queueing, hold it. A goal or action that reaches the loop after its
//! behaviour was replaced is dropped with a `rejected_input` event.
//! Rejection events are coalesced: the first refusal of a key and code in
//! an interval of [`realtime::REJECTION_INTERVAL`] loop time is published
//! at once, the ones after it as one event whose `count` says how many;
//! an interval tells [`realtime::MAX_REJECTION_REASONS`] keys and codes
//! apart and counts refusals beyond them in one more event.
//!
//! Sessions: [`zenoh_config`] gives peer mode, multicast scouting off and
//! explicit endpoints, or a user's configuration file; either way messages
//! of at most [`MAX_MESSAGE_SIZE`] (4 MiB instead of Zenoh's 1 GiB, unless
//! the file sets its own).
//!
//! ## Limits
//! - The in-process simulator has [`strata_control::MAX_OBSTACLES`]
//!   obstacle slots, parked far below the ground when unused (the obstacle
//!   update then never allocates); they move with the controller's
//!   obstacles between updates.
//! - Real-time pacing uses the operating system's sleep; a cycle later than
//!   a period is not made up.
//! - Read-outs (Jacobian, effective mass) are of the last cycle and are
//!   answered within one cycle; a read before the first cycle has 0 rows.
//! - Publications leave through a drain thread polling every 250 us, so a
//!   command of the external backend leaves up to that much after its cycle.
//! - After the loop died, subscribers and queryables stay declared (the
//!   `alive` token is what says the controller is gone) but nothing reaches
//!   a loop any more; a query whose handler panicked gets no reply.
//! - A goal on the reserved lane (an action) and one in a slot put before
//!   it: the action's wins, with the slot's other fields merged under it.
//! - With the shipped gains, JVRC-1 in strata-sim keeps standing for small
//!   hand steps (a few cm) but falls for a 10 cm step of the right hand.
#![warn(missing_docs)]

mod body;
mod config;
pub mod direct;
mod error;
mod limits;
pub mod realtime;
pub mod record;
pub mod replay;
mod service;
mod stats;

pub use config::{
    Backend, Clock, ControllerConfig, FaultDrill, LoopTimings, MAX_RATE, PRIORITY_RANGE,
    zenoh_config,
};
pub use direct::DirectRecorder;
pub use error::ControllerError;
pub use limits::{
    MAX_ACTION_PAYLOAD, MAX_BEHAVIOUR_PAYLOAD, MAX_GOAL_PAYLOAD, MAX_MESSAGE_SIZE,
    MAX_OBSTACLES_PAYLOAD, MAX_STATE_PAYLOAD,
};
pub use realtime::Scheduling;
pub use record::{RecordConfig, RecordError, RecordingMeta};
pub use replay::{Divergence, ReplayError, ReplayReport, recording_meta, replay};
pub use service::{ControllerHandle, SIMULATED_STALL_TIMEOUT, start};
pub use stats::{LoopReport, LoopStats};
