//! # strata-estimate
//!
//! Estimates a humanoid's floating base, the pose `q[0..7]` and twist
//! `v[0..6]` that a simulator knows and a real robot does not, from what
//! hardware measures: joint encoders, an IMU on the base, and a force
//! sensor under each sole. Synchronous, deterministic, no I/O; after
//! [`Estimator::data`] nothing allocates (a counting-allocator test proves it).
//!
//! ```no_run
//! use strata_estimate::{Estimator, ImuReading, Sample, Settings, Start};
//! let robot = strata_model::LoadedRobot::load("robots/jvrc1".as_ref(), "jvrc1")?;
//! let estimator = Estimator::new(&robot.model, &robot.collision, Settings::default())?;
//! let mut data = estimator.data();
//! let joints = vec![0.0; estimator.n_joint_positions()];
//! let feet = [[0.0, 0.0, 306.0]; 2];
//! let imu = ImuReading { stamp: 0.0, orientation: None, angular_velocity: [0.0; 3], linear_acceleration: [0.0, 0.0, 9.81] };
//! let mut sample = Sample { stamp: 0.0, joint_positions: &joints, joint_velocities: None, imu: Some(imu), foot_forces: &feet, foot_torques: None };
//! estimator.start(&mut data, &sample, Start::OnGround { ground_height: 0.0, xy: [0.0; 2], yaw: 0.0 })?;
//! sample.stamp = 0.001;
//! let faults = estimator.update(&mut data, &sample)?;
//! let q_base = data.estimate().base_pose;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Use it when the base state is not measured (a real robot, a simulator
//! publishing only hardware's sensors); do not use it where the base is
//! known (the Strata simulator's ground truth), or for a robot walking on
//! uneven, moving or slippery ground without retuning the foot drift.
//!
//! ## The filter
//! Two filters in cascade, each simple enough to check by hand:
//!
//! 1. **Orientation** `R_wb` and gyroscope bias `b`: an explicit
//!    complementary filter on SO(3) (Mahony, Hamel, Pflimlin, IEEE TAC 2008,
//!    Eq. 32) with two vector measurements: the up direction `u_m`, and
//!    the heading of each sole in stance, whose world orientation is held
//!    from its touchdown (the feet do not turn while they stand, so the yaw
//!    and the vertical gyro bias stay observable while standing). See
//!    `attitude::Attitude::step` for the equations. The up direction is
//!    the specific force less the base's own acceleration, which the stance
//!    legs give: `u_m = R_wb^T (R_wb f_m - d(R_wb v_b)/dt) / |g|` with
//!    `v_b` the base velocity that keeps the stance soles still, both terms
//!    low-passed alike in world axes ([`Settings::compensation_smoothing`]);
//!    so a base that accelerates (a push, the balance task's own motion)
//!    does not tilt the estimate, where the plain `f_m / |f_m|` would tilt
//!    it by `|a| / |g|`. Without a stance sole or measured joint rates it
//!    falls back to `f_m / |f_m|`, trusted only while
//!    `||f| - |g|| <= gravity_band |g|`; an IMU's own orientation replaces
//!    both. The gyroscope bias starts at the reading at rest.
//! 2. **Position and linear velocity**: a linear Kalman filter (the
//!    kinematic-inertial observer of Bloesch et al., RSS 2012, with the
//!    orientation taken from step 1, which makes it linear; as in Flayols et
//!    al., Humanoids 2017) on `x = [p, v, c_1 .. c_n]` (base position and
//!    velocity, sole centres; world). Prediction integrates
//!    `a = R_wb R_bi f_m + g`; each sole in stance gives two measurements,
//!    its position from the base `c_i - p = R_wb r_i(q_j)` and the base
//!    velocity that keeps its centre of pressure `o_i` still,
//!    `v = -R_wb (omega x r_o + dr_o/dt)` with `r_o = r_i + R_{b,i} o_i`.
//!    A touchdown restarts the sole's state at `p + R_wb r_i`. The three
//!    world axes share one covariance (every noise is isotropic). See
//!    `translation::Translation`.
//!
//! Contacts: a sole makes contact when its normal force `f_n = f . n`
//! exceeds [`Settings::contact_on`] `m |g|` and breaks it below
//! [`Settings::contact_off`] `m |g|` (hysteresis; defaults 10 % and 5 % of
//! the weight, 61 N and 31 N on JVRC-1). A sole in contact is in stance,
//! its leg used, while it is flat: its centre of pressure
//! `o_i = (n x tau_i) / f_n` (from the foot moments, when the sensors give
//! them) inside [`Settings::edge_margin`] of its half lengths. A foot whose
//! centre of pressure reaches an edge is rolling over it or landing on it,
//! and its kinematics would pull the estimate; it is back in stance,
//! restarted, once flat.
//!
//! ## Notation
//! | symbol | meaning | frame |
//! |---|---|---|
//! | `R_wb`, `p`, `v` | base orientation, position, velocity | world |
//! | `omega`, `omega_m`, `b` | base angular velocity, gyroscope reading, its bias | base |
//! | `f_m`, `u_m` | specific force (accelerometer), measured up direction | IMU, base |
//! | `R_bi` | IMU axes in the base ([`Settings::base_from_imu`]) | base |
//! | `r_i`, `J_i dq_j`, `R_{b,i}`, `omega_{b,i}` | sole `i` centre, its velocity, axes and rate relative to the base | base |
//! | `c_i`, `R_{w,i}` | sole `i` centre and held orientation | world |
//! | `k_g`, `k_h`, `k_b` | tilt, heading and bias gains | |
//! | `sigma_a`, `sigma_c`, `sigma_p`, `sigma_v` | acceleration, sole drift, kinematic position and velocity noise | |
//!
//! ## Faults
//! [`Fault`] lists each with its safe behaviour: a stale IMU (orientation
//! from the stance soles), a saturated foot sensor (its contact held, its
//! leg unused), a stamp that does not increase (sample refused).
//!
//! ## Measured (JVRC-1 in strata-sim, hardware-like sensors)
//! Encoders 0.1 mrad, gyroscope 2 mrad/s with a (0.01, -0.008, 0.006)
//! rad/s bias, accelerometer 0.05 m/s^2 with a (0.02, -0.015, 0.01) m/s^2
//! bias, foot forces 2 N (`tests/common`); errors against ground truth
//! (`tests/ground_truth.rs`, `tests/faults.rs`):
//!
//! | run | orientation RMS | height max | velocity RMS |
//! |---|---|---|---|
//! | standing 30 s | 0.15 deg | 0.15 mm | 0.13 cm/s |
//! | push, 10 % of the weight for 0.1 s | 0.16 deg | 0.31 mm | 0.19 cm/s |
//! | both arms raised and lowered, 6 s | 0.15 deg | 0.15 mm | 0.14 cm/s |
//! | sensors 5 ms late, 5 s | 0.15 deg | 0.25 mm | 0.15 cm/s |
//! | joint positions only (differenced), 5 s | 0.15 deg | 0.21 mm | 0.17 cm/s |
//! | IMU frozen 2 s (orientation from the soles) | 0.02 deg | 0.10 mm | 0.36 cm/s |
//! | left sole on its toe 0.1 s (out of stance) | 0.21 deg | 0.24 mm | 0.51 cm/s |
//!
//! In the controller's closed loop (`strata-controller`'s
//! `tests/estimated_base.rs`, the balance controller acting on the
//! estimate) the push scenario's push, 13 % of the weight, rolls JVRC-1
//! onto its toes and briefly off the ground; over ten noise seeds the
//! estimate stays within 0.22 deg RMS, 0.7 mm and 0.34 cm/s RMS and the
//! robot stands.
//!
//! Over 60 s of standing (`cargo run -p strata-estimate --example
//! standing_drift`): drift x -0.98 mm, y +1.30 mm, z -0.08 mm, yaw +0.0025 deg.
//! One update costs 2.66 us (criterion median, `cargo bench -p
//! strata-estimate`, 2026-12-22, on the otherwise idle two-core machine;
//! 2.43 us with joint positions only, which skip the compensated up
//! direction).
//!
//! ## Limits
//! - The IMU is at the base origin: a lever arm's `omega' x r + omega x
//!   (omega x r)` is not compensated (Strata's simulator puts it there).
//! - Flat contacts that stick: a sliding foot pulls the estimate with it
//!   until its force falls below `contact_off`. Without foot moments a
//!   rolling foot is not seen either.
//! - The start is at rest: the gyroscope's first reading is taken for its
//!   bias.
//! - The base position is observable only relative to the soles: `x`, `y`
//!   and the yaw drift as the feet slip or as steps accumulate errors; the
//!   height holds while the soles stay on the ground they started on.
//! - An accelerometer bias `beta` (horizontal) tilts the estimate by about
//!   `beta / |g|` (0.15 deg for the tests' 0.025 m/s^2): it is not estimated.
//! - The orientation has no covariance: [`Estimate::tilt_residual`] is its
//!   confidence.
//! - At most [`MAX_FEET`] soles.
#![warn(missing_docs)]

mod attitude;
mod error;
mod estimator;
mod legs;
mod sample;
mod settings;
mod translation;

pub use error::{BuildError, Fault, Faults, Input, MAX_FEET};
pub use estimator::{Estimator, EstimatorData};
pub use sample::{Estimate, ImuReading, OrientationSource, Sample, Start};
pub use settings::Settings;
