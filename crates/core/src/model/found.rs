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

use super::{ModelError, RateField, TimeBins};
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
    /// seen, seconds (default: 5).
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
            max_gap: 5.0,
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
        let check = |name: &'static str, v: f64, positive: bool| {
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
        };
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
        if self.sample > 1.0 {
            return Err(ModelError::BadParam {
                name: "sample",
                value: self.sample,
                expected: "at most 1 second",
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
}

impl FoundLayer {
    /// An empty layer (nothing observed) for `cells` × `bins`.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn new(params: FoundParams, cells: usize, bins: usize) -> Result<Self, ModelError> {
        params.validate()?;
        Ok(Self {
            params,
            cells,
            bins,
            counts: vec![FoundCounts::default(); cells * bins],
        })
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
        Ok(Self {
            params,
            cells,
            bins,
            counts,
        })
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
        WaitFound {
            alpha: p.alpha0 + c.wait_n,
            beta: p.beta0 + (c.wait_exposure - c.wait_present).max(0.0),
            present: c.wait_present / (c.wait_exposure + p.beta0),
            exposure: c.wait_exposure,
            observed: c.wait_exposure >= p.min_exposure && c.wait_exposure > 0.0,
        }
    }

    /// The search posterior of one (cell, bin, heading): (α, β, observed).
    pub fn search(&self, cell: usize, bin: usize, heading: usize) -> SearchFound {
        let c = self.at(cell, bin);
        let p = &self.params;
        let e = c.search_exposure[heading];
        SearchFound {
            alpha: p.alpha0 + c.search_n[heading],
            beta: p.beta0 + e,
            exposure: e,
            observed: e >= p.min_exposure && e > 0.0,
        }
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
        }
    }

    /// The same layer merged into one bin (the whole-day model): counts summed over bins.
    pub fn merged(&self) -> Self {
        let mut counts = vec![FoundCounts::default(); self.cells];
        for b in 0..self.bins {
            for (c, out) in counts.iter_mut().enumerate() {
                let s = self.at(c, b);
                out.wait_n += s.wait_n;
                out.wait_present += s.wait_present;
                out.wait_exposure += s.wait_exposure;
                for d in 0..HEADINGS {
                    out.search_n[d] += s.search_n[d];
                    out.search_exposure[d] += s.search_exposure[d];
                }
            }
        }
        Self {
            params: self.params,
            cells: self.cells,
            bins: 1,
            counts,
        }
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

    /// Posterior predictive probability that nobody has been found `t` seconds after arrival:
    /// 1 before τ, then (1 − p0)·(β/(β + t − τ))^α.
    pub fn survival(&self, t: f64, tau: f64) -> f64 {
        if t < tau {
            return 1.0;
        }
        (1.0 - self.present) * (self.beta / (self.beta + (t - tau))).powf(self.alpha)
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
}

impl FoundField {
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

    /// The search posterior at `p` for a robot heading `yaw` (radians, map frame), when that
    /// (cell, heading) is observed.
    pub fn search_at(&self, p: Point, yaw: f64) -> Option<SearchFound> {
        let g = self.geometry();
        let k = g.index_of(p)?;
        let d = heading_index(g.frame().yaw_to_local(yaw));
        let s = self.search[k][d];
        s.observed.then_some(s)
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
    fn wait_survival_and_score() {
        let w = WaitFound {
            alpha: 2.5,
            beta: 101.0,
            present: 0.2,
            exposure: 100.0,
            observed: true,
        };
        assert_eq!(w.survival(2.9, 3.0), 1.0);
        assert!((w.survival(3.0, 3.0) - 0.8).abs() < 1e-15);
        let s = w.survival(13.0, 3.0);
        assert!((s - 0.8 * (101.0f64 / 111.0).powf(2.5)).abs() < 1e-15);
        let score = w.score(3.0);
        assert!((score - (-(w.survival(63.0, 3.0)).ln() / 63.0)).abs() < 1e-15);
    }

    #[test]
    fn layer_validation_and_merge() {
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
        let mut c = vec![FoundCounts::default(); 4];
        c[3].wait_present = 5.0;
        c[3].wait_exposure = 4.0;
        assert!(FoundLayer::from_counts(p, 2, 2, c.clone()).is_err());
        c[3].wait_exposure = 100.0;
        c[1].wait_n = 3.0;
        c[1].wait_exposure = 50.0;
        c[1].search_n[2] = 1.0;
        c[1].search_exposure[2] = 70.0;
        let layer = FoundLayer::from_counts(p, 2, 2, c).unwrap();
        let m = layer.merged();
        assert_eq!(m.bins(), 1);
        assert_eq!(m.at(1, 0).wait_exposure, 150.0);
        assert_eq!(m.at(1, 0).wait_n, 3.0);
        assert!(m.wait(1, 0).observed);
        assert!(!layer.wait(1, 0).observed, "50 s < 60 s");
        assert!(layer.search(1, 0, 2).observed);
        assert!((layer.search(1, 0, 2).rate() - 1.5 / 71.0).abs() < 1e-15);
    }
}
