//! The error type of `strata-model`.

use thiserror::Error;

/// Everything that can go wrong while building a [`crate::Model`] or calling
/// an algorithm with inputs of the wrong shape. Every variant names the
/// element at fault.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("cannot read {path}: {message}")]
    Io {
        /// The path given.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// The input is a xacro file; expand it to plain URDF first
    /// (`xacro in.urdf.xacro > out.urdf`).
    #[error("{path} is a xacro file; expand it first (xacro FILE > robot.urdf)")]
    Xacro {
        /// The path or a description of the input.
        path: String,
    },
    /// The XML is malformed or does not follow the URDF schema.
    #[error("malformed URDF: {message}")]
    Malformed {
        /// The parser's message.
        message: String,
    },
    /// A joint has a `type` that URDF does not define.
    #[error("joint '{joint}' has unknown type '{kind}'")]
    UnknownJointType {
        /// The joint's name.
        joint: String,
        /// The type attribute given.
        kind: String,
    },
    /// A URDF joint type that Strata does not model (floating, planar, spherical).
    #[error(
        "joint '{joint}' has type '{kind}', which is not supported (use revolute, continuous, prismatic or fixed)"
    )]
    UnsupportedJointType {
        /// The joint's name.
        joint: String,
        /// The type.
        kind: String,
    },
    /// A number in the URDF is NaN or infinite where a finite value is required.
    #[error("non-finite value in {element} ({field})")]
    NonFinite {
        /// The element, e.g. `joint 'knee'` or `link 'thigh'`.
        element: String,
        /// The field, e.g. `origin xyz`.
        field: String,
    },
    /// A joint names a link that does not exist.
    #[error("joint '{joint}' refers to unknown link '{link}'")]
    UnknownLink {
        /// The joint's name.
        joint: String,
        /// The missing link.
        link: String,
    },
    /// Two links or two joints share a name.
    #[error("duplicate {kind} name '{name}'")]
    DuplicateName {
        /// `link` or `joint`.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A link is the child of more than one joint.
    #[error("link '{link}' is the child of several joints ('{first}' and '{second}')")]
    MultipleParents {
        /// The link.
        link: String,
        /// One parent joint.
        first: String,
        /// Another parent joint.
        second: String,
    },
    /// The joints form a cycle.
    #[error("the joints form a cycle through link '{link}'")]
    JointCycle {
        /// A link on the cycle.
        link: String,
    },
    /// More than one link has no parent joint.
    #[error("the URDF has several root links: {roots:?}")]
    MultipleRoots {
        /// The root links.
        roots: Vec<String>,
    },
    /// The URDF has no link at all.
    #[error("the URDF has no links")]
    NoLinks,
    /// A moving joint carries no mass at all: its whole subtree is massless,
    /// which makes the joint-space inertia singular.
    #[error(
        "link '{link}' moves (joint '{joint}') but it and everything attached to it carry no inertia"
    )]
    MissingInertia {
        /// The link.
        link: String,
        /// Its joint.
        joint: String,
    },
    /// A link's inertia is not physical (negative mass, or a rotational
    /// inertia that is not positive definite).
    #[error("link '{link}' has an invalid inertia: {reason}")]
    InvalidInertia {
        /// The link.
        link: String,
        /// What is wrong.
        reason: String,
    },
    /// A number in the URDF is finite but beyond a physical bound (see
    /// [`crate::urdf_bounds`]): a mass, a length, an inertia, a joint limit,
    /// an effort, a velocity, a damping or a mimic coefficient no robot has,
    /// whose products in the dynamics would overflow.
    #[error("{element}: {field} is {value}, beyond the bound {bound}")]
    OutOfBounds {
        /// The element, e.g. `joint 'knee'` or `link 'thigh'`.
        element: String,
        /// The field, e.g. `inertial mass`.
        field: String,
        /// The value given.
        value: f64,
        /// The bound, with its unit and the constant's name.
        bound: String,
    },
    /// A joint axis is zero.
    #[error("joint '{joint}' has a zero axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A moving joint has no effort limit (`effort="0"`, or no `<limit>`):
    /// its actuator's torque or force limit is unknown, and an infinite one
    /// would never saturate.
    #[error(
        "joint '{joint}' moves but has no effort limit (effort=\"0\" or no <limit>): give its actuator's torque or force limit as <limit effort=\"...\">"
    )]
    NoEffortLimit {
        /// The joint.
        joint: String,
    },
    /// A joint's lower limit is above its upper limit.
    #[error("joint '{joint}' has lower limit {lower} above upper limit {upper}")]
    InvalidLimits {
        /// The joint.
        joint: String,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// A name (to lock, or a mimic master) is not a joint of the model.
    #[error("unknown joint '{name}'")]
    UnknownJoint {
        /// The name.
        name: String,
    },
    /// A mimic joint follows a joint that is not itself a free degree of freedom.
    #[error("joint '{joint}' mimics '{master}', which is fixed, locked or itself a mimic joint")]
    InvalidMimic {
        /// The mimicking joint.
        joint: String,
        /// The joint it follows.
        master: String,
    },
    /// A vector or matrix passed to an algorithm has the wrong size.
    #[error("{what} has length {got}, expected {expected}")]
    WrongSize {
        /// Which argument.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A name is not a frame of the model.
    #[error("unknown frame '{name}'")]
    UnknownFrame {
        /// The name.
        name: String,
    },
}
