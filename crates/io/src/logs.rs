//! Robot logs as CSV (docs/formats.md §2): poses `t,x,y[,yaw]` and people tracks `t,track_id,x,y`.
//!
//! Format, exactly as read and written here:
//! - comma-separated, UTF-8, one header line naming the columns; columns are found by name
//!   (any order, names case-sensitive, surrounding spaces ignored);
//! - poses: `t`, `x`, `y` required, `yaw` optional (radians); tracks: `t`, `track_id`, `x`, `y`
//!   all required; a column with any other name is refused (so that a misspelt column is never
//!   silently ignored), as is a repeated column;
//! - `t` in seconds (absolute Unix time, or time since a start stated with the learner's time
//!   offset), `x`, `y` in metres in the map frame, `track_id` a non-negative integer;
//! - every value must be a finite number: `nan`, `inf` and empty fields are refused with the
//!   line and column;
//! - rows in time order: pose times strictly increasing, track times non-decreasing (several
//!   people share a time stamp);
//! - a file with no header, or a header and no rows, is refused;
//! - lines are numbered from 1 (the header is line 1).
//!
//! Written files use the same header, `\n` line ends, and Rust's shortest round-trip decimal
//! form of each number, so that reading a written file gives back the same values.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use person_search_core::model::{Pose, TrackPoint};
use thiserror::Error;

use crate::atomic::write_atomic;

/// Why a CSV log could not be read. Every message names the file, and the line and column where
/// there is one.
#[derive(Debug, Error)]
pub enum LogError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file is empty (no header line).
    #[error("{file}: the file is empty (expected a header line `{header}`)")]
    Empty {
        /// The file.
        file: PathBuf,
        /// The expected header.
        header: &'static str,
    },
    /// A header and no data rows.
    #[error("{file}: the file has a header but no data rows")]
    NoRows {
        /// The file.
        file: PathBuf,
    },
    /// The CSV structure is broken (e.g. a row with the wrong number of fields).
    #[error("{file}: line {line}: {reason}")]
    Csv {
        /// The file.
        file: PathBuf,
        /// Line number (1 = header).
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A required column is absent from the header.
    #[error(
        "{file}: line 1: missing column `{column}` (the header has: {found}; expected {expected})"
    )]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: &'static str,
        /// The header's columns.
        found: String,
        /// The accepted columns.
        expected: &'static str,
    },
    /// A column that the format does not have.
    #[error("{file}: line 1: unknown column `{column}` (expected {expected})")]
    UnknownColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: String,
        /// The accepted columns.
        expected: &'static str,
    },
    /// A column named twice.
    #[error("{file}: line 1: column `{column}` appears twice")]
    DuplicateColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: String,
    },
    /// A value that is not what the column holds.
    #[error("{file}: line {line}, column `{column}`: {found:?} is not {expected}")]
    BadValue {
        /// The file.
        file: PathBuf,
        /// Line number.
        line: u64,
        /// The column.
        column: &'static str,
        /// The text found.
        found: String,
        /// What the column holds.
        expected: &'static str,
    },
    /// Rows out of time order.
    #[error(
        "{file}: line {line}: t = {t} is {order} the previous row's t = {previous} \
         (rows must be sorted by time{strict})"
    )]
    Unsorted {
        /// The file.
        file: PathBuf,
        /// Line number.
        line: u64,
        /// This row's time.
        t: f64,
        /// The previous row's time.
        previous: f64,
        /// "before" or "equal to".
        order: &'static str,
        /// ", strictly increasing" for poses.
        strict: &'static str,
    },
}

const POSE_HEADER: &str = "t,x,y[,yaw]";
const TRACK_HEADER: &str = "t,track_id,x,y";

struct Columns {
    index: Vec<Option<usize>>,
}

fn columns(
    file: &Path,
    header: &csv::StringRecord,
    names: &[&'static str],
    required: usize,
    expected: &'static str,
) -> Result<Columns, LogError> {
    let mut index = vec![None; names.len()];
    for (k, raw) in header.iter().enumerate() {
        let name = raw.trim();
        let Some(which) = names.iter().position(|n| *n == name) else {
            return Err(LogError::UnknownColumn {
                file: file.to_path_buf(),
                column: crate::input::excerpt(name),
                expected,
            });
        };
        if index[which].is_some() {
            return Err(LogError::DuplicateColumn {
                file: file.to_path_buf(),
                column: crate::input::excerpt(name),
            });
        }
        index[which] = Some(k);
    }
    for (k, n) in names.iter().enumerate().take(required) {
        if index[k].is_none() {
            return Err(LogError::MissingColumn {
                file: file.to_path_buf(),
                column: n,
                found: crate::input::excerpt(
                    &header.iter().map(str::trim).collect::<Vec<_>>().join(","),
                ),
                expected,
            });
        }
    }
    Ok(Columns { index })
}

struct Rows<'a> {
    file: &'a Path,
    reader: csv::Reader<&'a [u8]>,
    record: csv::ByteRecord,
}

impl<'a> Rows<'a> {
    fn open(
        file: &'a Path,
        bytes: &'a [u8],
        header: &'static str,
    ) -> Result<(Self, csv::StringRecord), LogError> {
        if bytes.iter().all(u8::is_ascii_whitespace) {
            return Err(LogError::Empty {
                file: file.to_path_buf(),
                header,
            });
        }
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(bytes);
        let head = reader.headers().map_err(|e| csv_error(file, &e))?.clone();
        Ok((
            Self {
                file,
                reader,
                record: csv::ByteRecord::new(),
            },
            head,
        ))
    }

    /// The next row and its line number.
    fn next(&mut self) -> Result<Option<u64>, LogError> {
        match self.reader.read_byte_record(&mut self.record) {
            Ok(true) => Ok(Some(self.record.position().map_or(0, csv::Position::line))),
            Ok(false) => Ok(None),
            Err(e) => Err(csv_error(self.file, &e)),
        }
    }

    fn text(&self, k: usize) -> &[u8] {
        self.record.get(k).unwrap_or_default()
    }

    fn number(&self, line: u64, k: usize, column: &'static str) -> Result<f64, LogError> {
        let raw = self.text(k);
        let parsed = std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|v| v.is_finite());
        parsed.ok_or_else(|| LogError::BadValue {
            file: self.file.to_path_buf(),
            line,
            column,
            found: crate::input::excerpt(&String::from_utf8_lossy(raw)),
            expected: "a finite number",
        })
    }

    fn id(&self, line: u64, k: usize, column: &'static str) -> Result<u64, LogError> {
        let raw = self.text(k);
        std::str::from_utf8(raw)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| LogError::BadValue {
                file: self.file.to_path_buf(),
                line,
                column,
                found: crate::input::excerpt(&String::from_utf8_lossy(raw)),
                expected: "a non-negative integer",
            })
    }
}

fn csv_error(file: &Path, e: &csv::Error) -> LogError {
    let line = e.position().map_or(0, csv::Position::line);
    let reason = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            format!("the row has {len} fields, the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "the text is not valid UTF-8".to_string(),
        _ => e.to_string(),
    };
    LogError::Csv {
        file: file.to_path_buf(),
        line,
        reason,
    }
}

fn read_bytes(file: &Path) -> Result<Vec<u8>, LogError> {
    crate::input::read_limited(file, crate::input::InputKind::Csv).map_err(|cause| LogError::Io {
        file: file.to_path_buf(),
        cause,
    })
}

/// Reads a poses CSV (`t,x,y[,yaw]`).
///
/// # Errors
/// [`LogError`] for every malformed input (see the module documentation).
pub fn read_poses(file: &Path) -> Result<Vec<Pose>, LogError> {
    parse_poses(file, &read_bytes(file)?)
}

/// Parses poses CSV text; `file` is used in messages only.
///
/// # Errors
/// As [`read_poses`].
pub fn parse_poses(file: &Path, bytes: &[u8]) -> Result<Vec<Pose>, LogError> {
    const EXPECTED: &str = "the columns t, x, y and optionally yaw";
    let (mut rows, head) = Rows::open(file, bytes, POSE_HEADER)?;
    let c = columns(file, &head, &["t", "x", "y", "yaw"], 3, EXPECTED)?;
    let [Some(ct), Some(cx), Some(cy), cyaw] = c.index[..] else {
        unreachable!("required columns were checked")
    };
    let mut out: Vec<Pose> = Vec::new();
    while let Some(line) = rows.next()? {
        let t = rows.number(line, ct, "t")?;
        let x = rows.number(line, cx, "x")?;
        let y = rows.number(line, cy, "y")?;
        let yaw = cyaw.map(|k| rows.number(line, k, "yaw")).transpose()?;
        if let Some(prev) = out.last()
            && t <= prev.t
        {
            return Err(LogError::Unsorted {
                file: file.to_path_buf(),
                line,
                t,
                previous: prev.t,
                order: if t == prev.t { "equal to" } else { "before" },
                strict: ", strictly increasing",
            });
        }
        out.push(Pose { t, x, y, yaw });
    }
    if out.is_empty() {
        return Err(LogError::NoRows {
            file: file.to_path_buf(),
        });
    }
    Ok(out)
}

/// Reads a tracks CSV (`t,track_id,x,y`).
///
/// # Errors
/// [`LogError`] for every malformed input (see the module documentation).
pub fn read_tracks(file: &Path) -> Result<Vec<TrackPoint>, LogError> {
    parse_tracks(file, &read_bytes(file)?)
}

/// Parses tracks CSV text; `file` is used in messages only.
///
/// # Errors
/// As [`read_tracks`].
pub fn parse_tracks(file: &Path, bytes: &[u8]) -> Result<Vec<TrackPoint>, LogError> {
    const EXPECTED: &str = "the columns t, track_id, x, y";
    let (mut rows, head) = Rows::open(file, bytes, TRACK_HEADER)?;
    let c = columns(file, &head, &["t", "track_id", "x", "y"], 4, EXPECTED)?;
    let [Some(ct), Some(cid), Some(cx), Some(cy)] = c.index[..] else {
        unreachable!("required columns were checked")
    };
    let mut out: Vec<TrackPoint> = Vec::with_capacity(bytes.len() / 24);
    while let Some(line) = rows.next()? {
        let t = rows.number(line, ct, "t")?;
        let track = rows.id(line, cid, "track_id")?;
        let x = rows.number(line, cx, "x")?;
        let y = rows.number(line, cy, "y")?;
        if let Some(prev) = out.last()
            && t < prev.t
        {
            return Err(LogError::Unsorted {
                file: file.to_path_buf(),
                line,
                t,
                previous: prev.t,
                order: "before",
                strict: "",
            });
        }
        out.push(TrackPoint { t, track, x, y });
    }
    if out.is_empty() {
        return Err(LogError::NoRows {
            file: file.to_path_buf(),
        });
    }
    Ok(out)
}

/// The tracks CSV text of `points` (header `t,track_id,x,y`).
pub fn tracks_csv(points: &[TrackPoint]) -> String {
    let mut s = String::with_capacity(points.len() * 32 + 16);
    s.push_str("t,track_id,x,y\n");
    for p in points {
        // `+ 0.0` turns −0 into 0 and changes nothing else.
        let _ = writeln!(s, "{},{},{},{}", p.t + 0.0, p.track, p.x + 0.0, p.y + 0.0);
    }
    s
}

/// The poses CSV text of `poses` (header `t,x,y`, or `t,x,y,yaw` when every pose has a yaw).
pub fn poses_csv(poses: &[Pose]) -> String {
    let with_yaw = !poses.is_empty() && poses.iter().all(|p| p.yaw.is_some());
    let mut s = String::with_capacity(poses.len() * 40 + 16);
    s.push_str(if with_yaw { "t,x,y,yaw\n" } else { "t,x,y\n" });
    for p in poses {
        let _ = write!(s, "{},{},{}", p.t + 0.0, p.x + 0.0, p.y + 0.0);
        if let (true, Some(yaw)) = (with_yaw, p.yaw) {
            let _ = write!(s, ",{}", yaw + 0.0);
        }
        s.push('\n');
    }
    s
}

/// Writes a tracks CSV atomically.
///
/// # Errors
/// Any I/O error, with the file name.
pub fn write_tracks(file: &Path, points: &[TrackPoint]) -> std::io::Result<()> {
    write_atomic(file, tracks_csv(points).as_bytes())
}

/// Writes a poses CSV atomically.
///
/// # Errors
/// Any I/O error, with the file name.
pub fn write_poses(file: &Path, poses: &[Pose]) -> std::io::Result<()> {
    write_atomic(file, poses_csv(poses).as_bytes())
}
