//! The people occurrence model (docs/design.md §5, paper §III-B): a grid of piecewise-homogeneous Poisson
//! rates, one Gamma(α, β) posterior per (cell, time bin).
//!
//! - **Cells.** A regular grid of square cells of [`ModelParams::cell_size`] metres. Built over a
//!   map with [`PeopleModel::over_map`], the grid shares the map's origin pose (yaw included), so
//!   model cells are aligned with the map frame and model cell `(0, 0)` starts at the map's
//!   lower-left corner.
//! - **Time bins.** [`TimeBins`]: `bin_length` seconds within a `period`;
//!   τ(t) = ⌊(t mod period) / bin_length⌋ with the Euclidean remainder, so negative times and
//!   times past midnight wrap correctly.
//! - **Posterior.** Each (cell, τ) holds Gamma(α, β), prior α0 = β0 = 1. The mean rate is
//!   λ = α/β events per second, the variance α/β², and β − β0 is the number of seconds the cell
//!   was observed in that bin. A cell whose variance exceeds [`ModelParams::max_variance`] counts
//!   as *unobserved*: its admissible rate is 0 and the planner never samples it.
//! - **Queries.** [`PeopleModel::rate`], [`PeopleModel::is_observed`],
//!   [`PeopleModel::admissible_rate_at`], and for the planner's inner loop a [`RateField`]: one
//!   bin's admissible rates with row prefix sums, so that the sum over the cells whose centre lies
//!   within `r` of a point costs O(rows of the disc).
//! - **Learning** from robot logs or fixed sensors: [`learn_from_robot`], [`learn_static`], with
//!   the track filtering and segmentation of [`track_events`].
//!
//! ```
//! use person_search_core::grid::{GridGeometry, Point};
//! use person_search_core::model::{ModelParams, PeopleModel};
//!
//! let geometry = GridGeometry::new(10, 5, 1.0, [0.0, 0.0, 0.0])?;
//! let mut model = PeopleModel::new(geometry, &ModelParams::default())?;
//! // Cell (2, 1) was watched for 10 minutes at 12:xx and 30 people appeared.
//! let cell = geometry.index(2, 1);
//! let bin = model.bins().bin_of(12.5 * 3600.0);
//! model.observe(cell, bin, 600.0, 30.0);
//! assert!((model.rate(cell, bin) - 31.0 / 601.0).abs() < 1e-15);
//! assert!(model.is_observed(cell, bin));
//! // A cell never watched keeps the prior and counts as unobserved.
//! assert!(!model.is_observed(0, bin));
//! let field = model.rate_field(bin);
//! assert!(field.disc_sum(Point::new(2.5, 1.5), 0.5) > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod field;
pub mod found;
mod found_learn;
mod learn;
mod learn_input;
mod local_time;
mod tracks;

pub use field::{RateField, for_each_disc_row};
pub use found::{FoundField, FoundLayer, FoundParams};
pub use found_learn::{
    FoundStats, REVISIT_LAGS, RevisitRatio, RevisitStats, learn_found_from_robot,
    learn_found_static,
};
pub use learn::{LearnStats, free_cells, grid_over_tracks, learn_from_robot, learn_static};
pub use learn_input::{LearnError, LearnParams, Pose, TrackPoint};
pub use local_time::{LocalClock, LocalLogs, LocalTimeError};
pub use tracks::{TrackEvent, TrackStats, track_events};

use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use thiserror::Error;

use crate::grid::{GridError, GridGeometry, OccupancyGrid, Point};

/// The default [`ModelParams::max_variance`]: 1/60² s⁻² ≈ 2.8·10⁻⁴.
///
/// Why: a cell that has seen no event keeps α = α0 = 1, so its variance is 1/β² with β = 1 + the
/// seconds it was observed. The threshold 1/60² therefore admits such a cell after about one
/// minute (59 s) of observation, the shortest watch after which "nobody came" says something. A
/// busy cell needs longer: with α ≈ λ·s and β ≈ s the variance is ≈ λ/s, so a cell with rate λ
/// needs s ≥ λ·3600 seconds (for example 6 minutes at one person every 10 s). That is the
/// paper's intent ("cells with high variance are ignored", §V-B): a rate is used only once its
/// standard deviation is small.
pub const DEFAULT_MAX_VARIANCE: f64 = 1.0 / 3600.0;

/// Parameters of the model's shape, prior and admissibility (plain data; `Default` gives the
/// paper's values, docs/design.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelParams {
    /// Side of a model cell in metres (default: 1.0).
    pub cell_size: f64,
    /// Length of a time bin in seconds (default: 3600, one hour).
    pub bin_length: f64,
    /// Period of the time bins in seconds (default: 86 400, one day, so bins are hours of the
    /// day).
    pub period: f64,
    /// Prior shape α0 (default: 1).
    pub alpha0: f64,
    /// Prior rate β0 in seconds (default: 1).
    pub beta0: f64,
    /// A (cell, bin) whose posterior variance α/β² exceeds this (in s⁻²) is unobserved
    /// (default: [`DEFAULT_MAX_VARIANCE`] = 1/60², about one minute of observation).
    pub max_variance: f64,
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            cell_size: 1.0,
            bin_length: 3600.0,
            period: 86_400.0,
            alpha0: 1.0,
            beta0: 1.0,
            max_variance: DEFAULT_MAX_VARIANCE,
        }
    }
}

impl ModelParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::BadParam`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ModelError::BadParam {
                    name,
                    value: v,
                    expected: "a positive finite number",
                })
            }
        };
        positive("cell_size", self.cell_size)?;
        positive("alpha0", self.alpha0)?;
        positive("beta0", self.beta0)?;
        if self.max_variance.is_nan() || self.max_variance <= 0.0 {
            return Err(ModelError::BadParam {
                name: "max_variance",
                value: self.max_variance,
                expected: "a number > 0 (infinity admits every cell)",
            });
        }
        TimeBins::new(self.bin_length, self.period)?;
        Ok(())
    }

    /// The time bins these parameters describe.
    ///
    /// # Errors
    /// As [`TimeBins::new`].
    pub fn bins(&self) -> Result<TimeBins, ModelError> {
        TimeBins::new(self.bin_length, self.period)
    }
}

/// Errors building or querying a model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    /// A parameter is out of range.
    #[error("parameter {name} = {value:?} is invalid (expected {expected})")]
    BadParam {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The grid could not be built.
    #[error("model grid: {0}")]
    Grid(#[from] GridError),
    /// The geometry's cell size differs from the parameters'.
    #[error("the grid's cell size {grid} m differs from the parameter cell_size {params} m")]
    CellSizeMismatch {
        /// Resolution of the geometry.
        grid: f64,
        /// `cell_size` of the parameters.
        params: f64,
    },
    /// α or β arrays of the wrong length.
    #[error("{what} has {got} values, expected {expected} (cells × bins)")]
    WrongLength {
        /// Which array.
        what: &'static str,
        /// Its length.
        got: usize,
        /// cells × bins.
        expected: usize,
    },
    /// The grid and bins are over the size budget [`MAX_MODEL_VALUES`].
    #[error(
        "a grid of {width} x {height} cells with {bins} time bins has {values} cell-bin values \
         (expected at most {MAX_MODEL_VALUES} = 2^24: use larger cells or longer bins)"
    )]
    TooLarge {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Time bins.
        bins: usize,
        /// cells × bins (saturating).
        values: u128,
    },
    /// The grid and bins are over the found layer's budget [`MAX_FOUND_VALUES`].
    #[error(
        "a grid of {width} x {height} cells with {bins} time bins has {values} cell-bin values \
         (expected at most {MAX_FOUND_VALUES} = 2^20 with a found-person layer: use larger \
         cells, longer bins or no found layer)"
    )]
    TooLargeFound {
        /// Cells along x.
        width: usize,
        /// Cells along y.
        height: usize,
        /// Time bins.
        bins: usize,
        /// cells × bins (saturating).
        values: u128,
    },
    /// An α or β value is invalid.
    #[error("{what} of cell {cell} in bin {bin} is {value} (expected {expected})")]
    BadValue {
        /// Which array.
        what: &'static str,
        /// Flat cell index.
        cell: usize,
        /// Time bin.
        bin: usize,
        /// The value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
}

/// Time bins of `bin_length` seconds within a `period`: τ(t) = ⌊(t mod period) / bin_length⌋.
///
/// When the period is not a whole number of bins the last bin is shorter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeBins {
    bin_length: f64,
    period: f64,
    count: usize,
}

/// The most time bins a model may have.
pub const MAX_BINS: usize = 1 << 20;

/// The most cell-bin values (cells × bins) a model may have: 2^24, so α and β take at most
/// 256 MiB, whatever a flag or a file asks for.
pub const MAX_MODEL_VALUES: usize = 1 << 24;

/// The most cell-bin values a model with a found-person layer may have: 2^20. The layer
/// keeps 19 counts and, once localized, 18 local prior means per cell and bin (296 bytes:
/// 296 MiB at the budget); while learning, the learner also keeps the layers of the log's two
/// halves, three times that, and 192 bytes per cell for the search passes: about 1.1 GiB
/// in all, under a 2 GiB memory limit. A 1 m grid with 24 hourly bins fits 43,000 m² of floor.
pub const MAX_FOUND_VALUES: usize = 1 << 20;

/// Cells × bins of a `width` × `height` grid with `bins` bins, when over `limit`.
fn over_budget(width: usize, height: usize, bins: usize, limit: usize) -> Option<u128> {
    let values = width as u128 * height as u128 * bins as u128;
    (values > limit as u128).then_some(values)
}

/// Checks cells × bins against [`MAX_FOUND_VALUES`] before a found-person layer is learned or
/// read.
///
/// # Errors
/// [`ModelError::TooLargeFound`].
pub fn check_found_size(width: usize, height: usize, bins: usize) -> Result<(), ModelError> {
    match over_budget(width, height, bins, MAX_FOUND_VALUES) {
        Some(values) => Err(ModelError::TooLargeFound {
            width,
            height,
            bins,
            values,
        }),
        None => Ok(()),
    }
}

/// Checks cells × bins against [`MAX_MODEL_VALUES`] before anything is allocated.
///
/// # Errors
/// [`ModelError::TooLarge`].
pub fn check_model_size(width: usize, height: usize, bins: usize) -> Result<(), ModelError> {
    match over_budget(width, height, bins, MAX_MODEL_VALUES) {
        Some(values) => Err(ModelError::TooLarge {
            width,
            height,
            bins,
            values,
        }),
        None => Ok(()),
    }
}

impl TimeBins {
    /// Bins of `bin_length` seconds within `period` seconds.
    ///
    /// # Errors
    /// If either is not positive and finite, the bin is longer than the period, or there would
    /// be more than [`MAX_BINS`] bins.
    pub fn new(bin_length: f64, period: f64) -> Result<Self, ModelError> {
        for (name, v) in [("bin_length", bin_length), ("period", period)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ModelError::BadParam {
                    name,
                    value: v,
                    expected: "a positive finite number of seconds",
                });
            }
        }
        if bin_length > period * (1.0 + 1e-12) {
            return Err(ModelError::BadParam {
                name: "bin_length",
                value: bin_length,
                expected: "at most the period",
            });
        }
        let q = period / bin_length;
        if q > MAX_BINS as f64 {
            return Err(ModelError::BadParam {
                name: "bin_length",
                value: bin_length,
                expected: "at most 2^20 bins per period",
            });
        }
        let n = q.round();
        let count = if (q - n).abs() <= 1e-9 * q {
            n
        } else {
            q.ceil()
        };
        Ok(Self {
            bin_length,
            period,
            count: (count as usize).max(1),
        })
    }

    /// Length of a bin in seconds.
    pub fn bin_length(&self) -> f64 {
        self.bin_length
    }

    /// The period in seconds.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Number of bins.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The bin of time `t` (seconds): ⌊(t mod period) / bin_length⌋, with the Euclidean
    /// remainder (t = −1 s lies in the last bin of the previous period). A non-finite `t` gives
    /// bin 0.
    pub fn bin_of(&self, t: f64) -> usize {
        let s = t.rem_euclid(self.period);
        let k = (s / self.bin_length).floor();
        if k.is_nan() || k < 0.0 {
            0
        } else {
            (k as usize).min(self.count - 1)
        }
    }

    /// Start of bin `k` within the period, in seconds.
    pub fn bin_start(&self, k: usize) -> f64 {
        k as f64 * self.bin_length
    }

    /// End of bin `k` within the period, in seconds (the period for the last bin).
    pub fn bin_end(&self, k: usize) -> f64 {
        ((k + 1) as f64 * self.bin_length).min(self.period)
    }

    /// The first bin boundary strictly after `t` (absolute seconds): the end of `t`'s bin, or,
    /// when rounding puts that end at or before `t` (a bin length that is not a whole number of
    /// seconds), the end of a later bin. `t.next_up()` when no boundary is representable after a
    /// huge `t`; infinity for a non-finite `t`.
    pub fn next_boundary(&self, t: f64) -> f64 {
        if !t.is_finite() {
            return f64::INFINITY;
        }
        let mut day = (t / self.period).floor();
        let mut k = self.bin_of(t);
        for _ in 0..=self.count + 1 {
            let end = day * self.period + self.bin_end(k);
            if end > t {
                return end;
            }
            k += 1;
            if k == self.count {
                k = 0;
                day += 1.0;
            }
        }
        t.next_up()
    }
}

/// One (cell, bin) posterior and what follows from it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Posterior {
    /// Shape α.
    pub alpha: f64,
    /// Rate β (seconds).
    pub beta: f64,
    /// Mean rate α/β, events per second.
    pub rate: f64,
    /// Variance α/β², s⁻².
    pub variance: f64,
    /// Seconds of observation, β − β0.
    pub observed_seconds: f64,
    /// Whether the variance is at most `max_variance`.
    pub observed: bool,
}

/// The parameters' time bins, once the parameters, the cell size and the model size are checked.
fn checked_bins(geometry: &GridGeometry, params: &ModelParams) -> Result<TimeBins, ModelError> {
    params.validate()?;
    check_cell_size(geometry, params)?;
    let bins = params.bins()?;
    check_model_size(geometry.width(), geometry.height(), bins.count())?;
    Ok(bins)
}

/// Checks that α and β hold `n` values each.
fn check_lengths(alpha: &[f64], beta: &[f64], n: usize) -> Result<(), ModelError> {
    for (what, v) in [("alpha", alpha), ("beta", beta)] {
        if v.len() != n {
            return Err(ModelError::WrongLength {
                what,
                got: v.len(),
                expected: n,
            });
        }
    }
    Ok(())
}

/// Checks α ≥ 0 and β > 0, both finite, for bin-major values starting at bin `first_bin`.
fn check_values(
    alpha: &[f64],
    beta: &[f64],
    cells: usize,
    first_bin: usize,
) -> Result<(), ModelError> {
    for (k, (&a, &b)) in alpha.iter().zip(beta).enumerate() {
        let (bin, cell) = (first_bin + k / cells, k % cells);
        if !(a.is_finite() && a >= 0.0) {
            return Err(ModelError::BadValue {
                what: "alpha",
                cell,
                bin,
                value: a,
                expected: "a finite number >= 0",
            });
        }
        if !(b.is_finite() && b > 0.0) {
            return Err(ModelError::BadValue {
                what: "beta",
                cell,
                bin,
                value: b,
                expected: "a finite number > 0",
            });
        }
    }
    Ok(())
}

/// The people occurrence model: a Gamma(α, β) posterior per (cell, time bin).
///
/// α and β are stored bin-major: the values of bin `k` are the contiguous slice
/// `k·cells .. (k+1)·cells`, cells flat as in [`GridGeometry`] (`j·width + i`). A model read for
/// one bin ([`PeopleModel::from_one_bin`]) stores only that bin and one bin of prior values,
/// which every other bin reads; it behaves exactly as the full model with every other bin at the
/// prior (equality included), and becomes full on the first [`PeopleModel::observe`].
#[derive(Debug, Clone)]
pub struct PeopleModel {
    geometry: GridGeometry,
    bins: TimeBins,
    params: ModelParams,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    /// `Some(k)`: only bin `k` is stored (`alpha[..cells]`), followed by the prior
    /// (`alpha[cells..]`) that every other bin reads.
    kept: Option<usize>,
    /// The found-person layer, when learned.
    found: Option<FoundLayer>,
}

impl PartialEq for PeopleModel {
    fn eq(&self, other: &Self) -> bool {
        self.geometry == other.geometry
            && self.bins == other.bins
            && self.params == other.params
            && self.found == other.found
            && if self.kept.is_none() && other.kept.is_none() {
                self.alpha == other.alpha && self.beta == other.beta
            } else {
                self.alpha_values() == other.alpha_values()
                    && self.beta_values() == other.beta_values()
            }
    }
}

impl PeopleModel {
    /// A model at the prior over `geometry` (whose resolution must be `params.cell_size`).
    ///
    /// # Errors
    /// Invalid parameters, or a cell size that differs from the geometry's resolution.
    pub fn new(geometry: GridGeometry, params: &ModelParams) -> Result<Self, ModelError> {
        let bins = checked_bins(&geometry, params)?;
        let n = geometry.len() * bins.count();
        Ok(Self {
            geometry,
            bins,
            params: *params,
            alpha: vec![params.alpha0; n],
            beta: vec![params.beta0; n],
            kept: None,
            found: None,
        })
    }

    /// The geometry of a model over a map: the map's origin pose (yaw included), cells of
    /// `cell_size`, as many as cover the map (the last row and column may reach past the map's
    /// edge by less than one cell).
    ///
    /// # Errors
    /// A cell size that is not positive, or a grid that would be too large.
    pub fn geometry_over(map: &GridGeometry, cell_size: f64) -> Result<GridGeometry, ModelError> {
        if !(cell_size.is_finite() && cell_size > 0.0) {
            return Err(ModelError::BadParam {
                name: "cell_size",
                value: cell_size,
                expected: "a positive finite number",
            });
        }
        let cells = |m: f64| ((m / cell_size) - 1e-9).ceil().max(1.0);
        let (w, h) = (cells(map.width_m()), cells(map.height_m()));
        let max = crate::grid::MAX_GRID_SIDE as f64;
        if w > max || h > max {
            return Err(ModelError::Grid(GridError::BadSize {
                width: w.min(usize::MAX as f64) as usize,
                height: h.min(usize::MAX as f64) as usize,
                max: crate::grid::MAX_GRID_SIDE,
            }));
        }
        Ok(GridGeometry::new(
            w as usize,
            h as usize,
            cell_size,
            map.origin(),
        )?)
    }

    /// A model at the prior over the bounds of `map` (see [`PeopleModel::geometry_over`]).
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn over_map(map: &OccupancyGrid, params: &ModelParams) -> Result<Self, ModelError> {
        params.validate()?;
        Self::new(
            Self::geometry_over(map.geometry(), params.cell_size)?,
            params,
        )
    }

    /// A model from stored α and β (bin-major, `cells × bins` each), validated: α finite and
    /// ≥ 0, β finite and > 0.
    ///
    /// # Errors
    /// Invalid parameters, arrays of the wrong length, or an invalid value (the first one,
    /// naming the array, cell and bin).
    pub fn from_parts(
        geometry: GridGeometry,
        params: &ModelParams,
        alpha: Vec<f64>,
        beta: Vec<f64>,
    ) -> Result<Self, ModelError> {
        let bins = checked_bins(&geometry, params)?;
        let cells = geometry.len();
        let n = cells * bins.count();
        check_lengths(&alpha, &beta, n)?;
        check_values(&alpha, &beta, cells, 0)?;
        Ok(Self {
            geometry,
            bins,
            params: *params,
            alpha,
            beta,
            kept: None,
            found: None,
        })
    }

    /// A model from the α and β of one bin `bin` (flat cell order); every other bin at the prior
    /// (`params.alpha0`, `params.beta0`). Equal to [`Self::from_parts`] with the prior filled in,
    /// in a fraction of the memory.
    ///
    /// # Errors
    /// As [`Self::from_parts`]; also a `bin` beyond the parameters' bins.
    pub fn from_one_bin(
        geometry: GridGeometry,
        params: &ModelParams,
        bin: usize,
        mut alpha: Vec<f64>,
        mut beta: Vec<f64>,
    ) -> Result<Self, ModelError> {
        let bins = checked_bins(&geometry, params)?;
        let cells = geometry.len();
        if bin >= bins.count() {
            return Err(ModelError::WrongLength {
                what: "bins",
                got: bin + 1,
                expected: bins.count(),
            });
        }
        check_lengths(&alpha, &beta, cells)?;
        check_values(&alpha, &beta, cells, bin)?;
        alpha.resize(2 * cells, params.alpha0);
        beta.resize(2 * cells, params.beta0);
        Ok(Self {
            geometry,
            bins,
            params: *params,
            alpha,
            beta,
            kept: Some(bin),
            found: None,
        })
    }

    /// Stores every bin (a one-bin model before its first update).
    fn expand(&mut self) {
        if self.kept.is_some() {
            self.alpha = self.alpha_values().into_owned();
            self.beta = self.beta_values().into_owned();
            self.kept = None;
        }
    }

    /// The found-person layer, when the model has one.
    pub fn found(&self) -> Option<&FoundLayer> {
        self.found.as_ref()
    }

    /// Sets the found-person layer.
    ///
    /// # Errors
    /// [`ModelError::WrongLength`] when the layer's cells or bins differ from the model's.
    pub fn set_found(&mut self, layer: FoundLayer) -> Result<(), ModelError> {
        if layer.cells() != self.geometry.len() {
            return Err(ModelError::WrongLength {
                what: "found (cells)",
                got: layer.cells(),
                expected: self.geometry.len(),
            });
        }
        found::check_bins(&layer, &self.bins)?;
        let mut layer = layer;
        layer.localize(&self.geometry);
        self.found = Some(layer);
        Ok(())
    }

    /// Removes the found-person layer.
    pub fn clear_found(&mut self) {
        self.found = None;
    }

    /// One bin of the found layer for the planner, when the model has one.
    ///
    /// # Panics
    /// If `bin` is out of range.
    pub fn found_field(&self, bin: usize) -> Option<FoundField> {
        self.found.as_ref().map(|l| l.field(self.geometry, bin))
    }

    /// The grid of model cells.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// The time bins.
    pub fn bins(&self) -> &TimeBins {
        &self.bins
    }

    /// The parameters.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.geometry.len()
    }

    /// The flat index of the cell containing a world point, or `None` outside the grid.
    pub fn cell_at(&self, p: Point) -> Option<usize> {
        self.geometry.index_of(p)
    }

    /// The time bin of `t` seconds (see [`TimeBins::bin_of`]).
    pub fn bin_of(&self, t: f64) -> usize {
        self.bins.bin_of(t)
    }

    fn at(&self, cell: usize, bin: usize) -> usize {
        assert!(
            cell < self.geometry.len() && bin < self.bins.count(),
            "cell {cell} / bin {bin} out of range ({} cells, {} bins)",
            self.geometry.len(),
            self.bins.count()
        );
        match self.kept {
            None => bin * self.geometry.len() + cell,
            Some(k) if k == bin => cell,
            Some(_) => self.geometry.len() + cell,
        }
    }

    /// α of a (cell, bin).
    ///
    /// # Panics
    /// If the cell or bin is out of range (so for every accessor below).
    pub fn alpha(&self, cell: usize, bin: usize) -> f64 {
        self.alpha[self.at(cell, bin)]
    }

    /// β of a (cell, bin), in seconds.
    pub fn beta(&self, cell: usize, bin: usize) -> f64 {
        self.beta[self.at(cell, bin)]
    }

    /// Posterior mean rate α/β in events per second.
    pub fn rate(&self, cell: usize, bin: usize) -> f64 {
        let k = self.at(cell, bin);
        self.alpha[k] / self.beta[k]
    }

    /// Posterior variance α/β² in s⁻².
    pub fn variance(&self, cell: usize, bin: usize) -> f64 {
        let k = self.at(cell, bin);
        variance(self.alpha[k], self.beta[k])
    }

    /// Seconds of observation, β − β0 (0 for a cell at the prior).
    pub fn observed_seconds(&self, cell: usize, bin: usize) -> f64 {
        (self.beta(cell, bin) - self.params.beta0).max(0.0)
    }

    /// Whether the posterior variance is at most `max_variance`.
    pub fn is_observed(&self, cell: usize, bin: usize) -> bool {
        let k = self.at(cell, bin);
        variance(self.alpha[k], self.beta[k]) <= self.params.max_variance
    }

    /// The rate the planner may use: α/β when observed, 0 otherwise.
    pub fn admissible_rate(&self, cell: usize, bin: usize) -> f64 {
        let k = self.at(cell, bin);
        admissible(self.alpha[k], self.beta[k], self.params.max_variance)
    }

    /// The admissible rate of the cell containing `p`; 0 outside the grid.
    ///
    /// # Panics
    /// If `bin` is out of range.
    pub fn admissible_rate_at(&self, p: Point, bin: usize) -> f64 {
        assert!(bin < self.bins.count(), "bin {bin} out of range");
        self.cell_at(p)
            .map_or(0.0, |cell| self.admissible_rate(cell, bin))
    }

    /// Everything about one (cell, bin).
    pub fn posterior(&self, cell: usize, bin: usize) -> Posterior {
        let k = self.at(cell, bin);
        let (a, b) = (self.alpha[k], self.beta[k]);
        let v = variance(a, b);
        Posterior {
            alpha: a,
            beta: b,
            rate: a / b,
            variance: v,
            observed_seconds: (b - self.params.beta0).max(0.0),
            observed: v <= self.params.max_variance,
        }
    }

    /// The Bayesian update for `seconds` of observation with `events` events:
    /// β += seconds, α += events.
    ///
    /// # Panics
    /// Out-of-range cell or bin; in debug builds, negative or non-finite increments.
    pub fn observe(&mut self, cell: usize, bin: usize, seconds: f64, events: f64) {
        debug_assert!(seconds.is_finite() && seconds >= 0.0);
        debug_assert!(events.is_finite() && events >= 0.0);
        self.expand();
        let k = self.at(cell, bin);
        self.beta[k] += seconds;
        self.alpha[k] += events;
    }

    /// α of every cell in `bin` (flat cell order).
    pub fn alpha_bin(&self, bin: usize) -> &[f64] {
        let n = self.geometry.len();
        &self.alpha[self.at(0, bin)..][..n]
    }

    /// β of every cell in `bin` (flat cell order).
    pub fn beta_bin(&self, bin: usize) -> &[f64] {
        let n = self.geometry.len();
        &self.beta[self.at(0, bin)..][..n]
    }

    /// All α values, bin-major (built for a one-bin model).
    pub fn alpha_values(&self) -> Cow<'_, [f64]> {
        self.all_values(&self.alpha)
    }

    /// All β values, bin-major (built for a one-bin model).
    pub fn beta_values(&self) -> Cow<'_, [f64]> {
        self.all_values(&self.beta)
    }

    fn all_values<'s>(&self, stored: &'s [f64]) -> Cow<'s, [f64]> {
        match self.kept {
            None => Cow::Borrowed(stored),
            Some(k) => {
                let cells = self.geometry.len();
                let (kept, prior) = stored.split_at(cells);
                let mut all = Vec::with_capacity(cells * self.bins.count());
                for b in 0..self.bins.count() {
                    all.extend_from_slice(if b == k { kept } else { prior });
                }
                Cow::Owned(all)
            }
        }
    }

    /// Number of observed cells in `bin`.
    pub fn observed_count(&self, bin: usize) -> usize {
        let m = self.params.max_variance;
        self.alpha_bin(bin)
            .iter()
            .zip(self.beta_bin(bin))
            .filter(|&(&a, &b)| variance(a, b) <= m)
            .count()
    }

    /// One bin's admissible rates, prepared for fast disc sums (see [`RateField`]).
    ///
    /// # Panics
    /// If `bin` is out of range.
    pub fn rate_field(&self, bin: usize) -> RateField {
        let m = self.params.max_variance;
        let rates = self
            .alpha_bin(bin)
            .iter()
            .zip(self.beta_bin(bin))
            .map(|(&a, &b)| admissible(a, b, m))
            .collect();
        RateField::new(self.geometry, bin, rates)
    }

    /// Sum of the admissible rates of `bin` over the cells whose centre lies within `r` metres
    /// of `p` (computed directly; for many queries build a [`RateField`] once).
    pub fn disc_sum(&self, p: Point, r: f64, bin: usize) -> f64 {
        let m = self.params.max_variance;
        let (a, b) = (self.alpha_bin(bin), self.beta_bin(bin));
        let w = self.geometry.width();
        let mut sum = 0.0;
        for_each_disc_row(&self.geometry, p, r, |j, lo, hi| {
            for k in j * w + lo..=j * w + hi {
                sum += admissible(a[k], b[k], m);
            }
        });
        sum
    }
}

fn check_cell_size(geometry: &GridGeometry, params: &ModelParams) -> Result<(), ModelError> {
    let (g, p) = (geometry.resolution(), params.cell_size);
    if (g - p).abs() > 1e-9 * p {
        return Err(ModelError::CellSizeMismatch { grid: g, params: p });
    }
    Ok(())
}

/// A parameter `name` = `v` that must be finite and positive (or ≥ 0 when not `positive`).
pub(crate) fn check_number(name: &'static str, v: f64, positive: bool) -> Result<(), ModelError> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(())
    } else {
        Err(ModelError::BadParam {
            name,
            value: v,
            expected: if positive {
                "a positive finite number"
            } else {
                "a finite number >= 0"
            },
        })
    }
}

fn variance(a: f64, b: f64) -> f64 {
    a / (b * b)
}

fn admissible(a: f64, b: f64, max_variance: f64) -> f64 {
    if variance(a, b) <= max_variance {
        a / b
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-bin model is the full model with every other bin at the prior: every accessor,
    /// the rate fields, equality; its first update makes it full; bad input is named.
    #[test]
    fn one_bin_models_equal_the_full_model_with_the_prior_elsewhere() {
        let params = ModelParams {
            cell_size: 1.0,
            bin_length: 3600.0,
            period: 4.0 * 3600.0,
            alpha0: 0.7,
            beta0: 1.3,
            max_variance: 0.05,
        };
        let g = GridGeometry::new(3, 2, 1.0, [0.0, 0.0, 0.0]).unwrap();
        let cells = g.len();
        let kept_alpha: Vec<f64> = (0..cells).map(|c| 1.0 + c as f64).collect();
        let kept_beta: Vec<f64> = (0..cells).map(|c| 10.0 + 3.0 * c as f64).collect();
        let mut alpha = vec![0.7; 4 * cells];
        let mut beta = vec![1.3; 4 * cells];
        alpha[2 * cells..3 * cells].copy_from_slice(&kept_alpha);
        beta[2 * cells..3 * cells].copy_from_slice(&kept_beta);
        let full = PeopleModel::from_parts(g, &params, alpha.clone(), beta.clone()).unwrap();
        let one = PeopleModel::from_one_bin(g, &params, 2, kept_alpha.clone(), kept_beta.clone())
            .unwrap();
        assert_eq!(one, full);
        assert_eq!(one.alpha_values().as_ref(), alpha.as_slice());
        assert_eq!(one.beta_values().as_ref(), beta.as_slice());
        for bin in 0..4 {
            assert_eq!(one.alpha_bin(bin), full.alpha_bin(bin));
            assert_eq!(one.beta_bin(bin), full.beta_bin(bin));
            assert_eq!(one.rate_field(bin), full.rate_field(bin));
            assert_eq!(one.observed_count(bin), full.observed_count(bin));
            for c in 0..cells {
                assert_eq!(one.posterior(c, bin), full.posterior(c, bin));
                assert_eq!(one.admissible_rate(c, bin), full.admissible_rate(c, bin));
            }
        }
        // An update of another bin expands the model first.
        let (mut a, mut b) = (one.clone(), full.clone());
        a.observe(4, 1, 60.0, 2.0);
        b.observe(4, 1, 60.0, 2.0);
        assert_eq!(a, b);
        assert_eq!(a.alpha(4, 1), 2.7);
        assert_ne!(a, one);
        // Bad input.
        let bad = PeopleModel::from_one_bin(g, &params, 4, kept_alpha.clone(), kept_beta.clone());
        assert!(
            matches!(bad, Err(ModelError::WrongLength { what: "bins", .. })),
            "{bad:?}"
        );
        let bad = PeopleModel::from_one_bin(g, &params, 0, vec![1.0; 5], kept_beta.clone());
        assert!(
            matches!(bad, Err(ModelError::WrongLength { what: "alpha", .. })),
            "{bad:?}"
        );
        let mut neg = kept_beta;
        neg[3] = -1.0;
        let bad = PeopleModel::from_one_bin(g, &params, 2, kept_alpha, neg);
        assert!(
            matches!(
                bad,
                Err(ModelError::BadValue {
                    what: "beta",
                    cell: 3,
                    bin: 2,
                    ..
                })
            ),
            "{bad:?}"
        );
    }

    #[test]
    fn bins_wrap_midnight_and_negative_times() {
        let b = TimeBins::new(3600.0, 86_400.0).unwrap();
        assert_eq!(b.count(), 24);
        assert_eq!(b.bin_of(0.0), 0);
        assert_eq!(b.bin_of(3599.999), 0);
        assert_eq!(b.bin_of(3600.0), 1);
        assert_eq!(b.bin_of(86_399.9), 23);
        assert_eq!(b.bin_of(86_400.0), 0); // midnight of the next day
        assert_eq!(b.bin_of(86_400.0 + 7.5 * 3600.0), 7);
        assert_eq!(b.bin_of(-1.0), 23); // one second before midnight
        assert_eq!(b.bin_of(-86_400.0 - 3600.0), 23);
        assert_eq!(b.bin_of(-1e-20), 23);
        // A Unix time: 2021-05-30 13:20:00 UTC.
        assert_eq!(b.bin_of(1_622_380_800.0), 13);
        assert_eq!(b.bin_of(f64::NAN), 0);
        // A period that is not a whole number of bins: the last bin is short.
        let odd = TimeBins::new(7.0 * 60.0, 3600.0).unwrap();
        assert_eq!(odd.count(), 9);
        assert_eq!(odd.bin_of(3599.0), 8);
        assert!((odd.bin_end(8) - 3600.0).abs() < 1e-12);
        assert!(TimeBins::new(0.0, 10.0).is_err());
        assert!(TimeBins::new(20.0, 10.0).is_err());
        assert!(TimeBins::new(f64::NAN, 10.0).is_err());
    }

    #[test]
    fn next_boundary_always_moves_forward() {
        let b = TimeBins::new(3600.0, 86_400.0).unwrap();
        assert_eq!(b.next_boundary(0.0), 3600.0);
        assert_eq!(b.next_boundary(3599.5), 3600.0);
        assert_eq!(b.next_boundary(3600.0), 7200.0);
        assert_eq!(b.next_boundary(86_399.0), 86_400.0);
        assert_eq!(b.next_boundary(-1.0), 0.0);
        assert_eq!(b.next_boundary(f64::NAN), f64::INFINITY);
        // Bin lengths that are not whole seconds: walking from boundary to boundary never
        // stalls, and every step is at most one bin long.
        for (len, period) in [
            (100.1, 86_400.0),
            (86_400.0 / 7.0, 86_400.0),
            (1000.0 / 3.0, 1000.0),
        ] {
            let bins = TimeBins::new(len, period).unwrap();
            let mut t = 0.0;
            for _ in 0..10_000 {
                let next = bins.next_boundary(t);
                assert!(
                    next > t && next - t <= len * (1.0 + 1e-9),
                    "{len}: {t} -> {next}"
                );
                t = next;
            }
        }
    }

    #[test]
    fn default_threshold_needs_about_a_minute() {
        let g = GridGeometry::new(3, 1, 1.0, [0.0; 3]).unwrap();
        let mut m = PeopleModel::new(g, &ModelParams::default()).unwrap();
        assert!(!m.is_observed(0, 0));
        m.observe(0, 0, 58.0, 0.0);
        assert!(!m.is_observed(0, 0), "58 s of observation is not enough");
        m.observe(0, 0, 1.0, 0.0);
        assert!(m.is_observed(0, 0), "59 s (β = 60) is");
        assert_eq!(m.observed_seconds(0, 0), 59.0);
        assert_eq!(m.admissible_rate(0, 0), 1.0 / 60.0);
        assert_eq!(m.admissible_rate(1, 0), 0.0);
        let p = m.posterior(0, 0);
        assert_eq!((p.alpha, p.beta, p.observed), (1.0, 60.0, true));
        assert_eq!(m.observed_count(0), 1);
        assert_eq!(m.admissible_rate_at(Point::new(0.5, 0.5), 0), 1.0 / 60.0);
        assert_eq!(m.admissible_rate_at(Point::new(-0.5, 0.5), 0), 0.0);
    }

    #[test]
    fn geometry_over_rotated_map() {
        let map = GridGeometry::new(1730, 1300, 0.0504, [25.9, 48.5, 3.1]).unwrap();
        let g = PeopleModel::geometry_over(&map, 1.0).unwrap();
        assert_eq!((g.width(), g.height()), (88, 66)); // 87.19 m, 65.52 m
        assert_eq!(g.origin(), map.origin());
        // Model cell (0, 0) holds the map's first pixel.
        let p = map.cell_centre(0, 0);
        assert_eq!(g.cell_of(p), Some((0, 0)));
        let p = map.cell_centre(1729, 1299);
        assert_eq!(g.cell_of(p), Some((87, 65)));
        // Exact multiples do not gain a cell from rounding.
        let map = GridGeometry::new(500, 250, 0.1, [0.0; 3]).unwrap();
        let g = PeopleModel::geometry_over(&map, 1.0).unwrap();
        assert_eq!((g.width(), g.height()), (50, 25));
    }

    #[test]
    fn from_parts_validates() {
        let g = GridGeometry::new(2, 1, 1.0, [0.0; 3]).unwrap();
        let p = ModelParams {
            bin_length: 43_200.0,
            ..ModelParams::default()
        };
        assert!(PeopleModel::from_parts(g, &p, vec![1.0; 4], vec![1.0; 4]).is_ok());
        assert!(matches!(
            PeopleModel::from_parts(g, &p, vec![1.0; 3], vec![1.0; 4]),
            Err(ModelError::WrongLength { what: "alpha", .. })
        ));
        assert_eq!(
            PeopleModel::from_parts(g, &p, vec![1.0, 1.0, -1.0, 1.0], vec![1.0; 4]),
            Err(ModelError::BadValue {
                what: "alpha",
                cell: 0,
                bin: 1,
                value: -1.0,
                expected: "a finite number >= 0"
            })
        );
        assert!(matches!(
            PeopleModel::from_parts(g, &p, vec![1.0; 4], vec![1.0, 0.0, 1.0, 1.0]),
            Err(ModelError::BadValue {
                what: "beta",
                cell: 1,
                bin: 0,
                ..
            })
        ));
        let bad = ModelParams {
            cell_size: 0.5,
            ..p
        };
        assert!(matches!(
            PeopleModel::new(g, &bad),
            Err(ModelError::CellSizeMismatch { .. })
        ));
        let bad = ModelParams {
            max_variance: f64::NAN,
            ..p
        };
        assert!(PeopleModel::new(g, &bad).is_err());
    }
}
