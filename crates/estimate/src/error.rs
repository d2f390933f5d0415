//! What can go wrong: building an estimator ([`BuildError`]) and each
//! sample ([`Fault`], small and `Copy` for the control cycle).

use thiserror::Error;

/// The most soles an estimator handles (a quadruped's four feet).
pub const MAX_FEET: usize = 4;

/// Why an [`crate::Estimator`] could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildError {
    /// Leg kinematics need a free-flyer root.
    #[error("the model has a fixed base: there is no base to estimate")]
    FixedBase,
    /// The collision description has no sole to stand on.
    #[error("the collision description has no soles")]
    NoSoles,
    /// More soles than [`MAX_FEET`].
    #[error("{count} soles, at most {MAX_FEET} are supported")]
    TooManyFeet {
        /// How many soles the collision description has.
        count: usize,
    },
    /// A sole's link is not a frame of the model.
    #[error("sole {sole}: link {link} is not in the model")]
    UnknownLink {
        /// The sole's name.
        sole: String,
        /// Its link.
        link: String,
    },
    /// A sole's link is the world or the base itself, not on a leg.
    #[error("sole {sole}: link {link} does not move with the joints")]
    SoleNotOnALeg {
        /// The sole's name.
        sole: String,
        /// Its link.
        link: String,
    },
    /// A [`crate::Settings`] field is out of range.
    #[error("setting {field} {reason}")]
    InvalidSetting {
        /// The field.
        field: &'static str,
        /// What it must be.
        reason: &'static str,
    },
}

/// The part of a [`crate::Sample`] a fault is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// [`crate::Sample::stamp`].
    Stamp,
    /// [`crate::Sample::joint_positions`].
    JointPositions,
    /// [`crate::Sample::joint_velocities`].
    JointVelocities,
    /// [`crate::Sample::imu`].
    Imu,
    /// [`crate::Sample::foot_forces`].
    FootForces,
    /// [`crate::Sample::foot_torques`].
    FootTorques,
    /// The base pose of [`crate::Start::Pose`].
    StartPose,
}

impl std::fmt::Display for Input {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Input::Stamp => "stamp",
            Input::JointPositions => "joint_positions",
            Input::JointVelocities => "joint_velocities",
            Input::Imu => "imu",
            Input::FootForces => "foot_forces",
            Input::FootTorques => "foot_torques",
            Input::StartPose => "start pose",
        })
    }
}

/// A fault of one sample, each with its safe behaviour.
///
/// [`crate::Estimator::update`] returns the refusals (`StampNotIncreasing`,
/// `Invalid`, `WrongSize`, `NotStarted`) as its error, the estimate then
/// held unchanged; the degraded modes (`ImuStale`, `FootSaturated`) come
/// back in [`Faults`] with an estimate made without the faulty sensor.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum Fault {
    /// The IMU's newest reading is older than [`crate::Settings::imu_timeout`]
    /// (it stopped, or its stamp froze). Safe behaviour: the orientation is
    /// the stance sole's (its world orientation held since touchdown, times
    /// the leg kinematics), the angular velocity the opposite of that sole's
    /// rate relative to the base; with no sole in contact the orientation is
    /// held and the angular velocity is zero. The position and velocity
    /// follow the legs alone (no acceleration integrated), the gyroscope
    /// bias is frozen.
    #[error("IMU reading of {imu_stamp} s is {age} s old: orientation from the stance foot")]
    ImuStale {
        /// The newest IMU stamp seen (s); `NaN` before the first reading.
        imu_stamp: f64,
        /// How old it is at this sample (s); infinite before the first reading.
        age: f64,
    },
    /// A foot force reading is at the sensor's range
    /// ([`crate::Settings::force_range`]) or not finite. Safe behaviour:
    /// that sole's contact flag holds its last value and its leg
    /// kinematics are not used while the reading stays saturated (whether
    /// it slips or lifts cannot be told); the other soles carry the estimate.
    #[error("foot {foot}'s force sensor is saturated: its contact is held and its leg unused")]
    FootSaturated {
        /// The sole's index (order of the collision description's soles).
        foot: usize,
    },
    /// The sample's stamp is not after the previous sample's. Safe
    /// behaviour: the sample is refused, the estimate held unchanged; the
    /// next sample with a later stamp continues from it.
    #[error("stamp {stamp} s is not after the previous {previous} s: sample refused")]
    StampNotIncreasing {
        /// The stamp of the last accepted sample (s).
        previous: f64,
        /// The stamp refused (s).
        stamp: f64,
    },
    /// A value of the sample (or of a start pose) is NaN or infinite, or
    /// a quaternion's norm is not within 10 % of one; the foot forces
    /// excepted (they make `FootSaturated`). The sample is refused.
    #[error("{input} is not finite or not a unit quaternion: sample refused")]
    Invalid {
        /// Which input.
        input: Input,
    },
    /// An input has the wrong length. The sample is refused.
    #[error("{input} has {got} values, expected {expected}: sample refused")]
    WrongSize {
        /// Which input.
        input: Input,
        /// The length given.
        got: usize,
        /// The length expected.
        expected: usize,
    },
    /// [`crate::Estimator::update`] before [`crate::Estimator::start`]. The sample is refused.
    #[error("the estimator has not been started")]
    NotStarted,
    /// [`crate::Start::OnGround`] with no sole loaded above
    /// [`crate::Settings::contact_on`]: the base height cannot be placed.
    #[error("no foot is in contact: cannot start on the ground")]
    NoContactAtStart,
}

/// The degraded-mode faults of one accepted sample: at most one
/// [`Fault::ImuStale`] and one [`Fault::FootSaturated`] per sole.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    list: [Option<Fault>; 1 + MAX_FEET],
}

impl Faults {
    pub(crate) fn push(&mut self, fault: Fault) {
        if let Some(slot) = self.list.iter_mut().find(|f| f.is_none()) {
            *slot = Some(fault);
        }
    }
    /// No fault: every sensor was used.
    pub fn is_empty(&self) -> bool {
        self.list.iter().all(Option::is_none)
    }
    /// The faults, IMU first, then the soles in order.
    pub fn iter(&self) -> impl Iterator<Item = Fault> + '_ {
        self.list.iter().flatten().copied()
    }
}
