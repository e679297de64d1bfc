//! ROS `map_server` maps: a YAML file naming an image, read exactly as `nav2_map_server` does
//! (docs/formats.md §1).
//!
//! - `image` (path relative to the YAML file, or absolute), `resolution` (m/pixel), `origin`
//!   `[x, y, yaw]` (pose of the lower-left pixel), `negate` (0/1 or a boolean),
//!   `occupied_thresh`, `free_thresh`, and optional `mode` (`trinary`, `scale`, `raw`).
//! - Each pixel's shade is the mean of its colour channels in [0, 1] (in `trinary` mode an alpha
//!   channel is averaged in as well, as map_server does). Occupancy is `1 − shade`, or `shade`
//!   with `negate: 1`.
//! - `trinary`: occupied if occupancy > `occupied_thresh`, free if < `free_thresh`, unknown
//!   otherwise. `scale`: a transparent pixel is unknown; otherwise as trinary, but values in
//!   between are scaled to 0–100 as map_server does (0 reads as free, 100 as occupied, 1–99 as
//!   unknown for planning). `raw`: the value is
//!   `round(shade · 255)` when it lies in 0–100 (unknown otherwise), classified with the
//!   thresholds applied to value/100.
//! - The image's first row is the top of the map.

use std::path::{Path, PathBuf};

use person_search_core::grid::{
    GridGeometry, MAX_ORIGIN, MAX_RESOLUTION, MAX_YAW, MIN_RESOLUTION, Occupancy, OccupancyGrid,
};
use thiserror::Error;
use yaml_rust2::parser::{Event, MarkedEventReceiver, Parser};
use yaml_rust2::scanner::Marker;
use yaml_rust2::{Yaml, YamlLoader};

use crate::atomic::write_atomic;
use crate::image::{self, Image};

/// How pixel values become occupancy values (map_server's `mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MapMode {
    /// Free, occupied or unknown by the thresholds (the default).
    #[default]
    Trinary,
    /// As trinary, with values between the thresholds scaled to 0–100; transparency is unknown.
    Scale,
    /// The pixel value is the occupancy value.
    Raw,
}

/// The metadata of a map file.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MapMeta {
    /// The YAML file.
    pub yaml: PathBuf,
    /// The image file, resolved against the YAML file's folder.
    pub image: PathBuf,
    /// Metres per pixel.
    pub resolution: f64,
    /// Pose `[x, y, yaw]` of the lower-left pixel.
    pub origin: [f64; 3],
    /// Whether black means free.
    pub negate: bool,
    /// Occupancy above which a pixel is occupied.
    pub occupied_thresh: f64,
    /// Occupancy below which a pixel is free.
    pub free_thresh: f64,
    /// Pixel interpretation.
    pub mode: MapMode,
}

/// A loaded map: its metadata and the occupancy grid.
#[derive(Debug, Clone)]
pub struct LoadedMap {
    /// The YAML fields.
    pub meta: MapMeta,
    /// The grid (row 0 at the bottom).
    pub grid: OccupancyGrid,
}

/// Why a map could not be loaded. Every message names the file and, where there is one, the
/// field.
#[derive(Debug, Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("{file}: cannot read the file: {cause}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// The YAML text does not parse.
    #[error("{file}: not valid YAML: {reason}")]
    Syntax {
        /// The file.
        file: PathBuf,
        /// The parser's message.
        reason: String,
    },
    /// A required key is absent.
    #[error("{file}: missing key `{key}` (expected {expected})")]
    MissingKey {
        /// The file.
        file: PathBuf,
        /// The key.
        key: &'static str,
        /// What it should hold.
        expected: &'static str,
    },
    /// A key holds the wrong kind of value, or an invalid one.
    #[error("{file}: key `{key}` is invalid: expected {expected}, found {found}")]
    BadValue {
        /// The file.
        file: PathBuf,
        /// The key.
        key: &'static str,
        /// What it should hold.
        expected: String,
        /// What it holds.
        found: String,
    },
    /// The image is missing, unreadable or malformed.
    #[error("{file}: image {image}: {reason}")]
    Image {
        /// The YAML file.
        file: PathBuf,
        /// The image file.
        image: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

fn describe(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) => format!("the number {s}"),
        Yaml::Integer(i) => format!("the number {i}"),
        Yaml::String(s) if s.chars().count() > 60 => {
            let head: String = s.chars().take(60).collect();
            format!("the text {head:?}… ({} characters)", s.chars().count())
        }
        Yaml::String(s) => format!("the text {s:?}"),
        Yaml::Boolean(b) => format!("the boolean {b}"),
        Yaml::Array(a) => format!("a list of {} items", a.len()),
        Yaml::Hash(_) => "a mapping".into(),
        Yaml::Null => "nothing (null)".into(),
        Yaml::Alias(_) | Yaml::BadValue => "an unreadable value".into(),
    }
}

fn number(y: &Yaml) -> Option<f64> {
    match y {
        Yaml::Real(_) => y.as_f64(),
        Yaml::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

struct Fields<'a> {
    file: &'a Path,
    doc: &'a Yaml,
}

impl Fields<'_> {
    fn get(&self, key: &'static str, expected: &'static str) -> Result<&Yaml, MapError> {
        match &self.doc[key] {
            Yaml::BadValue => Err(MapError::MissingKey {
                file: self.file.to_path_buf(),
                key,
                expected,
            }),
            y => Ok(y),
        }
    }

    fn bad(&self, key: &'static str, expected: impl Into<String>, found: String) -> MapError {
        MapError::BadValue {
            file: self.file.to_path_buf(),
            key,
            expected: expected.into(),
            found,
        }
    }

    fn number(&self, key: &'static str, expected: &'static str) -> Result<f64, MapError> {
        let y = self.get(key, expected)?;
        match number(y) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(key, expected, describe(y))),
        }
    }
}

/// Loads a map_server YAML file and its image.
///
/// # Errors
/// [`MapError`] naming the file and field for every malformed input.
pub fn load_map(yaml_path: &Path) -> Result<LoadedMap, MapError> {
    let meta = read_meta(yaml_path)?;
    let bytes =
        crate::input::read_limited(&meta.image, crate::input::InputKind::Image).map_err(|e| {
            MapError::Image {
                file: yaml_path.to_path_buf(),
                image: meta.image.clone(),
                reason: format!("cannot read the file: {e}"),
            }
        })?;
    let img = image::decode(&bytes).map_err(|reason| MapError::Image {
        file: yaml_path.to_path_buf(),
        image: meta.image.clone(),
        reason,
    })?;
    let grid = grid_from_image(&meta, &img).map_err(|reason| MapError::Image {
        file: yaml_path.to_path_buf(),
        image: meta.image.clone(),
        reason,
    })?;
    Ok(LoadedMap { meta, grid })
}

/// Records the first YAML anchor (`&a`) or alias (`*a`) of a document, with its line.
#[derive(Default)]
struct FirstAnchor(Option<(&'static str, usize)>);

impl MarkedEventReceiver for FirstAnchor {
    fn on_event(&mut self, ev: Event, mark: Marker) {
        if self.0.is_some() {
            return;
        }
        let what = match ev {
            Event::Alias(_) => "an alias",
            Event::Scalar(_, _, id, _)
            | Event::SequenceStart(id, _)
            | Event::MappingStart(id, _)
                if id != 0 =>
            {
                "an anchor"
            }
            _ => return,
        };
        self.0 = Some((what, mark.line()));
    }
}

/// Refuses YAML anchors and aliases: a `map_server` YAML never needs them, and aliases let a
/// small file expand into a huge document ("billion laughs"). Syntax errors are left to the
/// loader, which reports them.
fn refuse_anchors(yaml_path: &Path, text: &str) -> Result<(), MapError> {
    let mut first = FirstAnchor::default();
    let _ = Parser::new_from_str(text).load(&mut first, true);
    match first.0 {
        Some((what, line)) => Err(MapError::Syntax {
            file: yaml_path.to_path_buf(),
            reason: format!(
                "line {line}: {what}; YAML anchors (&) and aliases (*) are not accepted in a map \
                 file"
            ),
        }),
        None => Ok(()),
    }
}

/// What `resolution` must be, for messages.
fn resolution_range() -> String {
    format!("metres per pixel in [{MIN_RESOLUTION:?}, {MAX_RESOLUTION:?}]")
}

/// Reads and validates the YAML fields of a map file (without loading the image).
///
/// # Errors
/// [`MapError`] for a missing, ill-typed or invalid key.
pub fn read_meta(yaml_path: &Path) -> Result<MapMeta, MapError> {
    let text = crate::input::read_text_limited(yaml_path, crate::input::InputKind::MapYaml)
        .map_err(|cause| MapError::Io {
            file: yaml_path.to_path_buf(),
            cause,
        })?;
    // A UTF-8 byte-order mark (some Windows editors write one) is not part of the text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    refuse_anchors(yaml_path, text)?;
    let docs = YamlLoader::load_from_str(text).map_err(|e| MapError::Syntax {
        file: yaml_path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let Some(doc) = docs.first() else {
        return Err(MapError::Syntax {
            file: yaml_path.to_path_buf(),
            reason: "the file holds no YAML document".into(),
        });
    };
    if !matches!(doc, Yaml::Hash(_)) {
        return Err(MapError::Syntax {
            file: yaml_path.to_path_buf(),
            reason: format!("expected a mapping of keys, found {}", describe(doc)),
        });
    }
    let f = Fields {
        file: yaml_path,
        doc,
    };

    let image_rel = match f.get("image", "the image file name")? {
        Yaml::String(s) if !s.trim().is_empty() => s.clone(),
        y => return Err(f.bad("image", "the image file name (text)", describe(y))),
    };
    let image = {
        let p = Path::new(&image_rel);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            yaml_path.parent().unwrap_or_else(|| Path::new(".")).join(p)
        }
    };

    let resolution = match number(f.get("resolution", "metres per pixel")?) {
        Some(v) if (MIN_RESOLUTION..=MAX_RESOLUTION).contains(&v) => v,
        Some(v) => return Err(f.bad("resolution", resolution_range(), format!("{v:?}"))),
        None => {
            let y = f.get("resolution", "metres per pixel")?;
            return Err(f.bad("resolution", resolution_range(), describe(y)));
        }
    };

    let origin_y = f.get("origin", "a list [x, y, yaw]")?;
    let origin = match origin_y {
        Yaml::Array(items) if items.len() == 3 => {
            let mut o = [0.0; 3];
            for (k, item) in items.iter().enumerate() {
                o[k] = number(item).filter(|v| v.is_finite()).ok_or_else(|| {
                    f.bad(
                        "origin",
                        "a list of three numbers [x, y, yaw]",
                        format!("{} at position {}", describe(item), k + 1),
                    )
                })?;
            }
            if !(o[0].abs() <= MAX_ORIGIN && o[1].abs() <= MAX_ORIGIN && o[2].abs() <= MAX_YAW) {
                return Err(f.bad(
                    "origin",
                    format!(
                        "[x, y, yaw] with |x|, |y| <= {MAX_ORIGIN:?} m and |yaw| <= {MAX_YAW:?} rad"
                    ),
                    format!("{o:?}"),
                ));
            }
            o
        }
        y => {
            return Err(f.bad("origin", "a list of three numbers [x, y, yaw]", describe(y)));
        }
    };

    let negate = match f.get("negate", "0 or 1")? {
        Yaml::Integer(0) => false,
        Yaml::Integer(1) => true,
        Yaml::Boolean(b) => *b,
        y => return Err(f.bad("negate", "0 or 1 (or a boolean)", describe(y))),
    };

    let occupied_thresh = f.number("occupied_thresh", "a number in [0, 1]")?;
    let free_thresh = f.number("free_thresh", "a number in [0, 1]")?;
    for (key, v) in [
        ("occupied_thresh", occupied_thresh),
        ("free_thresh", free_thresh),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return Err(f.bad(key, "a number in [0, 1]", format!("{v}")));
        }
    }
    if free_thresh >= occupied_thresh {
        return Err(f.bad(
            "free_thresh",
            format!("a value below occupied_thresh ({occupied_thresh})"),
            format!("{free_thresh}"),
        ));
    }

    let mode = match &doc["mode"] {
        Yaml::BadValue | Yaml::Null => MapMode::Trinary,
        Yaml::String(s) => match s.as_str() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            other => {
                return Err(f.bad("mode", "one of trinary, scale, raw", format!("{other:?}")));
            }
        },
        y => return Err(f.bad("mode", "one of trinary, scale, raw", describe(y))),
    };

    Ok(MapMeta {
        yaml: yaml_path.to_path_buf(),
        image,
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// Builds the occupancy grid from the decoded image, exactly as map_server does.
///
/// # Errors
/// A reason when the image does not fit the metadata.
pub fn grid_from_image(meta: &MapMeta, img: &Image) -> Result<OccupancyGrid, String> {
    let geometry = GridGeometry::new(img.width, img.height, meta.resolution, meta.origin)
        .map_err(|e| e.to_string())?;
    let n = img.width * img.height;
    let stride = img.stride();
    let max = f64::from(img.max_value);
    let mut cells = vec![Occupancy::Unknown; n];
    let mut values = vec![-1i8; n];
    // What one pixel (its samples) means.
    let classify = |px: &[u8]| -> (Occupancy, i8) {
        let colour = &px[..img.colour_channels];
        let alpha = img.has_alpha.then(|| px[img.colour_channels]);
        let mut sum: f64 = colour.iter().map(|&c| f64::from(c)).sum();
        let mut count = colour.len() as f64;
        if meta.mode == MapMode::Trinary
            && let Some(a) = alpha
        {
            sum += f64::from(a);
            count += 1.0;
        }
        let shade = sum / count / max;
        let occ = if meta.negate { shade } else { 1.0 - shade };
        match meta.mode {
            MapMode::Trinary => threshold(meta, occ),
            MapMode::Scale => {
                if alpha.is_some_and(|a| a != 255) {
                    (Occupancy::Unknown, -1)
                } else if occ > meta.occupied_thresh {
                    (Occupancy::Occupied, 100)
                } else if occ < meta.free_thresh {
                    (Occupancy::Free, 0)
                } else {
                    let v = ((occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh)
                        * 100.0)
                        .round_ties_even();
                    // The value is what map_server publishes; 0 and 100 read as free and
                    // occupied, anything in between is neither.
                    let cell = match v as i8 {
                        0 => Occupancy::Free,
                        100 => Occupancy::Occupied,
                        _ => Occupancy::Unknown,
                    };
                    (cell, v as i8)
                }
            }
            MapMode::Raw => {
                let v = (shade * 255.0).round();
                if (0.0..=100.0).contains(&v) {
                    let (cell, _) = threshold(meta, v / 100.0);
                    (cell, v as i8)
                } else {
                    (Occupancy::Unknown, -1)
                }
            }
        }
    };
    // A grey image without alpha (every map_server PGM) has at most 256 distinct pixels: each
    // is classified once, by the same function.
    let table: Option<Vec<(Occupancy, i8)>> =
        (stride == 1).then(|| (0..=255u8).map(|v| classify(&[v])).collect());
    for row in 0..img.height {
        // Image row 0 is the top; grid row 0 is the bottom.
        let j = img.height - 1 - row;
        let line = &img.samples[row * img.width * stride..][..img.width * stride];
        let (cells_row, values_row) = (
            &mut cells[geometry.index(0, j)..][..img.width],
            &mut values[geometry.index(0, j)..][..img.width],
        );
        match &table {
            Some(t) => {
                for ((c, v), &px) in cells_row.iter_mut().zip(values_row.iter_mut()).zip(line) {
                    (*c, *v) = t[usize::from(px)];
                }
            }
            None => {
                for ((c, v), px) in cells_row
                    .iter_mut()
                    .zip(values_row.iter_mut())
                    .zip(line.chunks_exact(stride))
                {
                    (*c, *v) = classify(px);
                }
            }
        }
    }
    OccupancyGrid::from_parts(geometry, cells, values).map_err(|e| e.to_string())
}

fn threshold(meta: &MapMeta, occ: f64) -> (Occupancy, i8) {
    if occ > meta.occupied_thresh {
        (Occupancy::Occupied, 100)
    } else if occ < meta.free_thresh {
        (Occupancy::Free, 0)
    } else {
        (Occupancy::Unknown, -1)
    }
}

/// Writes a grid as map_server files `<dir>/<stem>.yaml` and `<dir>/<stem>.pgm` (trinary, as
/// map_saver does: 0 occupied, 254 free, 205 unknown; thresholds 0.65 / 0.196). Both files are
/// written atomically.
///
/// # Errors
/// Any I/O error, with the file name.
pub fn write_map(dir: &Path, stem: &str, grid: &OccupancyGrid) -> std::io::Result<PathBuf> {
    let yaml_path = dir.join(format!("{stem}.yaml"));
    write_map_yaml(&yaml_path, grid)?;
    Ok(yaml_path)
}

/// Writes a grid as the map_server YAML file `yaml_path` with its image beside it: the same
/// file name with the extension `.pgm` (trinary, as [`write_map`]). The image is written first,
/// so a YAML file never names a missing image; both are written atomically.
///
/// # Errors
/// Any I/O error, with the file name; `InvalidInput` when `yaml_path` has no file name.
pub fn write_map_yaml(yaml_path: &Path, grid: &OccupancyGrid) -> std::io::Result<()> {
    let Some(stem) = yaml_path.file_stem().filter(|s| !s.is_empty()) else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{}: not a file name", yaml_path.display()),
        ));
    };
    let g = grid.geometry();
    let (w, h) = (g.width(), g.height());
    let grey = grid.image_pixels(|c| match c {
        Occupancy::Free => 254,
        Occupancy::Occupied => 0,
        Occupancy::Unknown => 205,
    });
    let pgm_path = yaml_path.with_file_name(format!("{}.pgm", stem.to_string_lossy()));
    let pgm_name = pgm_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_atomic(&pgm_path, &image::encode_pgm(w, h, &grey))?;
    let [ox, oy, yaw] = g.origin();
    let yaml = format!(
        "image: {pgm_name}\nmode: trinary\nresolution: {}\norigin: [{ox}, {oy}, {yaw}]\nnegate: 0\n\
         occupied_thresh: 0.65\nfree_thresh: 0.196\n",
        g.resolution()
    );
    write_atomic(yaml_path, yaml.as_bytes())
}
