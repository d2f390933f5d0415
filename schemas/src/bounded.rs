//! Lists with a maximum, checked while parsing (issue 14, item 1): a list
//! longer than its cap is refused at its first element beyond the cap,
//! which is skipped without being stored ([`IgnoredAny`]), so a payload
//! never makes the parser allocate more than the caps allow.
//!
//! Every cap of the wire is a constant here; the crate docs (`## Limits`)
//! list them and the JSON Schemas carry them as `maxItems`.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, DeserializeSeed, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Number, Value};

/// Most velocity coordinates of a robot (`nv`): the controller's
/// preallocated state and torque buffers (`MAX_NV`). `q` has at most one
/// more (a floating base's quaternion), joint lists and postures at most
/// this many.
pub const MAX_DOFS: usize = 128;
/// Values of a spatial vector or a per-axis gain: linear x y z, angular x y z.
pub const MAX_SPATIAL: usize = 6;
/// Most world obstacles (the controller's `strata_control::MAX_OBSTACLES`).
pub const MAX_OBSTACLES: usize = 8;
/// Most levels of a behaviour.
pub const MAX_LEVELS: usize = 32;
/// Most primitives of a behaviour, all levels together (and so of one level).
pub const MAX_PRIMITIVES: usize = 64;
/// Most capsules an obstacle primitive names.
pub const MAX_CAPSULES: usize = 64;
/// Most capsule pairs a self-collision primitive names (every pair of
/// [`MAX_CAPSULES`] capsules).
pub const MAX_CAPSULE_PAIRS: usize = MAX_CAPSULES * (MAX_CAPSULES - 1) / 2;
/// Most mirror pairs of a symmetry posture (each joint in one pair).
pub const MAX_MIRROR_PAIRS: usize = MAX_DOFS / 2;
/// Most measured contact wrenches in a robot state.
pub const MAX_CONTACTS: usize = 16;

/// Opening of the message of a list beyond its cap; [`crate::error`]
/// classifies it as `too_many`.
pub(crate) const TOO_MANY_OPENING: &str = "too many values";

/// The error of a list beyond its cap of `max`.
fn too_many<E: de::Error>(max: usize) -> E {
    E::custom(format!("{TOO_MANY_OPENING}: this list holds at most {max}"))
}

/// Reads the elements of `seq` into a vector of at most `max`; the first
/// element beyond is skipped unread and refused.
pub(crate) fn collect<'de, A, T>(mut seq: A, max: usize) -> Result<Vec<T>, A::Error>
where
    A: SeqAccess<'de>,
    T: Deserialize<'de>,
{
    let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(max));
    while out.len() < max {
        match seq.next_element()? {
            Some(x) => out.push(x),
            None => return Ok(out),
        }
    }
    match seq.next_element::<IgnoredAny>()? {
        Some(_) => Err(too_many(max)),
        None => Ok(out),
    }
}

/// The visitor of a list of at most `N` `T`s.
struct BoundedVisitor<T, const N: usize>(PhantomData<T>);

impl<'de, T: Deserialize<'de>, const N: usize> Visitor<'de> for BoundedVisitor<T, N> {
    type Value = Vec<T>;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "an array of at most {N} values")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Vec<T>, A::Error> {
        collect(seq, N)
    }
}

/// `#[serde(deserialize_with = "crate::bounded::vec::<N, _, _>")]`: a list
/// of at most `N` elements.
pub(crate) fn vec<'de, const N: usize, T, D>(deserializer: D) -> Result<Vec<T>, D::Error>
where
    T: Deserialize<'de>,
    D: Deserializer<'de>,
{
    deserializer.deserialize_seq(BoundedVisitor::<T, N>(PhantomData))
}

/// [`vec`] for an optional list: `null` or absent (with `#[serde(default)]`)
/// is `None`.
pub(crate) fn option_vec<'de, const N: usize, T, D>(
    deserializer: D,
) -> Result<Option<Vec<T>>, D::Error>
where
    T: Deserialize<'de>,
    D: Deserializer<'de>,
{
    /// A present list, bounded.
    struct Present<T, const N: usize>(Vec<T>);
    impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for Present<T, N> {
        fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
            vec::<N, T, D>(deserializer).map(Present)
        }
    }
    Option::<Present<T, N>>::deserialize(deserializer).map(|p| p.map(|p| p.0))
}

/// A list of at most `N` `T`s as a type of its own, for a payload that is
/// a list (`strata/<robot>/obstacles`): deserializes through the same
/// bounded visitor, serializes and derefs as the vector.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
#[serde(transparent)]
pub struct BoundedVec<T, const N: usize>(pub Vec<T>);

impl<T, const N: usize> BoundedVec<T, N> {
    /// The elements.
    pub fn into_inner(self) -> Vec<T> {
        self.0
    }
}

impl<T, const N: usize> std::ops::Deref for BoundedVec<T, N> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<'de, T: Deserialize<'de>, const N: usize> Deserialize<'de> for BoundedVec<T, N> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        vec::<N, T, D>(deserializer).map(BoundedVec)
    }
}

impl<T: schemars::JsonSchema, const N: usize> schemars::JsonSchema for BoundedVec<T, N> {
    fn schema_name() -> std::borrow::Cow<'static, str> {
        format!("Array_of_at_most_{N}_{}", T::schema_name()).into()
    }
    fn json_schema(generator: &mut schemars::SchemaGenerator) -> schemars::Schema {
        let mut schema = Vec::<T>::json_schema(generator);
        schema.insert("maxItems".into(), N.into());
        schema
    }
}

/// Fields of a tagged object (a primitive kind, a shape) that are buffered
/// to keep the paths of their errors: more than any kind or shape has.
const MAX_BUFFERED_FIELDS: usize = 8;
/// Nesting below a buffered tagged object: a self-collision kind's `pairs`
/// (array) of pairs (array) of names is 2 deep, a symmetry kind's pairs of
/// objects of numbers too.
const MAX_BUFFERED_DEPTH: usize = 3;
/// The longest list inside a buffered tagged object: the longest cap of a
/// kind's lists. Each field's own cap then applies as it converts.
const MAX_BUFFERED_ITEMS: usize = MAX_CAPSULE_PAIRS;

/// A tagged object's fields, buffered within the caps above: at most
/// [`MAX_BUFFERED_FIELDS`] fields in any object, [`MAX_BUFFERED_DEPTH`]
/// levels of nesting below it, [`MAX_BUFFERED_ITEMS`] values in any list.
/// Beyond, the object is refused at the first value too many, unread; the
/// paths of those refusals are the field's (`kind.pairs`).
pub(crate) fn buffered_object<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> Result<Map<String, Value>, D::Error> {
    /// The tagged object itself.
    struct TaggedObject;
    impl<'de> Visitor<'de> for TaggedObject {
        type Value = Map<String, Value>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an object with a `type` field")
        }
        fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
            buffer_map(map, Buffered { depth: 1 })
        }
    }
    deserializer.deserialize_map(TaggedObject)
}

/// The fields of an object, their values buffered by `seed`.
fn buffer_map<'de, A: MapAccess<'de>>(
    mut map: A,
    seed: Buffered,
) -> Result<Map<String, Value>, A::Error> {
    let mut out = Map::new();
    while let Some(key) = map.next_key::<String>()? {
        if out.len() == MAX_BUFFERED_FIELDS {
            return Err(de::Error::custom(format!(
                "{TOO_MANY_OPENING}: an object here has at most {MAX_BUFFERED_FIELDS} fields"
            )));
        }
        let value = map.next_value_seed(seed)?;
        out.insert(key, value);
    }
    Ok(out)
}

/// Buffers one JSON value `depth` levels below a tagged object.
#[derive(Clone, Copy)]
struct Buffered {
    depth: usize,
}

impl Buffered {
    /// The seed of the values inside a list or an object at this depth.
    fn inside<E: de::Error>(self) -> Result<Buffered, E> {
        if self.depth >= MAX_BUFFERED_DEPTH {
            return Err(E::custom(format!(
                "{TOO_MANY_OPENING} levels of nesting: at most {MAX_BUFFERED_DEPTH} here"
            )));
        }
        Ok(Buffered {
            depth: self.depth + 1,
        })
    }
}

impl<'de> DeserializeSeed<'de> for Buffered {
    type Value = Value;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl<'de> Visitor<'de> for Buffered {
    type Value = Value;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, x: bool) -> Result<Value, E> {
        Ok(Value::Bool(x))
    }
    fn visit_i64<E>(self, x: i64) -> Result<Value, E> {
        Ok(Value::Number(x.into()))
    }
    fn visit_u64<E>(self, x: u64) -> Result<Value, E> {
        Ok(Value::Number(x.into()))
    }
    fn visit_f64<E: de::Error>(self, x: f64) -> Result<Value, E> {
        Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| E::custom("number is not finite"))
    }
    fn visit_str<E>(self, x: &str) -> Result<Value, E> {
        Ok(Value::String(x.to_string()))
    }
    fn visit_string<E>(self, x: String) -> Result<Value, E> {
        Ok(Value::String(x))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let seed = self.inside()?;
        let mut out = Vec::new();
        while out.len() < MAX_BUFFERED_ITEMS {
            match seq.next_element_seed(seed)? {
                Some(x) => out.push(x),
                None => return Ok(Value::Array(out)),
            }
        }
        match seq.next_element::<IgnoredAny>()? {
            Some(_) => Err(too_many(MAX_BUFFERED_ITEMS)),
            None => Ok(Value::Array(out)),
        }
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<Value, A::Error> {
        buffer_map(map, self.inside()?).map(Value::Object)
    }
}
