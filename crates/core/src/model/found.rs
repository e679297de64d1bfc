//! The found-person layer of the model (`docs/found-model.md`): how often a robot standing at a
//! cell, or driving through it, *finds* someone under the success rule (a person within r, in
//! view, for the confirmation time τ), learned from the same logs as the occurrence layer.
//!
//! The occurrence layer ([`super::PeopleModel`]'s α, β) counts track pieces, as the paper
//! trains it. A person walking past is counted many times there, but is almost never found:
//! finding needs τ seconds within r. This layer counts what the robot's own success rule
//! counts, by replaying the logged tracks against *virtual observers*:
//!
//! - **Wait.** A virtual robot standing at the cell's centre. Per (cell, bin): the seconds of
//!   exposure E during which the whole detection zone (the disc of radius r around the centre,
//!   as far as it is in view from there) was watched by the real robot (or the fixed sensor);
//!   the number n of *arrivals*: visibility runs (a person continuously within r and in view)
//!   that start while watched and last at least τ, counted when nobody findable was there
//!   already (the moments someone becomes findable); and the seconds O of exposure at which
//!   someone findable is there. A robot that arrives finds someone at τ with probability
//!   p0 = O / (E + β0); if not, it waits for the next moment someone becomes findable, whose
//!   rate, per second of nobody being findable, has the posterior Gamma(α0 + n, β0 + E − O).
//! - **Search.** A virtual robot driving through the cell's centre at v̄ in one of eight
//!   headings. Per (cell, bin, heading): the exposure E of virtual passes (2h seconds each, h
//!   the time to cross half a cell) and the number n of people whose visibility run relative to
//!   the moving virtual robot reached τ while the robot was within h of the centre. The
//!   posterior of the finding hazard is Gamma(α0 + n, β0 + E).
//!
//! A (cell, bin) is observed for waiting, and a (cell, bin, heading) for searching, when its
//! exposure is at least [`FoundParams::min_exposure`] seconds.

use serde::{Deserialize, Serialize};

use super::{ModelError, RateField, TimeBins, check_number};
use crate::grid::{GridGeometry, Point};

/// Number of search headings (every 45°, heading 0 along the model grid's +x axis).
pub const HEADINGS: usize = 8;

/// Parameters of the found-person layer (plain data; `Default` gives the documented values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FoundParams {
    /// Confirmation time τ in seconds: how long a person must stay within r and in view to be
    /// found (default: 3, the paper's rule).
    pub confirm_time: f64,
    /// Detection radius r in metres (default: 2). The planner's r must equal it.
    pub detection_radius: f64,
    /// Speed v̄ of the virtual searching robot, m/s (default: 0.5, the paper's v̄).
    pub speed: f64,
    /// Seconds of exposure after which a (cell, bin) counts as observed (default: 60).
    pub min_exposure: f64,
    /// Prior shape α0 of the found rates (default: 0.5).
    pub alpha0: f64,
    /// Prior rate β0 of the found rates, seconds (default: 1).
    pub beta0: f64,
    /// A visibility run that starts within this many seconds of the start of a watch counts as
    /// "already there", not as an arrival (default: 1).
    pub lead: f64,
    /// Longest gap between two points of a track over which the person counts as continuously
    /// seen, seconds (default: 60: a track is one person, as a replay of the log takes it).
    pub max_gap: f64,
    /// Track stitching: a track that starts at most this many seconds after another ended,
    /// within [`Self::join_distance`] of where it ended, is taken as the same person (a tracker
    /// that lost and re-acquired them), and the gap is bridged (default: 3; 0 turns stitching
    /// off, as for replayed logs whose tracks *are* the people).
    pub join_gap: f64,
    /// Largest distance between the end of a track and the start of its continuation, metres
    /// (default: 1.5).
    pub join_distance: f64,
    /// A person out of view of a virtual observer for at most this many seconds is taken as
    /// seen throughout: position noise makes a person standing near the edge of the detection
    /// disc flicker in and out of it, which a real person standing still does not (default: 1).
    pub flicker: f64,
    /// Time step at which tracks are replayed against the virtual observers, seconds
    /// (default: 0.2).
    pub sample: f64,
}

impl Default for FoundParams {
    fn default() -> Self {
        Self {
            confirm_time: 3.0,
            detection_radius: 2.0,
            speed: 0.5,
            min_exposure: 60.0,
            alpha0: 0.5,
            beta0: 1.0,
            lead: 1.0,
            max_gap: 60.0,
            join_gap: 3.0,
            join_distance: 1.5,
            flicker: 1.0,
            sample: 0.2,
        }
    }
}

impl FoundParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ModelError::BadParam`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let check = check_number;
        check("confirm_time", self.confirm_time, true)?;
        check("detection_radius", self.detection_radius, true)?;
        check("speed", self.speed, true)?;
        check("min_exposure", self.min_exposure, false)?;
        check("alpha0", self.alpha0, true)?;
        check("beta0", self.beta0, true)?;
        check("lead", self.lead, false)?;
        check("max_gap", self.max_gap, false)?;
        check("join_gap", self.join_gap, false)?;
        check("join_distance", self.join_distance, false)?;
        check("flicker", self.flicker, false)?;
        check("sample", self.sample, true)?;
        if !(0.01..=1.0).contains(&self.sample) {
            // Tracks are resampled at this interval for every virtual observer: a microsecond
            // makes an hour of tracks billions of samples.
            return Err(ModelError::BadParam {
                name: "sample",
                value: self.sample,
                expected: "0.01 to 1 second",
            });
        }
        Ok(())
    }

    /// Half the time the virtual searching robot needs to cross a cell of `cell_size`, h.
    pub fn half_crossing(&self, cell_size: f64) -> f64 {
        cell_size / (2.0 * self.speed)
    }
}

/// The unit vector of search heading `d` (0..8) in the model grid's frame.
pub fn heading_vector(d: usize) -> (f64, f64) {
    let a = d as f64 * std::f64::consts::FRAC_PI_4;
    (a.cos(), a.sin())
}

/// The heading index nearest to the direction angle `yaw` (radians, grid frame).
pub fn heading_index(yaw: f64) -> usize {
    let k = (yaw / std::f64::consts::FRAC_PI_4).round() as i64;
    k.rem_euclid(HEADINGS as i64) as usize
}

/// The counts of one (cell, bin): waiting and the eight search headings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FoundCounts {
    /// Wait: arrivals n.
    pub wait_n: f64,
    /// Wait: seconds at which someone findable was already there, O.
    pub wait_present: f64,
    /// Wait: exposure E, seconds.
    pub wait_exposure: f64,
    /// Search: people found per heading.
    pub search_n: [f64; HEADINGS],
    /// Search: exposure per heading, seconds.
    pub search_exposure: [f64; HEADINGS],
}

/// The found-person layer: [`FoundCounts`] per (cell, bin), bin-major like the occurrence
/// layer, with the parameters they were learned with.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundLayer {
    params: FoundParams,
    cells: usize,
    bins: usize,
    counts: Vec<FoundCounts>,
    /// Per bin: the squared coefficient of variation of the arrival rate over time, learned
    /// from how much the arrivals vary between watches (0: constant rates).
    dispersion: Vec<f64>,
    /// Per bin: the same for the search hazards.
    search_dispersion: Vec<f64>,
    /// Per bin: the fitted priors (derived from the counts, not stored).
    priors: Vec<Priors>,
    /// The grid, once known ([`Self::localize`]): a cell's neighbours are the cells whose
    /// centres lie within r of its centre, the cell itself excluded. They are visited row by
    /// row when needed, not stored: stored lists take cells × πr²/cell² entries (5 GB for a
    /// 100 m square at 0.1 m cells).
    geometry: Option<GridGeometry>,
    /// Per (bin, cell): the local prior mean rates for waiting and per heading for searching
    /// (derived; empty before [`Self::localize`]).
    local: Vec<LocalMeans>,
    /// Per bin: the shapes (wait, search) of the local priors ([`fit_local_shape`]; derived,
    /// empty before [`Self::localize`]).
    local_shapes: Vec<(f64, f64)>,
    /// Per bin: local prior shapes the learner cross-fitted between two halves of the log
    /// ([`Self::cross_fit_local_shapes`]); when set, [`Self::localize`] uses them instead of
    /// fitting the shapes to this layer's own counts.
    learned_shapes: Option<Vec<(f64, f64)>>,
}

/// The prior mean rates of one (cell, bin) from its neighbours (see [`FoundLayer::localize`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LocalMeans {
    wait: f64,
    /// Variance of `wait` as an estimate (its neighbours' posterior variance).
    wait_var: f64,
    search: [f64; HEADINGS],
    search_var: [f64; HEADINGS],
}

/// The Gamma priors of one bin, fitted to the counts of all observed cells (empirical Bayes),
/// as (shape, rate in seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Priors {
    wait: (f64, f64),
    search: (f64, f64),
}

/// Fewest observed cells (or cell-headings) for which a prior is fitted; below that the
/// parameters' (α0, β0) hold.
const MIN_FIT: usize = 10;

/// The Gamma(a, b) prior of Poisson rates fitted by the method of moments to counts `n` in
/// exposures `e`: the pooled mean m = Σn/Σe and the spread beyond Poisson,
/// 1/a = Σ((n − m e)² − n) / Σ(m e)² (clamped to a ∈ [0.05, 1000]), b = a/m. With fewer than
/// [`MIN_FIT`] pairs, or no count at all, `(alpha0, beta0)` with b raised to alpha0/m.
fn fit_prior(pairs: &[(f64, f64)], alpha0: f64, beta0: f64) -> (f64, f64) {
    let (sn, se) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), &(n, e)| (a + n, b + e));
    let pooled = (sn + alpha0) / (se + beta0);
    if pairs.len() < MIN_FIT || sn <= 0.0 {
        return (alpha0, beta0.max(alpha0 / pooled));
    }
    let m = sn / se;
    // The same moments as a local prior's, around the one pooled mean m (known: v = 0).
    let around: Vec<(f64, f64, f64, f64)> = pairs.iter().map(|&(n, e)| (n, e, m, 0.0)).collect();
    let a = fit_local_shape(&around).unwrap_or(1000.0);
    (a, a / m)
}

/// The shape a of a local prior, fitted by the method of moments to counts n in exposures e
/// of cells whose neighbourhood mean rate is m (an estimate of variance v): a cell's rate lies
/// around m with variance m²/a, so E[(n − m e)²] = n̄ + e²m²/a + e²v and
/// 1/a = Σ((n − m e)² − n − e²v) / Σ(m e)² (clamped to a ∈ [0.05, 1000]). `None` with fewer
/// than [`MIN_FIT`] cells.
fn fit_local_shape(cells: &[(f64, f64, f64, f64)]) -> Option<f64> {
    if cells.len() < MIN_FIT {
        return None;
    }
    let (mut num, mut den) = (0.0, 0.0);
    for &(n, e, m, v) in cells {
        num += (n - m * e).powi(2) - n - e * e * v;
        den += (m * e).powi(2);
    }
    if den <= 0.0 {
        return None;
    }
    let inv = (num / den).max(0.0);
    Some(if inv > 0.0 {
        (1.0 / inv).clamp(0.05, 1000.0)
    } else {
        1000.0
    })
}

impl FoundLayer {
    /// An empty layer (nothing observed) for `cells` × `bins`.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn new(params: FoundParams, cells: usize, bins: usize) -> Result<Self, ModelError> {
        params.validate()?;
        let mut layer = Self {
            params,
            cells,
            bins,
            counts: vec![FoundCounts::default(); cells * bins],
            dispersion: vec![0.0; bins],
            search_dispersion: vec![0.0; bins],
            priors: Vec::new(),
            geometry: None,
            local: Vec::new(),
            local_shapes: Vec::new(),
            learned_shapes: None,
        };
        layer.fit_priors();
        Ok(layer)
    }

    /// Sets the per-bin dispersion of the arrival rates over time and fits the priors to the
    /// counts (the learner calls it when the counts are complete).
    ///
    /// # Errors
    /// A dispersion list of the wrong length or with a value that is not finite and ≥ 0.
    pub fn finish(
        &mut self,
        dispersion: Vec<f64>,
        search_dispersion: Vec<f64>,
    ) -> Result<(), ModelError> {
        for (what, v) in [
            ("found.wait_dispersion", &dispersion),
            ("found.search_dispersion", &search_dispersion),
        ] {
            if v.len() != self.bins {
                return Err(ModelError::WrongLength {
                    what,
                    got: v.len(),
                    expected: self.bins,
                });
            }
            if let Some((bin, &x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(ModelError::BadValue {
                    what,
                    cell: 0,
                    bin,
                    value: x,
                    expected: "a finite number >= 0",
                });
            }
        }
        self.dispersion = dispersion;
        self.search_dispersion = search_dispersion;
        self.fit_priors();
        Ok(())
    }

    /// Makes the priors local (`docs/found-model.md`): each cell's prior keeps the shape a of
    /// the map-wide fit, and its mean is the posterior mean of its neighbours' pooled counts
    /// (the cells whose centres lie within r, the cell itself excluded) under the map-wide
    /// prior: m_c = (a + Σ n_j)/(a/m + Σ e_j). A cell in an empty room is then expected to be
    /// as empty as the room, not as busy as the building. [`super::PeopleModel::set_found`]
    /// calls it with the model's grid.
    ///
    /// # Panics
    /// If the geometry does not have one cell per count.
    pub fn localize(&mut self, geometry: &GridGeometry) {
        assert_eq!(geometry.len(), self.cells, "one count per cell");
        self.geometry = Some(*geometry);
        self.fit_local();
    }

    fn fit_local(&mut self) {
        let Some(geometry) = self.geometry else {
            self.local.clear();
            return;
        };
        let (r, width) = (self.params.detection_radius, geometry.width());
        let p = self.params;
        let mut local = Vec::with_capacity(self.bins * self.cells);
        let mut near = vec![false; self.cells];
        for b in 0..self.bins {
            let pr = self.priors[b];
            let counts = &self.counts[b * self.cells..(b + 1) * self.cells];
            // Only cells with an exposed cell within r add anything to a neighbourhood sum; the
            // others' sums are exactly 0. Marking the cells within r + 2 cells of every exposed
            // cell (the margin covers rounding in the disc test) makes the sums cost
            // O(exposed cells × disc) instead of O(cells × disc), with the same bits.
            near.fill(false);
            let margin = r + 2.0 * geometry.resolution();
            for (k, x) in counts.iter().enumerate() {
                let exposed = x.wait_exposure > 0.0 || x.search_exposure.iter().any(|&e| e > 0.0);
                if exposed {
                    let centre = geometry.index_centre(k);
                    super::field::for_each_disc_row(&geometry, centre, margin, |j, lo, hi| {
                        near[j * width + lo..=j * width + hi].fill(true);
                    });
                }
            }
            for (c, &is_near) in near.iter().enumerate().take(self.cells) {
                let (mut wn, mut we) = (0.0, 0.0);
                let (mut sn, mut se) = ([0.0; HEADINGS], [0.0; HEADINGS]);
                let centre = geometry.index_centre(c);
                let rows = if is_near { r } else { -1.0 };
                super::field::for_each_disc_row(&geometry, centre, rows, |j, lo, hi| {
                    for k in (j * width + lo..=j * width + hi).filter(|&k| k != c) {
                        let x = &counts[k];
                        if x.wait_exposure >= p.min_exposure && x.wait_exposure > 0.0 {
                            wn += x.wait_n;
                            we += (x.wait_exposure - x.wait_present).max(0.0);
                        }
                        for d in 0..HEADINGS {
                            if x.search_exposure[d] >= p.min_exposure && x.search_exposure[d] > 0.0
                            {
                                sn[d] += x.search_n[d];
                                se[d] += x.search_exposure[d];
                            }
                        }
                    }
                });
                let (wa, wb) = pr.wait;
                let (sa, sb) = pr.search;
                local.push(LocalMeans {
                    wait: (wa + wn) / (wb + we),
                    wait_var: (wa + wn) / (wb + we).powi(2),
                    search: std::array::from_fn(|d| (sa + sn[d]) / (sb + se[d])),
                    search_var: std::array::from_fn(|d| (sa + sn[d]) / (sb + se[d]).powi(2)),
                });
            }
        }
        // The shapes of the local priors: how far the cells' rates lie from their
        // neighbourhoods' (not from the map's mean, which the map-wide shape measures).
        let mut shapes = Vec::with_capacity(self.bins);
        for b in 0..self.bins {
            let counts = &self.counts[b * self.cells..(b + 1) * self.cells];
            let means = &local[b * self.cells..(b + 1) * self.cells];
            let mut wait = Vec::new();
            let mut search = Vec::new();
            for (x, l) in counts.iter().zip(means) {
                let e = (x.wait_exposure - x.wait_present).max(0.0);
                if x.wait_exposure >= p.min_exposure && e > 0.0 && l.wait > 0.0 {
                    wait.push((x.wait_n, e, l.wait, l.wait_var));
                }
                for d in 0..HEADINGS {
                    let e = x.search_exposure[d];
                    if e >= p.min_exposure && e > 0.0 && l.search[d] > 0.0 {
                        search.push((x.search_n[d], e, l.search[d], l.search_var[d]));
                    }
                }
            }
            let pr = self.priors[b];
            shapes.push((
                fit_local_shape(&wait).unwrap_or(pr.wait.0),
                fit_local_shape(&search).unwrap_or(pr.search.0),
            ));
        }
        self.local = local;
        self.local_shapes = match &self.learned_shapes {
            Some(learned) => learned.clone(),
            None => shapes,
        };
    }

    /// The local prior shapes per bin, (wait, search), when the learner cross-fitted them
    /// ([`Self::cross_fit_local_shapes`]); `None` when they are fitted to this layer's counts.
    pub fn learned_local_shapes(&self) -> Option<&[(f64, f64)]> {
        self.learned_shapes.as_deref()
    }

    /// Sets the local prior shapes per bin, (wait, search), as the learner cross-fitted them
    /// (a model file stores them), and refits the local priors.
    ///
    /// # Errors
    /// A list of the wrong length, or a shape that is not finite in [0.05, 1000].
    pub fn set_local_shapes(&mut self, shapes: Vec<(f64, f64)>) -> Result<(), ModelError> {
        if shapes.len() != self.bins {
            return Err(ModelError::WrongLength {
                what: "found.local_shapes",
                got: shapes.len(),
                expected: self.bins,
            });
        }
        if let Some((bin, &(w, s))) = shapes
            .iter()
            .enumerate()
            .find(|(_, (w, s))| ![*w, *s].iter().all(|x| (0.05..=1000.0).contains(x)))
        {
            return Err(ModelError::BadValue {
                what: "found.local_shapes",
                cell: 0,
                bin,
                value: if (0.05..=1000.0).contains(&w) { s } else { w },
                expected: "a number in [0.05, 1000]",
            });
        }
        self.learned_shapes = Some(shapes);
        self.fit_local();
        Ok(())
    }

    /// Fits the local prior shapes by cross-fitting between two halves of the log (`halves`:
    /// the same counts split by alternating blocks of time, each localized with the same grid
    /// as `self`), then uses them ([`Self::set_local_shapes`]).
    ///
    /// The moment estimator of the local shape (`docs/found-model.md`, "Priors") compares a
    /// cell's count with its neighbourhood's mean rate. Neighbours within r watch overlapping
    /// discs, so on one log they count the same people as the cell: the count and the mean
    /// move together, the residual is smaller than Poisson noise alone, and the shape comes
    /// out at its upper clamp (the neighbours' mean is then taken as certain for the cell,
    /// however much the cell's own counts disagree). Taking the count from one half and the
    /// neighbourhood's mean from the other makes the two independent (different people), and
    /// the mean's variance is taken from how the halves' means differ, so the residual spread
    /// beyond noise is the cells' true spread around their neighbourhoods. Where the halves
    /// have too few cells to fit, the shape fitted to the whole layer's counts stays. `self`
    /// must be localized.
    pub fn cross_fit_local_shapes(&mut self, halves: &[FoundLayer; 2]) {
        if self.local.is_empty() || halves.iter().any(|h| h.local.is_empty()) {
            return;
        }
        let cells = self.cells;
        let shapes = (0..self.bins)
            .map(|b| {
                let (mut wait, mut search) = (Vec::new(), Vec::new());
                for (x, y) in [(0, 1), (1, 0)] {
                    let (hx, hy) = (&halves[x], &halves[y]);
                    let p = hx.params;
                    for c in 0..cells {
                        let n = hx.at(c, b);
                        let (l, own) = (&hy.local[b * cells + c], &hx.local[b * cells + c]);
                        // The neighbourhood mean's variance, from how the two halves' means
                        // differ (Poisson alone would miss that neighbours share people).
                        let e = (n.wait_exposure - n.wait_present).max(0.0);
                        if n.wait_exposure >= p.min_exposure && e > 0.0 && l.wait > 0.0 {
                            let v = 0.5 * (own.wait - l.wait).powi(2);
                            wait.push((n.wait_n, e, l.wait, v));
                        }
                        for d in 0..HEADINGS {
                            let e = n.search_exposure[d];
                            if e >= p.min_exposure && e > 0.0 && l.search[d] > 0.0 {
                                let v = 0.5 * (own.search[d] - l.search[d]).powi(2);
                                search.push((n.search_n[d], e, l.search[d], v));
                            }
                        }
                    }
                }
                let own = self.local_shapes[b];
                (
                    fit_local_shape(&wait).unwrap_or(own.0),
                    fit_local_shape(&search).unwrap_or(own.1),
                )
            })
            .collect();
        // Within [0.05, 1000] by construction.
        let _ = self.set_local_shapes(shapes);
    }

    /// The wait prior (shape, rate) of one (cell, bin).
    fn wait_prior(&self, cell: usize, bin: usize) -> (f64, f64) {
        let (a, b) = self.priors[bin].wait;
        match self.local.get(bin * self.cells + cell) {
            Some(l) if l.wait > 0.0 => {
                let a = self.local_shapes[bin].0;
                (a, a / l.wait)
            }
            _ => (a, b),
        }
    }

    /// The search prior (shape, rate) of one (cell, bin, heading).
    fn search_prior(&self, cell: usize, bin: usize, heading: usize) -> (f64, f64) {
        let (a, b) = self.priors[bin].search;
        match self.local.get(bin * self.cells + cell) {
            Some(l) if l.search[heading] > 0.0 => {
                let a = self.local_shapes[bin].1;
                (a, a / l.search[heading])
            }
            _ => (a, b),
        }
    }

    /// The per-bin dispersion of the search hazards over time.
    pub fn search_dispersion(&self) -> &[f64] {
        &self.search_dispersion
    }

    /// The per-bin dispersion of the arrival rates over time.
    pub fn dispersion(&self) -> &[f64] {
        &self.dispersion
    }

    fn fit_priors(&mut self) {
        let p = self.params;
        self.priors = (0..self.bins)
            .map(|b| {
                let counts = &self.counts[b * self.cells..(b + 1) * self.cells];
                let wait: Vec<(f64, f64)> = counts
                    .iter()
                    .filter(|c| c.wait_exposure >= p.min_exposure && c.wait_exposure > 0.0)
                    .map(|c| (c.wait_n, (c.wait_exposure - c.wait_present).max(0.0)))
                    .filter(|&(_, e)| e > 0.0)
                    .collect();
                let search: Vec<(f64, f64)> = counts
                    .iter()
                    .flat_map(|c| (0..HEADINGS).map(move |d| (c.search_n[d], c.search_exposure[d])))
                    .filter(|&(_, e)| e >= p.min_exposure && e > 0.0)
                    .collect();
                Priors {
                    wait: fit_prior(&wait, p.alpha0, p.beta0),
                    search: fit_prior(&search, p.alpha0, p.beta0),
                }
            })
            .collect();
        self.fit_local();
    }

    /// A layer from stored counts (bin-major), validated: every number finite and ≥ 0, and no
    /// more present-seconds than exposure.
    ///
    /// # Errors
    /// Invalid parameters, the wrong number of entries, or an invalid count (naming the field,
    /// cell and bin).
    pub fn from_counts(
        params: FoundParams,
        cells: usize,
        bins: usize,
        counts: Vec<FoundCounts>,
        dispersion: Vec<f64>,
        search_dispersion: Vec<f64>,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        if counts.len() != cells * bins {
            return Err(ModelError::WrongLength {
                what: "found",
                got: counts.len(),
                expected: cells * bins,
            });
        }
        for (k, c) in counts.iter().enumerate() {
            let (bin, cell) = (k / cells.max(1), k % cells.max(1));
            let bad = |what: &'static str, value: f64| ModelError::BadValue {
                what,
                cell,
                bin,
                value,
                expected: "a finite number >= 0",
            };
            for (what, v) in [
                ("found.wait_n", c.wait_n),
                ("found.wait_present", c.wait_present),
                ("found.wait_exposure", c.wait_exposure),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(what, v));
                }
            }
            for d in 0..HEADINGS {
                if !(c.search_n[d].is_finite() && c.search_n[d] >= 0.0) {
                    return Err(bad("found.search_n", c.search_n[d]));
                }
                if !(c.search_exposure[d].is_finite() && c.search_exposure[d] >= 0.0) {
                    return Err(bad("found.search_exposure", c.search_exposure[d]));
                }
            }
            if c.wait_present > c.wait_exposure * (1.0 + 1e-9) + 1e-9 {
                return Err(ModelError::BadValue {
                    what: "found.wait_present",
                    cell,
                    bin,
                    value: c.wait_present,
                    expected: "at most found.wait_exposure",
                });
            }
        }
        let mut layer = Self {
            params,
            cells,
            bins,
            counts,
            dispersion: vec![0.0; bins],
            search_dispersion: vec![0.0; bins],
            priors: Vec::new(),
            geometry: None,
            local: Vec::new(),
            local_shapes: Vec::new(),
            learned_shapes: None,
        };
        layer.finish(dispersion, search_dispersion)?;
        Ok(layer)
    }

    /// The parameters the layer was learned with.
    pub fn params(&self) -> &FoundParams {
        &self.params
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// All counts, bin-major.
    pub fn counts(&self) -> &[FoundCounts] {
        &self.counts
    }

    /// The counts of one (cell, bin).
    ///
    /// # Panics
    /// If the cell or bin is out of range.
    pub fn at(&self, cell: usize, bin: usize) -> &FoundCounts {
        assert!(
            cell < self.cells && bin < self.bins,
            "cell/bin out of range"
        );
        &self.counts[bin * self.cells + cell]
    }

    /// Mutable counts of one (cell, bin).
    ///
    /// # Panics
    /// If the cell or bin is out of range.
    pub fn at_mut(&mut self, cell: usize, bin: usize) -> &mut FoundCounts {
        assert!(
            cell < self.cells && bin < self.bins,
            "cell/bin out of range"
        );
        &mut self.counts[bin * self.cells + cell]
    }

    /// The waiting posterior of one (cell, bin).
    pub fn wait(&self, cell: usize, bin: usize) -> WaitFound {
        let c = self.at(cell, bin);
        let p = &self.params;
        let (a0, b0) = self.wait_prior(cell, bin);
        WaitFound {
            alpha: a0 + c.wait_n,
            beta: b0 + (c.wait_exposure - c.wait_present).max(0.0),
            present: c.wait_present / (c.wait_exposure + p.beta0),
            dispersion: self.dispersion[bin],
            exposure: c.wait_exposure,
            observed: c.wait_exposure >= p.min_exposure && c.wait_exposure > 0.0,
        }
    }

    /// The search posterior of one (cell, bin, heading): (α, β, observed).
    pub fn search(&self, cell: usize, bin: usize, heading: usize) -> SearchFound {
        let c = self.at(cell, bin);
        let p = &self.params;
        let e = c.search_exposure[heading];
        let (a0, b0) = self.search_prior(cell, bin, heading);
        SearchFound {
            alpha: a0 + c.search_n[heading],
            beta: b0 + e,
            exposure: e,
            observed: e >= p.min_exposure && e > 0.0,
        }
    }

    /// The search posterior the planner uses for one (cell, bin, heading): that heading's
    /// when observed, else the cell's nearest observed headings' ([`FoundField::search_at`]).
    pub fn planned_search(&self, cell: usize, bin: usize, heading: usize) -> Option<SearchFound> {
        let row: [SearchFound; HEADINGS] = std::array::from_fn(|d| self.search(cell, bin, d));
        planned_search(&row, heading)
    }

    /// Number of cells observed for waiting in `bin`.
    pub fn observed_count(&self, bin: usize) -> usize {
        (0..self.cells)
            .filter(|&c| self.wait(c, bin).observed)
            .count()
    }

    /// The layer of one bin for the planner.
    ///
    /// # Panics
    /// If `bin` is out of range.
    pub fn field(&self, geometry: GridGeometry, bin: usize) -> FoundField {
        assert!(bin < self.bins, "bin {bin} out of range");
        assert_eq!(geometry.len(), self.cells, "one count per cell");
        let wait: Vec<WaitFound> = (0..self.cells).map(|c| self.wait(c, bin)).collect();
        let search: Vec<[SearchFound; HEADINGS]> = (0..self.cells)
            .map(|c| std::array::from_fn(|d| self.search(c, bin, d)))
            .collect();
        let tau = self.params.confirm_time;
        let scores = wait
            .iter()
            .map(|w| if w.observed { w.score(tau) } else { 0.0 })
            .collect();
        FoundField {
            params: self.params,
            scores: RateField::new(geometry, bin, scores),
            wait,
            search,
            search_dispersion: self.search_dispersion[bin],
        }
    }
}

/// Largest mixture shape treated as such: beyond it (only a huge prior shape α0 with no time
/// spread gets there) the predictive law is the exponential, whose limit it is, and
/// (1 + x/a)^(−a) would round to 1.
pub const MAX_SHAPE: f64 = 1e12;

/// The survival of the predictive waiting law at x = rate × time: (1 + x/a)^(−a) for a Gamma
/// mixture of shape a, e^(−x) without one (its limit).
pub fn mixture_survival(x: f64, shape: Option<f64>) -> f64 {
    match shape {
        Some(a) => (1.0 + x / a).powf(-a),
        None => (-x).exp(),
    }
}

/// Seconds over which [`WaitFound::score`] averages the chance of finding someone: a minute.
pub const SCORE_HORIZON: f64 = 60.0;

/// The waiting posterior of one (cell, bin).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaitFound {
    /// Shape α of the arrival rate's Gamma posterior.
    pub alpha: f64,
    /// Rate β of the arrival rate's Gamma posterior, seconds.
    pub beta: f64,
    /// Chance p0 that someone findable is already there when the robot arrives.
    pub present: f64,
    /// Squared coefficient of variation of the arrival rate over time (see
    /// [`FoundLayer::dispersion`]).
    pub dispersion: f64,
    /// Seconds of exposure.
    pub exposure: f64,
    /// Whether the exposure reaches the threshold.
    pub observed: bool,
}

impl WaitFound {
    /// Mean arrival rate α/β per second.
    pub fn rate(&self) -> f64 {
        self.alpha / self.beta
    }

    /// The shape of the predictive mixture: the rate at a random time is the posterior's
    /// (shape α) times an independent time factor of mean 1 and squared coefficient of
    /// variation d; their product is approximated by the Gamma of the same mean and variance,
    /// shape 1/((1 + 1/α)(1 + d) − 1).
    pub fn mixture_shape(&self) -> f64 {
        1.0 / ((1.0 + 1.0 / self.alpha) * (1.0 + self.dispersion) - 1.0)
    }

    /// [`Self::mixture_shape`] while it is below [`MAX_SHAPE`]; `None` beyond (no spread at
    /// all: the law is the exponential, the mixture's limit).
    pub fn finite_mixture_shape(&self) -> Option<f64> {
        let a = self.mixture_shape();
        (a.is_finite() && a < MAX_SHAPE).then_some(a)
    }

    /// The mean arrival rate given that nobody findable was there when the robot arrived.
    ///
    /// Presence and arrivals share the factor Z of the predictive mixture (Gamma of shape a =
    /// [`Self::mixture_shape`] and mean 1): a busy time brings both. With P(nobody there | Z) =
    /// e^(−cZ), c fitted so that E[e^(−cZ)] = (1 + c/a)^(−a) = 1 − p0, finding the place
    /// empty updates Z to a Gamma of shape a and rate a + c, so the arrivals that follow come
    /// at the mean rate λ·a/(a + c) with the same shape (`docs/found-model.md`, "Presence and
    /// arrivals share the time factor"). Taking the two as independent would count a wait's
    /// two chances (someone there, someone coming) twice at places that are busy at some times
    /// and empty at others.
    pub fn rate_after_empty(&self) -> f64 {
        let Some(a) = self.finite_mixture_shape() else {
            // No spread at all (a huge prior shape): nothing to learn from an empty place.
            return self.rate();
        };
        let rest = (1.0 - self.present).clamp(0.0, 1.0);
        if rest <= 0.0 {
            return 0.0;
        }
        let c = a * (rest.powf(-1.0 / a) - 1.0);
        self.rate() * a / (a + c)
    }

    /// Posterior predictive probability that nobody has been found `t` seconds after arrival:
    /// 1 before τ, then (1 − p0)·(1 + λ′(t − τ)/a)^−a with λ′ the
    /// [`Self::rate_after_empty`] and a the [`Self::mixture_shape`].
    pub fn survival(&self, t: f64, tau: f64) -> f64 {
        if t < tau {
            return 1.0;
        }
        let x = self.rate_after_empty() * (t - tau);
        (1.0 - self.present) * mixture_survival(x, self.finite_mixture_shape())
    }

    /// The planner's ranking value of the cell: the constant rate that finds someone with the
    /// same probability within τ + [`SCORE_HORIZON`] seconds, −ln S(τ + 60)/(τ + 60).
    pub fn score(&self, tau: f64) -> f64 {
        let t = tau + SCORE_HORIZON;
        let s = self.survival(t, tau).max(1e-300);
        (-s.ln() / t).max(0.0)
    }
}

/// The search posterior of one (cell, bin, heading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SearchFound {
    /// Shape α of the hazard's Gamma posterior.
    pub alpha: f64,
    /// Rate β, seconds.
    pub beta: f64,
    /// Seconds of exposure.
    pub exposure: f64,
    /// Whether the exposure reaches the threshold.
    pub observed: bool,
}

impl SearchFound {
    /// Mean hazard α/β per second.
    pub fn rate(&self) -> f64 {
        self.alpha / self.beta
    }
}

/// One bin of the found layer, ready for the planner: the waiting and search posteriors of
/// every cell and a [`RateField`] of ranking scores ([`WaitFound::score`], 0 where unobserved)
/// for choosing places.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundField {
    params: FoundParams,
    scores: RateField,
    wait: Vec<WaitFound>,
    search: Vec<[SearchFound; HEADINGS]>,
    search_dispersion: f64,
}

impl FoundField {
    /// The squared coefficient of variation over time of the search hazards: a search's
    /// cumulative hazard Λ is scaled by a time factor of mean 1 and this variance, so its
    /// survival is (1 + dΛ)^(−1/d).
    pub fn search_dispersion(&self) -> f64 {
        self.search_dispersion
    }

    /// The parameters the layer was learned with (τ, r, v̄).
    pub fn params(&self) -> &FoundParams {
        &self.params
    }

    /// The confirmation time τ.
    pub fn confirm_time(&self) -> f64 {
        self.params.confirm_time
    }

    /// The ranking scores (per second), for place sampling and the greedy baselines.
    pub fn scores(&self) -> &RateField {
        &self.scores
    }

    /// The model grid.
    pub fn geometry(&self) -> &GridGeometry {
        self.scores.geometry()
    }

    /// The waiting posterior of the cell containing `p`, when that cell is observed.
    pub fn wait_at(&self, p: Point) -> Option<WaitFound> {
        let k = self.geometry().index_of(p)?;
        let w = self.wait[k];
        w.observed.then_some(w)
    }

    /// The search posterior at `p` for a robot heading `yaw` (radians, map frame): that
    /// (cell, heading)'s when it is observed, else the posterior of the cell's observed
    /// headings nearest in angle (the mean of the two at ±45° when both are observed, then
    /// ±90°, …), marked observed; `None` when no heading of the cell is observed (a cell never
    /// watched expects nobody, as for waits).
    pub fn search_at(&self, p: Point, yaw: f64) -> Option<SearchFound> {
        let (k, d) = self.key(p, yaw)?;
        self.planned_search(k, d)
    }

    /// The search posterior the planner uses for cell `k` and heading `d` (see
    /// [`Self::search_at`]).
    pub fn planned_search(&self, k: usize, d: usize) -> Option<SearchFound> {
        planned_search(&self.search[k], d)
    }

    /// The search posterior of cell `k` and heading `d` (any observation state).
    pub fn search_cell(&self, k: usize, d: usize) -> SearchFound {
        self.search[k][d]
    }

    /// The cell index and heading index of a point and yaw, when on the grid.
    pub fn key(&self, p: Point, yaw: f64) -> Option<(usize, usize)> {
        let g = self.geometry();
        let k = g.index_of(p)?;
        Some((k, heading_index(g.frame().yaw_to_local(yaw))))
    }
}

/// The posterior the planner uses for heading `d` of one cell's headings `row`: its own when
/// observed, else the mean of the observed headings nearest in angle to `d` (the two at ±45°
/// when both are, then ±90°, …), marked observed; `None` when no heading is observed.
///
/// A virtual pass is usable only when every cell it crosses was watched, so near walls and
/// furniture some headings of a watched cell have no passes; its people are still there for a
/// robot that drives through it in that heading, and the nearest headings see them with the
/// most similar relative motion. Without this the hazard was 0 there: a search from the
/// demo's cafeteria help location along a diagonal (greedy-to-the-maximum, 200 runs) was
/// predicted to find someone by 50 s with 0.15, against 0.55 realised.
fn planned_search(row: &[SearchFound; HEADINGS], d: usize) -> Option<SearchFound> {
    if row[d].observed {
        return Some(row[d]);
    }
    (1..=HEADINGS / 2).find_map(|step| {
        let mut sum = (0.0, 0.0, 0.0, 0usize);
        for h in [(d + step) % HEADINGS, (d + HEADINGS - step) % HEADINGS] {
            let s = row[h];
            // At step HEADINGS/2 both are the opposite heading: count it once.
            if s.observed && !(sum.3 == 1 && step == HEADINGS / 2) {
                sum = (
                    sum.0 + s.alpha,
                    sum.1 + s.beta,
                    sum.2 + s.exposure,
                    sum.3 + 1,
                );
            }
        }
        (sum.3 > 0).then(|| {
            let n = sum.3 as f64;
            SearchFound {
                alpha: sum.0 / n,
                beta: sum.1 / n,
                exposure: sum.2 / n,
                observed: true,
            }
        })
    })
}

/// Checks that `bins` agree with a layer's bin count.
pub(crate) fn check_bins(layer: &FoundLayer, bins: &TimeBins) -> Result<(), ModelError> {
    if layer.bins() == bins.count() {
        Ok(())
    } else {
        Err(ModelError::WrongLength {
            what: "found (bins)",
            got: layer.bins(),
            expected: bins.count(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_round_to_the_nearest_eighth() {
        use std::f64::consts::PI;
        assert_eq!(heading_index(0.0), 0);
        assert_eq!(heading_index(0.3), 0);
        assert_eq!(heading_index(PI / 2.0), 2);
        assert_eq!(heading_index(-PI / 2.0), 6);
        assert_eq!(heading_index(PI), 4);
        assert_eq!(heading_index(-PI + 0.1), 4);
        assert_eq!(heading_index(7.0 * PI / 4.0 + 0.2), 7);
        let (x, y) = heading_vector(1);
        assert!((x - y).abs() < 1e-15 && (x - 0.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn local_prior_shape_measures_the_spread_around_the_neighbourhood() {
        // Too few cells: no fit.
        assert_eq!(fit_local_shape(&[(1.0, 100.0, 0.01, 0.0); 9]), None);
        // Counts exactly at their neighbourhoods' means (less than Poisson spread): the local
        // mean is trusted (a = 1000).
        let flat: Vec<_> = (0..20).map(|_| (1.0, 100.0, 0.01, 0.0)).collect();
        assert_eq!(fit_local_shape(&flat), Some(1000.0));
        // Rates of 0.5m and 1.5m around m (e = 1000 s, m = 0.01): squared deviations 25, minus
        // the Poisson part 5 and 15 → 1/a = (20 + 10)/(2·100) = 0.15 (no variance of m).
        let spread: Vec<_> = (0..20)
            .map(|k| (if k % 2 == 0 { 5.0 } else { 15.0 }, 1000.0, 0.01, 0.0))
            .collect();
        let a = fit_local_shape(&spread).unwrap();
        assert!((a - 1.0 / 0.15).abs() < 1e-9, "{a}");
        // The neighbourhood mean's own uncertainty is not counted as spread: e²v = 10 of the 25.
        let noisy: Vec<_> = spread.iter().map(|&(n, e, m, _)| (n, e, m, 1e-5)).collect();
        let b = fit_local_shape(&noisy).unwrap();
        assert!((b - 1.0 / 0.05).abs() < 1e-9, "{b}");
    }

    #[test]
    fn wait_survival_and_score() {
        let w = WaitFound {
            alpha: 2.5,
            beta: 101.0,
            present: 0.2,
            dispersion: 0.0,
            exposure: 100.0,
            observed: true,
        };
        assert_eq!(w.survival(2.9, 3.0), 1.0);
        assert!((w.survival(3.0, 3.0) - 0.8).abs() < 1e-15);
        // Presence and arrivals share the factor: with a = α = 2.5 (no time spread) and c
        // from (1 + c/a)^(−a) = 0.8, the joint survival is (1 + (c + λu)/a)^(−a), λu = 25/101.
        let s = w.survival(13.0, 3.0);
        let c = 2.5 * (0.8f64.powf(-1.0 / 2.5) - 1.0);
        assert!((s - (1.0 + (c + 25.0 / 101.0) / 2.5).powf(-2.5)).abs() < 1e-15);
        // Finding the place empty is news of a quiet time: more survival than the two taken
        // as independent, 0.8·(101/111)^2.5.
        assert!(s > 0.8 * (101.0f64 / 111.0).powf(2.5) + 1e-3);
        assert!((w.rate_after_empty() - 2.5 / 101.0 * 2.5 / (2.5 + c)).abs() < 1e-15);
        // Nobody ever there: the rate is the posterior's.
        let empty = WaitFound { present: 0.0, ..w };
        assert_eq!(empty.rate_after_empty(), empty.rate());
        let score = w.score(3.0);
        assert!((score - (-(w.survival(63.0, 3.0)).ln() / 63.0)).abs() < 1e-15);
    }

    #[test]
    fn a_rate_known_exactly_gives_the_exponential_not_nan() {
        // A huge prior shape and no time spread: (1 + 1/α)(1 + d) − 1 rounds to 0 and the
        // mixture's shape to infinity; the law is the exponential, its limit.
        let w = WaitFound {
            alpha: 1e17,
            beta: 1e19,
            present: 0.2,
            dispersion: 0.0,
            exposure: 100.0,
            observed: true,
        };
        assert!(w.mixture_shape() > MAX_SHAPE);
        assert_eq!(w.rate_after_empty(), w.rate());
        let s = w.survival(103.0, 3.0);
        assert!((s - 0.8 * (-0.01f64 * 100.0).exp()).abs() < 1e-12, "{s}");
    }

    #[test]
    fn layer_validation() {
        let p = FoundParams::default();
        assert!(FoundLayer::new(p, 2, 2).is_ok());
        let bad = FoundParams {
            confirm_time: 0.0,
            ..p
        };
        assert!(matches!(
            FoundLayer::new(bad, 2, 2),
            Err(ModelError::BadParam {
                name: "confirm_time",
                ..
            })
        ));
        for sample in [1e-6, 2.0] {
            assert!(matches!(
                FoundParams { sample, ..p }.validate(),
                Err(ModelError::BadParam { name: "sample", .. })
            ));
        }
        let mut c = vec![FoundCounts::default(); 4];
        c[3].wait_present = 5.0;
        c[3].wait_exposure = 4.0;
        assert!(FoundLayer::from_counts(p, 2, 2, c.clone(), vec![0.0; 2], vec![0.0; 2]).is_err());
        c[3].wait_exposure = 100.0;
        c[1].wait_n = 3.0;
        c[1].wait_exposure = 50.0;
        c[1].search_n[2] = 1.0;
        c[1].search_exposure[2] = 70.0;
        assert!(FoundLayer::from_counts(p, 2, 2, c.clone(), vec![0.0], vec![0.0; 2]).is_err());
        assert!(
            FoundLayer::from_counts(p, 2, 2, c.clone(), vec![0.0, -1.0], vec![0.0; 2]).is_err()
        );
        let layer = FoundLayer::from_counts(p, 2, 2, c, vec![0.0, 0.5], vec![0.0; 2]).unwrap();
        assert!(!layer.wait(1, 0).observed, "50 s < 60 s");
        assert!(layer.wait(1, 1).observed);
        assert_eq!(layer.wait(1, 1).dispersion, 0.5);
        assert!(layer.search(1, 0, 2).observed);
        // Too few cells to fit a prior: (α0, β0) with β0 raised to α0 over the pooled mean.
        let s = layer.search(1, 0, 2);
        let pooled = 1.5 / 71.0;
        assert!((s.alpha - 1.5).abs() < 1e-12);
        assert!((s.beta - (0.5 / pooled + 70.0)).abs() < 1e-9);
    }

    #[test]
    fn priors_fitted_to_many_cells_follow_the_spread_of_the_rates() {
        // 40 cells watched 1000 s each: half with rate 0.01, half with 0.001.
        let p = FoundParams::default();
        let counts: Vec<FoundCounts> = (0..40)
            .map(|k| FoundCounts {
                wait_n: if k % 2 == 0 { 10.0 } else { 1.0 },
                wait_exposure: 1000.0,
                ..FoundCounts::default()
            })
            .collect();
        let layer = FoundLayer::from_counts(p, 40, 1, counts, vec![0.0], vec![0.0]).unwrap();
        let (a, b) = layer.priors[0].wait;
        // Mean 0.0055; the rates' variance 2.0e-5 gives a ≈ 0.0055² / 2.0e-5 ≈ 1.5.
        assert!((a / b - 0.0055).abs() < 1e-12);
        assert!(a > 1.0 && a < 2.5, "{a}");
        // A cell with nothing in 1000 s is then far below the pooled mean.
        assert!(layer.wait(1, 0).rate() < 0.003);
    }

    #[test]
    fn an_unobserved_heading_takes_the_nearest_observed_headings_of_its_cell() {
        let g = GridGeometry::new(2, 1, 1.0, [0.0; 3]).unwrap();
        let mut counts = vec![FoundCounts::default(); 2];
        // Cell 0: heading 0 (east) watched for 100 s with 5 finds, heading 2 (north) for
        // 300 s with 3, the rest never. Cell 1: nothing.
        counts[0].search_exposure[0] = 100.0;
        counts[0].search_n[0] = 5.0;
        counts[0].search_exposure[2] = 300.0;
        counts[0].search_n[2] = 3.0;
        let layer =
            FoundLayer::from_counts(FoundParams::default(), 2, 1, counts, vec![0.0], vec![0.0])
                .unwrap();
        let field = layer.field(g, 0);
        let at = |x: f64, deg: f64| field.search_at(Point::new(x, 0.5), deg.to_radians());
        let east = layer.search(0, 0, 0);
        let north = layer.search(0, 0, 2);
        // Observed headings are their own.
        assert_eq!(at(0.5, 0.0), Some(east));
        assert_eq!(at(0.5, 90.0), Some(north));
        // −45° (heading 7) is next to east only; 45° (heading 1) lies between the two, and so
        // (135° from each) does 225°: their mean.
        assert_eq!(at(0.5, -45.0), Some(east));
        assert_eq!(at(0.5, 225.0), at(0.5, 45.0));
        let between = at(0.5, 45.0).unwrap();
        assert!(between.observed);
        assert!((between.alpha - 0.5 * (east.alpha + north.alpha)).abs() < 1e-12);
        assert!((between.beta - 0.5 * (east.beta + north.beta)).abs() < 1e-12);
        // West (heading 4) is 90° from north, 180° from east: north's.
        assert_eq!(at(0.5, 180.0), Some(north));
        // A cell with no observed heading expects nobody.
        assert_eq!(at(1.5, 0.0), None);
        // The layer answers as the field does (`model query` asks the layer).
        for cell in 0..2 {
            for d in 0..HEADINGS {
                assert_eq!(
                    layer.planned_search(cell, 0, d),
                    field.planned_search(cell, d)
                );
            }
        }
        // Only heading 0 observed: its opposite (180°) is 180° away on both sides, once.
        let mut only = vec![FoundCounts::default(); 2];
        only[0].search_exposure[0] = 100.0;
        let layer =
            FoundLayer::from_counts(FoundParams::default(), 2, 1, only, vec![0.0], vec![0.0])
                .unwrap();
        let field = layer.field(g, 0);
        let west = field
            .search_at(Point::new(0.5, 0.5), std::f64::consts::PI)
            .unwrap();
        assert_eq!(west, layer.search(0, 0, 0));
    }
}
