//! JSON input checks shared by every JSON reader: duplicate keys are refused.
//!
//! serde keeps the last of two equal keys in a map (and `serde_json::Value` does the same), so a
//! file with `"alpha"` twice would load silently with the second value. Every JSON input goes
//! through [`check_unique_keys`] first: one pass over the text that keeps nothing but the keys
//! of the object being read (the nesting depth is bounded by serde_json's recursion limit).

use std::collections::HashSet;
use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

/// A JSON value that is checked for duplicate keys and then dropped.
struct Unique;

impl<'de> Deserialize<'de> for Unique {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(UniqueVisitor)
    }
}

struct UniqueVisitor;

impl<'de> Visitor<'de> for UniqueVisitor {
    type Value = Unique;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a JSON value")
    }

    fn visit_bool<E: de::Error>(self, _: bool) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_i64<E: de::Error>(self, _: i64) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_u64<E: de::Error>(self, _: u64) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_f64<E: de::Error>(self, _: f64) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_str<E: de::Error>(self, _: &str) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_unit<E: de::Error>(self) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_none<E: de::Error>(self) -> Result<Unique, E> {
        Ok(Unique)
    }

    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Unique, D::Error> {
        Unique::deserialize(d)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Unique, A::Error> {
        while seq.next_element::<Unique>()?.is_some() {}
        Ok(Unique)
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Unique, A::Error> {
        let mut seen = HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            map.next_value::<Unique>()?;
            if !seen.insert(key.clone()) {
                return Err(de::Error::custom(format_args!(
                    "duplicate key {key:?} (each key may appear once in an object)"
                )));
            }
        }
        Ok(Unique)
    }
}

/// Checks that no JSON object in `text` has the same key twice.
///
/// Text that is not JSON passes (the reader's own parser reports the syntax error in its
/// words); the message of a duplicate names the key and its line and column.
///
/// # Errors
/// The message `duplicate key "k" (each key may appear once in an object) at line L column C`.
pub fn check_unique_keys(text: &str) -> Result<(), String> {
    match serde_json::from_str::<Unique>(text) {
        Err(e) if e.to_string().starts_with("duplicate key ") => Err(e.to_string()),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_keys_are_found_at_any_depth() {
        assert!(check_unique_keys(r#"{"a": 1, "b": [1, {"c": null}]}"#).is_ok());
        assert!(check_unique_keys("not json").is_ok());
        let e = check_unique_keys(r#"{"a": 1, "b": [{"c": 1, "c": 2}]}"#).unwrap_err();
        assert!(e.contains("duplicate key \"c\""), "{e}");
        assert!(e.contains("line 1"), "{e}");
        let e = check_unique_keys("{\"a\": 1,\n \"a\": {\"x\": 1}}").unwrap_err();
        assert!(e.contains("\"a\"") && e.contains("line 2"), "{e}");
    }
}
