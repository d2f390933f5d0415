//! # strata-model
//!
//! Rigid-body kinematics and dynamics of a robot described by URDF, for the
//! Strata whole-body controller.
//!
//! A [`Model`] is built once from URDF with [`ModelBuilder`] and never
//! changes; a [`Data`] holds every buffer the algorithms write into, so that
//! after `Data::new` no algorithm allocates. Every algorithm has the shape
//! `algo(&model, &mut data, inputs)` (Pinocchio's Model/Data split).
//!
//! [`LoadedRobot`] (module [`robot`]) loads a robot as every service does:
//! `<robot_dir>/<id>.urdf` with a floating base, and its collision
//! description ([`RobotCollision`], module [`collision`]), with errors that
//! name the file at fault.
//!
//! [`PackagePath`] (module [`package`]) finds the files a URDF names
//! (`package://NAME/...`) through `--package-path` folders,
//! `STRATA_PACKAGE_PATH` and the usual layouts beside the URDF.
//!
//! [`Shape`] (module [`shape`]) is the world shape (sphere, capsule,
//! oriented box) that the controller's obstacles and the simulator's placed
//! obstacles share; [`geometry`] holds the distance queries on it.
//!
//! ## Conventions (DESIGN.md §3)
//! - Floating base: `q = [p_base (3), quat_base (4, x y z w), joints]`,
//!   `v = [v_base (3), w_base (3), joint rates]`, base twist in the base frame.
//! - DoF order: depth-first walk of the URDF tree in declaration order.
//! - Spatial vectors linear first; frame Jacobians world-aligned at the frame
//!   origin ([`Reference::LocalWorldAligned`]) unless asked otherwise.
//! - Fixed joints are merged: their child's inertia moves to the moving
//!   ancestor, and the child stays addressable as a frame.
//! - SI units.
//!
//! ## Algorithms
//! | algorithm | writes |
//! |---|---|
//! | [`forward_kinematics`], [`forward_velocity`], [`forward_acceleration`], [`update_frame_placements`] | placements, body twists and accelerations |
//! | [`compute_joint_jacobians`], [`frame_jacobian`] | world motion axes; a frame's 6 x nv Jacobian |
//! | [`frame_velocity`], [`frame_classical_acceleration`] | frame twist; `Jdot v` |
//! | [`crba`], [`cholesky_decompose`], [`cholesky_solve`], [`mass_matrix_inverse`] | `A`, its tree-sparse `L^T D L` factor, `A^-1 b`, `A^-1` |
//! | [`cholesky_decompose_shifted`], [`cholesky_lt_solve`], [`cholesky_lt_solve_sparse`], [`cholesky_lt_solve_sparse3`], [`cholesky_l_solve`] | the factor of `A + diag(shift)`; half solves `L^-T x`, `L^-1 x` (with `D^-1`: the contact-space matrix `J A^-1 J^T`) |
//! | [`cholesky_rt_solve`], [`cholesky_r_solve`], [`cholesky_r_mul`], [`cholesky_rt_mul`] | products with the square-root factor `R = D^{1/2} L`, `A = R^T R` |
//! | [`point_jacobian_row`], [`point_classical_acceleration`], [`point_velocity`] | distance-constraint rows for points on bodies |
//! | [`rnea`], [`nonlinear_effects`], [`gravity_torques`] | `tau`, `b + g`, `g` |
//! | [`aba`], [`forward_dynamics_cholesky`] | `qdd` |
//! | [`update_dynamics`] | all of a control cycle's kinematics and dynamics in one pass |
//! | [`center_of_mass`], [`com_jacobian`], [`com_drift`] | CoM, `J_com`, `Jdot_com v` |
//! | [`integrate`], [`difference`] | configuration-space arithmetic |
//!
//! ## Limits
//! - Joint types: revolute, continuous, prismatic, fixed, plus the free-flyer
//!   root. URDF `floating`, `planar` and `spherical` joints are refused.
//! - A continuous joint has one configuration coordinate (its angle), not
//!   Pinocchio's `(cos, sin)` pair.
//! - Visual and collision geometry, transmissions and Gazebo tags are not read
//!   here; mesh files are never opened.
//! - Mimic joints are independent DoFs unless [`ModelBuilder::honour_mimic`];
//!   honoured mimic joints make the factorization dense and [`aba`] falls back
//!   to the Cholesky path.
//! - A floating base whose root link is massless and carries a single moving
//!   joint has a singular `A` (the base can follow that joint); such models
//!   build (their kinematics are fine) but their forward dynamics are not
//!   defined.
//! - A URDF's numbers must be finite and within the physical bounds of
//!   [`urdf_bounds`] (mass, lengths, inertia, limits, effort, velocity,
//!   damping); a mimic joint without an effort limit takes its master's.
//! - Algorithms panic on inputs of the wrong size (a programming error);
//!   validate untrusted input at the boundary.
#![warn(missing_docs)]

pub mod collision;
mod configuration;
mod data;
pub mod dense;
mod dynamics;
mod error;
pub mod geometry;
mod kinematics;
mod model;
pub mod package;
pub mod robot;
pub mod shape;
pub mod spatial;
mod urdf;
pub mod urdf_bounds;

pub use collision::{Capsule, CollisionBox, CollisionError, RobotCollision, Sole};
pub use configuration::{SplitMix64, difference, integrate, normalize, random_configuration};
pub use data::Data;
pub use dynamics::{
    aba, center_of_mass, cholesky_decompose, cholesky_decompose_shifted, cholesky_l_solve,
    cholesky_lt_solve, cholesky_lt_solve_sparse, cholesky_lt_solve_sparse3, cholesky_r_mul,
    cholesky_r_solve, cholesky_rt_mul, cholesky_rt_solve, cholesky_solve, cholesky_solve_columns,
    com_drift, com_drift_from_kinematics, com_jacobian, com_jacobian_from_kinematics, crba,
    forward_dynamics, forward_dynamics_cholesky, gravity_torques, kinetic_energy,
    mass_matrix_inverse, nonlinear_effects, potential_energy, rnea, update_dynamics,
};
pub use error::ModelError;
pub use kinematics::{
    Reference, compute_joint_jacobians, forward_acceleration, forward_kinematics, forward_velocity,
    frame_acceleration, frame_classical_acceleration, frame_jacobian, frame_velocity,
    frames_forward_kinematics, point_classical_acceleration, point_jacobian_row, point_velocity,
    update_frame_placements,
};
pub use model::{Body, BodyId, Frame, FrameId, JointKind, JointLimits, Mimic, Model};
pub use package::PackagePath;
pub use robot::{Base, ForceSensor, LoadedRobot, RobotLoadError, RobotManifest, RobotSensors};
pub use shape::Shape;
pub use urdf::ModelBuilder;
