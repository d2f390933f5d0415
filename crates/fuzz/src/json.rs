//! Structure-aware mutation of JSON documents: a valid seed is parsed to a
//! `serde_json::Value`, a few of its nodes are changed (numbers to
//! extremes, fields dropped, duplicated or renamed, wrong types, arrays
//! lengthened and shortened, enum tags swapped, subtrees spliced from other
//! seeds, deep nesting), the tree is written back and, sometimes, the text
//! is damaged byte by byte ([`crate::bytes`]).
//!
//! What a `Value` cannot hold (a duplicate key, `NaN`, `1e400`, a
//! 30-digit integer, 5000 nested arrays) is put in as a placeholder string
//! and substituted in the text after writing.

use serde_json::{Map, Value};

use crate::bytes;
use crate::rng::Rng;

/// Words the mutators use: every enum tag and field name of the wire's
/// JSON Schemas, and the robot's link, joint and frame names.
#[derive(Clone, Debug, Default)]
pub(crate) struct Vocabulary {
    pub strings: Vec<String>,
    pub keys: Vec<String>,
}

impl Vocabulary {
    /// The tags (`const`, `enum`) and field names (`properties`, `required`)
    /// of the committed JSON Schemas, plus `names`.
    pub(crate) fn new(names: impl IntoIterator<Item = String>) -> Vocabulary {
        let mut v = Vocabulary::default();
        for text in SCHEMAS {
            if let Ok(schema) = serde_json::from_str::<Value>(text) {
                harvest(&schema, &mut v);
            }
        }
        v.strings.extend(names);
        v.strings.sort();
        v.strings.dedup();
        v.keys.sort();
        v.keys.dedup();
        v
    }
}

/// The committed JSON Schemas of the wire types (`schemas/json`).
const SCHEMAS: &[&str] = &[
    include_str!("../../../schemas/json/behaviour.schema.json"),
    include_str!("../../../schemas/json/goal.schema.json"),
    include_str!("../../../schemas/json/gains.schema.json"),
    include_str!("../../../schemas/json/obstacles.schema.json"),
    include_str!("../../../schemas/json/robot_state.schema.json"),
    include_str!("../../../schemas/json/command.schema.json"),
];

fn harvest(schema: &Value, v: &mut Vocabulary) {
    match schema {
        Value::Object(map) => {
            for (k, x) in map {
                match (k.as_str(), x) {
                    ("const", Value::String(s)) => v.strings.push(s.clone()),
                    ("enum", Value::Array(items)) => v
                        .strings
                        .extend(items.iter().filter_map(|i| i.as_str().map(str::to_string))),
                    ("properties", Value::Object(props)) => v.keys.extend(props.keys().cloned()),
                    _ => {}
                }
                harvest(x, v);
            }
        }
        Value::Array(items) => items.iter().for_each(|i| harvest(i, v)),
        _ => {}
    }
}

/// Numbers at the edges of what a field could hold.
const EXTREMES: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    1e308,
    -1e308,
    1e-308,
    5e-324,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1e16,
    9007199254740993.0,
    1e9,
    -1e9,
    1e6,
    1e-9,
];

/// Number-like tokens a `Value` cannot hold, or holds differently.
const RAW_NUMBERS: &[&str] = &[
    "NaN",
    "Infinity",
    "-Infinity",
    "1e400",
    "-1e400",
    "1e-400",
    "123456789012345678901234567890",
    "18446744073709551616",
    "-9223372036854775809",
    "18446744073709551615",
    "-0",
    "0e0",
    "1E+2",
    "01",
    "1.",
    ".5",
    "+1",
    "0x10",
];

/// Strings with a history of breaking parsers and key builders.
const ODD_STRINGS: &[&str] = &[
    "",
    " ",
    "NaN",
    "inf",
    "-0",
    "1e308",
    "null",
    "a/b",
    "*",
    "**",
    "$*",
    "@",
    "..",
    "é",
    "\u{0}",
    "\u{202e}",
    "\u{1F916}",
    "\\",
    "\"",
];

/// A placeholder substituted by raw text after writing.
struct Raw {
    marker: String,
    text: String,
}

struct Mutation<'a> {
    rng: &'a mut Rng,
    donors: &'a [Value],
    vocab: &'a Vocabulary,
    raws: Vec<Raw>,
}

/// One step from a node to a child.
#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

/// A mutant of `seed`: 1 to 6 structural mutations, then byte damage
/// with probability 0.15. `donors` give subtrees to splice in.
pub(crate) fn mutate(rng: &mut Rng, seed: &Value, donors: &[Value], vocab: &Vocabulary) -> Vec<u8> {
    let mut doc = seed.clone();
    let mut m = Mutation {
        rng,
        donors,
        vocab,
        raws: Vec::new(),
    };
    let n = 1 + m.geometric(5);
    // A quarter of the mutants keep the document's shape and change only
    // numbers, keeping their sign: a large strict document (a behaviour)
    // is then still accepted, with magnitudes it was not written for.
    let gentle = m.rng.chance(0.25);
    for _ in 0..n {
        if gentle {
            m.number(&mut doc);
        } else {
            m.once(&mut doc);
        }
    }
    let mut text = serde_json::to_string(&doc).unwrap_or_default();
    for raw in m.raws.iter().rev() {
        text = text.replace(&format!("\"{}\"", raw.marker), &raw.text);
    }
    let mut out = text.into_bytes();
    if !gentle && m.rng.chance(0.15) {
        let donor = serde_json::to_vec(m.rng.pick(donors)).unwrap_or_default();
        bytes::damage(m.rng, &mut out, &donor);
    }
    out
}

fn paths(v: &Value, here: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    out.push(here.clone());
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                here.push(Step::Key(k.clone()));
                paths(x, here, out);
                here.pop();
            }
        }
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                here.push(Step::Index(i));
                paths(x, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

fn node_mut<'v>(mut v: &'v mut Value, path: &[Step]) -> &'v mut Value {
    for step in path {
        v = match step {
            Step::Key(k) => &mut v[k.as_str()],
            Step::Index(i) => &mut v[*i],
        };
    }
    v
}

impl Mutation<'_> {
    /// 0 with probability 1/2, 1 with 1/4, ... at most `max`.
    fn geometric(&mut self, max: usize) -> usize {
        let mut n = 0;
        while n < max && self.rng.chance(0.5) {
            n += 1;
        }
        n
    }

    fn raw(&mut self, text: String) -> Value {
        let marker = format!("__strata_fuzz_raw_{}__", self.raws.len());
        self.raws.push(Raw {
            marker: marker.clone(),
            text,
        });
        Value::String(marker)
    }

    fn extreme(&mut self) -> Value {
        match self.rng.below(4) {
            0 => Value::from(u64::MAX),
            1 => Value::from(i64::MIN),
            2 => {
                let t = self.rng.pick(RAW_NUMBERS).to_string();
                self.raw(t)
            }
            _ => Value::from(*self.rng.pick(EXTREMES)),
        }
    }

    fn donor_subtree(&mut self) -> Value {
        let donor = self.rng.pick(self.donors);
        let mut all = Vec::new();
        paths(donor, &mut Vec::new(), &mut all);
        let path = self.rng.pick(&all).clone();
        let mut d = donor.clone();
        node_mut(&mut d, &path).take()
    }

    fn wrong_type(&mut self) -> Value {
        match self.rng.below(9) {
            0 => Value::Null,
            1 => Value::Bool(self.rng.chance(0.5)),
            2 => Value::String(String::new()),
            3 => Value::String("NaN".into()),
            4 => Value::Array(Vec::new()),
            5 => Value::Object(Map::new()),
            6 => Value::String("1.0".into()),
            7 => Value::from(0),
            _ => Value::from(-1),
        }
    }

    fn any_string(&mut self) -> String {
        match self.rng.below(4) {
            0 => self.rng.pick(ODD_STRINGS).to_string(),
            1 => "x".repeat(1 + self.rng.below(10_000)),
            _ => self.rng.pick(&self.vocab.strings).clone(),
        }
    }

    fn any_value(&mut self) -> Value {
        match self.rng.below(4) {
            0 => self.extreme(),
            1 => Value::String(self.any_string()),
            2 => self.wrong_type(),
            _ => self.donor_subtree(),
        }
    }

    /// One number of `doc` scaled by 0.5 to 2, or set to a magnitude
    /// from 1e-300 to 1e300 (or 0) of the same sign.
    fn number(&mut self, doc: &mut Value) {
        let mut all = Vec::new();
        paths(doc, &mut Vec::new(), &mut all);
        all.retain(|p| node_mut(doc, p).is_number());
        if all.is_empty() {
            return;
        }
        let path = self.rng.pick(&all).clone();
        let node = node_mut(doc, &path);
        let x = node.as_f64().unwrap_or(0.0);
        let y = if self.rng.chance(0.6) {
            x * self.rng.range(0.5, 2.0)
        } else {
            x.signum() * self.rng.pick(&[0.0, 1e-300, 1e-9, 1e3, 1e6, 1e16, 1e300])
        };
        *node = Value::from(y);
    }

    fn once(&mut self, doc: &mut Value) {
        let mut all = Vec::new();
        paths(doc, &mut Vec::new(), &mut all);
        let path = self.rng.pick(&all).clone();
        if path.is_empty() && self.rng.chance(0.05) {
            *doc = self.rng.pick(self.donors).clone();
            return;
        }
        let node = node_mut(doc, &path);
        // A third of the time, whatever the node: a generic change.
        if self.rng.chance(0.3) {
            *node = match self.rng.below(4) {
                0 => self.wrong_type(),
                1 => self.donor_subtree(),
                2 => {
                    let depth = 100 + self.rng.below(5000);
                    let inner = serde_json::to_string(node).unwrap_or_default();
                    let (open, close) = if self.rng.chance(0.5) {
                        ("[", "]")
                    } else {
                        ("{\"a\":", "}")
                    };
                    self.raw(format!(
                        "{}{inner}{}",
                        open.repeat(depth),
                        close.repeat(depth)
                    ))
                }
                _ => self.extreme(),
            };
            return;
        }
        match node {
            Value::Number(x) => {
                let x = x.as_f64().unwrap_or(0.0);
                *node = match self.rng.below(3) {
                    0 => self.extreme(),
                    1 => Value::from(x * self.rng.range(-10.0, 10.0)),
                    _ => Value::from(
                        x + self.rng.range(-1.0, 1.0) * 10f64.powi(self.rng.below(12) as i32 - 6),
                    ),
                };
            }
            Value::String(_) => *node = Value::String(self.any_string()),
            Value::Bool(b) => *b = !*b,
            Value::Null => *node = self.any_value(),
            Value::Array(items) => self.array(items),
            Value::Object(map) => self.object(map),
        }
    }

    fn array(&mut self, items: &mut Vec<Value>) {
        let n = items.len();
        match self.rng.below(8) {
            0 if n > 0 => {
                items.remove(self.rng.below(n));
            }
            1 if n > 0 => {
                let i = self.rng.below(n);
                items.insert(i, items[i].clone());
            }
            2 => {
                let v = self.extreme();
                items.push(v);
            }
            3 if n > 0 => {
                // Long arrays: up to 1000 copies, rarely 100 000.
                let k = if self.rng.chance(0.1) {
                    100_000
                } else {
                    1 + self.rng.below(1000)
                };
                let x = items[self.rng.below(n)].clone();
                items.extend(std::iter::repeat_n(x, k));
            }
            4 => items.clear(),
            5 => items.truncate(1),
            6 => items.reverse(),
            _ => {
                let v = self.any_value();
                items.push(v);
            }
        }
    }

    fn object(&mut self, map: &mut Map<String, Value>) {
        let keys: Vec<String> = map.keys().cloned().collect();
        match self.rng.below(6) {
            0 if !keys.is_empty() => {
                map.remove(self.rng.pick(&keys));
            }
            1 if !keys.is_empty() => {
                let k = self.rng.pick(&keys).clone();
                let v = map.remove(&k).unwrap_or_default();
                let renamed = match self.rng.below(3) {
                    0 => k.to_uppercase(),
                    1 => format!("{k}_"),
                    _ => self.rng.pick(&self.vocab.keys).clone(),
                };
                map.insert(renamed, v);
            }
            2 if !keys.is_empty() => {
                // The same key twice, the second with another value.
                let k = self.rng.pick(&keys).clone();
                let first = serde_json::to_string(&map[&k]).unwrap_or_default();
                let second = self.any_value();
                let key = serde_json::to_string(&k).unwrap_or_default();
                let marker = self.raw(format!("{key}:{first},{key}"));
                if let Value::String(m) = marker {
                    map.remove(&k);
                    map.insert(m, second);
                }
            }
            3 if map.contains_key("type") => {
                let tag = self.rng.pick(&self.vocab.strings).clone();
                map.insert("type".into(), Value::String(tag));
            }
            _ => {
                let k = self.rng.pick(&self.vocab.keys).clone();
                let v = self.any_value();
                map.insert(k, v);
            }
        }
    }
}
