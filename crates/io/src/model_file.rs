//! The model file: versioned JSON, `"schema": "person-search/model/2"` (version 1 files, without
//! the found-person layer, still load).
//!
//! ```json
//! {
//!   "schema": "person-search/model/1",
//!   "source": "learn: robot logs (poses.csv, tracks.csv)",
//!   "grid": {"width": 50, "height": 25, "cell_size": 1, "origin": [0, 0, 0]},
//!   "time": {"bins": 24, "bin_length": 3600, "period": 86400},
//!   "prior": {"alpha": 1, "beta": 1},
//!   "max_variance": 0.0002777777777777778,
//!   "learning": {"step": 1, "training_range": 5, ...} or null,
//!   "alpha": [[...cells of bin 0...], [...bin 1...], ...],
//!   "beta": [[...], ...]
//! }
//! ```
//!
//! - `grid`: the model cells; `origin` `[x, y, yaw]` is the pose of the lower-left corner of
//!   cell (0, 0) in the map frame (the map's origin for models built over a map); cell
//!   `(i, j)` has flat index `j·width + i`, row 0 at the bottom.
//! - `time`: `bins` must equal the number of bins of `bin_length` in `period` (rounded up).
//! - `alpha`, `beta`: one array per bin, each with `width·height` values in flat cell order; α
//!   finite and ≥ 0, β finite and > 0. Mean rate α/β events per second, variance α/β².
//! - `learning`: the [`LearnParams`] the model was learned with (`null` for imported models);
//!   `source`: free text on where the model came from.
//! - `found` (version 2, optional): the found-person layer (`docs/found-model.md`):
//!   `params` (the [`FoundParams`] it was learned with), `wait_n`, `wait_present`,
//!   `wait_exposure` (one array of cells per bin: arrivals, seconds someone findable was
//!   there, seconds of exposure) and `search_n`, `search_exposure` (per bin, eight arrays of
//!   cells, one per heading 0°, 45°, …, 315° in the grid frame: finds and seconds of exposure),
//!   and `wait_dispersion`, `search_dispersion` (one number per bin: how much the arrival
//!   rates and search hazards vary over time); optionally `local_shapes` (one `[wait, search]`
//!   pair per bin: the local priors' shapes as the learner cross-fitted them between two halves
//!   of the log; without it, as older files, the shapes are fitted to the counts at load).
//!
//! Numbers are written in the shortest form that reads back to the same `f64` (whole numbers
//! without a fraction), so write → read gives identical values and the bytes are deterministic.
//! Loading refuses unknown keys, a wrong schema, missing keys and every invalid value, naming
//! the file and the field (`alpha[3][17]`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use person_search_core::grid::GridGeometry;
use person_search_core::model::found::{FoundCounts, HEADINGS};
use person_search_core::model::{
    FoundLayer, FoundParams, LearnParams, ModelError, ModelParams, PeopleModel,
};
use serde::Deserialize;
use serde_json::value::RawValue;
use thiserror::Error;

use crate::atomic::write_atomic;

/// The schema string of model files written today (version 2: the found-person layer may
/// follow the occurrence layer).
pub const MODEL_SCHEMA: &str = "person-search/model/2";

/// The schema of version-1 model files (occurrence layer only), still read.
pub const MODEL_SCHEMA_V1: &str = "person-search/model/1";

/// Whether `schema` is one of the model file schemas this version reads.
pub fn is_model_schema(schema: &str) -> bool {
    schema == MODEL_SCHEMA || schema == MODEL_SCHEMA_V1
}

/// What a model file says besides the numbers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ModelMeta {
    /// Where the model came from (free text).
    pub source: String,
    /// The learning parameters, for learned models.
    pub learning: Option<LearnParams>,
}

/// Why a model file could not be read. Every message names the file and the field.
#[derive(Debug, Error)]
pub enum ModelFileError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// Not JSON, or not an object.
    #[error("{file}: not a model file: {reason}")]
    Syntax {
        /// The file.
        file: PathBuf,
        /// The parser's message (with line and column).
        reason: String,
    },
    /// Another schema.
    #[error(
        "{file}: field `schema` is {found}, expected \"{MODEL_SCHEMA}\" (or \"{MODEL_SCHEMA_V1}\")"
    )]
    Schema {
        /// The file.
        file: PathBuf,
        /// What it holds.
        found: String,
    },
    /// A field that is missing, of the wrong type, or invalid.
    #[error("{file}: field `{field}`: {reason}")]
    Field {
        /// The file.
        file: PathBuf,
        /// The field's path.
        field: String,
        /// What is wrong.
        reason: String,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    width: usize,
    height: usize,
    cell_size: f64,
    origin: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTime {
    bins: usize,
    bin_length: f64,
    period: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPrior {
    alpha: f64,
    beta: f64,
}

const KEYS: [&str; 10] = [
    "schema",
    "source",
    "grid",
    "time",
    "prior",
    "max_variance",
    "learning",
    "alpha",
    "beta",
    "found",
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFound {
    params: FoundParams,
    wait_n: Vec<Vec<f64>>,
    wait_present: Vec<Vec<f64>>,
    wait_exposure: Vec<Vec<f64>>,
    search_n: Vec<Vec<Vec<f64>>>,
    search_exposure: Vec<Vec<Vec<f64>>>,
    wait_dispersion: Vec<f64>,
    search_dispersion: Vec<f64>,
    #[serde(default)]
    local_shapes: Option<Vec<[f64; 2]>>,
}

/// Appends the shortest round-trip form of `v` (whole numbers without `.0`).
fn push_number(out: &mut String, v: f64) {
    if v == 0.0 {
        out.push('0');
    } else if v.fract() == 0.0 && v.abs() < 1e15 {
        let _ = write!(out, "{}", v as i64);
    } else {
        // serde_json writes the shortest representation that parses back to the same value.
        match serde_json::Number::from_f64(v) {
            Some(n) => {
                let _ = write!(out, "{n}");
            }
            None => out.push_str("null"),
        }
    }
}

fn push_array(out: &mut String, values: &[f64]) {
    out.push('[');
    for (k, &v) in values.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        push_number(out, v);
    }
    out.push(']');
}

/// The JSON text of a model file.
pub fn model_json(model: &PeopleModel, meta: &ModelMeta) -> String {
    let g = model.geometry();
    let b = model.bins();
    let p = model.params();
    let mut s = String::with_capacity(model.alpha_values().len() * 12 + 1024);
    s.push_str("{\n  \"schema\": ");
    s.push_str(&serde_json::to_string(MODEL_SCHEMA).unwrap_or_default());
    s.push_str(",\n  \"source\": ");
    s.push_str(&serde_json::to_string(&meta.source).unwrap_or_default());
    let _ = write!(
        s,
        ",\n  \"grid\": {{\"width\": {}, \"height\": {}, \"cell_size\": ",
        g.width(),
        g.height()
    );
    push_number(&mut s, g.resolution());
    s.push_str(", \"origin\": ");
    push_array(&mut s, &g.origin());
    let _ = write!(
        s,
        "}},\n  \"time\": {{\"bins\": {}, \"bin_length\": ",
        b.count()
    );
    push_number(&mut s, b.bin_length());
    s.push_str(", \"period\": ");
    push_number(&mut s, b.period());
    s.push_str("},\n  \"prior\": {\"alpha\": ");
    push_number(&mut s, p.alpha0);
    s.push_str(", \"beta\": ");
    push_number(&mut s, p.beta0);
    s.push_str("},\n  \"max_variance\": ");
    push_number(&mut s, p.max_variance);
    s.push_str(",\n  \"learning\": ");
    match &meta.learning {
        Some(l) => {
            let fields = [
                ("step", l.step),
                ("training_range", l.training_range),
                ("max_pose_gap", l.max_pose_gap),
                ("min_track_duration", l.min_track_duration),
                ("segment_distance", l.segment_distance),
                ("segment_duration", l.segment_duration),
                ("time_offset", l.time_offset),
            ];
            s.push('{');
            for (k, (name, v)) in fields.iter().enumerate() {
                let _ = write!(s, "{}\"{name}\": ", if k > 0 { ", " } else { "" });
                push_number(&mut s, *v);
            }
            s.push('}');
        }
        None => s.push_str("null"),
    }
    for (name, values) in [
        ("alpha", model.alpha_values()),
        ("beta", model.beta_values()),
    ] {
        let _ = write!(s, ",\n  \"{name}\": [");
        for (k, bin) in values.chunks_exact(g.len()).enumerate() {
            s.push_str(if k > 0 { ",\n    " } else { "\n    " });
            push_array(&mut s, bin);
        }
        s.push_str("\n  ]");
    }
    if let Some(layer) = model.found() {
        push_found(&mut s, layer, g.len());
    }
    s.push_str("\n}\n");
    s
}

/// Reads one per-cell count of the found layer.
type ScalarGet = fn(&FoundCounts) -> f64;
/// Reads one per-cell, per-heading count.
type HeadedGet = fn(&FoundCounts, usize) -> f64;
/// Writes one per-cell count.
type ScalarSlot = fn(&mut FoundCounts) -> &mut f64;
/// Per bin, per heading, per cell.
type HeadedArrays = Vec<Vec<Vec<f64>>>;
/// Writes one per-cell, per-heading count.
type HeadedSlot = fn(&mut FoundCounts, usize) -> &mut f64;

/// Appends the `found` object of a model file.
fn push_found(s: &mut String, layer: &FoundLayer, cells: usize) {
    let p = layer.params();
    s.push_str(",\n  \"found\": {\n    \"params\": {");
    let fields = [
        ("confirm_time", p.confirm_time),
        ("detection_radius", p.detection_radius),
        ("speed", p.speed),
        ("min_exposure", p.min_exposure),
        ("alpha0", p.alpha0),
        ("beta0", p.beta0),
        ("lead", p.lead),
        ("max_gap", p.max_gap),
        ("join_gap", p.join_gap),
        ("join_distance", p.join_distance),
        ("flicker", p.flicker),
        ("sample", p.sample),
    ];
    for (k, (name, v)) in fields.iter().enumerate() {
        let _ = write!(s, "{}\"{name}\": ", if k > 0 { ", " } else { "" });
        push_number(s, *v);
    }
    s.push('}');
    let counts = layer.counts();
    let per_bin: Vec<&[FoundCounts]> = counts.chunks_exact(cells.max(1)).collect();
    let scalar: [(&str, ScalarGet); 3] = [
        ("wait_n", |c| c.wait_n),
        ("wait_present", |c| c.wait_present),
        ("wait_exposure", |c| c.wait_exposure),
    ];
    for (name, get) in scalar {
        let _ = write!(s, ",\n    \"{name}\": [");
        for (k, bin) in per_bin.iter().enumerate() {
            s.push_str(if k > 0 { ",\n      " } else { "\n      " });
            let v: Vec<f64> = bin.iter().map(get).collect();
            push_array(s, &v);
        }
        s.push_str("\n    ]");
    }
    let headed: [(&str, HeadedGet); 2] = [
        ("search_n", |c, d| c.search_n[d]),
        ("search_exposure", |c, d| c.search_exposure[d]),
    ];
    for (name, get) in headed {
        let _ = write!(s, ",\n    \"{name}\": [");
        for (k, bin) in per_bin.iter().enumerate() {
            s.push_str(if k > 0 { ",\n      [" } else { "\n      [" });
            for d in 0..HEADINGS {
                if d > 0 {
                    s.push_str(",\n       ");
                }
                let v: Vec<f64> = bin.iter().map(|c| get(c, d)).collect();
                push_array(s, &v);
            }
            s.push(']');
        }
        s.push_str("\n    ]");
    }
    s.push_str(",\n    \"wait_dispersion\": ");
    push_array(s, layer.dispersion());
    s.push_str(",\n    \"search_dispersion\": ");
    push_array(s, layer.search_dispersion());
    if let Some(shapes) = layer.learned_local_shapes() {
        s.push_str(",\n    \"local_shapes\": [");
        for (b, &(w, x)) in shapes.iter().enumerate() {
            s.push_str(if b > 0 { ", " } else { "" });
            push_array(s, &[w, x]);
        }
        s.push(']');
    }
    s.push_str("\n  }");
}

/// Parses the `found` object of a model file.
fn parse_found(
    raw: &RawValue,
    cells: usize,
    bins: usize,
    err: &dyn Fn(&str, String) -> ModelFileError,
) -> Result<FoundLayer, ModelFileError> {
    let f: RawFound = parse(
        raw,
        "found",
        "{params, wait_n, wait_present, wait_exposure, search_n, search_exposure, \
         wait_dispersion, search_dispersion[, local_shapes]}",
        err,
    )?;
    f.params.validate().map_err(|e| {
        let field = match &e {
            ModelError::BadParam { name, .. } => format!("found.params.{name}"),
            _ => "found.params".to_string(),
        };
        err(&field, e.to_string())
    })?;
    let mut counts = vec![FoundCounts::default(); cells * bins];
    let check_shape = |name: &str, n: usize, len: usize, what: &str| {
        if n == len {
            Ok(())
        } else {
            Err(err(
                &format!("found.{name}"),
                format!("has {n} {what}, expected {len}"),
            ))
        }
    };
    let scalar: [(&str, &Vec<Vec<f64>>, ScalarSlot); 3] = [
        ("wait_n", &f.wait_n, |c| &mut c.wait_n),
        ("wait_present", &f.wait_present, |c| &mut c.wait_present),
        ("wait_exposure", &f.wait_exposure, |c| &mut c.wait_exposure),
    ];
    for (name, arr, slot) in scalar {
        check_shape(name, arr.len(), bins, "bin arrays")?;
        for (b, values) in arr.iter().enumerate() {
            check_shape(&format!("{name}[{b}]"), values.len(), cells, "values")?;
            for (c, &v) in values.iter().enumerate() {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(err(
                        &format!("found.{name}[{b}][{c}]"),
                        format!("is {v}, expected a finite number >= 0"),
                    ));
                }
                *slot(&mut counts[b * cells + c]) = v;
            }
        }
    }
    let headed: [(&str, &HeadedArrays, HeadedSlot); 2] = [
        ("search_n", &f.search_n, |c, d| &mut c.search_n[d]),
        ("search_exposure", &f.search_exposure, |c, d| {
            &mut c.search_exposure[d]
        }),
    ];
    for (name, arr, slot) in headed {
        check_shape(name, arr.len(), bins, "bin arrays")?;
        for (b, per_heading) in arr.iter().enumerate() {
            check_shape(
                &format!("{name}[{b}]"),
                per_heading.len(),
                HEADINGS,
                "heading arrays",
            )?;
            for (d, values) in per_heading.iter().enumerate() {
                check_shape(&format!("{name}[{b}][{d}]"), values.len(), cells, "values")?;
                for (c, &v) in values.iter().enumerate() {
                    if !(v.is_finite() && v >= 0.0) {
                        return Err(err(
                            &format!("found.{name}[{b}][{d}][{c}]"),
                            format!("is {v}, expected a finite number >= 0"),
                        ));
                    }
                    *slot(&mut counts[b * cells + c], d) = v;
                }
            }
        }
    }
    check_shape("wait_dispersion", f.wait_dispersion.len(), bins, "values")?;
    check_shape(
        "search_dispersion",
        f.search_dispersion.len(),
        bins,
        "values",
    )?;
    let mut layer = FoundLayer::from_counts(
        f.params,
        cells,
        bins,
        counts,
        f.wait_dispersion,
        f.search_dispersion,
    )
    .map_err(|e| {
        let field = match &e {
            ModelError::BadValue { what, bin, .. } if what.ends_with("_dispersion") => {
                format!("{what}[{bin}]")
            }
            ModelError::BadValue {
                what, cell, bin, ..
            } => format!("{what}[{bin}][{cell}]"),
            _ => "found".to_string(),
        };
        err(&field, e.to_string())
    })?;
    if let Some(shapes) = f.local_shapes {
        layer
            .set_local_shapes(shapes.iter().map(|&[w, s]| (w, s)).collect())
            .map_err(|e| {
                let field = match &e {
                    ModelError::BadValue { bin, .. } => format!("found.local_shapes[{bin}]"),
                    _ => "found.local_shapes".to_string(),
                };
                err(&field, e.to_string())
            })?;
    }
    Ok(layer)
}

/// Writes a model file atomically.
///
/// # Errors
/// Any I/O error, with the file name.
pub fn write_model(file: &Path, model: &PeopleModel, meta: &ModelMeta) -> std::io::Result<()> {
    write_atomic(file, model_json(model, meta).as_bytes())
}

/// Reads and validates a model file.
///
/// # Errors
/// [`ModelFileError`] naming the file and field for every malformed input.
pub fn read_model(file: &Path) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let text =
        crate::input::read_text_limited(file, crate::input::InputKind::Model).map_err(|cause| {
            ModelFileError::Io {
                file: file.to_path_buf(),
                cause,
            }
        })?;
    parse_model(file, &text)
}

/// Parses one top-level field, naming it in the error.
fn parse<'a, T: Deserialize<'a>>(
    raw: &'a RawValue,
    key: &str,
    what: &str,
    err: &dyn Fn(&str, String) -> ModelFileError,
) -> Result<T, ModelFileError> {
    serde_json::from_str(raw.get()).map_err(|e| err(key, format!("expected {what}: {e}")))
}

/// Parses and validates model file text; `file` is used in messages only.
///
/// # Errors
/// As [`read_model`].
pub fn parse_model(file: &Path, text: &str) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let field_err = |field: &str, reason: String| ModelFileError::Field {
        file: file.to_path_buf(),
        field: field.to_string(),
        reason,
    };
    crate::json::check_unique_keys(text).map_err(|reason| ModelFileError::Syntax {
        file: file.to_path_buf(),
        reason,
    })?;
    let top: std::collections::BTreeMap<String, &RawValue> =
        serde_json::from_str(text).map_err(|e| ModelFileError::Syntax {
            file: file.to_path_buf(),
            reason: if e.is_data() {
                format!("expected a JSON object ({e})")
            } else {
                e.to_string()
            },
        })?;
    if let Some(k) = top.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(field_err(
            k,
            format!("unknown key (a model file has: {})", KEYS.join(", ")),
        ));
    }
    let get = |key: &str| {
        top.get(key)
            .copied()
            .ok_or_else(|| field_err(key, "missing".to_string()))
    };
    let schema: serde_json::Value = parse(get("schema")?, "schema", "a string", &field_err)?;
    if !schema.as_str().is_some_and(is_model_schema) {
        return Err(ModelFileError::Schema {
            file: file.to_path_buf(),
            found: schema.to_string(),
        });
    }
    let source: String = match top.get("source") {
        Some(raw) => parse(raw, "source", "a string", &field_err)?,
        None => String::new(),
    };
    let grid: RawGrid = parse(
        get("grid")?,
        "grid",
        "{width, height, cell_size, origin: [x, y, yaw]}",
        &field_err,
    )?;
    let time: RawTime = parse(
        get("time")?,
        "time",
        "{bins, bin_length, period}",
        &field_err,
    )?;
    let prior: RawPrior = parse(get("prior")?, "prior", "{alpha, beta}", &field_err)?;
    let max_variance: f64 = parse(get("max_variance")?, "max_variance", "a number", &field_err)?;
    let learning: Option<LearnParams> = match top.get("learning") {
        Some(raw) => parse(
            raw,
            "learning",
            "null or the learning parameters",
            &field_err,
        )?,
        None => None,
    };
    if let Some(l) = &learning {
        l.validate()
            .map_err(|e| field_err("learning", e.to_string()))?;
    }
    let geometry = GridGeometry::new(grid.width, grid.height, grid.cell_size, grid.origin)
        .map_err(|e| field_err("grid", e.to_string()))?;
    let params = ModelParams {
        cell_size: grid.cell_size,
        bin_length: time.bin_length,
        period: time.period,
        alpha0: prior.alpha,
        beta0: prior.beta,
        max_variance,
    };
    params.validate().map_err(|e| {
        let field = match &e {
            ModelError::BadParam { name, .. } => match *name {
                "alpha0" => "prior.alpha".to_string(),
                "beta0" => "prior.beta".to_string(),
                "bin_length" | "period" => format!("time.{name}"),
                other => other.to_string(),
            },
            _ => "time".to_string(),
        };
        field_err(&field, e.to_string())
    })?;
    let bins = params
        .bins()
        .map_err(|e| field_err("time", e.to_string()))?;
    if bins.count() != time.bins {
        return Err(field_err(
            "time.bins",
            format!(
                "is {}, but period {} s / bin_length {} s gives {} bins",
                time.bins,
                time.period,
                time.bin_length,
                bins.count()
            ),
        ));
    }
    person_search_core::model::check_model_size(grid.width, grid.height, bins.count())
        .map_err(|e| field_err("grid", e.to_string()))?;
    if top.contains_key("found") {
        person_search_core::model::check_found_size(grid.width, grid.height, bins.count())
            .map_err(|e| field_err("found", e.to_string()))?;
    }
    let cells = geometry.len();
    let mut arrays = Vec::with_capacity(2);
    for key in ["alpha", "beta"] {
        let nested: Vec<Vec<f64>> = parse(
            get(key)?,
            key,
            "one array of numbers per time bin",
            &field_err,
        )?;
        if nested.len() != bins.count() {
            return Err(field_err(
                key,
                format!(
                    "has {} bin arrays, expected {} (time.bins)",
                    nested.len(),
                    bins.count()
                ),
            ));
        }
        let mut flat = Vec::with_capacity(cells * bins.count());
        for (bin, values) in nested.iter().enumerate() {
            if values.len() != cells {
                return Err(field_err(
                    &format!("{key}[{bin}]"),
                    format!(
                        "has {} values, expected {cells} (grid.width × grid.height)",
                        values.len()
                    ),
                ));
            }
            for (cell, &v) in values.iter().enumerate() {
                let ok = v.is_finite() && if key == "alpha" { v >= 0.0 } else { v > 0.0 };
                if !ok {
                    return Err(field_err(
                        &format!("{key}[{bin}][{cell}]"),
                        format!(
                            "is {v}, expected a finite number {}",
                            if key == "alpha" { ">= 0" } else { "> 0" }
                        ),
                    ));
                }
            }
            flat.extend_from_slice(values);
        }
        arrays.push(flat);
    }
    let beta = arrays.pop().unwrap_or_default();
    let alpha = arrays.pop().unwrap_or_default();
    let mut model = PeopleModel::from_parts(geometry, &params, alpha, beta)
        .map_err(|e| field_err("alpha/beta", e.to_string()))?;
    if let Some(raw) = top.get("found") {
        if schema.as_str() == Some(MODEL_SCHEMA_V1) {
            return Err(field_err(
                "found",
                format!("is not part of {MODEL_SCHEMA_V1} files (it came with {MODEL_SCHEMA})"),
            ));
        }
        let layer = parse_found(raw, cells, bins.count(), &field_err)?;
        model
            .set_found(layer)
            .map_err(|e| field_err("found", e.to_string()))?;
    }
    Ok((model, ModelMeta { source, learning }))
}
