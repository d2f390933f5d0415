//! Errors of `strata-control`.

use thiserror::Error;

/// Building a hierarchy or writing a goal or gain failed. Every variant
/// names what is wrong; nothing invalid reaches the cycle.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// A frame (URDF link) name is not part of the model.
    #[error("unknown frame '{name}' in primitive '{primitive}'")]
    UnknownFrame {
        /// The primitive.
        primitive: String,
        /// The name.
        name: String,
    },
    /// A joint name is not a degree of freedom of the model.
    #[error("unknown joint '{name}' in primitive '{primitive}'")]
    UnknownJoint {
        /// The primitive.
        primitive: String,
        /// The name.
        name: String,
    },
    /// A collision capsule or sole name is not in the robot's collision model.
    #[error("unknown collision geometry '{name}' in primitive '{primitive}'")]
    UnknownGeometry {
        /// The primitive.
        primitive: String,
        /// The name.
        name: String,
    },
    /// A primitive needs the robot's collision model and none was given.
    #[error("primitive '{primitive}' needs the robot's collision model")]
    NoCollisionModel {
        /// The primitive.
        primitive: String,
    },
    /// Two primitives share a name.
    #[error("duplicate primitive name '{name}'")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// No primitive has this name.
    #[error("unknown primitive '{name}'")]
    UnknownPrimitive {
        /// The name.
        name: String,
    },
    /// A primitive sits in a level of another category.
    #[error("primitive '{primitive}' of category {kind} cannot be in a {level} level")]
    WrongCategory {
        /// The primitive.
        primitive: String,
        /// Its category.
        kind: &'static str,
        /// The level's category.
        level: &'static str,
    },
    /// Levels are ordered against the hierarchy (supports, constraints,
    /// balance, tasks, postures).
    #[error("level '{level}' ({category}) cannot come after a {previous} level")]
    LevelOrder {
        /// The level.
        level: String,
        /// Its category.
        category: &'static str,
        /// The category before it.
        previous: &'static str,
    },
    /// A number is NaN or infinite.
    #[error("non-finite value in {field} of '{primitive}'")]
    NonFinite {
        /// The primitive.
        primitive: String,
        /// The field.
        field: &'static str,
    },
    /// A vector has the wrong length.
    #[error("{field} of '{primitive}' has {got} values, expected {expected}")]
    WrongSize {
        /// The primitive.
        primitive: String,
        /// The field.
        field: &'static str,
        /// Values given.
        got: usize,
        /// Values expected.
        expected: usize,
    },
    /// A value is outside its allowed range (negative gain, zero inertia,
    /// a safety distance above the activation distance, ...).
    #[error("{field} of '{primitive}' is out of range: {reason}")]
    OutOfRange {
        /// The primitive.
        primitive: String,
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// A goal or gain field that this primitive kind does not have.
    #[error("primitive '{primitive}' ({kind}) has no {field}")]
    NotApplicable {
        /// The primitive.
        primitive: String,
        /// Its kind.
        kind: &'static str,
        /// The field.
        field: &'static str,
    },
    /// The hierarchy is empty or has too many rows for the workspace limits.
    #[error("invalid hierarchy: {reason}")]
    Invalid {
        /// Why.
        reason: String,
    },
}

/// A cycle could not produce torques. `Copy`, so it can be returned from the
/// real-time loop without allocating; the caller falls back to a safe hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum CycleError {
    /// The robot state has the wrong size.
    #[error("robot state has the wrong size")]
    WrongStateSize,
    /// The robot state contains NaN or infinity.
    #[error("robot state is not finite")]
    NonFiniteState,
    /// The computation produced a non-finite torque (numerical failure).
    #[error("the hierarchy produced a non-finite torque")]
    NonFiniteTorque,
}
