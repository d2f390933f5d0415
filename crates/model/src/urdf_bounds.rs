//! The physical bounds a URDF's numbers are checked against at load.
//!
//! A finite number can still be one no robot has: a link of 1e308 kg, an
//! inertial origin 1e308 m away. Such numbers load into a model whose
//! inertias, gravity torques or mass matrix overflow, so the loader refuses
//! them with [`crate::ModelError::OutOfBounds`], naming the link or joint,
//! the field and the bound. The bounds are generous (orders of magnitude
//! beyond any published robot: the largest link of example-robot-data is
//! 18 kg, the largest effort 300 N m) and chosen so that every product the
//! dynamics form stays far from overflow: a chain of a thousand links at
//! the bounds has inertias below 1e20.

/// The largest mass of a link, kg.
pub const MAX_MASS: f64 = 1e5;
/// The largest length: every coordinate of a joint's or an inertial's
/// `<origin xyz>`, and a prismatic joint's position limits, m.
pub const MAX_LENGTH: f64 = 1e3;
/// The largest position limit of a revolute joint, rad (some 160 turns).
pub const MAX_ANGLE: f64 = 1e3;
/// The largest radius of gyration, m: each entry of a link's rotational
/// inertia (about its centre of mass) is at most `mass * MAX_GYRATION^2`,
/// the inertia of its mass at that distance. An inertia is thereby
/// consistent with its link's mass and size.
pub const MAX_GYRATION: f64 = MAX_LENGTH;
/// The largest effort limit, N m or N.
pub const MAX_EFFORT: f64 = 1e6;
/// The largest velocity limit, rad/s or m/s.
pub const MAX_VELOCITY: f64 = 1e4;
/// The largest joint damping (`<dynamics damping>`), N m s/rad or N s/m.
/// Damping and friction must also be non-negative.
pub const MAX_DAMPING: f64 = 1e6;
/// The largest joint friction (`<dynamics friction>`), N m or N: that of
/// [`MAX_EFFORT`].
pub const MAX_FRICTION: f64 = MAX_EFFORT;
/// The largest `|multiplier|` of a `<mimic>`, and the largest `|offset|`
/// (rad or m).
pub const MAX_MIMIC: f64 = 1e3;
