//! Gains: [`GainsMsg`] merged into the controller's [`Gains`], and back.

use strata_control::Gains;
use strata_schemas::check::check_number;
use strata_schemas::{GainsMsg, PerAxis, WireError, code};

/// [`GainsMsg`] over a primitive's [`Gains`].
pub trait GainsMsgExt {
    /// `current` with the fields of this message replaced, validated (the
    /// wire's rules: finite, in range). Errors name the field (`damping`,
    /// `stiffness[2]`, `max_force`). A `null` maximum is infinite: no
    /// velocity limit, and for `max_force` the robot's force cap, which
    /// `strata_control::Controller` puts in its place. Stability at the loop
    /// rate and the caps need the controller: `Controller::set_gains` and
    /// `Controller::new` check them ([`crate::wire_error`] locates them).
    fn apply_to(&self, current: &Gains) -> Result<Gains, WireError>;
}

impl GainsMsgExt for GainsMsg {
    fn apply_to(&self, current: &Gains) -> Result<Gains, WireError> {
        let mut g = *current;
        let axes = |field: &str, v: &Option<PerAxis>, keep: [f64; 6], strict: bool| match v {
            Some(v) => v.rows(strict).map_err(|e| e.within(field)),
            None => Ok(keep),
        };
        g.stiffness = axes("stiffness", &self.stiffness, g.stiffness, false)?;
        g.damping = axes("damping", &self.damping, g.damping, false)?;
        g.inertia = axes("inertia", &self.inertia, g.inertia, true)?;
        for (field, v, out) in [
            ("max_velocity", self.max_velocity, &mut g.max_velocity),
            (
                "max_angular_velocity",
                self.max_angular_velocity,
                &mut g.max_angular_velocity,
            ),
            ("max_force", self.max_force, &mut g.max_force),
        ] {
            match v {
                Some(Some(x)) => {
                    check_number(x, true).map_err(|e| e.within(field))?;
                    *out = x;
                }
                Some(None) => *out = f64::INFINITY,
                None => {}
            }
        }
        g.force_gain = non_negative("force_gain", self.force_gain, g.force_gain)?;
        g.safety_distance =
            non_negative("safety_distance", self.safety_distance, g.safety_distance)?;
        g.activation_distance = non_negative(
            "activation_distance",
            self.activation_distance,
            g.activation_distance,
        )?;
        g.hysteresis = non_negative("hysteresis", self.hysteresis, g.hysteresis)?;
        if g.activation_distance <= g.safety_distance {
            let field = if self.activation_distance.is_some() || self.safety_distance.is_none() {
                "activation_distance"
            } else {
                "safety_distance"
            };
            return Err(WireError::new(
                code::OUT_OF_RANGE,
                field,
                format!(
                    "activation_distance ({}) must exceed safety_distance ({})",
                    g.activation_distance, g.safety_distance
                ),
            ));
        }
        Ok(g)
    }
}

/// `value` when present, `current` when absent; a present value must be
/// finite and `>= 0`, and its errors name `field`.
pub(crate) fn non_negative(
    field: &str,
    value: Option<f64>,
    current: f64,
) -> Result<f64, WireError> {
    match value {
        Some(x) => check_number(x, false)
            .map(|()| x)
            .map_err(|e| e.within(field)),
        None => Ok(current),
    }
}

/// The wire form of gains: every field present; infinite maxima as `null`
/// (a controller's `max_force` is always finite: its force cap by default).
pub fn gains_msg(g: &Gains) -> GainsMsg {
    let max = |x: f64| Some(if x.is_finite() { Some(x) } else { None });
    GainsMsg {
        stiffness: Some(PerAxis::from(g.stiffness)),
        damping: Some(PerAxis::from(g.damping)),
        inertia: Some(PerAxis::from(g.inertia)),
        max_velocity: max(g.max_velocity),
        max_angular_velocity: max(g.max_angular_velocity),
        max_force: max(g.max_force),
        force_gain: Some(g.force_gain),
        safety_distance: Some(g.safety_distance),
        activation_distance: Some(g.activation_distance),
        hysteresis: Some(g.hysteresis),
    }
}
