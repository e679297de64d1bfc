//! Robot logs as CSV (docs/formats.md §2): poses `t,x,y[,yaw]` and people tracks `t,track_id,x,y`.
//!
//! Format, exactly as read and written here:
//! - comma-separated, UTF-8, one header line naming the columns; columns are found by name
//!   (any order, names case-sensitive, surrounding spaces ignored);
//! - poses: `t`, `x`, `y` required, `yaw` optional (radians); tracks: `t`, `track_id`, `x`, `y`
//!   all required; a file that names them differently says where they are with [`ColumnNames`]
//!   (`FIELD=COLUMN,…`, the CLI's `--pose-columns` and `--track-columns`); columns holding no
//!   field are skipped and listed in [`CsvLog::ignored`], which the CLI prints, so that a
//!   misspelt column is never silently ignored; a column named twice is refused;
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
    #[error("{file}: line 1: missing column {name} (the header has: {found}; expected {expected})")]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The field.
        column: &'static str,
        /// The column looked for, quoted: `` `x` ``, or `` `px` (field `x`, as the column
        /// names say) `` when [`ColumnNames`] renames it.
        name: String,
        /// The header's columns.
        found: String,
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
    ignored: Vec<String>,
}

/// Where the fields of a CSV log are: the file's column name for a field, where it is not the
/// field's own name. The command line writes it `FIELD=COLUMN,…` (`--track-columns
/// t=stamp,track_id=person`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ColumnNames {
    renamed: Vec<(&'static str, String)>,
}

/// The fields of a poses CSV, in order; `t`, `x`, `y` are required.
pub const POSE_FIELDS: [&str; 4] = ["t", "x", "y", "yaw"];
/// The fields of a tracks CSV, all required.
pub const TRACK_FIELDS: [&str; 4] = ["t", "track_id", "x", "y"];

impl ColumnNames {
    /// Parses `FIELD=COLUMN[,FIELD=COLUMN…]` for a log with `fields`.
    ///
    /// # Errors
    /// A pair without `=`, an unknown or repeated field, an empty column name, or two fields
    /// in one column, described without the flag's name.
    pub fn parse(spec: &str, fields: &[&'static str]) -> Result<Self, String> {
        let mut renamed: Vec<(&'static str, String)> = Vec::new();
        for pair in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((field, column)) = pair.split_once('=') else {
                return Err(format!("{pair:?} is not FIELD=COLUMN"));
            };
            let (field, column) = (field.trim(), column.trim());
            let Some(&field) = fields.iter().find(|f| **f == field) else {
                return Err(format!(
                    "{field:?} is not a field (expected one of {})",
                    fields.join(", ")
                ));
            };
            if column.is_empty() {
                return Err(format!("{field}: the column name is empty"));
            }
            if renamed.iter().any(|(f, _)| *f == field) {
                return Err(format!("{field} is given twice"));
            }
            if let Some((other, _)) = renamed.iter().find(|(_, c)| c == column) {
                return Err(format!(
                    "{other} and {field} both name the column {column:?}"
                ));
            }
            renamed.push((field, column.to_string()));
        }
        if renamed.is_empty() {
            return Err("expected FIELD=COLUMN pairs, e.g. t=stamp,x=px".to_string());
        }
        Ok(Self { renamed })
    }

    /// The column that holds `field`.
    fn name_of(&self, field: &'static str) -> &str {
        self.renamed
            .iter()
            .find(|(f, _)| *f == field)
            .map_or(field, |(_, c)| c.as_str())
    }

    fn is_renamed(&self, field: &'static str) -> bool {
        self.renamed.iter().any(|(f, _)| *f == field)
    }
}

/// A CSV log as read: its rows, and the columns of the file that hold no field (skipped).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvLog<T> {
    /// The rows, in file order.
    pub rows: Vec<T>,
    /// Header names of the columns that were not read, in file order.
    pub ignored: Vec<String>,
}

fn columns(
    file: &Path,
    header: &csv::StringRecord,
    fields: &[&'static str],
    required: usize,
    expected: &'static str,
    names: &ColumnNames,
) -> Result<Columns, LogError> {
    let mut index = vec![None; fields.len()];
    let mut ignored = Vec::new();
    for (k, raw) in header.iter().enumerate() {
        let name = raw.trim();
        let Some(which) = fields.iter().position(|f| names.name_of(f) == name) else {
            ignored.push(crate::input::excerpt(name));
            continue;
        };
        if index[which].is_some() {
            return Err(LogError::DuplicateColumn {
                file: file.to_path_buf(),
                column: crate::input::excerpt(name),
            });
        }
        index[which] = Some(k);
    }
    for (k, field) in fields.iter().enumerate().take(required) {
        if index[k].is_none() {
            return Err(LogError::MissingColumn {
                file: file.to_path_buf(),
                column: field,
                name: if names.is_renamed(field) {
                    format!(
                        "`{}` (field `{field}`, as the column names say)",
                        names.name_of(field)
                    )
                } else {
                    format!("`{field}`")
                },
                found: crate::input::excerpt(
                    &header.iter().map(str::trim).collect::<Vec<_>>().join(","),
                ),
                expected,
            });
        }
    }
    Ok(Columns { index, ignored })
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
    read_poses_with(file, &ColumnNames::default()).map(|log| log.rows)
}

/// Reads a poses CSV whose columns `names` says where to find.
///
/// # Errors
/// As [`read_poses`].
pub fn read_poses_with(file: &Path, names: &ColumnNames) -> Result<CsvLog<Pose>, LogError> {
    parse_poses_with(file, &read_bytes(file)?, names)
}

/// Parses poses CSV text; `file` is used in messages only.
///
/// # Errors
/// As [`read_poses`].
pub fn parse_poses(file: &Path, bytes: &[u8]) -> Result<Vec<Pose>, LogError> {
    parse_poses_with(file, bytes, &ColumnNames::default()).map(|log| log.rows)
}

/// Parses poses CSV text whose columns `names` says where to find.
///
/// # Errors
/// As [`read_poses`].
pub fn parse_poses_with(
    file: &Path,
    bytes: &[u8],
    names: &ColumnNames,
) -> Result<CsvLog<Pose>, LogError> {
    const EXPECTED: &str = "the columns t, x, y and optionally yaw";
    let (mut rows, head) = Rows::open(file, bytes, POSE_HEADER)?;
    let c = columns(file, &head, &POSE_FIELDS, 3, EXPECTED, names)?;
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
    Ok(CsvLog {
        rows: out,
        ignored: c.ignored,
    })
}

/// Reads a tracks CSV (`t,track_id,x,y`).
///
/// # Errors
/// [`LogError`] for every malformed input (see the module documentation).
pub fn read_tracks(file: &Path) -> Result<Vec<TrackPoint>, LogError> {
    read_tracks_with(file, &ColumnNames::default()).map(|log| log.rows)
}

/// Reads a tracks CSV whose columns `names` says where to find.
///
/// # Errors
/// As [`read_tracks`].
pub fn read_tracks_with(file: &Path, names: &ColumnNames) -> Result<CsvLog<TrackPoint>, LogError> {
    parse_tracks_with(file, &read_bytes(file)?, names)
}

/// Parses tracks CSV text; `file` is used in messages only.
///
/// # Errors
/// As [`read_tracks`].
pub fn parse_tracks(file: &Path, bytes: &[u8]) -> Result<Vec<TrackPoint>, LogError> {
    parse_tracks_with(file, bytes, &ColumnNames::default()).map(|log| log.rows)
}

/// Parses tracks CSV text whose columns `names` says where to find.
///
/// # Errors
/// As [`read_tracks`].
pub fn parse_tracks_with(
    file: &Path,
    bytes: &[u8],
    names: &ColumnNames,
) -> Result<CsvLog<TrackPoint>, LogError> {
    const EXPECTED: &str = "the columns t, track_id, x, y";
    let (mut rows, head) = Rows::open(file, bytes, TRACK_HEADER)?;
    let c = columns(file, &head, &TRACK_FIELDS, 4, EXPECTED, names)?;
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
    Ok(CsvLog {
        rows: out,
        ignored: c.ignored,
    })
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
