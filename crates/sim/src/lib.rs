//! # strata-sim
//!
//! A simulated humanoid for Strata: the floating-base rigid-body tree of
//! `strata-model`, contacts with the ground, obstacles and itself, joint
//! limits, joint damping and friction, actuator torque limits, pushes, model
//! mismatch, and sensors with noise and delay. Synchronous, deterministic, no
//! I/O, no threads; [`Simulator::step`] does not allocate.
//!
//! ```no_run
//! use strata_model::{ModelBuilder, RobotCollision};
//! use strata_sim::{SimConfig, Simulator, World};
//! let model = ModelBuilder::new().floating(true).build_from_file("robots/jvrc1/jvrc1.urdf")?;
//! let collision = RobotCollision::for_urdf_file("robots/jvrc1/jvrc1.urdf")?;
//! let mut sim = Simulator::new(&model, &collision, World::default(), SimConfig::default())?;
//! let posture = collision.standing_configuration(&model)?;
//! sim.stand(&posture)?;
//! let tau = vec![0.0; sim.n_actuated()];
//! sim.step(&tau)?;
//! println!("left foot {:?} N", sim.sensors().feet[0].force);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## The step (velocity-level, semi-implicit)
//! 1. `A(q)` by CRBA and `b + g` by RNEA (strata-model); `A + dt D` (joint
//!    damping `D`, implicit) is factorized tree-sparse as `L^T D L`
//!    (strata-model's [`strata_model::cholesky_decompose_shifted`]).
//! 2. Free velocity `v_f = v + dt (A + dt D)^-1 (tau + tau_push - b - g - D v)`.
//! 3. Contacts: every sole corner, box corner and capsule against the ground
//!    plane, the obstacles (box, sphere, capsule) and, for the listed pairs,
//!    the other capsules, when the surfaces are closer than
//!    [`ContactParams::margin`]. Each contact has three rows (normal, two
//!    tangents); each joint near a limit one unilateral row; each joint with
//!    Coulomb friction one row bounded by `dt F`.
//! 4. The Delassus matrix `W = J (A + dt D)^-1 J^T = X^T D^-1 X` with
//!    `X = L^-T J^T` computed sparsely (a foot contact touches only the base
//!    and its leg), plus a relative regularization on its diagonal.
//! 5. Projected Gauss–Seidel on the impulses: normal `>= 0`, friction in the
//!    exact circular Coulomb cone `|lambda_t| <= mu lambda_n` (a 2 x 2
//!    tangential solve while sticking, a projected gradient step, whose fixed
//!    point opposes the slip, while sliding), joint rows clamped to their
//!    bounds; warm-started from the previous step's impulses of the same
//!    contact feature. When the first sweep has not converged, the active set
//!    it reached is solved exactly (dense Cholesky of its block of `W`) and
//!    kept if it satisfies every complementarity condition, so resting
//!    contact is exact rather than limited by the sweep tolerance.
//! 6. Restitution is zero; the normal velocity target is `-phi / dt` for a gap
//!    `phi >= 0` (speculative contact: may close the gap, not cross it) and
//!    `beta (depth - slop) / dt` for a penetration (Baumgarte). Joint limits
//!    use the same targets on `q - lower` and `upper - q`. Moving obstacles
//!    add their surface velocity to the targets.
//! 7. `v+ = v_f + (A + dt D)^-1 J^T lambda`, `q+ = q (+) dt v+` on the manifold.
//!
//! [`Integrator::RungeKutta4`] advances the steps that have no constraint
//! row with RK4 (ABA) instead, which conserves energy closely.
//!
//! ## Sensors
//! [`Simulator::sensors`] gives `q`, `v` (base pose and twist included), an
//! IMU at the base origin (angular velocity; specific force `a - g`, from the
//! change of the base velocity over the step), one wrench per sole at its
//! centre in world axes (and the same in the sole's own axes, as a foot
//! force-torque sensor reports it: [`Sensors::feet_local`]), the applied
//! torques and a time stamp, with Gaussian noise (Box–Muller on
//! SplitMix64), optional constant IMU biases ([`SensorNoise::gyroscope_bias`],
//! [`SensorNoise::accelerometer_bias`]) and a delay of N steps
//! (preallocated ring).
//! Force-torque sensors ([`Simulator::set_force_sensors`], e.g. a wrist
//! sensor) measure the wrench of the external forces on the links distal
//! to them (pushes and contacts), reduced to the sensor frame's origin in
//! world axes: an ideal gravity- and tool-inertia-compensated reading,
//! with the wrench noise ([`SimConfig::wrench_noise`]) and the same delay.
//! [`Simulator::ground_truth`] and [`Simulator::contacts`] are exact.
//!
//! ## Parameters (defaults)
//! `dt` 1 ms (stable at 2 ms), `mu` 0.8, Baumgarte 0.2, slop 0.1 mm, contact
//! margin 1 cm, Delassus regularization 1e-6 (relative), at most 100 sweeps,
//! sweep tolerance 1e-7 m/s, at most 64 contacts; joint damping and friction
//! from the URDF `<dynamics>` unless overridden. See [`SimConfig`].
//!
//! ## Limits
//! - Obstacles are kinematic (moved by their twist, never by the robot).
//! - Coriolis, centrifugal and gyroscopic forces are explicit: light links
//!   spun up to hundreds of rad/s (a whipping unlimited arm) make the
//!   semi-implicit step gain energy and eventually diverge (then
//!   [`StepError::Diverged`]); the RK4 path copes far better without contacts.
//! - Robot boxes collide through their eight corners only: an edge or a face
//!   can pass through a round obstacle or a corner of a box obstacle.
//! - Only points (sole and box corners) and capsules of the robot collide;
//!   a capsule gives at most two contacts with the ground and three with a box.
//! - One Gauss–Seidel solve per step: long chains of stacked contacts converge
//!   slowly; [`SolverParams::max_iterations`] bounds the cost.
//! - Honoured mimic joints (`ModelBuilder::honour_mimic`) are refused.
//! - No actuator dynamics, no joint velocity limits, no restitution.
//! - [`run_standing`]'s real-time factor is wall-clock and so not reproducible.
#![warn(missing_docs)]
// Kernels over parallel arrays (rows, DoFs, axes) read like the equations
// with explicit indices; iterator chains would hide which array is which.
#![allow(clippy::needless_range_loop)]

mod config;
mod error;
mod geometry;
mod sensors;
mod sim;
mod standing;
mod world;

pub use config::{
    ContactParams, Integrator, LinkOffset, LinkScale, ModelMismatch, SensorNoise, SimConfig,
    SolverParams, WrenchNoise,
};
pub use error::{SimError, StepError};
pub use sensors::{FootWrench, Imu, SensorWrench, Sensors, SoleWrench};
pub use sim::{Against, Contact, Geometry, MAX_PUSHES, Simulator, State, StepReport};
pub use standing::{
    DEFAULT_PUSH_DURATION, FootForce, GravityCompensation, PushSpec, StandingController,
    StandingGains, StandingOptions, StandingSummary, run_standing,
};
/// The robot description's force sensor, which [`Simulator::set_force_sensors`] mounts.
pub use strata_model::ForceSensor;
pub use world::{Obstacle, Shape, World};
