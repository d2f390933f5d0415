//! The controller's refusals ([`ControlError`]) as wire errors.

use strata_control::ControlError;
use strata_schemas::{WireError, code};

/// The error of a goal or gain write that the controller refused
/// (`strata_control::Controller::set_goal`, `set_gains`), with the field
/// inside that goal or gains payload as the path when the controller names
/// one. [`crate::BehaviourSpecExt::locate`] places the errors of
/// `Controller::new` in a behaviour.
pub fn wire_error(err: &ControlError) -> WireError {
    let (code, field) = match err {
        ControlError::UnknownFrame { .. } => (code::UNKNOWN_FRAME, ""),
        ControlError::UnknownJoint { .. } => (code::UNKNOWN_JOINT, ""),
        ControlError::UnknownGeometry { .. } => (code::UNKNOWN_GEOMETRY, ""),
        ControlError::NoCollisionModel { .. } => (code::NO_COLLISION_MODEL, ""),
        ControlError::DuplicateName { .. } => (code::DUPLICATE_NAME, ""),
        ControlError::UnknownPrimitive { .. } => (code::UNKNOWN_PRIMITIVE, ""),
        ControlError::WrongCategory { .. } => (code::WRONG_CATEGORY, ""),
        ControlError::LevelOrder { .. } => (code::LEVEL_ORDER, ""),
        ControlError::NonFinite { field, .. } => (code::NON_FINITE, *field),
        ControlError::WrongSize { field, .. } => (code::WRONG_LENGTH, *field),
        ControlError::OutOfRange { field, .. } => (code::OUT_OF_RANGE, *field),
        ControlError::NotApplicable { field, .. } => (code::NOT_APPLICABLE, *field),
        ControlError::Invalid { .. } => (code::INVALID_HIERARCHY, ""),
    };
    WireError::new(code, field, err.to_string())
}
