//! The committed JSON Schemas are the ones the types generate.

use std::path::Path;

use serde_json::Value;
use strata_schemas::{all_schemas, schema_files};

const REGENERATE: &str =
    "run `cargo run -p strata-schemas --bin generate-schemas` and commit schemas/json";

#[test]
fn committed_schemas_match_the_types() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("json");
    let files = schema_files();
    let mut drift = Vec::new();
    for (name, text) in &files {
        if std::fs::read_to_string(dir.join(name)).ok().as_ref() != Some(text) {
            drift.push(format!("{name} differs or is missing"));
        }
    }
    for entry in std::fs::read_dir(&dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".schema.json") && !files.iter().any(|(f, _)| *f == name) {
            drift.push(format!("{name} has no type any more"));
        }
    }
    assert!(
        drift.is_empty(),
        "schemas/json is out of date ({}): {REGENERATE}",
        drift.join(", ")
    );
}

/// Every object schema refuses unknown properties, as the parser does.
fn assert_closed(value: &Value, at: &str) {
    match value {
        Value::Object(map) => {
            if map.contains_key("properties") {
                assert_eq!(
                    map.get("additionalProperties"),
                    Some(&Value::Bool(false)),
                    "{at} accepts unknown fields"
                );
            }
            for (k, v) in map {
                assert_closed(v, &format!("{at}/{k}"));
            }
        }
        Value::Array(items) => items
            .iter()
            .enumerate()
            .for_each(|(i, v)| assert_closed(v, &format!("{at}/{i}"))),
        _ => {}
    }
}

#[test]
fn every_schema_is_draft_2020_12_and_closed() {
    let schemas = all_schemas();
    let names: Vec<&str> = schemas.iter().map(|(n, _)| *n).collect();
    for expected in [
        "goal",
        "gains",
        "primitive_state",
        "event",
        "robot_state",
        "command",
        "jacobian",
    ] {
        assert!(names.contains(&expected), "{expected}");
    }
    for expected in ["effective_mass", "primitives", "behaviour", "error"] {
        assert!(names.contains(&expected), "{expected}");
    }
    for (name, schema) in &schemas {
        assert_eq!(
            schema["$schema"], "https://json-schema.org/draft/2020-12/schema",
            "{name}"
        );
        assert_closed(schema, name);
    }
}
