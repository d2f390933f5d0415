//! The one error of the wire: a stable snake_case code, a message, and the
//! JSON path of the offending field.

use std::fmt::Display;

use schemars::JsonSchema;
use serde::de::{self, DeserializeOwned, Deserializer};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use serde_path_to_error::{Segment, Track};
use thiserror::Error;

use crate::bounded::{TOO_MANY_OPENING, buffered_object};

/// The stable error codes of [`WireError::code`]. Clients may match on them;
/// they never change meaning (new codes may be added).
pub mod code {
    /// Not JSON at all: a syntax error, or the text ends early or runs on.
    pub const INVALID_JSON: &str = "invalid_json";
    /// A value of the wrong JSON type (a string where a number belongs).
    pub const INVALID_TYPE: &str = "invalid_type";
    /// A field that the type does not have (every payload denies unknown fields).
    pub const UNKNOWN_FIELD: &str = "unknown_field";
    /// A required field is absent.
    pub const MISSING_FIELD: &str = "missing_field";
    /// A tag that names no variant: a bad kind `type`, category, law, policy, mode.
    pub const UNKNOWN_VARIANT: &str = "unknown_variant";
    /// A number that is not finite: beyond the `f64` range in JSON (`1e400`),
    /// a `NaN` or `Infinity` literal or string, or a non-finite value built
    /// in Rust.
    pub const NON_FINITE: &str = "non_finite";
    /// An array of the wrong length.
    pub const WRONG_LENGTH: &str = "wrong_length";
    /// A list longer than its documented maximum (the crate docs'
    /// `## Limits`), refused while parsing at its first value too many; or
    /// a tagged object (a kind, a shape) with more fields or nesting than
    /// any has.
    pub const TOO_MANY: &str = "too_many";
    /// An orientation quaternion whose norm is not within 1e-3 of 1.
    pub const NON_UNIT_QUATERNION: &str = "non_unit_quaternion";
    /// A number outside its range (a negative gain, a zero inertia).
    pub const OUT_OF_RANGE: &str = "out_of_range";
    /// A value of the right type that is not allowed here (no axis
    /// selected, a mirror sign other than +-1, a behaviour that falls back
    /// to itself, DoF names that differ from the model's).
    pub const INVALID_VALUE: &str = "invalid_value";
    /// A robot, behaviour, level or primitive name that is not `[a-z0-9_]{1,64}`.
    pub const INVALID_ID: &str = "invalid_id";
    /// A key expression that is not one of DESIGN.md §5.
    pub const INVALID_KEY: &str = "invalid_key";
    /// Two primitives (or two levels) of a behaviour share a name.
    pub const DUPLICATE_NAME: &str = "duplicate_name";
    /// A primitive kind that does not belong in its level's category.
    pub const WRONG_CATEGORY: &str = "wrong_category";
    /// Levels out of the hierarchy's order (support, constraint, balance, task, posture).
    pub const LEVEL_ORDER: &str = "level_order";
    /// A list that must not be empty (levels, a level's primitives).
    pub const EMPTY: &str = "empty";
    /// A goal or gain field that this primitive kind does not have.
    pub const NOT_APPLICABLE: &str = "not_applicable";
    /// A frame (URDF link) that the robot model does not have.
    pub const UNKNOWN_FRAME: &str = "unknown_frame";
    /// A joint that is not an actuated degree of freedom of the model.
    pub const UNKNOWN_JOINT: &str = "unknown_joint";
    /// A capsule or sole that the robot's collision model does not have.
    pub const UNKNOWN_GEOMETRY: &str = "unknown_geometry";
    /// A primitive that needs the robot's collision model, and there is none.
    pub const NO_COLLISION_MODEL: &str = "no_collision_model";
    /// No primitive of that name.
    pub const UNKNOWN_PRIMITIVE: &str = "unknown_primitive";
    /// A force sensor the robot folder's `sensors.json` does not name.
    pub const UNKNOWN_SENSOR: &str = "unknown_sensor";
    /// The controller's queue toward its control loop is full: the input was
    /// dropped (send it again; a teleoperation stream just sends the next).
    pub const QUEUE_FULL: &str = "queue_full";
    /// A payload larger than its key's maximum: refused before it is parsed.
    pub const TOO_LARGE: &str = "too_large";
    /// A hierarchy that the controller cannot build for other reasons (too
    /// many rows for its workspace limits).
    pub const INVALID_HIERARCHY: &str = "invalid_hierarchy";
}

/// Input from the wire that was refused: before it reached the control cycle.
///
/// `path` is the JSON path of the offending field from the root of the
/// payload (`levels[2].primitives[0].gains.stiffness`, `position[1]`), empty
/// when the payload as a whole is at fault.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("{}{message}", located(path))]
pub struct WireError {
    /// A stable snake_case code, one of [`code`].
    pub code: &'static str,
    /// What is wrong, for a person.
    pub message: String,
    /// JSON path of the field.
    pub path: String,
}

fn located(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("{path}: ")
    }
}

impl WireError {
    /// An error of `code` at `path`.
    pub fn new(code: &'static str, path: impl Into<String>, message: impl Into<String>) -> Self {
        WireError {
            code,
            message: message.into(),
            path: path.into(),
        }
    }

    /// The same error seen from a parent: `prefix` is prepended to the path
    /// (`gains` + `stiffness[1]` gives `gains.stiffness[1]`).
    pub fn within(mut self, prefix: &str) -> Self {
        self.path = join(prefix, &self.path);
        self
    }
}

/// Joins two JSON paths (`a` + `b.c` = `a.b.c`, `a` + `[1]` = `a[1]`).
pub fn join(prefix: &str, path: &str) -> String {
    match (prefix.is_empty(), path.is_empty()) {
        (true, _) => path.to_string(),
        (false, true) => prefix.to_string(),
        (false, false) if path.starts_with('[') => format!("{prefix}{path}"),
        (false, false) => format!("{prefix}.{path}"),
    }
}

/// The payload of an error reply (a Zenoh query or a goal write refused, an
/// HTTP problem's extension members): a wire error as owned data, so that
/// a client can read it back.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ErrorMsg {
    /// A stable snake_case code (see the `code` list of the crate docs).
    pub code: String,
    /// What is wrong, for a person.
    pub message: String,
    /// JSON path of the offending field; empty for the whole payload.
    pub path: String,
}

impl From<&WireError> for ErrorMsg {
    fn from(e: &WireError) -> Self {
        ErrorMsg {
            code: e.code.to_string(),
            message: e.message.clone(),
            path: e.path.clone(),
        }
    }
}

/// Parses a JSON payload into a wire type. Every failure is a [`WireError`]
/// with the path of the field: an unknown field is named in the path
/// (`gains.stiffnes`), a missing one too (`levels[0].name`).
pub fn from_json<T: DeserializeOwned>(text: &str) -> Result<T, WireError> {
    from_json_slice(text.as_bytes())
}

/// [`from_json`] for raw bytes (a Zenoh payload).
pub fn from_json_slice<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, WireError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        // `.` is the root; a trailing `?` is a key serde_json had not read
        // yet when the text ended.
        let path = e.path().to_string();
        let path = path
            .strip_suffix(".?")
            .or_else(|| path.strip_suffix('?'))
            .unwrap_or(&path);
        classify(
            bytes,
            if path == "." {
                String::new()
            } else {
                path.to_string()
            },
            &e.into_inner(),
        )
    })?;
    de.end().map_err(|e| classify(bytes, String::new(), &e))?;
    Ok(value)
}

/// Maps a serde_json error to a code. serde reports its data errors as text
/// only; their openings (`unknown field`, `missing field`, ...) are fixed by
/// `serde::de::Error`'s provided constructors and are matched here.
fn classify(bytes: &[u8], mut path: String, e: &serde_json::Error) -> WireError {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let mut message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
    // A path below `path`, from `deserialize_tagged`.
    while let Some(rest) = message.strip_prefix(SUBPATH) {
        let Some((sub, inner)) = rest.split_once(SUBPATH) else {
            break;
        };
        path = join(&path, sub);
        message = inner.to_string();
    }
    match e.classify() {
        serde_json::error::Category::Data => {
            // serde_path_to_error has the unknown key in the path for plain
            // structs, not for tagged enums; a missing one never.
            let field = message.split('`').nth(1).unwrap_or("");
            let named = if path == field || path.ends_with(&format!(".{field}")) {
                path.clone()
            } else {
                join(&path, field)
            };
            let (code, path) = if message.starts_with("unknown field") {
                (code::UNKNOWN_FIELD, named)
            } else if message.starts_with("missing field") {
                (code::MISSING_FIELD, named)
            } else if message.starts_with("invalid type: string")
                && names_non_finite(&quoted_string(&message))
            {
                (code::NON_FINITE, path)
            } else if message.starts_with("invalid type") {
                (code::INVALID_TYPE, path)
            } else if message.starts_with(TOO_MANY_OPENING) {
                (code::TOO_MANY, path)
            } else if message.starts_with("invalid length") {
                (code::WRONG_LENGTH, path)
            } else if message.starts_with("unknown variant") {
                (code::UNKNOWN_VARIANT, path)
            } else {
                (code::INVALID_VALUE, path)
            };
            WireError::new(code, path, message)
        }
        serde_json::error::Category::Syntax if message.starts_with("number out of range") => {
            WireError::new(
                code::NON_FINITE,
                path,
                "number is beyond the range of f64 (not finite)",
            )
        }
        serde_json::error::Category::Syntax if non_finite_literal(bytes, e.line(), e.column()) => {
            WireError::new(
                code::NON_FINITE,
                path,
                "NaN and Infinity are not JSON numbers; send finite values",
            )
        }
        _ => WireError::new(code::INVALID_JSON, path, message),
    }
}

/// The string of serde's `invalid type: string "...", expected ...`.
fn quoted_string(message: &str) -> String {
    message.split('"').nth(1).unwrap_or("").to_string()
}

/// Whether a token spells a non-finite number (`NaN`, `-Infinity`, `inf`).
fn names_non_finite(token: &str) -> bool {
    let t = token.trim_start_matches(['-', '+']).to_ascii_lowercase();
    t.starts_with("nan") || t.starts_with("inf")
}

/// Whether a syntax error sits on a `NaN` / `Infinity` literal (what Python's
/// `json.dumps` writes for non-finite floats). serde_json points at the
/// literal's first byte, or one past a sign or an `n` it took for `null`.
fn non_finite_literal(bytes: &[u8], line: usize, column: usize) -> bool {
    let Some(line_start) = (if line <= 1 {
        Some(0)
    } else {
        bytes
            .iter()
            .enumerate()
            .filter(|(_, b)| **b == b'\n')
            .nth(line - 2)
            .map(|(i, _)| i + 1)
    }) else {
        return false;
    };
    let at = line_start + column.saturating_sub(1);
    [at.saturating_sub(1), at].iter().any(|&start| {
        let tail: Vec<u8> = bytes.iter().skip(start).take(4).copied().collect();
        names_non_finite(&String::from_utf8_lossy(&tail))
    })
}

/// Opens and closes, in a custom serde error message, a path below the value
/// being deserialized; [`classify`] joins it to the path serde saw.
const SUBPATH: char = '\u{1f}';

/// A custom serde error at `path` below the value being deserialized
/// (`[3].primitives` below `levels`).
pub(crate) fn error_below<E: de::Error>(path: &str, message: &dyn Display) -> E {
    E::custom(format!("{SUBPATH}{path}{SUBPATH}{message}"))
}

/// Deserializes an internally tagged object (`{"type": "sphere", ...}`)
/// through `external`, a deserializer of its externally tagged form
/// (`{"sphere": {...}}`, the mirror that `tagged_enum!` in `behaviour.rs`
/// declares with the enum). serde's own internally tagged enums buffer the
/// object and lose the path of the errors inside it (`kind` instead of
/// `kind.axes`); this keeps it. The object is buffered within caps
/// (`bounded::buffered_object`: fields, nesting, list lengths), so that no
/// payload makes it store more than a kind can hold.
pub(crate) fn deserialize_tagged<'de, D, T>(
    deserializer: D,
    external: impl FnOnce(
        serde_path_to_error::Deserializer<'_, '_, Value>,
    ) -> Result<T, serde_json::Error>,
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
{
    let nested = |path: &str, message: &dyn Display| error_below::<D::Error>(path, message);
    let mut map = buffered_object(deserializer)?;
    let tag = match map.remove("type") {
        Some(Value::String(tag)) => tag,
        Some(_) => {
            return Err(nested(
                "type",
                &"invalid type: expected the variant name as a string",
            ));
        }
        None => return Err(nested("type", &"missing field `type`")),
    };
    let mut track = Track::new();
    let form = Value::Object(Map::from_iter([(tag, Value::Object(map))]));
    external(serde_path_to_error::Deserializer::new(form, &mut track)).map_err(|e| {
        let message = e.to_string();
        if message.starts_with("unknown variant") {
            return nested("type", &message);
        }
        // The first segment is the variant.
        let below =
            track
                .path()
                .iter()
                .skip(1)
                .fold(String::new(), |path, segment| match segment {
                    Segment::Seq { index } => format!("{path}[{index}]"),
                    Segment::Map { key } => join(&path, key),
                    Segment::Enum { variant } => join(&path, variant),
                    Segment::Unknown => join(&path, "?"),
                });
        nested(&below, &message)
    })
}

/// Checks that every value is finite; the path names the first bad element.
pub fn check_finite(field: &str, values: &[f64]) -> Result<(), WireError> {
    match values.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(WireError::new(
            code::NON_FINITE,
            format!("{field}[{i}]"),
            "value is not finite",
        )),
    }
}
