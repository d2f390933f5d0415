//! Assertions on wire payloads, shared by the tests of `strata-schemas` and
//! of `strata-behaviours` (which include this file by path, so that the
//! wire crate needs no test crate and no dependency for them).
// Each test file uses part of what is here.
#![allow(dead_code)]

use std::fmt::Debug;

use serde::Serialize;
use serde::de::DeserializeOwned;
use strata_schemas::{WireError, from_json};

/// Serializes, parses back, and compares; also through `serde_json::Value`.
pub fn round_trip<T: Serialize + DeserializeOwned + PartialEq + Debug>(value: &T) {
    let text = serde_json::to_string(value).unwrap();
    let back: T = from_json(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
    assert_eq!(&back, value, "{text}");
    let again: T = serde_json::from_value(serde_json::to_value(value).unwrap()).unwrap();
    assert_eq!(&again, value);
}

/// The error of parsing `json` as a `T`.
pub fn parse_err<T: DeserializeOwned + Debug>(json: &str) -> WireError {
    match from_json::<T>(json) {
        Ok(v) => panic!("{json} parsed as {v:?}"),
        Err(e) => e,
    }
}

/// Asserts an error's code and path, and that it has a message.
pub fn assert_err(e: &WireError, code: &str, path: &str) {
    assert_eq!((e.code, e.path.as_str()), (code, path), "{e}");
    assert!(!e.message.is_empty());
}

/// Asserts that each `(json, code, path)` fails to parse as a `T` with
/// that code at that path.
pub fn assert_parse_errs<T: DeserializeOwned + Debug>(cases: &[(&str, &str, &str)]) {
    for (json, code, path) in cases {
        assert_err(&parse_err::<T>(json), code, path);
    }
}
