//! # strata-schemas
//!
//! The wire contract of Strata (DESIGN.md §5): the Zenoh key expressions,
//! the JSON payloads that travel on them, the behaviour composition the
//! HTTP supervisor accepts, and their JSON Schemas. Data types only (serde
//! and schemars) and the wire's own rules (ids, finite numbers, unit
//! quaternions, shapes of matrices: [`check`]): no I/O, no threads, no
//! async, and no Strata math crate, so that a client that only speaks the
//! wire builds this crate alone. The conversions into and out of
//! `strata-control` and `strata-model` types, which validate what needs
//! the controller's types or limits (a behaviour into a hierarchy, goals,
//! gains, obstacles, the robot protocol against a model), live in
//! `strata-behaviours`; between them, input is checked at the boundary so
//! that nothing malformed, non-finite, of the wrong size or out of range
//! reaches the control cycle.
//!
//! ## Keys and payloads
//! | key (`strata/<robot>/...`) | direction | payload |
//! |---|---|---|
//! | `state` | robot -> controller | [`RobotStateMsg`] |
//! | `command` | controller -> robot | [`CommandMsg`] |
//! | `primitives` | query | a JSON array of [`PrimitiveInfo`] |
//! | `primitives/<p>/state` | published | [`PrimitiveStateMsg`] |
//! | `primitives/<p>/jacobian` | query | [`JacobianMsg`] |
//! | `primitives/<p>/effective_mass` | query | [`EffectiveMassMsg`] |
//! | `primitives/<p>/goal` | subscribed | [`GoalMsg`] |
//! | `primitives/<p>/gains` | subscribed | [`GainsMsg`] |
//! | `behaviour` | query | [`BehaviourSpec`] |
//! | `body` | query | [`BodyMsg`]: link frames, collision capsules and obstacles in the world |
//! | `events` | published | [`EventMsg`] |
//! | `telemetry` | published | [`TelemetryMsg`] |
//! | `obstacles` | subscribed | [`ObstaclesMsg`]: a JSON array of at most [`MAX_OBSTACLES`] [`ShapeMsg`], each with an optional `velocity` (m/s, of its centre or a capsule's midpoint) and `angular_velocity` (rad/s, world axes, about that point) |
//! | `actions` | query | [`ActionMsg`]: the supervisor's policy goals, on a reserved lane |
//! | `alive` | liveliness token | none |
//!
//! [`keys`] builds and parses them; robot ids and primitive names are
//! `[a-z0-9_]`, 1 to 64 characters. Every payload is a JSON object with
//! snake_case fields; unknown fields are refused, so a typo never passes
//! silently. Conventions are DESIGN.md §3: SI units, spatial vectors linear
//! first, world axes, quaternions `[x, y, z, w]`, stamps in seconds.
//!
//! A refused payload gives a [`WireError`]: a stable snake_case `code`
//! (listed in [`code`]), a message, and the JSON `path` of the field
//! (`levels[2].primitives[0].gains.stiffness`). Parse with [`from_json`] or
//! [`from_json_slice`] to get one for serde's own errors too; the controller
//! answers a bad query with an [`ErrorMsg`] and reports a bad write as a
//! `rejected_input` [`EventMsg`].
//!
//! ## The robot protocol
//! What a hardware driver (or the simulator) implements to be driven by the
//! controller:
//! 1. Publish a [`RobotStateMsg`] on `strata/<robot>/state` at the control
//!    rate: `stamp` (s, a monotonic robot clock), `q` and `v` in the model's
//!    conventions (floating base first: `q = [p (3), quat x y z w (4),
//!    joints]`, `v = [v (3), w (3), joint rates]`, the base twist in the base
//!    frame; joints in the URDF's depth-first order), optionally the
//!    measured `contact_forces` and the `dof_names` the controller will check.
//!    A measured wrench is the environment's on the robot, world axes,
//!    named after a sole of the collision model (torque about its centre)
//!    or a force sensor of the robot folder's `sensors.json` (torque about
//!    its frame's origin), with its own `stamp` if sampled on another
//!    clock; a task that reads a sensor holds when its reading is missing,
//!    or more than 20 ms older than the state.
//! 2. Subscribe to `strata/<robot>/command`. A [`CommandMsg`] with
//!    `"mode":"torque"` carries one torque per actuated joint (`tau`, same
//!    order, no base) computed from the state of the same `stamp`; apply it
//!    until the next command. `"mode":"damping"` asks for a safe hold: damp
//!    every joint with the driver's own damping.
//! 3. Hold safely on its own too: when no command arrives for a few control
//!    periods, or a command answers a stamp much older than the latest
//!    state, switch to damping. The controller stops commanding when states
//!    stop arriving (a `watchdog` event with `"tripped":"robot_state"`).
//!
//! ```json
//! {"stamp": 12.001, "q": [0, 0, 0.8, 0, 0, 0, 1, 0.1, ...], "v": [0, 0, 0, 0, 0, 0, 0, ...]}
//! {"stamp": 12.001, "mode": "torque", "tau": [1.5, -0.2, ...]}
//! ```
//!
//! ## JSON Schema
//! [`all_schemas`] generates a draft 2020-12 schema for every payload; they
//! are committed as `schemas/json/<name>.schema.json`, so that a client in
//! any language can validate, and a test fails when they drift from the
//! types (`cargo run -p strata-schemas --bin generate-schemas` rewrites them).
//!
//! ## Limits
//! - Every list has a maximum, checked while parsing: a list is refused
//!   with `too_many` (at the list's path) at its first value beyond the
//!   cap, which is skipped unread, so that no payload makes the parser
//!   store more than the caps allow. The caps, also the schemas' `maxItems`:
//!
//!   | list | at most |
//!   |---|---|
//!   | a goal's `velocity`, `acceleration`, `force`, `measured_force`; a per-axis gain | [`MAX_SPATIAL`] (6) |
//!   | a goal's `posture`; a state's `v` and `dof_names`; a command's `tau` and `dof_names`; a kind's `joints` | [`MAX_DOFS`] (128, the controller's preallocated `nv`) |
//!   | a state's `q` | [`MAX_DOFS`]` + 1` (a floating base's quaternion) |
//!   | a state's `contact_forces` | [`MAX_CONTACTS`] (16) |
//!   | the obstacles ([`ObstaclesMsg`], a behaviour's `obstacles`) | [`MAX_OBSTACLES`] (8, `strata_control::MAX_OBSTACLES`) |
//!   | a behaviour's levels | [`MAX_LEVELS`] (32) |
//!   | primitives, in a level and in a whole behaviour | [`MAX_PRIMITIVES`] (64) |
//!   | an obstacle kind's `capsules` | [`MAX_CAPSULES`] (64) |
//!   | a self-collision kind's `pairs` | [`MAX_CAPSULE_PAIRS`] (2016: every pair of 64 capsules) |
//!   | a symmetry kind's `pairs` | [`MAX_MIRROR_PAIRS`] (64) |
//!
//!   A tagged object (a kind, a shape) is buffered to keep its errors'
//!   paths, within at most 8 fields, 3 levels of nesting and lists of
//!   [`MAX_CAPSULE_PAIRS`] values (`too_many` beyond). Strings (names, a
//!   description) have no cap of their own here: the message size bounds
//!   them; ids are 1 to 64 characters once parsed.
//! - JSON carries no NaN or infinity: non-finite numbers are refused
//!   (`1e400` and `NaN` literals give `non_finite`). An unlimited maximum
//!   velocity is written `null`; a `null` `max_force` is the robot's force
//!   cap (see below).
//! - Magnitudes need the model and the loop rate, so they are checked by
//!   `strata_control::Controller` (`strata_control::bounds`): every row's
//!   stiffness and damping must give a stable discrete loop at the period
//!   with a gain margin of 2 (`Kd dt < 1`, `Kp dt^2 + 2 Kd dt < 2`,
//!   `Kp dt < 2 Kd`: no stiffness without damping; impedance: over the
//!   inertia), `force_gain < 0.5`, and velocity goals, feed-forward
//!   accelerations, force goals, measured forces and `max_force` stay
//!   within caps from the robot's weight and reach (10 m g, 10 g, ...);
//!   refusals are `out_of_range` with the bound in the message.
//! - A goal's 3-value spatial vector is the linear part; a per-axis gain's 3
//!   values apply to the linear and the angular rows alike.
//! - What needs the robot model (frame, joint and geometry names, posture
//!   limits, row counts) is checked by `strata_control::Controller::new`;
//!   `strata_behaviours::BehaviourSpecExt::locate` puts the JSON path on
//!   its errors.
//! - The schemas describe structure (types, array lengths, tags, required
//!   and unknown fields) and simple ranges. Finiteness, unit quaternions,
//!   names and rules that relate fields (`activation_distance >
//!   safety_distance`, level order) are checked by the conversions only.
#![warn(missing_docs)]

mod action;
pub mod behaviour;
mod bounded;
mod error;
mod event;
mod gains;
mod goal;
pub mod keys;
mod loop_stats;
mod robot;
mod schema;
mod telemetry;

pub use action::{ActionGoal, ActionMsg, MAX_ACTION_GOALS};
pub use behaviour::{
    BehaviourSpec, CategoryMsg, KindMsg, LawMsg, LevelMsg, MirrorPairMsg, ObstaclesMsg, OptionsMsg,
    Policy, PrimitiveMsg, ShapeMsg,
};
pub use bounded::{
    BoundedVec, MAX_CAPSULE_PAIRS, MAX_CAPSULES, MAX_CONTACTS, MAX_DOFS, MAX_LEVELS,
    MAX_MIRROR_PAIRS, MAX_OBSTACLES, MAX_PRIMITIVES, MAX_SPATIAL,
};
pub use error::{ErrorMsg, WireError, code, from_json, from_json_slice};
pub use event::{ControllerStatus, EventMsg, Watchdog};
pub use gains::{GainsMsg, PerAxis};
pub use goal::{GoalMsg, QUATERNION_TOLERANCE};
pub use loop_stats::{BaseEstimateMsg, BaseTruthMsg, MAX_SOLES, TelemetryMsg};
pub use robot::{CommandMode, CommandMsg, ContactForceMsg, ImuMsg, RobotStateMsg, WrenchAxes};
pub use schema::{all_schemas, schema_files};
pub use telemetry::{
    BodyMsg, CapsuleMsg, EffectiveMassMsg, JacobianMsg, LinkMsg, PrimitiveInfo, PrimitiveStateMsg,
};

/// The wire's value rules and JSON path building, for the conversions that
/// live beside the controller (`strata-behaviours`): every refusal there is
/// worded and located as it is here.
pub mod check {
    pub use crate::error::{check_finite, join};
    pub use crate::gains::check_number;
    pub use crate::goal::unit_quaternion;
    pub use crate::keys::check_id;
}
