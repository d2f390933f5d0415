//! JSON Schema (draft 2020-12) of every payload, generated from the types
//! and committed under `schemas/json/` (regenerate with
//! `cargo run -p strata-schemas --bin generate-schemas`).

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde_json::Value;

use crate::{
    ActionMsg, BehaviourSpec, BodyMsg, CommandMsg, EffectiveMassMsg, ErrorMsg, EventMsg, GainsMsg,
    GoalMsg, JacobianMsg, ObstaclesMsg, PrimitiveInfo, PrimitiveStateMsg, RobotStateMsg,
    TelemetryMsg,
};

fn schema_of<T: JsonSchema>() -> Value {
    schemars::schema_for!(T).to_value()
}

/// Every payload's schema, by name: the key it travels on (`goal`,
/// `primitive_state`, `robot_state`, ...), `behaviour` for the HTTP
/// supervisor's composition and `error` for error replies.
pub fn all_schemas() -> Vec<(&'static str, Value)> {
    vec![
        ("actions", schema_of::<ActionMsg>()),
        ("behaviour", schema_of::<BehaviourSpec>()),
        ("body", schema_of::<BodyMsg>()),
        ("command", schema_of::<CommandMsg>()),
        ("effective_mass", schema_of::<EffectiveMassMsg>()),
        ("error", schema_of::<ErrorMsg>()),
        ("event", schema_of::<EventMsg>()),
        ("gains", schema_of::<GainsMsg>()),
        ("goal", schema_of::<GoalMsg>()),
        ("jacobian", schema_of::<JacobianMsg>()),
        ("obstacles", schema_of::<ObstaclesMsg>()),
        ("primitive_state", schema_of::<PrimitiveStateMsg>()),
        ("primitives", schema_of::<Vec<PrimitiveInfo>>()),
        ("robot_state", schema_of::<RobotStateMsg>()),
        ("telemetry", schema_of::<TelemetryMsg>()),
    ]
}

/// The committed files: `(file name, contents)`, `<name>.schema.json`.
/// Objects have sorted keys whatever serde_json's `preserve_order` feature
/// says elsewhere in the build, so the bytes only change with the types.
pub fn schema_files() -> Vec<(String, String)> {
    all_schemas()
        .into_iter()
        .map(|(name, value)| {
            let mut text = serde_json::to_string_pretty(&sorted(value))
                .expect("a JSON value always serializes");
            text.push('\n');
            (format!("{name}.schema.json"), text)
        })
        .collect()
}

fn sorted(value: Value) -> Value {
    match value {
        Value::Object(map) => {
            let mut entries: Vec<(String, Value)> = map.into_iter().collect();
            entries.sort_by(|a, b| a.0.cmp(&b.0));
            Value::Object(entries.into_iter().map(|(k, v)| (k, sorted(v))).collect())
        }
        Value::Array(items) => Value::Array(items.into_iter().map(sorted).collect()),
        other => other,
    }
}

/// The schema of a spatial vector: 3 values (linear) or 6 (linear then angular).
pub(crate) fn linear_or_spatial(_: &mut SchemaGenerator) -> Schema {
    json_schema!({
        "oneOf": [
            { "type": "array", "items": { "type": "number" }, "minItems": 3, "maxItems": 3 },
            { "type": "array", "items": { "type": "number" }, "minItems": 6, "maxItems": 6 },
            { "type": "null" }
        ]
    })
}
