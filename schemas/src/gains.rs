//! `strata/<robot>/primitives/<p>/gains`: gains and limits of a primitive.

use std::borrow::Cow;
use std::fmt;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

use crate::bounded::{MAX_SPATIAL, collect};
use crate::error::{WireError, code};

/// A gain for every task row (one number), or per axis: 3 values for x y z
/// (used for the linear and the angular rows alike) or 6 values (linear
/// x y z, then angular x y z). Postures and constraints read the first. A
/// list is refused at its 7th value, while parsing (`too_many`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PerAxis {
    /// The same value on every row.
    Uniform(f64),
    /// Per axis: 3 or 6 values.
    Axes(Vec<f64>),
}

impl PerAxis {
    /// The six row values, each finite and `>= 0` (`> 0` when `strict`);
    /// paths name the bad element (`[4]`).
    pub fn rows(&self, strict: bool) -> Result<[f64; 6], WireError> {
        let v = match self {
            PerAxis::Uniform(x) => return check_number(*x, strict).map(|()| [*x; 6]),
            PerAxis::Axes(v) => v,
        };
        for (i, &x) in v.iter().enumerate() {
            check_number(x, strict).map_err(|e| e.within(&format!("[{i}]")))?;
        }
        match v.len() {
            3 => Ok([v[0], v[1], v[2], v[0], v[1], v[2]]),
            6 => Ok([v[0], v[1], v[2], v[3], v[4], v[5]]),
            n => Err(WireError::new(
                code::WRONG_LENGTH,
                "",
                format!("{n} values, expected a number, 3 or 6 values"),
            )),
        }
    }
}

impl From<[f64; 6]> for PerAxis {
    /// One number when every row has the same value.
    fn from(v: [f64; 6]) -> Self {
        if v.iter().all(|x| *x == v[0]) {
            PerAxis::Uniform(v[0])
        } else {
            PerAxis::Axes(v.to_vec())
        }
    }
}

impl<'de> Deserialize<'de> for PerAxis {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct PerAxisVisitor;
        impl<'de> Visitor<'de> for PerAxisVisitor {
            type Value = PerAxis;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number or an array of 3 or 6 numbers")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<PerAxis, E> {
                Ok(PerAxis::Uniform(x))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<PerAxis, E> {
                Ok(PerAxis::Uniform(x as f64))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<PerAxis, E> {
                Ok(PerAxis::Uniform(x as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<PerAxis, A::Error> {
                collect(seq, MAX_SPATIAL).map(PerAxis::Axes)
            }
        }
        deserializer.deserialize_any(PerAxisVisitor)
    }
}

impl JsonSchema for PerAxis {
    fn schema_name() -> Cow<'static, str> {
        "PerAxis".into()
    }
    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "One number for every task row, or per axis: 3 values (x y z, used for the linear and the angular rows alike) or 6 (linear x y z, then angular x y z).",
            "oneOf": [
                { "type": "number" },
                { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3 },
                { "type": "array", "items": { "type": "number" }, "minItems": 6, "maxItems": 6 }
            ]
        })
    }
}

/// Gains and limits; absent fields keep their current value.
///
/// `{"stiffness":100,"damping":20,"max_velocity":0.5}`. Every value must be
/// finite and non-negative; `inertia`, the three maxima and
/// `activation_distance - safety_distance` must be positive. A maximum
/// velocity set to `null` means no limit; `max_force` set to `null` means
/// the robot's force cap. The controller also refuses gains whose discrete
/// loop is unstable at its rate, and forces beyond the cap (see the crate
/// docs' `## Limits`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct GainsMsg {
    /// Stiffness `K_p` (1/s^2; N/m or N m/rad for the impedance law).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<PerAxis>,
    /// Damping `K_d` (1/s; N s/m or N m s/rad for the impedance law).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<PerAxis>,
    /// Desired apparent inertia of the impedance law (kg, kg m^2), > 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inertia: Option<PerAxis>,
    /// Largest linear velocity the PD law commands (m/s; rad/s for
    /// postures); `null` for none.
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "limit")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_velocity: Option<Option<f64>>,
    /// Largest angular velocity the PD law commands (rad/s); `null` for none.
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "limit")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_angular_velocity: Option<Option<f64>>,
    /// Largest task force `|Lambda* F*|` (N), at most the robot's force cap
    /// (10 times its weight); `null` for that cap.
    #[serde(skip_serializing_if = "Option::is_none", deserialize_with = "limit")]
    #[schemars(extend("exclusiveMinimum" = 0))]
    pub max_force: Option<Option<f64>>,
    /// Gain of the force loop of the hybrid law (dimensionless, below 0.5).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub force_gain: Option<f64>,
    /// Constraints: the distance to keep (m; rad for joint limits).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub safety_distance: Option<f64>,
    /// Constraints: the distance below which the constraint activates; must
    /// exceed `safety_distance`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub activation_distance: Option<f64>,
    /// Constraints: released beyond `activation_distance * (1 + hysteresis)`.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0))]
    pub hysteresis: Option<f64>,
}

/// A present field is `Some`, so that `null` (no limit) differs from absent.
fn limit<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Option<Option<f64>>, D::Error> {
    Option::<f64>::deserialize(deserializer).map(Some)
}

/// A finite number `>= 0` (`> 0` when `strict`).
pub fn check_number(x: f64, strict: bool) -> Result<(), WireError> {
    if !x.is_finite() {
        return Err(WireError::new(code::NON_FINITE, "", "value is not finite"));
    }
    if x < 0.0 || (strict && x == 0.0) {
        let op = if strict { ">" } else { ">=" };
        return Err(WireError::new(
            code::OUT_OF_RANGE,
            "",
            format!("{x} is out of range: must be {op} 0"),
        ));
    }
    Ok(())
}
