//! # strata-behaviours
//!
//! Where the wire meets the controller. `strata-schemas` holds the wire
//! types and their rules and knows nothing of the math crates; this crate
//! is the side that needs both, and holds every conversion between them:
//!
//! - a behaviour composition into a hierarchy: [`BehaviourSpecExt`]
//!   (`to_spec`, `obstacles`, and `locate`, which puts the JSON path of the
//!   field at fault on a refusal of `Controller::new`), with
//!   [`PrimitiveMsgExt`], [`KindMsgExt`], [`OptionsMsgExt`] and
//!   [`ShapeMsgExt`] / [`shapes`] for its parts, and [`sensor_uses`]: which
//!   primitives read which of the robot's force sensors;
//! - world obstacles and their motion both ways: [`shapes`],
//!   [`given_velocities`] / [`velocities`] (of each shape's centre, a
//!   capsule's midpoint), [`angular_velocities`] (about that point) and
//!   [`shape_msg`]; velocities and angular velocities are refused in a
//!   behaviour's own obstacles, which are fixed;
//! - goals and gains both ways: [`GoalMsgExt`] / [`goal_msg`],
//!   [`GainsMsgExt`] / [`gains_msg`]; kinds, categories and laws:
//!   [`kind_msg`], [`to_category`] / [`category_msg`], [`to_law`] /
//!   [`law_msg`];
//! - the controller's outputs as wire messages: [`primitive_state_msg`],
//!   [`primitive_info`], [`row_labels`], [`cycle_events`], and its refusals
//!   as wire errors: [`wire_error`];
//! - the robot protocol checked against a `Model`: [`ModelCheck`];
//! - the one behaviour loader ([`read_behaviour`], [`read_library`],
//!   [`library_files`]: `robots/<robot>/behaviours/*.json`, sorted, errors
//!   naming the file) and the one behaviour -> controller conversion
//!   ([`build_controller`]), used by the CLI, the supervisor, the controller
//!   service and the scenarios.
//!
//! Conversions from the wire validate as they convert, and every error is a
//! [`strata_schemas::WireError`] whose path names the field
//! (`levels[2].primitives[0].gains.stiffness`); the wire's own value rules
//! (finite numbers, unit quaternions, ids) come from
//! [`strata_schemas::check`]. Wire types have no methods from this crate
//! except through its extension traits: bring the trait into scope
//! (`use strata_behaviours::BehaviourSpecExt;`) to call `spec.to_spec()`.
//!
//! ## Limits
//! - Lists are bounded while parsing, by `strata-schemas` (its `## Limits`:
//!   6 values per spatial vector or per-axis gain, 128 DoFs, 8 obstacles,
//!   32 levels, 64 primitives in a behaviour, 64 capsules, 2016 capsule
//!   pairs, 64 mirror pairs); [`shapes`] checks the obstacle cap again for
//!   lists built in Rust (`too_many`).
//! - Magnitudes are `strata_control::Controller`'s (`strata_control::bounds`),
//!   reached through [`build_controller`] and `set_gains` / `set_goal`, and
//!   located here (`levels[3].primitives[0].gains.stiffness`,
//!   `goal.acceleration`; code `out_of_range`, the bound in the message): at
//!   the controller's period (1 ms until `Controller::set_period`) every
//!   row's loop must be stable with a gain margin of 2 (`Kd dt < 1`,
//!   `Kp dt^2 + 2 Kd dt < 2`, `Kp dt < 2 Kd`, over the inertia for the
//!   impedance law), `force_gain < 0.5`; velocity goals (`sqrt(2 · 10 g · L)`
//!   m/s), feed-forward accelerations (10 g), force goals, measured forces
//!   and `max_force` (10 times the robot's weight, N; times its reach `L`
//!   for N m) stay within the robot's caps. A `null` `max_force` is that
//!   force cap: every task's is finite.
//!
//! ## What it is not
//! No I/O but reading behaviour files, no threads, no async, no network: it
//! is not the controller service (`strata-controller`) nor the supervisor's
//! library (`strata-supervisor` keeps its in-memory library and its
//! fallback checks). It adds no rule of its own to the wire: a payload is
//! refused here exactly when the controller would refuse it.
#![warn(missing_docs)]

mod behaviour;
mod build;
mod error;
mod gains;
mod goal;
mod kind;
mod library;
mod protocol;
mod readout;
mod shape;

pub use behaviour::{BehaviourSpecExt, OptionsMsgExt, PrimitiveMsgExt, SensorUse, sensor_uses};
pub use build::build_controller;
pub use error::wire_error;
pub use gains::{GainsMsgExt, gains_msg};
pub use goal::{GoalMsgExt, goal_msg};
pub use kind::{KindMsgExt, category_msg, kind_msg, law_msg, to_category, to_law};
pub use library::{
    LIBRARY_DIR, LoadError, behaviour_path, library_dir, library_files, read_behaviour,
    read_library,
};
pub use protocol::{ModelCheck, StateShape};
pub use readout::{cycle_events, primitive_info, primitive_state_msg, row_labels};
pub use shape::{ShapeMsgExt, angular_velocities, given_velocities, shape_msg, shapes, velocities};
