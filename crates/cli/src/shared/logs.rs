//! Reading the CSV logs a command is given (`learn`, `map from-tracks`, `trials --replay`): the
//! column names the user gives (`--track-columns`, `--pose-columns`), and one warning line for
//! the columns that hold no field.

use std::path::Path;

use anyhow::Result;
use person_search_core::model::{Pose, TrackPoint};
use person_search_io::logs::{
    ColumnNames, POSE_FIELDS, TRACK_FIELDS, read_poses_with, read_tracks_with,
};

/// Parses a `--track-columns` / `--pose-columns` value (absent: every field under its own name).
fn names(spec: Option<&str>, flag: &str, fields: &[&'static str]) -> Result<ColumnNames> {
    spec.map_or_else(
        || Ok(ColumnNames::default()),
        |s| {
            ColumnNames::parse(s, fields)
                .map_err(|e| anyhow::anyhow!("{flag} {s:?}: {e} (expected FIELD=COLUMN,…)"))
        },
    )
}

fn warn_ignored(file: &Path, ignored: &[String], flag: &str) {
    if !ignored.is_empty() {
        eprintln!(
            "warning: {}: column{} {} hold{} no field and {} skipped (say where a field is with \
             {flag} FIELD=COLUMN)",
            file.display(),
            if ignored.len() == 1 { "" } else { "s" },
            ignored
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", "),
            if ignored.len() == 1 { "s" } else { "" },
            if ignored.len() == 1 { "is" } else { "are" },
        );
    }
}

/// Reads a tracks CSV with the column names of `--track-columns`.
///
/// # Errors
/// A bad `--track-columns` value (named) or a bad file.
pub fn read_tracks(file: &Path, columns: Option<&str>) -> Result<Vec<TrackPoint>> {
    let flag = "--track-columns";
    let log = read_tracks_with(file, &names(columns, flag, &TRACK_FIELDS)?)?;
    warn_ignored(file, &log.ignored, flag);
    Ok(log.rows)
}

/// Reads a poses CSV with the column names of `--pose-columns`.
///
/// # Errors
/// A bad `--pose-columns` value (named) or a bad file.
pub fn read_poses(file: &Path, columns: Option<&str>) -> Result<Vec<Pose>> {
    let flag = "--pose-columns";
    let log = read_poses_with(file, &names(columns, flag, &POSE_FIELDS)?)?;
    warn_ignored(file, &log.ignored, flag);
    Ok(log.rows)
}
