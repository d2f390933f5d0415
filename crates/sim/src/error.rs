//! Error types: [`SimError`] for set-up calls, the `Copy` [`StepError`] for
//! the real-time step.

use strata_model::CollisionError;
use thiserror::Error;

/// Why a simulator could not be built or a set-up call was refused.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The collision description does not fit the model.
    #[error(transparent)]
    Collision(#[from] CollisionError),
    /// A name is not a link (frame) of the model.
    #[error("unknown link '{name}'")]
    UnknownLink {
        /// The name.
        name: String,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    WrongSize {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which argument.
        what: &'static str,
    },
    /// A configuration field is out of range.
    #[error("invalid configuration field {field}: {reason}")]
    InvalidConfig {
        /// The field, e.g. `contact.baumgarte`.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The model cannot be simulated.
    #[error("unsupported model: {reason}")]
    UnsupportedModel {
        /// Why.
        reason: String,
    },
    /// An obstacle is malformed.
    #[error("obstacle '{name}': {reason}")]
    InvalidObstacle {
        /// The obstacle's name.
        name: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A push could not be parsed or is out of range.
    #[error("invalid push '{text}': {reason}")]
    InvalidPush {
        /// The push as given.
        text: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A step failed during a run.
    #[error("step failed: {0}")]
    Step(#[from] StepError),
    /// No room for another simultaneous push.
    #[error("at most {max} pushes can be pending at once")]
    TooManyPushes {
        /// The capacity.
        max: usize,
    },
}

/// Why a step was refused or failed. Small and `Copy`, for the control cycle;
/// the state is unchanged when a step is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum StepError {
    /// The torque vector does not have one entry per actuated DoF.
    #[error("torque vector has length {got}, expected {expected}")]
    WrongTorqueCount {
        /// Its length.
        got: usize,
        /// `nv - 6` for a floating base, `nv` otherwise.
        expected: usize,
    },
    /// A commanded torque is NaN or infinite.
    #[error("commanded torque {index} is not finite")]
    NonFiniteTorque {
        /// Index in the actuated torque vector.
        index: usize,
    },
    /// The joint-space inertia matrix lost positive definiteness.
    #[error("the joint-space inertia matrix is not positive definite")]
    SingularMassMatrix,
    /// The new state is not finite; the simulation blew up and the state was not updated.
    #[error("the simulation diverged (non-finite state)")]
    Diverged,
}
