//! The hierarchy's numerical tolerances, each named once.

/// Two capsules' closest points nearer than this (m) share no direction:
/// the contact normal falls back to world `z`.
pub(crate) const COINCIDENT_POINTS: f64 = 1e-12;

/// [`crate::Controller::effective_masses`]: `Lambda*` drops directions
/// whose eigenvalue is below this fraction of the largest.
pub(crate) const PSEUDO_INVERSE_CUTOFF: f64 = 1e-12;

/// A row block whose largest unprioritized diagonal `diag(Ĵ Ĵ^T)` is at
/// most this has no mobility: its rows get scale 0.
pub(crate) const MIN_UNPRIORITIZED_DIAGONAL: f64 = 1e-300;

/// The damping threshold `tau` of a support level: supports are physical,
/// never damped, only rank-checked.
pub(crate) const SUPPORT_RANK_THRESHOLD: f64 = 1e-9;

/// A level direction whose projection weight `g_k` is below this does not
/// enter the basis of the higher levels.
pub(crate) const MIN_DIRECTION_WEIGHT: f64 = 1e-6;

/// A force row whose projection onto the level's other directions has a
/// norm below this adds no basis direction.
pub(crate) const MIN_FORCE_DIRECTION_NORM: f64 = 1e-9;

/// Regularisation of a lower level's own Gram `Ĵ Ĵ^T` (for the release
/// test), as a fraction of its largest diagonal entry.
pub(crate) const FREE_GRAM_REGULARISATION: f64 = 1e-6;

/// The effort posture's damping floor (N m s/rad) in `-kp g / kd`.
pub(crate) const EFFORT_DAMPING_FLOOR: f64 = 1e-9;

/// A lower level has an opinion along a constraint direction when its
/// component there exceeds this fraction of its whitened acceleration.
pub(crate) const PRESSURE_OPINION: f64 = 1e-3;

/// The margin an infeasible support must exceed to recover (hysteresis).
pub(crate) const SUPPORT_RECOVERY_MARGIN: f64 = 0.02;

/// The smallest room (m or rad) the constraint law brakes over.
pub(crate) const MIN_BRAKING_ROOM: f64 = 1e-3;

/// The smallest activation zone width (m or rad) of a constraint row's
/// proximity ramp.
pub(crate) const MIN_ZONE_SPAN: f64 = 1e-12;

/// A support row's blend weight floor in its force regularisation.
pub(crate) const MIN_SUPPORT_WEIGHT: f64 = 1e-3;

/// Regularisation `eps` of a support row's force in the least-torque
/// problem: linear rows (N^-2 scale).
pub(crate) const SUPPORT_FORCE_REGULARISATION: f64 = 1e-6;

/// Regularisation `eps` of a support row's moment in the least-torque
/// problem: angular rows.
pub(crate) const SUPPORT_MOMENT_REGULARISATION: f64 = 1e-4;

/// An orientation goal's quaternion norm may differ from 1 by this.
pub(crate) const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// A sole normal this close to the link's x axis (norm of the remainder)
/// takes the sole x axis from `y x z` instead.
pub(crate) const PARALLEL_AXES: f64 = 1e-9;
