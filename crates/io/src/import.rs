//! Importers for the public datasets in `../shared/data/` (units and axes from their READMEs).
//!
//! - [`read_obsmat`]: ETH/UCY `obsmat.txt` → track points. Eight whitespace-separated numbers
//!   per row, `frame pedestrian pos_x pos_z pos_y v_x v_z v_y`; x is column 3 and **y column 5**,
//!   in metres. Time t = frame / fps. The fps is given, or inferred from the frame step: the
//!   annotation runs at 2.5 Hz (0.4 s), so fps = (most common frame step of a pedestrian) / 0.4,
//!   which gives 15 for `eth` (step 6) and 25 for the others (step 10). Rows are sorted by time
//!   then pedestrian (zara01/zara02 are grouped by pedestrian in the file).
//! - [`read_edinburgh`]: Edinburgh Informatics Forum `tracks.*.txt` (MATLAB-style text) → track
//!   points. `TRACK.Rk=[[x y frame];...];` in image pixels of a 640 × 480 nadir camera:
//!   x_m = s·x, y_m = s·(480 − y) with s = 0.0247 m/px (the image's y axis points down, the map's
//!   up, so the result is right-handed with its origin at the image's bottom-left corner);
//!   t = frame / 9 (about 9 fps). Track id = k. `Properties.Rk=[n ...]` lines, when present,
//!   must agree with the number of points of `TRACK.Rk`.
//! - [`read_atc_grid`] and [`atc_model`]: the ATC rate grid of CoPA-Map, CSV `x1,x2,t,y` (cell
//!   centre in metres, 1-hour bin index, people per hour in that 0.5 m cell; zeros written as
//!   1e-6) → a [`PeopleModel`] directly (see [`atc_model`] for the mapping).

use std::path::{Path, PathBuf};

use person_search_core::grid::{GridGeometry, Point};
use person_search_core::model::{ModelError, ModelParams, PeopleModel, TrackPoint};
use thiserror::Error;

/// Why a dataset file could not be imported. Every message names the file, and the line where
/// there is one.
#[derive(Debug, Error)]
pub enum ImportError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// The file holds no data.
    #[error("{file}: the file holds no {what}")]
    Empty {
        /// The file.
        file: PathBuf,
        /// What was expected.
        what: &'static str,
    },
    /// A malformed line.
    #[error("{file}: line {line}: {reason}")]
    Line {
        /// The file.
        file: PathBuf,
        /// Line number (from 1).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// The frame rate could not be inferred.
    #[error("{file}: cannot infer the frame rate (no pedestrian has two rows); give it with --fps")]
    NoFrameStep {
        /// The file.
        file: PathBuf,
    },
    /// A parameter is invalid.
    #[error("{what} = {value} is invalid (expected {expected})")]
    BadOption {
        /// The option.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The model could not be built.
    #[error("{file}: {cause}")]
    Model {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: ModelError,
    },
}

fn read_text(file: &Path) -> Result<String, ImportError> {
    crate::input::read_text_limited(file, crate::input::InputKind::Csv).map_err(|cause| {
        ImportError::Io {
            file: file.to_path_buf(),
            cause,
        }
    })
}

fn line_error(file: &Path, line: usize, reason: impl Into<String>) -> ImportError {
    ImportError::Line {
        file: file.to_path_buf(),
        line,
        reason: reason.into(),
    }
}

fn positive(what: &'static str, v: f64) -> Result<(), ImportError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ImportError::BadOption {
            what,
            value: v,
            expected: "a positive number",
        })
    }
}

fn integer(v: f64) -> Option<u64> {
    (v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 9.0e15).then_some(v as u64)
}

fn sort_points(points: &mut [TrackPoint]) {
    points.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
}

/// Options of the ETH/UCY importer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObsmatOptions {
    /// Video frames per second; `None` infers it from the frame step (default).
    pub fps: Option<f64>,
    /// Seconds between annotated frames, used to infer the fps (default: 0.4, i.e. 2.5 Hz).
    pub annotation_interval: f64,
}

impl Default for ObsmatOptions {
    fn default() -> Self {
        Self {
            fps: None,
            annotation_interval: 0.4,
        }
    }
}

/// What the ETH/UCY importer found.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ObsmatInfo {
    /// Rows read.
    pub rows: usize,
    /// Distinct pedestrians.
    pub pedestrians: usize,
    /// The most common frame step of a pedestrian (0 when no pedestrian has two rows).
    pub frame_step: u64,
    /// The frame rate used.
    pub fps: f64,
    /// Whether the frame rate was inferred.
    pub fps_inferred: bool,
}

/// Reads an ETH/UCY `obsmat.txt` into track points sorted by time.
///
/// # Errors
/// [`ImportError`] for an unreadable file, a row without eight numbers, a non-integer frame or
/// pedestrian id, a non-finite position, an empty file, or a frame rate that cannot be inferred.
pub fn read_obsmat(
    file: &Path,
    options: &ObsmatOptions,
) -> Result<(Vec<TrackPoint>, ObsmatInfo), ImportError> {
    positive("annotation interval", options.annotation_interval)?;
    if let Some(f) = options.fps {
        positive("fps", f)?;
    }
    let text = read_text(file)?;
    // (frame, pedestrian, x, y)
    let mut rows: Vec<(u64, u64, f64, f64)> = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let n = k + 1;
        if line.trim().is_empty() {
            continue;
        }
        let mut v = [0.0; 8];
        let mut count = 0;
        for (c, field) in line.split_whitespace().enumerate() {
            if c < 8 {
                v[c] = field.parse::<f64>().map_err(|_| {
                    line_error(
                        file,
                        n,
                        format!(
                            "column {}: {:?} is not a number",
                            c + 1,
                            crate::input::excerpt(field)
                        ),
                    )
                })?;
            }
            count += 1;
        }
        if count != 8 {
            return Err(line_error(
                file,
                n,
                format!("expected 8 numbers (frame pedestrian x z y vx vz vy), found {count}"),
            ));
        }
        let frame = integer(v[0]).ok_or_else(|| {
            line_error(
                file,
                n,
                format!("column 1: frame {} is not a non-negative integer", v[0]),
            )
        })?;
        let id = integer(v[1]).ok_or_else(|| {
            line_error(
                file,
                n,
                format!(
                    "column 2: pedestrian {} is not a non-negative integer",
                    v[1]
                ),
            )
        })?;
        if !(v[2].is_finite() && v[4].is_finite()) {
            return Err(line_error(
                file,
                n,
                "columns 3 and 5 (x, y) must be finite numbers",
            ));
        }
        rows.push((frame, id, v[2], v[4]));
    }
    if rows.is_empty() {
        return Err(ImportError::Empty {
            file: file.to_path_buf(),
            what: "obsmat rows",
        });
    }
    // Frame step: the most common positive difference between a pedestrian's consecutive rows.
    let mut by_ped: Vec<(u64, u64)> = rows.iter().map(|r| (r.1, r.0)).collect();
    by_ped.sort_unstable();
    let mut steps = std::collections::BTreeMap::<u64, usize>::new();
    let mut pedestrians = 0;
    for (k, w) in by_ped.iter().enumerate() {
        if k == 0 || by_ped[k - 1].0 != w.0 {
            pedestrians += 1;
        } else if w.1 > by_ped[k - 1].1 {
            *steps.entry(w.1 - by_ped[k - 1].1).or_default() += 1;
        }
    }
    // Most common step; ties go to the smaller step (BTreeMap order, strict `>`).
    let frame_step = steps
        .iter()
        .fold(
            (0u64, 0usize),
            |best, (&s, &c)| if c > best.1 { (s, c) } else { best },
        )
        .0;
    let (fps, inferred) = match options.fps {
        Some(f) => (f, false),
        None if frame_step > 0 => (frame_step as f64 / options.annotation_interval, true),
        None => {
            return Err(ImportError::NoFrameStep {
                file: file.to_path_buf(),
            });
        }
    };
    let mut points: Vec<TrackPoint> = rows
        .iter()
        .map(|&(frame, track, x, y)| TrackPoint {
            t: frame as f64 / fps,
            track,
            x,
            y,
        })
        .collect();
    sort_points(&mut points);
    let info = ObsmatInfo {
        rows: rows.len(),
        pedestrians,
        frame_step,
        fps,
        fps_inferred: inferred,
    };
    Ok((points, info))
}

/// Options of the Edinburgh importer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EdinburghOptions {
    /// Frames per second (default: 9).
    pub fps: f64,
    /// Metres per pixel (default: 0.0247).
    pub pixel_size: f64,
    /// Image height in pixels, for flipping y (default: 480).
    pub image_height: f64,
}

impl Default for EdinburghOptions {
    fn default() -> Self {
        Self {
            fps: 9.0,
            pixel_size: 0.0247,
            image_height: 480.0,
        }
    }
}

/// What the Edinburgh importer found.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EdinburghInfo {
    /// Trajectories read.
    pub tracks: usize,
    /// Points read.
    pub points: usize,
    /// The count in the first line (`% Total number of trajectories in file are N`), if any.
    pub declared_tracks: Option<usize>,
}

/// Reads an Edinburgh Informatics Forum `tracks.*.txt` into track points in metres, sorted by
/// time (see the module documentation for the conversion).
///
/// # Errors
/// [`ImportError`] for an unreadable file, a malformed `TRACK` or `Properties` line, a point
/// count that disagrees with `Properties`, or a file without tracks.
pub fn read_edinburgh(
    file: &Path,
    options: &EdinburghOptions,
) -> Result<(Vec<TrackPoint>, EdinburghInfo), ImportError> {
    positive("fps", options.fps)?;
    positive("pixel size", options.pixel_size)?;
    positive("image height", options.image_height)?;
    let text = read_text(file)?;
    let mut points = Vec::new();
    let mut declared_counts = std::collections::HashMap::<u64, (usize, usize)>::new();
    let mut declared_tracks = None;
    let mut tracks = 0;
    let mut seen = std::collections::HashSet::new();
    for (k, raw) in text.lines().enumerate() {
        let n = k + 1;
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix('%') {
            if let Some(num) = rest
                .trim()
                .strip_prefix("Total number of trajectories in file are")
            {
                declared_tracks = num.trim().parse().ok();
            }
            continue;
        }
        if let Some(rest) = line.strip_prefix("Properties.R") {
            let (id, body) = split_assignment(file, n, rest)?;
            let first = body
                .trim_start_matches('[')
                .split_whitespace()
                .next()
                .and_then(|s| s.parse::<f64>().ok())
                .and_then(integer)
                .ok_or_else(|| {
                    line_error(
                        file,
                        n,
                        "Properties: the first value (point count) is not an integer",
                    )
                })?;
            declared_counts.insert(id, (first as usize, n));
            continue;
        }
        let Some(rest) = line.strip_prefix("TRACK.R") else {
            return Err(line_error(
                file,
                n,
                "expected a `TRACK.Rk=[...]`, `Properties.Rk=[...]` or `%` comment line",
            ));
        };
        let (id, body) = split_assignment(file, n, rest)?;
        if !seen.insert(id) {
            return Err(line_error(file, n, format!("track R{id} appears twice")));
        }
        let inner = body.trim().trim_end_matches(';').trim();
        let inner = inner
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .ok_or_else(|| line_error(file, n, "TRACK: expected [[x y t];...]"))?;
        let mut count = 0;
        for triple in inner.split(';') {
            let triple = triple.trim().trim_start_matches('[').trim_end_matches(']');
            if triple.trim().is_empty() {
                continue;
            }
            let v: Vec<f64> = triple
                .split_whitespace()
                .map(str::parse::<f64>)
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    line_error(
                        file,
                        n,
                        format!("TRACK.R{id}: point {triple:?} is not three numbers"),
                    )
                })?;
            if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
                return Err(line_error(
                    file,
                    n,
                    format!(
                        "TRACK.R{id}: point {triple:?} is not three finite numbers [x y frame]"
                    ),
                ));
            }
            points.push(TrackPoint {
                t: v[2] / options.fps,
                track: id,
                x: v[0] * options.pixel_size,
                y: (options.image_height - v[1]) * options.pixel_size,
            });
            count += 1;
        }
        if let Some(&(declared, _)) = declared_counts.get(&id)
            && declared != count
        {
            return Err(line_error(
                file,
                n,
                format!("TRACK.R{id} has {count} points but Properties.R{id} says {declared}"),
            ));
        }
        tracks += 1;
    }
    if points.is_empty() {
        return Err(ImportError::Empty {
            file: file.to_path_buf(),
            what: "TRACK lines with points",
        });
    }
    sort_points(&mut points);
    let info = EdinburghInfo {
        tracks,
        points: points.len(),
        declared_tracks,
    };
    Ok((points, info))
}

fn split_assignment<'a>(
    file: &Path,
    n: usize,
    rest: &'a str,
) -> Result<(u64, &'a str), ImportError> {
    let (id, body) = rest
        .split_once('=')
        .ok_or_else(|| line_error(file, n, "expected `Rk=[...]`"))?;
    let id = id.trim().parse::<u64>().map_err(|_| {
        line_error(
            file,
            n,
            format!("track number {:?} is not an integer", id.trim()),
        )
    })?;
    Ok((id, body))
}

/// One row of the ATC rate grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtcRow {
    /// Line in the file (from 1; the header is line 1).
    pub line: usize,
    /// Cell centre x, metres.
    pub x: f64,
    /// Cell centre y, metres.
    pub y: f64,
    /// Hour index.
    pub hour: usize,
    /// People per hour in the cell (the file's 1e-6 for zero is kept as read).
    pub people_per_hour: f64,
}

/// Reads the ATC rate grid CSV (`x1,x2,t,y`, header required, columns by name).
///
/// # Errors
/// [`ImportError`] for an unreadable file, a missing or unknown column, a non-finite value, a
/// negative rate, an hour index that is not a non-negative integer, or no rows.
pub fn read_atc_grid(file: &Path) -> Result<Vec<AtcRow>, ImportError> {
    let text = read_text(file)?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(ImportError::Empty {
            file: file.to_path_buf(),
            what: "header line `x1,x2,t,y`",
        });
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut col = [usize::MAX; 4];
    for (k, name) in names.iter().enumerate() {
        let which = ["x1", "x2", "t", "y"]
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| {
                line_error(
                    file,
                    1,
                    format!(
                        "unknown column `{}` (expected x1, x2, t, y)",
                        crate::input::excerpt(name)
                    ),
                )
            })?;
        if col[which] != usize::MAX {
            return Err(line_error(
                file,
                1,
                format!("column `{name}` appears twice"),
            ));
        }
        col[which] = k;
    }
    if let Some(k) = col.iter().position(|&c| c == usize::MAX) {
        return Err(line_error(
            file,
            1,
            format!(
                "missing column `{}` (expected x1, x2, t, y)",
                ["x1", "x2", "t", "y"][k]
            ),
        ));
    }
    let mut rows = Vec::new();
    for (k, line) in lines {
        let n = k + 1;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(line_error(
                file,
                n,
                format!(
                    "the row has {} fields, the header has {}",
                    fields.len(),
                    names.len()
                ),
            ));
        }
        let num = |c: usize, name: &str| {
            fields[c]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    line_error(
                        file,
                        n,
                        format!(
                            "column `{name}`: {:?} is not a finite number",
                            crate::input::excerpt(fields[c])
                        ),
                    )
                })
        };
        let x = num(col[0], "x1")?;
        let y = num(col[1], "x2")?;
        let t = num(col[2], "t")?;
        let rate = num(col[3], "y")?;
        let hour = integer(t).filter(|&h| h < 1 << 20).ok_or_else(|| {
            line_error(
                file,
                n,
                format!("column `t`: {t} is not an hour index (an integer >= 0)"),
            )
        })?;
        if rate < 0.0 {
            return Err(line_error(
                file,
                n,
                format!("column `y`: rate {rate} is negative"),
            ));
        }
        rows.push(AtcRow {
            line: n,
            x,
            y,
            hour: hour as usize,
            people_per_hour: rate,
        });
    }
    if rows.is_empty() {
        return Err(ImportError::Empty {
            file: file.to_path_buf(),
            what: "data rows",
        });
    }
    // `t` counts consecutive observed hours, and the model gets one bin per index up to the
    // largest: a stray large index (a typo such as 99 among 0…23) would add empty hours to the
    // period silently. An hour without rows is an unobserved bin, but most hours empty is an
    // error.
    let mut seen = vec![false; rows.iter().map(|r| r.hour).max().unwrap_or(0) + 1];
    for r in &rows {
        seen[r.hour] = true;
    }
    let empty = seen.iter().filter(|&&s| !s).count();
    if 2 * empty > seen.len() {
        let last = rows
            .iter()
            .max_by_key(|r| (r.hour, r.line))
            .map_or(0, |r| r.line);
        let largest = seen.len() - 1;
        return Err(line_error(
            file,
            last,
            format!(
                "column `t`: hour index {largest} makes a period of {} hours, {empty} of them \
                 without any row (expected hour indices 0, 1, 2, … of consecutive observed \
                 hours, at most half of them empty)",
                seen.len()
            ),
        ));
    }
    Ok(rows)
}

/// Options of the ATC import.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtcOptions {
    /// Side of the grid's cells in metres (default: 0.5, the CSV's).
    pub cell_size: f64,
    /// Seconds of observation assumed behind each listed (cell, hour) (default: 3600: the CSV's
    /// rates are scaled to the one-hour bin).
    pub exposure: f64,
    /// Rates at or below this many people per hour are the file's zero (default: 1e-6).
    pub zero: f64,
    /// Prior shape α0 (default: 1).
    pub alpha0: f64,
    /// Prior rate β0, seconds (default: 1).
    pub beta0: f64,
    /// Variance threshold of the model (default: the model's default).
    pub max_variance: f64,
}

impl Default for AtcOptions {
    fn default() -> Self {
        let m = ModelParams::default();
        Self {
            cell_size: 0.5,
            exposure: 3600.0,
            zero: 1e-6,
            alpha0: m.alpha0,
            beta0: m.beta0,
            max_variance: m.max_variance,
        }
    }
}

/// Builds a model from the ATC rate grid over the map `map` (the map's origin and bounds, cells
/// of `cell_size`).
///
/// Mapping:
/// - **Bins.** The CSV's `t` is an index of consecutive *observed* hours, not a time of day (the
///   repository gives no dates). The model gets one bin per index: `bin_length` = 3600 s and
///   `period` = (largest index + 1) · 3600 s, so bin k is CSV hour k; query it with `--bin k`.
/// - **Rates.** `y` people per hour per 0.5 m cell → λ = y / 3600 events per second per cell;
///   values ≤ `zero` (the file writes 0 as 1e-6) are 0.
/// - **Posterior.** The CSV carries no observation time, so each listed (cell, hour) is taken as
///   observed for `exposure` seconds: β = β0 + exposure and α = λ·β, the Gamma whose mean is
///   exactly the CSV's rate (variance λ/β). Cells and hours not listed stay at the prior and are
///   unobserved.
///
/// # Errors
/// [`ImportError`] for invalid options, a row whose centre lies outside the grid, or two rows for
/// the same (cell, hour) (both naming the line).
pub fn atc_model(
    file: &Path,
    rows: &[AtcRow],
    map: &GridGeometry,
    options: &AtcOptions,
) -> Result<PeopleModel, ImportError> {
    positive("exposure", options.exposure)?;
    if !(options.zero.is_finite() && options.zero >= 0.0) {
        return Err(ImportError::BadOption {
            what: "zero",
            value: options.zero,
            expected: "a number >= 0",
        });
    }
    let hours = rows.iter().map(|r| r.hour).max().unwrap_or(0) + 1;
    let params = ModelParams {
        cell_size: options.cell_size,
        bin_length: 3600.0,
        period: hours as f64 * 3600.0,
        alpha0: options.alpha0,
        beta0: options.beta0,
        max_variance: options.max_variance,
    };
    let model_err = |cause| ImportError::Model {
        file: file.to_path_buf(),
        cause,
    };
    let geometry = PeopleModel::geometry_over(map, options.cell_size).map_err(model_err)?;
    let prior = PeopleModel::new(geometry, &params).map_err(model_err)?;
    let cells = geometry.len();
    let mut alpha = prior.alpha_values().to_vec();
    let mut beta = prior.beta_values().to_vec();
    let mut first_line = vec![0usize; alpha.len()];
    for r in rows {
        let cell = geometry.index_of(Point::new(r.x, r.y)).ok_or_else(|| {
            line_error(
                file,
                r.line,
                format!("cell centre ({}, {}) lies outside the map's grid", r.x, r.y),
            )
        })?;
        let k = r.hour * cells + cell;
        if first_line[k] != 0 {
            return Err(line_error(
                file,
                r.line,
                format!(
                    "a second row for the cell at ({}, {}) in hour {} (first on line {})",
                    r.x, r.y, r.hour, first_line[k]
                ),
            ));
        }
        first_line[k] = r.line;
        let rate = if r.people_per_hour <= options.zero {
            0.0
        } else {
            r.people_per_hour / 3600.0
        };
        let b = options.beta0 + options.exposure;
        beta[k] = b;
        alpha[k] = rate * b;
    }
    PeopleModel::from_parts(geometry, &params, alpha, beta).map_err(model_err)
}
