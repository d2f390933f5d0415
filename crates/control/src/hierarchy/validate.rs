//! Validation of what a spec or a caller gives a hierarchy: finite values,
//! gains in range and within the robot's [`Bounds`]. Reads its arguments
//! only.

use crate::bounds::Bounds;
use crate::error::ControlError;
use crate::spec::{Gains, Law};

/// Whether every entry is finite.
pub(crate) fn finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Validates gains for a primitive: finite, in range, stable at the
/// bounds' period; returns them with an infinite `max_force` set to the
/// force cap ([`Bounds`]).
pub(crate) fn check_gains(
    name: &str,
    law: &Law,
    g: &Gains,
    bounds: &Bounds,
) -> Result<Gains, ControlError> {
    let bad = |field: &'static str, reason: &str| ControlError::OutOfRange {
        primitive: name.to_string(),
        field,
        reason: reason.to_string(),
    };
    let nf = |field| ControlError::NonFinite {
        primitive: name.to_string(),
        field,
    };
    if !finite(&g.stiffness) {
        return Err(nf("stiffness"));
    }
    if !finite(&g.damping) {
        return Err(nf("damping"));
    }
    if !finite(&g.inertia) {
        return Err(nf("inertia"));
    }
    for (field, x) in [
        ("max_velocity", g.max_velocity),
        ("max_angular_velocity", g.max_angular_velocity),
        ("max_force", g.max_force),
        ("force_gain", g.force_gain),
        ("safety_distance", g.safety_distance),
        ("activation_distance", g.activation_distance),
        ("hysteresis", g.hysteresis),
    ] {
        if x.is_nan()
            || (x.is_infinite()
                && !matches!(field, "max_velocity" | "max_angular_velocity" | "max_force"))
        {
            return Err(nf(field));
        }
    }
    if g.stiffness.iter().any(|x| *x < 0.0) {
        return Err(bad("stiffness", "must be >= 0"));
    }
    if g.damping.iter().any(|x| *x < 0.0) {
        return Err(bad("damping", "must be >= 0"));
    }
    if matches!(law, Law::Impedance) && g.inertia.iter().any(|x| *x <= 0.0) {
        return Err(bad("inertia", "must be > 0 for impedance control"));
    }
    if g.max_velocity <= 0.0 || g.max_angular_velocity <= 0.0 {
        return Err(bad("max_velocity", "must be > 0"));
    }
    if g.max_force <= 0.0 {
        return Err(bad("max_force", "must be > 0"));
    }
    if g.force_gain < 0.0 {
        return Err(bad("force_gain", "must be >= 0"));
    }
    if g.safety_distance < 0.0 {
        return Err(bad("safety_distance", "must be >= 0"));
    }
    if g.activation_distance <= g.safety_distance {
        return Err(bad(
            "activation_distance",
            "must be greater than safety_distance",
        ));
    }
    if g.hysteresis < 0.0 {
        return Err(bad("hysteresis", "must be >= 0"));
    }
    bounds.gains(name, law, g)
}
