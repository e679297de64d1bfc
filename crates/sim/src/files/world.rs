//! Files of the demo world (docs/formats.md §9): what `person-search world demo --out DIR` writes.
//!
//! | file | content |
//! |---|---|
//! | `map.yaml`, `map.pgm` | the occupancy map ([`person_search_io::map::write_map`]) |
//! | `truth.json` | the truth people process ([`Truth`], schema `person-search/truth/1`) |
//! | `places.json` | named help locations, a JSON array `[{"name", "x", "y"}]`, metres, map frame |
//! | `poses.csv` | robot poses `t,x,y,yaw` ([`person_search_io::logs`]) |
//! | `tracks.csv` | people tracks `t,track_id,x,y` ([`person_search_io::logs`]) |
//!
//! JSON is written with two-space indentation, one object member per line, arrays of numbers
//! on one line and arrays of objects or arrays with one element per line, so that the files
//! stay small and readable; every number is in Rust's shortest round-trip form. Reading a
//! written file gives back the same values.

use std::io;
use std::path::{Path, PathBuf};

use crate::world::{Demo, NamedPlace, TRUTH_SCHEMA, Truth};
use serde::Serialize;
use serde_json::ser::Formatter;
use thiserror::Error;

use person_search_io::atomic::{create_dir, write_atomic};
use person_search_io::logs;
use person_search_io::map::write_map;

/// Why a world file could not be read or written.
#[derive(Debug, Error)]
pub enum WorldFileError {
    /// Reading failed.
    #[error("{file}: cannot read the file: {cause}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: io::Error,
    },
    /// Writing failed (the message names the file).
    #[error(transparent)]
    Write(#[from] io::Error),
    /// The file is not what it should be.
    #[error("{file}: {reason}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

fn invalid(file: &Path, reason: impl Into<String>) -> WorldFileError {
    WorldFileError::Invalid {
        file: file.to_path_buf(),
        reason: reason.into(),
    }
}

/// JSON layout: objects one member per line; arrays inline unless they hold objects or arrays.
#[derive(Debug, Default)]
struct Layout {
    /// Open containers: `true` for an object, `false` for an array; with "has items" and (for
    /// arrays) "broken over lines".
    stack: Vec<(bool, bool, bool)>,
}

impl Layout {
    fn indent<W: ?Sized + io::Write>(w: &mut W, depth: usize) -> io::Result<()> {
        w.write_all(b"\n")?;
        for _ in 0..depth {
            w.write_all(b"  ")?;
        }
        Ok(())
    }

    /// Called before a value: inside an array, a container goes on its own line and a scalar
    /// after a space.
    fn before_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        container: bool,
    ) -> io::Result<()> {
        let depth = self.stack.len();
        if let Some((false, has_items, broken)) = self.stack.last_mut() {
            if container {
                *broken = true;
                Self::indent(w, depth)?;
            } else if *has_items {
                w.write_all(b" ")?;
            }
            *has_items = true;
        }
        Ok(())
    }
}

macro_rules! scalar {
    ($($name:ident: $t:ty),*) => {$(
        fn $name<W: ?Sized + io::Write>(&mut self, w: &mut W, v: $t) -> io::Result<()> {
            self.before_value(w, false)?;
            serde_json::ser::CompactFormatter.$name(w, v)
        }
    )*};
}

impl Formatter for Layout {
    fn write_null<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, false)?;
        w.write_all(b"null")
    }

    scalar!(write_bool: bool, write_i8: i8, write_i16: i16, write_i32: i32, write_i64: i64,
        write_u8: u8, write_u16: u16, write_u32: u32, write_u64: u64, write_f32: f32,
        write_f64: f64);

    fn write_number_str<W: ?Sized + io::Write>(&mut self, w: &mut W, v: &str) -> io::Result<()> {
        self.before_value(w, false)?;
        w.write_all(v.as_bytes())
    }

    fn begin_string<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        // Object keys are strings too; they come after `begin_object_key`, inside an object.
        self.before_value(w, false)?;
        w.write_all(b"\"")
    }

    fn begin_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, true)?;
        self.stack.push((false, false, false));
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if let Some((_, _, true)) = self.stack.pop() {
            Self::indent(w, self.stack.len())?;
        }
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if first { Ok(()) } else { w.write_all(b",") }
    }

    fn end_array_value<W: ?Sized + io::Write>(&mut self, _w: &mut W) -> io::Result<()> {
        Ok(())
    }

    fn begin_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        self.before_value(w, true)?;
        self.stack.push((true, false, true));
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        if let Some((_, true, _)) = self.stack.pop() {
            Self::indent(w, self.stack.len())?;
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        if let Some(top) = self.stack.last_mut() {
            top.1 = true;
        }
        Self::indent(w, self.stack.len())
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
}

/// A value as JSON text in this module's layout, with a final newline.
///
/// # Errors
/// If the value cannot be serialised (a non-finite number).
pub fn json_text<T: Serialize + ?Sized>(value: &T) -> Result<String, serde_json::Error> {
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, Layout::default());
    value.serialize(&mut ser)?;
    out.push(b'\n');
    Ok(String::from_utf8(out).expect("serde_json writes UTF-8"))
}

fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), WorldFileError> {
    let text = json_text(value).map_err(|e| invalid(path, format!("cannot encode JSON: {e}")))?;
    Ok(write_atomic(path, text.as_bytes())?)
}

fn read_text(path: &Path) -> Result<String, WorldFileError> {
    person_search_io::input::read_text_limited(path, person_search_io::input::InputKind::World)
        .map_err(|cause| WorldFileError::Read {
            file: path.to_path_buf(),
            cause,
        })
}

/// Writes `truth.json` atomically.
///
/// # Errors
/// [`WorldFileError::Write`] (the message names the file).
pub fn write_truth(path: &Path, truth: &Truth) -> Result<(), WorldFileError> {
    write_json(path, truth)
}

/// Reads and validates a truth file.
///
/// # Errors
/// [`WorldFileError::Read`] when it cannot be read, [`WorldFileError::Invalid`] when it is not a
/// truth file of schema `person-search/truth/1` or does not validate
/// ([`Truth::validate`]).
pub fn read_truth(path: &Path) -> Result<Truth, WorldFileError> {
    parse_truth(path, &read_text(path)?)
}

/// Parses truth JSON text; `path` is used in messages only.
///
/// # Errors
/// As [`read_truth`].
pub fn parse_truth(path: &Path, text: &str) -> Result<Truth, WorldFileError> {
    person_search_io::json::check_unique_keys(text).map_err(|e| invalid(path, e))?;
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| invalid(path, format!("not valid JSON: {e}")))?;
    match value.get("schema").and_then(serde_json::Value::as_str) {
        Some(TRUTH_SCHEMA) => {}
        Some(other) => {
            return Err(invalid(
                path,
                format!("schema is {other:?}, expected {TRUTH_SCHEMA:?}"),
            ));
        }
        None => {
            return Err(invalid(
                path,
                format!("no \"schema\" field (expected {TRUTH_SCHEMA:?}): not a truth file"),
            ));
        }
    }
    let truth: Truth = serde_json::from_value(value)
        .map_err(|e| invalid(path, format!("not a valid truth process: {e}")))?;
    truth.validate().map_err(|e| invalid(path, e.to_string()))?;
    Ok(truth)
}

/// Writes `places.json` atomically: `[{"name", "x", "y"}, ...]`.
///
/// # Errors
/// [`WorldFileError::Write`] (the message names the file).
pub fn write_places(path: &Path, places: &[NamedPlace]) -> Result<(), WorldFileError> {
    write_json(path, places)
}

/// Reads a places file: a JSON array of `{"name", "x", "y"}` with unique names and finite
/// coordinates.
///
/// # Errors
/// [`WorldFileError::Read`] when it cannot be read, [`WorldFileError::Invalid`] when it is not
/// such an array.
pub fn read_places(path: &Path) -> Result<Vec<NamedPlace>, WorldFileError> {
    parse_places(path, &read_text(path)?)
}

/// Parses places JSON text; `path` is used in messages only.
///
/// # Errors
/// As [`read_places`].
pub fn parse_places(path: &Path, text: &str) -> Result<Vec<NamedPlace>, WorldFileError> {
    person_search_io::json::check_unique_keys(text).map_err(|e| invalid(path, e))?;
    let places: Vec<NamedPlace> = serde_json::from_str(text).map_err(|e| {
        invalid(
            path,
            format!("expected a JSON array of {{\"name\", \"x\", \"y\"}}: {e}"),
        )
    })?;
    let mut seen = std::collections::BTreeSet::new();
    for p in &places {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(invalid(
                path,
                format!("place {:?} has a non-finite position", p.name),
            ));
        }
        if !seen.insert(p.name.as_str()) {
            return Err(invalid(
                path,
                format!("place name {:?} is used twice", p.name),
            ));
        }
    }
    Ok(places)
}

/// The files [`write_demo`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DemoFiles {
    /// `map.yaml` (with `map.pgm` beside it).
    pub map: PathBuf,
    /// `truth.json`.
    pub truth: PathBuf,
    /// `places.json`.
    pub places: PathBuf,
    /// `poses.csv`.
    pub poses: PathBuf,
    /// `tracks.csv`.
    pub tracks: PathBuf,
}

/// Writes the demo world into `dir` (created if needed): `map.yaml`, `map.pgm`, `truth.json`,
/// `places.json`, `poses.csv`, `tracks.csv`, each atomically.
///
/// # Errors
/// [`WorldFileError::Write`] (the message names the file).
pub fn write_demo(dir: &Path, demo: &Demo) -> Result<DemoFiles, WorldFileError> {
    create_dir(dir)?;
    let map = write_map(dir, "map", demo.world.grid())?;
    let files = DemoFiles {
        map,
        truth: dir.join("truth.json"),
        places: dir.join("places.json"),
        poses: dir.join("poses.csv"),
        tracks: dir.join("tracks.csv"),
    };
    write_truth(&files.truth, &demo.truth)?;
    write_places(&files.places, demo.world.places())?;
    let poses: Vec<_> = demo.poses().copied().collect();
    logs::write_poses(&files.poses, &poses)?;
    let tracks: Vec<_> = demo.tracks().copied().collect();
    logs::write_tracks(&files.tracks, &tracks)?;
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Sample {
        name: &'static str,
        numbers: Vec<f64>,
        nested: Vec<Vec<u32>>,
        objects: Vec<NamedPlace>,
        empty: Vec<u32>,
        none: Option<u32>,
    }

    #[test]
    fn layout() {
        let s = Sample {
            name: "a",
            numbers: vec![1.0, 0.5, -2.25],
            nested: vec![vec![1, 2], vec![3]],
            objects: vec![NamedPlace {
                name: "p".into(),
                x: 1.0,
                y: 2.5,
            }],
            empty: vec![],
            none: None,
        };
        let text = json_text(&s).unwrap();
        let expected = r#"{
  "name": "a",
  "numbers": [1.0, 0.5, -2.25],
  "nested": [
    [1, 2],
    [3]
  ],
  "objects": [
    {
      "name": "p",
      "x": 1.0,
      "y": 2.5
    }
  ],
  "empty": [],
  "none": null
}
"#;
        assert_eq!(text, expected);
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, serde_json::to_value(&s).unwrap());
    }

    #[test]
    fn places_are_checked() {
        let p = Path::new("places.json");
        let ok = parse_places(p, r#"[{"name": "a", "x": 1, "y": 2}]"#).unwrap();
        assert_eq!(ok[0].point().x, 1.0);
        let e = parse_places(
            p,
            r#"[{"name": "a", "x": 1, "y": 2}, {"name": "a", "x": 0, "y": 0}]"#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("twice"), "{e}");
        let e = parse_places(p, r#"{"name": "a"}"#).unwrap_err().to_string();
        assert!(e.starts_with("places.json: expected a JSON array"), "{e}");
        let e = parse_places(p, r#"[{"name": "a", "x": 1, "y": 2, "z": 3}]"#).unwrap_err();
        assert!(e.to_string().contains('z'), "{e}");
    }

    #[test]
    fn truth_schema_is_checked() {
        let p = Path::new("truth.json");
        let e = parse_truth(p, r#"{"schema": "person-search/model/1"}"#).unwrap_err();
        assert!(e.to_string().contains("person-search/truth/1"), "{e}");
        let e = parse_truth(p, "[1, 2]").unwrap_err();
        assert!(e.to_string().contains("not a truth file"), "{e}");
        let e = parse_truth(p, "{").unwrap_err();
        assert!(e.to_string().contains("not valid JSON"), "{e}");
        let e = parse_truth(p, r#"{"schema": "person-search/truth/1"}"#).unwrap_err();
        assert!(e.to_string().contains("not a valid truth process"), "{e}");
    }
}
