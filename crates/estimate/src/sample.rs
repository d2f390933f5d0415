//! What goes in ([`Sample`], [`Start`]) and what comes out ([`Estimate`]).

use crate::error::MAX_FEET;

/// One IMU reading, in the IMU's own frame (see
/// [`crate::Settings::base_from_imu`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImuReading {
    /// When the IMU took it (s, the samples' clock). A reading whose stamp
    /// does not advance is an old one: the IMU is stale after
    /// [`crate::Settings::imu_timeout`].
    pub stamp: f64,
    /// `R_wi` as a quaternion `x y z w`, if the unit gives one. Only its
    /// gravity direction is used (in place of the accelerometer's); its
    /// heading is the unit's own (magnetometer or arbitrary) and is ignored.
    pub orientation: Option<[f64; 4]>,
    /// `omega_m` (rad/s): angular velocity, bias included.
    pub angular_velocity: [f64; 3],
    /// `f_m` (m/s^2): specific force, acceleration minus gravity; `+|g|`
    /// up at rest.
    pub linear_acceleration: [f64; 3],
}

/// One cycle's measurements. Borrowed, fixed size: nothing is copied
/// into a growing buffer.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// When the joints and feet were measured (s); must increase.
    pub stamp: f64,
    /// Joint positions (`nq - 7`, the model's joint order: `q[7..]`).
    pub joint_positions: &'a [f64],
    /// Joint velocities (`nv - 6`, `v[6..]`), if the drive gives them;
    /// otherwise successive positions are differenced.
    pub joint_velocities: Option<&'a [f64]>,
    /// The newest IMU reading, if any.
    pub imu: Option<ImuReading>,
    /// Force on each sole (N), in the frame of the sole's link, what the
    /// ground exerts on the foot (a foot force-torque sensor's force), in the
    /// order of the collision description's soles.
    pub foot_forces: &'a [[f64; 3]],
    /// Moment on each sole about its centre (N m), in the same frame, if
    /// the sensors give one: the stance legs' velocity is then taken at
    /// each sole's centre of pressure, the point that stays still when a
    /// foot rolls onto an edge (see the crate docs); without it, at the
    /// sole's centre.
    pub foot_torques: Option<&'a [[f64; 3]]>,
}

/// Where the base is when estimation starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// A known base pose `[p (3), quaternion x y z w]` (motion capture, a
    /// simulator), at rest.
    Pose([f64; 7]),
    /// Standing at rest, the soles in contact flat on level ground: the
    /// tilt such that their normals point up (`R_wb R_{b,i} n_i = e_z`,
    /// averaged), the heading `yaw` (rad) and horizontal position `xy` (m)
    /// as given, the height such that their centres are at `ground_height` (m).
    OnGround {
        /// Height of the ground (m, world).
        ground_height: f64,
        /// Base position `x y` (m, world).
        xy: [f64; 2],
        /// Base heading (rad, about world `z`).
        yaw: f64,
    },
}

/// Where the estimate's orientation came from at a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrientationSource {
    /// The gyroscope, corrected by gravity and the stance soles' heading.
    Imu,
    /// The stance sole's held world orientation and the leg kinematics
    /// (the IMU is stale).
    Legs,
    /// Held from the last sample (IMU stale, no sole in contact).
    Held,
}

/// The base estimate after a sample, in Strata's conventions (DESIGN.md §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Stamp of the sample it is for (s).
    pub stamp: f64,
    /// `q[0..7]`: base position (m, world) then orientation `R_wb`
    /// (quaternion `x y z w`).
    pub base_pose: [f64; 7],
    /// `v[0..6]`: base linear then angular velocity, in the base frame.
    pub base_twist: [f64; 6],
    /// Standard deviation of each position coordinate (m), from the
    /// filter's covariance (the same on every axis, see the crate docs).
    pub position_std: f64,
    /// Standard deviation of each linear velocity coordinate (m/s).
    pub linear_velocity_std: f64,
    /// Angle (rad) between the measured and the estimated gravity
    /// direction: near zero when the orientation is consistent; `None` when
    /// no gravity measurement was used at this sample (accelerating base,
    /// stale IMU).
    pub tilt_residual: Option<f64>,
    /// `b`: the estimated gyroscope bias (rad/s, base frame).
    pub gyro_bias: [f64; 3],
    /// Contact flag of each sole (collision description order); soles
    /// beyond the robot's count are `false`.
    pub contacts: [bool; MAX_FEET],
    /// The soles whose legs this estimate used: in contact, flat (their
    /// centre of pressure inside [`crate::Settings::edge_margin`] of their
    /// edges) and their sensor not saturated.
    pub stance: [bool; MAX_FEET],
    /// Where the orientation came from.
    pub orientation_source: OrientationSource,
}
