//! Helpers shared by the commands for printing and writing results.

use std::path::Path;

use anyhow::{Context, Result};
use serde::Serialize;

/// Pretty JSON text of a value, with a final newline.
pub fn json_text<T: Serialize>(value: &T) -> Result<String> {
    let mut s = serde_json::to_string_pretty(value).context("cannot encode JSON")?;
    s.push('\n');
    Ok(s)
}

/// Writes a value as pretty JSON, atomically.
#[allow(dead_code, reason = "used by the commands that write JSON files")]
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    person_search_io::atomic::write_atomic(path, json_text(value)?.as_bytes())?;
    Ok(())
}
