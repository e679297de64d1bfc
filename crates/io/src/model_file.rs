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

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use person_search_core::grid::GridGeometry;
use person_search_core::model::found::{FoundCounts, HEADINGS};
use person_search_core::model::{
    FoundLayer, FoundParams, LearnParams, ModelError, ModelParams, PeopleModel, TimeBins,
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
    /// Read as an object first: every parameter must be present (see [`found_params`]).
    params: serde_json::Map<String, serde_json::Value>,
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
    let mut s = String::with_capacity(model.geometry().len() * model.bins().count() * 12 + 1024);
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
    // Infinity (every cell admitted) is written as null, which reads back as infinity.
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

/// The `found.params` object: the parameters the layer was learned with. Every one must be
/// present: `learn` writes them all, and a missing one would silently read as its default,
/// which need not be what the counts were learned with (a layer counted with τ = 1 s read as
/// τ = 3 s predicts other waits). The configuration's `[found]` section, by contrast, may
/// leave keys at their defaults.
fn found_params(
    raw: serde_json::Map<String, serde_json::Value>,
    err: &dyn Fn(&str, String) -> ModelFileError,
) -> Result<FoundParams, ModelFileError> {
    // The field names, from the type itself (an object: a struct of numbers).
    let expected = serde_json::to_value(FoundParams::default())
        .ok()
        .and_then(|v| v.as_object().cloned())
        .unwrap_or_default();
    let names = || expected.keys().cloned().collect::<Vec<_>>().join(", ");
    if let Some(missing) = expected.keys().find(|k| !raw.contains_key(*k)) {
        return Err(err(
            "found.params",
            format!(
                "has no `{missing}` (expected every parameter the layer was learned with: {})",
                names()
            ),
        ));
    }
    serde_json::from_value(serde_json::Value::Object(raw))
        .map_err(|e| err("found.params", format!("expected {{{}}}: {e}", names())))
}

/// Parses the `found` object of a model file.
fn parse_found(
    raw: &str,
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
    let params = found_params(f.params, err)?;
    params.validate().map_err(|e| {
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
        params,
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

/// A model file's text, within the model size limit.
fn read_model_text(file: &Path) -> Result<String, ModelFileError> {
    crate::input::read_text_limited(file, crate::input::InputKind::Model).map_err(|cause| {
        ModelFileError::Io {
            file: file.to_path_buf(),
            cause,
        }
    })
}

/// Reads and validates a model file.
///
/// # Errors
/// [`ModelFileError`] naming the file and field for every malformed input.
pub fn read_model(file: &Path) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let text = read_model_text(file)?;
    parse_model(file, &text)
}

/// Reads a model file for planning one bin: `keep` is given the file's time bins and names the
/// bin a plan needs (or `None` for all). Only that bin's α and β are converted to numbers; the
/// other bins' values are checked as [`read_model`] checks them (every value a JSON number,
/// finite, α ≥ 0, β > 0, the right counts) without keeping them: in the returned model they
/// hold the prior (α₀, β₀). The kept bin, the found-person layer, the grid, the time bins and
/// the metadata are exactly [`read_model`]'s; a file [`read_model`] refuses is refused with
/// the same error (anything unusual is handed to the full parser).
///
/// # Errors
/// As [`read_model`].
pub fn read_model_bin(
    file: &Path,
    keep: &dyn Fn(&TimeBins) -> Option<usize>,
) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let text = read_model_text(file)?;
    parse_model_bin(file, &text, keep)
}

/// [`read_model_bin`] on file text; `file` is used in messages only.
///
/// # Errors
/// As [`read_model`].
pub fn parse_model_bin(
    file: &Path,
    text: &str,
    keep: &dyn Fn(&TimeBins) -> Option<usize>,
) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let fast = top_level(text).and_then(|top| {
        // Duplicate keys: the top level is checked by `top_level`; the α and β arrays hold no
        // objects once `scan_bins` accepts them; every other value is checked here.
        let small_ok = top
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "alpha" | "beta"))
            .all(|(_, v)| crate::json::check_unique_keys(v).is_ok());
        small_ok.then_some(top)
    });
    match fast.map(|top| build_model(file, &top, keep)) {
        Some(Ok(done)) => Ok(done),
        // Anything the fast path does not accept: the full parser decides (and names the
        // error exactly as `read_model` does).
        _ => parse_model(file, text),
    }
}

const fn is_ws(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\n' | b'\r')
}

fn skip_ws(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && is_ws(b[i]) {
        i += 1;
    }
    i
}

/// The top-level object of a model file as key → value text, when it is a JSON object with
/// distinct plain keys (no escapes) and nothing but whitespace after it; `None` otherwise. The
/// values are only delimited here (strings, brackets), not checked: each is parsed later.
fn top_level(text: &str) -> Option<BTreeMap<String, &str>> {
    let b = text.as_bytes();
    let mut i = skip_ws(b, 0);
    if b.get(i) != Some(&b'{') {
        return None;
    }
    i = skip_ws(b, i + 1);
    let mut out = BTreeMap::new();
    if b.get(i) == Some(&b'}') {
        return (skip_ws(b, i + 1) == b.len()).then_some(out);
    }
    loop {
        if b.get(i) != Some(&b'"') {
            return None;
        }
        let start = i + 1;
        let mut j = start;
        while j < b.len() && b[j] != b'"' {
            if b[j] == b'\\' || b[j] < 0x20 {
                return None;
            }
            j += 1;
        }
        let key = text.get(start..j)?;
        i = skip_ws(b, j + 1);
        if b.get(i) != Some(&b':') {
            return None;
        }
        i = skip_ws(b, i + 1);
        let end = if matches!(key, "alpha" | "beta") {
            bins_end(text, i)?
        } else {
            value_end(b, i)?
        };
        if out.insert(key.to_string(), text.get(i..end)?).is_some() {
            return None;
        }
        i = skip_ws(b, end);
        match b.get(i) {
            Some(b',') => i = skip_ws(b, i + 1),
            Some(b'}') => return (skip_ws(b, i + 1) == b.len()).then_some(out),
            _ => return None,
        }
    }
}

/// The end of an array of arrays of numbers starting at `i`, found by the inner arrays'
/// closing brackets alone (checked by [`scan_bins`] later).
fn bins_end(text: &str, i: usize) -> Option<usize> {
    let b = text.as_bytes();
    if b.get(i) != Some(&b'[') {
        return None;
    }
    let mut k = skip_ws(b, i + 1);
    loop {
        match b.get(k)? {
            b']' => return Some(k + 1),
            b'[' => {
                // `str::find` of one byte is a fast memchr.
                k += text.get(k..)?.find(']')? + 1;
                k = skip_ws(b, k);
                match b.get(k)? {
                    b',' => k = skip_ws(b, k + 1),
                    b']' => return Some(k + 1),
                    _ => return None,
                }
            }
            _ => return None,
        }
    }
}

/// The end of the JSON value starting at `i` (delimited by strings and brackets only).
fn value_end(b: &[u8], i: usize) -> Option<usize> {
    // The end of the string whose opening quote is at `k`.
    let string_end = |mut k: usize| -> Option<usize> {
        k += 1;
        while k < b.len() && b[k] != b'"' {
            k += if b[k] == b'\\' { 2 } else { 1 };
        }
        (k < b.len()).then_some(k + 1)
    };
    match *b.get(i)? {
        b'"' => string_end(i),
        b'[' | b'{' => {
            let mut depth = 0usize;
            let mut k = i;
            while k < b.len() {
                match b[k] {
                    b'"' => {
                        k = string_end(k)?;
                        continue;
                    }
                    b'[' | b'{' => depth += 1,
                    b']' | b'}' => {
                        depth = depth.checked_sub(1)?;
                        if depth == 0 {
                            return Some(k + 1);
                        }
                    }
                    _ => {}
                }
                k += 1;
            }
            None
        }
        _ => {
            let mut k = i;
            while k < b.len() && !matches!(b[k], b',' | b'}' | b']') && !is_ws(b[k]) {
                k += 1;
            }
            (k > i).then_some(k)
        }
    }
}

/// The α (`alpha`) or β values of bin `keep` (parsed by serde, as [`parse_model`] does) from an
/// array of `bins` arrays of `cells` numbers; every other bin's values are checked without being
/// kept: each a JSON number that is finite and ≥ 0 (α) or > 0 (β). `None` if anything is
/// otherwise (the full parser then gives the error).
fn scan_bins(text: &str, alpha: bool, bins: usize, cells: usize, keep: usize) -> Option<Vec<f64>> {
    let b = text.as_bytes();
    let valid = |v: f64| v.is_finite() && if alpha { v >= 0.0 } else { v > 0.0 };
    if b.first() != Some(&b'[') {
        return None;
    }
    let mut out = Vec::with_capacity(cells);
    let mut i = skip_ws(b, 1);
    for bin in 0..bins {
        if bin > 0 {
            if b.get(i) != Some(&b',') {
                return None;
            }
            i = skip_ws(b, i + 1);
        }
        if b.get(i) != Some(&b'[') {
            return None;
        }
        let start = i;
        // The bin's closing bracket: a bin holds numbers, commas and whitespace only.
        let close = start + 1 + text.get(start + 1..)?.find(']')?;
        let inner = &b[start + 1..close];
        if bin == keep {
            let values: Vec<f64> = serde_json::from_str(text.get(start..=close)?).ok()?;
            if values.len() != cells || !values.iter().all(|&v| valid(v)) {
                return None;
            }
            out.extend_from_slice(&values);
        } else if scan_numbers(inner, alpha)? != cells {
            return None;
        }
        i = skip_ws(b, close + 1);
    }
    (b.get(i) == Some(&b']') && i + 1 == b.len()).then_some(out)
}

/// Counts the comma-separated JSON numbers of `inner` (the inside of one bin's array),
/// checking each: a plain decimal without sign or exponent and with at most 24 characters is
/// finite and ≥ 0 (and > 0 when it has a non-zero digit); any other token is parsed by serde
/// and checked. `None` if a token is not a number or not valid (β must be > 0 unless `alpha`).
fn scan_numbers(inner: &[u8], alpha: bool) -> Option<usize> {
    // Runs of `1,` (cells at a prior of 1), eight bytes at a time.
    const ONES: u64 = u64::from_le_bytes(*b"1,1,1,1,");
    let mut count = 0usize;
    let mut i = skip_ws(inner, 0);
    if i == inner.len() {
        return Some(0);
    }
    loop {
        while let Some(chunk) = inner.get(i..i + 9) {
            let word = u64::from_le_bytes(chunk[..8].try_into().unwrap_or_default());
            if word != ONES {
                break;
            }
            i += 8;
            count += 4;
        }
        let start = i;
        while i < inner.len() && !matches!(inner[i], b',') && !is_ws(inner[i]) {
            i += 1;
        }
        let tok = &inner[start..i];
        if !plain_number(tok, alpha) {
            let v: f64 = serde_json::from_slice(tok).ok()?;
            if !(v.is_finite() && if alpha { v >= 0.0 } else { v > 0.0 }) {
                return None;
            }
        }
        count += 1;
        i = skip_ws(inner, i);
        if i == inner.len() {
            return Some(count);
        }
        if inner[i] != b',' {
            return None;
        }
        i = skip_ws(inner, i + 1);
        if i == inner.len() {
            return None;
        }
    }
}

/// Whether `tok` is `0` or `[1-9][0-9]*`, optionally followed by `.[0-9]+`, at most 24
/// characters, and (for β, `alpha` false) not zero: such a number is finite, ≥ 0, and > 0 when
/// not zero.
fn plain_number(tok: &[u8], alpha: bool) -> bool {
    if tok.is_empty() || tok.len() > 24 {
        return false;
    }
    let (int, frac) = match tok.iter().position(|&c| c == b'.') {
        Some(p) => (&tok[..p], Some(&tok[p + 1..])),
        None => (tok, None),
    };
    let digits = |d: &[u8]| !d.is_empty() && d.iter().all(u8::is_ascii_digit);
    if !digits(int) || (int.len() > 1 && int[0] == b'0') {
        return false;
    }
    if frac.is_some_and(|f| !digits(f)) {
        return false;
    }
    alpha || tok.iter().any(|&c| (b'1'..=b'9').contains(&c))
}

/// Parses one top-level field, naming it in the error.
fn parse<'a, T: Deserialize<'a>>(
    raw: &'a str,
    key: &str,
    what: &str,
    err: &dyn Fn(&str, String) -> ModelFileError,
) -> Result<T, ModelFileError> {
    serde_json::from_str(raw).map_err(|e| err(key, format!("expected {what}: {e}")))
}

/// Parses and validates model file text; `file` is used in messages only.
///
/// # Errors
/// As [`read_model`].
pub fn parse_model(file: &Path, text: &str) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    crate::json::check_unique_keys(text).map_err(|reason| ModelFileError::Syntax {
        file: file.to_path_buf(),
        reason,
    })?;
    let top: BTreeMap<String, &RawValue> =
        serde_json::from_str(text).map_err(|e| ModelFileError::Syntax {
            file: file.to_path_buf(),
            reason: if e.is_data() {
                format!("expected a JSON object ({e})")
            } else {
                e.to_string()
            },
        })?;
    let top: BTreeMap<String, &str> = top.into_iter().map(|(k, v)| (k, v.get())).collect();
    build_model(file, &top, &|_| None)
}

/// The model from the top-level fields of its file (`top`: key → JSON text). When `keep`
/// names a bin (given the file's time bins), only that bin's α and β are converted and
/// checked by serde; the other bins' values must pass [`scan_bins`] (else `None` is returned
/// as a parse error would be, and the caller parses the whole file) and hold the prior.
fn build_model(
    file: &Path,
    top: &BTreeMap<String, &str>,
    keep: &dyn Fn(&TimeBins) -> Option<usize>,
) -> Result<(PeopleModel, ModelMeta), ModelFileError> {
    let field_err = |field: &str, reason: String| ModelFileError::Field {
        file: file.to_path_buf(),
        field: field.to_string(),
        reason,
    };
    // The schema first: another kind of file (a truth or plan JSON given as the model) is
    // named as such, not by the first of its keys a model lacks.
    let schema: Option<serde_json::Value> = top
        .get("schema")
        .map(|&raw| parse(raw, "schema", "a string", &field_err))
        .transpose()?;
    if let Some(s) = &schema
        && !s.as_str().is_some_and(is_model_schema)
    {
        return Err(ModelFileError::Schema {
            file: file.to_path_buf(),
            found: s.to_string(),
        });
    }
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
    let schema = schema.ok_or_else(|| field_err("schema", "missing".to_string()))?;
    let source: String = match top.get("source") {
        Some(&raw) => parse(raw, "source", "a string", &field_err)?,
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
    // `null` is infinity (every cell admitted), which JSON cannot write as a number.
    let max_variance: Option<f64> = parse(
        get("max_variance")?,
        "max_variance",
        "a number or null (infinity)",
        &field_err,
    )?;
    let max_variance = max_variance.unwrap_or(f64::INFINITY);
    let learning: Option<LearnParams> = match top.get("learning") {
        Some(&raw) => parse(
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
    let kept = keep(&bins).filter(|&b| b < bins.count());
    let mut arrays = Vec::with_capacity(2);
    for key in ["alpha", "beta"] {
        if let Some(b) = kept {
            let flat = scan_bins(get(key)?, key == "alpha", bins.count(), cells, b)
                .ok_or_else(|| field_err(key, "not in the fast path's form".to_string()))?;
            arrays.push(flat);
            continue;
        }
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
    let mut model = match kept {
        Some(b) => PeopleModel::from_one_bin(geometry, &params, b, alpha, beta),
        None => PeopleModel::from_parts(geometry, &params, alpha, beta),
    }
    .map_err(|e| field_err("alpha/beta", e.to_string()))?;
    if let Some(&raw) = top.get("found") {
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
