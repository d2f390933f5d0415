//! # strata-control
//!
//! The prioritized whole-body control hierarchy of Sentis & Khatib (2006):
//! support contacts, constraints (joint limits, near-body obstacles,
//! self-collision), an optional balance level, operational tasks and
//! postures, for fixed- or free-floating-base robots, with a feasibility
//! monitor on every primitive. Pure, synchronous and allocation-free in its
//! cycle ([`Controller::update`]); everything is validated and allocated when
//! the hierarchy is built.
//!
//! ## How it computes
//! See [`hierarchy`] for the full derivation. In short: with `A = R^T R` the
//! tree-sparse square-root factor of the joint-space inertia, whitened
//! Jacobian rows `Ĵ = J R^-1` turn the paper's dynamically consistent
//! null spaces into orthogonal projections; levels are solved in priority
//! order for the whitened acceleration; the torques are its inverse dynamics
//! under the support constraint, with the internal support forces chosen for
//! least torque within the contact constraints (normal force, friction
//! pyramid, centre of pressure inside the sole) whenever the internal forces
//! can meet them (`contact`). In a constraint level the joint-limit rows are
//! solved first and the distance rows (obstacles, self-collision) in their
//! null space, so that no distance row drives a joint through its hard stop.
//!
//! ## Notation (paper symbol -> name here)
//! The hierarchy is split as Pinocchio splits `Model` and `Data`: a
//! `HierarchyModel` built once from the spec (levels, resolved primitives,
//! capsules, actuated DoFs, limits, options) and a `HierarchyData` the cycle
//! writes (dynamics, primitives' goals, blends and states, the `Workspace`,
//! outputs, events). Workspace buffers (`ws.*`, in `hierarchy/data.rs`)
//! each hold one quantity:
//!
//! | paper | here | meaning |
//! |---|---|---|
//! | `A` | `Data::mass_matrix` | joint-space inertia |
//! | `A = R^T R` | `strata_model::cholesky_r_*` | its tree-sparse square-root factor |
//! | `b + g` | `Data::nonlinear_effects` | Coriolis/centrifugal and gravity forces |
//! | `J_k`, `J_s` | `ws.jac`, `ws.support_jac` | task / support Jacobian rows (world-aligned, linear first) |
//! | `Jdot v` | `ws.drift` | drift acceleration of each row |
//! | `Ĵ = J R^-1` | `ws.white` | whitened rows |
//! | `J_{k\|prev}` | `ws.raw_proj` (`Ĵ_{k\|prev}`: `ws.proj`) | prioritized Jacobian (Eq. 4, 5, 25) |
//! | `Lambda_k` | `(Ĵ_k Ĵ_k^T)^-1`, [`Controller::effective_masses`] | unconstrained task inertia |
//! | `Lambda*_{k\|prev}^-1` | `ws.gram` = `Ĵ_{k\|prev} Ĵ_{k\|prev}^T` | prioritized inverse inertia (Eq. 7) |
//! | `N_prev` | `P_prev = I - Q Q^T`, `Q` = `ws.basis` (`R^T Q`: `ws.held_jac`) | dynamically consistent null space |
//! | `F*` | `ws.fstar` | desired task acceleration from the control law (Eq. 11, 13, 14) |
//! | `u = R qdd` | `ws.u` | whitened acceleration |
//! | `Lambda* (F* - ...)` | `ws.row_force` | the level's row forces |
//! | `w`, `s`, `omega`, `g` | `ws.weight`, `ws.row_scale`, `ws.omega`, `ws.keep` / `ws.basis_keep` | blend weight, row scale, their product, projection weight |
//! | `mu, p` | implicit | compensated exactly by the inverse dynamics |
//! | `Gamma` | [`CycleOutput::torque`] | actuated joint torques |
//! | `F_support` | [`CycleOutput::support_forces`] (`ws.support_force`) | implied support reactions (Eq. 21) |
//!
//! ## Feasibility
//! A primitive's margin is the smallest eigenvalue of its prioritized inverse
//! inertia `Ĵ_{k|prev} Ĵ_{k|prev}^T`, with each row scaled by the largest
//! unprioritized diagonal entry of its block (the primitive's linear or
//! angular rows): the fraction of its mobility that the higher levels and the
//! configuration leave it (1 for a well-conditioned, unconstrained task, 0 at
//! a singularity). Directions below `discard_threshold` (15 % by default) are
//! damped — their gain fades as `lambda / threshold^2` — so an infeasible task
//! keeps controlling its feasible directions; the flag drops below
//! `feasibility_threshold` and recovers with hysteresis. Eigenvalues come
//! from a Cholesky test and inverse iteration when a block is well
//! conditioned, from a Householder + QL eigen-decomposition otherwise.
//!
//! ## Blending
//! A primitive switched on or off, or a constraint row entering its zone or
//! released, has a blend weight `w` in [0, 1] (smoothstep over
//! `Options::blend_time`). Its rows enter the level solve weighted and damped,
//! `Gn = Omega G Omega + diag(1 - w)`. What the level then holds of each
//! direction is the soft projector `S = sum_j g_j e_j e_j^T` (orthonormal
//! whitened directions `e_j`, weights `g_j` in [0, 1]: 0 at `w = 0`, 1 for a
//! settled, feasible direction, the damping weight `(lambda / tau)^2` for a
//! damped one). Lower levels act in `I - S`; the posture's joint-space
//! projection averages the exact projections onto the null spaces of the
//! directions with `g_j >= t` over `t` in [0, 1]. Everything is continuous in
//! the weights, and exact (strict priority) once every weight is 1.
//!
//! ## Moving obstacles
//! [`Controller::set_moving_obstacles`] gives each world obstacle a rigid
//! motion: the linear velocity `v` of its reference point `c` (a sphere's
//! or box's centre, a capsule's midpoint) and its angular velocity `w`
//! about `c` (world axes). An obstacle row's distance rate (the damping
//! term of Eq. 14) is the robot point's normal velocity less that of the
//! obstacle's material point at its closest point `p`,
//! `n . (v + w x (p - c))` ([`geometry::obstacle_normal_velocity`]);
//! [`PrimitiveState::distance_rate`] reports it for the closest live row.
//! The obstacle's acceleration is not modelled (a turning obstacle's
//! centripetal one included). [`Controller::set_obstacles`] is the same
//! with no angular velocities, bit for bit.
//!
//! ## Profiling
//! [`Controller::update_probed`] runs the same cycle and tells a
//! [`CycleProbe`] each time it moves from one [`CyclePhase`] to the next
//! (dynamics, projections, feasibility, support forces); `strata bench --cycle`
//! times the stages that way.
//!
//! ## Limits
//! - While a transition runs, the rows in transit are soft: lower levels and
//!   the posture keep part of their motion along them, so priorities are
//!   exact only once every transition has finished. Constraint rows between
//!   the safety and the activation distance stay soft (their proximity
//!   weight is below 1).
//! - A constraint row that appears deep inside its zone (an obstacle placed
//!   there at once) enters at its proximity weight in one cycle.
//! - A level has at most [`MAX_LEVEL_ROWS`] live rows; the controller tracks
//!   at most [`MAX_OBSTACLES`] world obstacles.
//! - Gains must give a stable discrete loop at the loop period, with a gain
//!   margin of 2, and goals' velocities, feed-forward accelerations and
//!   forces keep caps derived from the robot's weight and reach; every
//!   task's `max_force` is finite (the force cap by default): see
//!   [`bounds`]. The period is [`DEFAULT_PERIOD`] (1 kHz) until
//!   [`Controller::set_period`].
//! - The effort posture differentiates gravity torques analytically for
//!   revolute joints; prismatic joints are skipped.
#![warn(missing_docs)]

pub mod bounds;
mod contact;
mod error;
pub mod force;
pub mod geometry;
pub mod hierarchy;
mod probe;
mod ramp;
mod spec;
mod switcher;

pub use bounds::{Bounds, DEFAULT_PERIOD};
pub use error::{ControlError, CycleError};
pub use force::{ForceBinding, SensorFault, WrenchFilter, WrenchFilterSettings, WrenchReading};
pub use geometry::Shape;
pub use hierarchy::{
    ActivationChange, Controller, CycleEvents, CycleOutput, FeasibilityFlip, MAX_CYCLE_EVENTS,
    MAX_LEVEL_ROWS, MAX_OBSTACLES, Primitive, PrimitiveJacobians, PrimitiveState,
};
pub use probe::{CyclePhase, CycleProbe};
pub use ramp::{Ramp, smoothstep};
pub use spec::{
    Category, Gains, Goal, HierarchySpec, Law, LevelSpec, MirrorPair, Options, PrimitiveKind,
    PrimitiveSpec,
};
pub use switcher::{Switched, Switcher};
