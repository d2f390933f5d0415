//! JSON helpers shared by the commands.

use serde::ser::{Serialize, SerializeMap, Serializer};

/// A JSON object whose keys keep the order they were pushed in (model
/// frame order, kernel registry order), without serde_json's
/// `preserve_order` feature, which would change every crate's `Map`.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderedMap<K, V>(pub Vec<(K, V)>);

impl<K, V> Default for OrderedMap<K, V> {
    fn default() -> Self {
        OrderedMap(Vec::new())
    }
}

impl<K, V> OrderedMap<K, V> {
    /// Appends an entry.
    pub fn push(&mut self, key: K, value: V) {
        self.0.push((key, value));
    }
}

impl<K: Serialize, V: Serialize> Serialize for OrderedMap<K, V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// Rows of a column-major `nrows x ncols` matrix, for JSON (`[[row], ...]`).
pub fn rows_of_column_major(m: &[f64], nrows: usize, ncols: usize) -> Vec<Vec<f64>> {
    debug_assert_eq!(m.len(), nrows * ncols);
    (0..nrows)
        .map(|r| (0..ncols).map(|c| m[c * nrows + r]).collect())
        .collect()
}

/// A limit for JSON: `null` when unbounded.
pub fn finite_or_null(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}
