//! The people of a simulated run (docs/evaluation.md §2.2): where the simulator's people come from.
//!
//! - [`People::Truth`]: the demo world's truth process ([`TruthSampler`]): people who walk
//!   between entrances, lifts and rooms and sit for a while.
//! - [`People::Model`]: a people model's own rates ([`ModelPeople`]): in every admissible
//!   cell, people appear as a Poisson process at the cell's rate λ for the current time bin,
//!   each stands still at a uniform point of the cell (a free map point when one is found) for
//!   a dwell time ([`DEFAULT_DWELL`] by default). Unobserved cells produce nobody.
//! - [`People::Replay`]: a replayed track log ([`Replay`]): real pedestrian tracks, linearly
//!   interpolated between their points; a run starts at a chosen log time, and a log shorter
//!   than a run is looped (copies shifted by the log's span).
//! - [`People::Calibration`]: the model's own assumptions, for checking the simulator against
//!   the analysis: Poisson appearances at the planning bin's rates in every cell, a person
//!   appearing in a cell whose centre lies within r of the robot is found at once (no dwell,
//!   no 3 s rule). See [`super::sim`].
//!
//! Each run gets a [`Crowd`]: the people of its time window, activated as the clock advances.

use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::mix_seed;
use crate::world::{PathCache, Person, TruthSampler};
use person_search_core::grid::{GridGeometry, Point};
use person_search_core::model::{PeopleModel, RateField, TimeBins, TrackPoint};

/// Default dwell time of a model person, seconds: a model event is a track segment, which
/// lasts at most 20 s (docs/design.md §5), so a person standing for 20 s per event reproduces the
/// occupancy the model was learned from.
pub const DEFAULT_DWELL: f64 = 20.0;

const STREAM_TRUTH: u64 = 0x0074_7275_7468;
const STREAM_MODEL: u64 = 0x006d_6f64_656c;

/// Where the people of the simulated runs come from.
#[derive(Debug, Clone)]
pub enum People {
    /// The demo world's truth process.
    Truth(Box<TruthSampler>),
    /// A people model's rates with a dwell time.
    Model(ModelPeople),
    /// A replayed track log.
    Replay(Replay),
    /// The model's own assumptions (found on appearance within r).
    Calibration,
}

impl People {
    /// A short name for reports (`truth`, `model`, `replay`, `calibration`).
    pub fn kind(&self) -> &'static str {
        match self {
            People::Truth(_) => "truth",
            People::Model(_) => "model",
            People::Replay(_) => "replay",
            People::Calibration => "calibration",
        }
    }
}

/// People drawn from a model's rates: per time bin, the cells with a positive admissible rate
/// and their cumulative rates.
#[derive(Debug, Clone)]
pub struct ModelPeople {
    geometry: GridGeometry,
    bins_of_day: TimeBins,
    dwell: f64,
    /// Per bin: (cell, cumulative rate) of the positive cells, in flat order.
    bins: Vec<Vec<(usize, f64)>>,
    /// Map free space (the map's geometry), to place people on free points.
    free: Option<(GridGeometry, Arc<Vec<bool>>)>,
}

impl ModelPeople {
    /// People at `model`'s admissible rates, standing `dwell` seconds each. When `free` (the
    /// map's geometry and free cells) is given, people are placed on free points of their cell
    /// where one is found in a few tries.
    ///
    /// # Panics
    /// If `dwell` is not a positive finite number.
    pub fn new(
        model: &PeopleModel,
        dwell: f64,
        free: Option<(GridGeometry, Arc<Vec<bool>>)>,
    ) -> Self {
        assert!(dwell.is_finite() && dwell > 0.0, "dwell must be positive");
        let bins = (0..model.bins().count())
            .map(|b| {
                let field = model.rate_field(b);
                let mut acc = 0.0;
                field
                    .positive_cells()
                    .into_iter()
                    .map(|c| {
                        acc += field.rate(c);
                        (c, acc)
                    })
                    .collect()
            })
            .collect();
        Self {
            geometry: *model.geometry(),
            bins_of_day: *model.bins(),
            dwell,
            bins,
            free,
        }
    }

    /// The dwell time, seconds.
    pub fn dwell(&self) -> f64 {
        self.dwell
    }

    /// The largest total rate (people per second) of any bin.
    pub fn busiest_rate(&self) -> f64 {
        self.bins.iter().map(|b| bin_total(b)).fold(0.0, f64::max)
    }

    /// Total rate (people per second) of the bin containing time `t`.
    pub fn total_rate(&self, t: f64) -> f64 {
        bin_total(&self.bins[self.bin_index(t)])
    }

    fn bin_index(&self, t: f64) -> usize {
        self.bins_of_day.bin_of(t)
    }

    fn place(&self, cell: usize, rng: &mut ChaCha8Rng) -> Point {
        let (i, j) = self.geometry.coords(cell);
        let mut first = None;
        for _ in 0..8 {
            let p = self.geometry.grid_to_world(
                i as f64 + rng.random::<f64>(),
                j as f64 + rng.random::<f64>(),
            );
            first.get_or_insert(p);
            match &self.free {
                None => return p,
                Some((g, free)) => {
                    if g.index_of(p).is_some_and(|k| free[k]) {
                        return p;
                    }
                }
            }
        }
        first.unwrap_or_else(|| self.geometry.index_centre(cell))
    }
}

/// The total rate of a bin's (cell, cumulative rate) list: its last cumulative rate.
fn bin_total(bin: &[(usize, f64)]) -> f64 {
    bin.last().map_or(0.0, |&(_, c)| c)
}

/// One pedestrian track of a replayed log.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    id: u64,
    times: Vec<f64>,
    points: Vec<Point>,
}

impl Track {
    fn start(&self) -> f64 {
        self.times[0]
    }

    fn end(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// Position at log time `t`, from the point at index ≥ `*cursor` on (the cursor moves
    /// forward for increasing times, so a run costs O(1) per query).
    fn position(&self, t: f64, cursor: &mut usize) -> Option<Point> {
        if t < self.start() || t > self.end() {
            return None;
        }
        let n = self.times.len();
        if *cursor >= n || self.times[*cursor] > t {
            *cursor = self.times.partition_point(|&x| x <= t).saturating_sub(1);
        }
        while *cursor + 1 < n && self.times[*cursor + 1] <= t {
            *cursor += 1;
        }
        let k = *cursor;
        if k + 1 >= n {
            return Some(self.points[n - 1]);
        }
        let (t0, t1) = (self.times[k], self.times[k + 1]);
        let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
        Some(self.points[k].lerp(self.points[k + 1], f))
    }
}

/// Why a track log cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The log has no points.
    #[error("the track log has no points")]
    Empty,
    /// No point lies on the map.
    #[error(
        "none of the {points} track points lies on the map (map spans {map_min}–{map_max}, \
         tracks span {tracks_min}–{tracks_max}): is the log in the map's frame?"
    )]
    OffMap {
        /// Number of points.
        points: usize,
        /// Lower-left of the map.
        map_min: Point,
        /// Upper-right of the map.
        map_max: Point,
        /// Lower-left of the tracks.
        tracks_min: Point,
        /// Upper-right of the tracks.
        tracks_max: Point,
    },
}

/// A track log ready to be replayed.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    tracks: Vec<Track>,
    start: f64,
    end: f64,
    points: usize,
    on_map: usize,
}

impl Replay {
    /// The tracks of `points` (grouped by track id, sorted by time; repeated times keep the
    /// first point), checked against the map `geometry`.
    ///
    /// # Errors
    /// [`ReplayError::Empty`] for no points, [`ReplayError::OffMap`] when no point lies inside
    /// the map.
    pub fn new(points: &[TrackPoint], geometry: &GridGeometry) -> Result<Self, ReplayError> {
        if points.is_empty() {
            return Err(ReplayError::Empty);
        }
        let mut sorted: Vec<&TrackPoint> = points.iter().collect();
        sorted.sort_by(|a, b| a.track.cmp(&b.track).then(a.t.total_cmp(&b.t)));
        let mut tracks: Vec<Track> = Vec::new();
        let mut on_map = 0;
        let (mut lo, mut hi) = (
            Point::new(f64::INFINITY, f64::INFINITY),
            Point::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for p in sorted {
            let q = Point::new(p.x, p.y);
            lo = Point::new(lo.x.min(q.x), lo.y.min(q.y));
            hi = Point::new(hi.x.max(q.x), hi.y.max(q.y));
            if geometry.index_of(q).is_some() {
                on_map += 1;
            }
            match tracks.last_mut() {
                Some(t) if t.id == p.track => {
                    if p.t > t.end() {
                        t.times.push(p.t);
                        t.points.push(q);
                    }
                }
                _ => tracks.push(Track {
                    id: p.track,
                    times: vec![p.t],
                    points: vec![q],
                }),
            }
        }
        if on_map == 0 {
            let (map_min, map_max) = geometry.world_bounds();
            return Err(ReplayError::OffMap {
                points: points.len(),
                map_min,
                map_max,
                tracks_min: lo,
                tracks_max: hi,
            });
        }
        tracks.sort_by(|a, b| a.start().total_cmp(&b.start()).then(a.id.cmp(&b.id)));
        let start = tracks
            .iter()
            .map(Track::start)
            .fold(f64::INFINITY, f64::min);
        let end = tracks
            .iter()
            .map(Track::end)
            .fold(f64::NEG_INFINITY, f64::max);
        Ok(Self {
            tracks,
            start,
            end,
            points: points.len(),
            on_map,
        })
    }

    /// First log time, seconds.
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Last log time, seconds.
    pub fn end(&self) -> f64 {
        self.end
    }

    /// The loop period: the log's span (at least 1 s).
    pub fn span(&self) -> f64 {
        (self.end - self.start).max(1.0)
    }

    /// Number of tracks.
    pub fn tracks(&self) -> usize {
        self.tracks.len()
    }

    /// Number of points, and how many of them lie inside the map.
    pub fn points(&self) -> (usize, usize) {
        (self.points, self.on_map)
    }
}

/// One person of a run.
#[derive(Debug, Clone)]
enum Walker {
    /// A truth person.
    Truth(Person),
    /// A model person standing still.
    Still { at: Point, appear: f64, vanish: f64 },
    /// A replayed track shifted by `shift` seconds (position at t is the track's at t − shift).
    Track {
        track: usize,
        shift: f64,
        cursor: usize,
    },
}

/// An active person: the walker and the start of its current continuous visibility.
#[derive(Debug, Clone)]
struct Active {
    id: u64,
    walker: Walker,
    vanish: f64,
    visible_since: Option<f64>,
}

/// The people of one run, activated as the clock advances.
#[derive(Debug, Clone)]
pub struct Crowd<'a> {
    source: Source<'a>,
    /// Walkers not yet active, sorted by appearance, with their appear/vanish times; `next` is
    /// the first one not yet activated.
    pending: Vec<(f64, f64, Walker)>,
    next: usize,
    active: Vec<Active>,
    next_id: u64,
}

#[derive(Debug, Clone)]
enum Source<'a> {
    Fixed,
    Replay(&'a Replay),
    Model {
        people: &'a ModelPeople,
        rng: Box<ChaCha8Rng>,
        /// Time of the next appearance (already drawn), and its cell.
        next: Option<(f64, usize)>,
    },
    Calibration(&'a RateField),
}

impl<'a> Crowd<'a> {
    /// The crowd of a run over `[t0, t1]` (clock seconds) from `people`, seeded by `seed`.
    /// `plan_rates` (the planning bin's rates) are the rates of [`People::Calibration`];
    /// `cache` speeds up the truth's walking paths (it does not change the result).
    pub fn new(
        people: &'a People,
        plan_rates: &'a RateField,
        t0: f64,
        t1: f64,
        seed: u64,
        cache: &mut PathCache,
    ) -> Self {
        let mut crowd = Self {
            source: Source::Fixed,
            pending: Vec::new(),
            next: 0,
            active: Vec::new(),
            next_id: 0,
        };
        match people {
            People::Truth(sampler) => {
                let persons = sampler.sample_seeded(mix_seed(seed, &[STREAM_TRUTH]), t0, t1, cache);
                crowd.pending = persons
                    .into_iter()
                    .map(|p| (p.appear(), p.vanish(), Walker::Truth(p)))
                    .collect();
            }
            People::Model(m) => {
                let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(seed, &[STREAM_MODEL]));
                let first = Self::draw_after(m, t0 - m.dwell, &mut rng);
                crowd.source = Source::Model {
                    people: m,
                    rng: Box::new(rng),
                    next: first,
                };
            }
            People::Replay(r) => {
                let span = r.span();
                let copies = ((t1 - r.start) / span).ceil().max(0.0) as usize + 1;
                for m in 0..copies {
                    let shift = m as f64 * span;
                    for (k, tr) in r.tracks.iter().enumerate() {
                        let (a, b) = (tr.start() + shift, tr.end() + shift);
                        if b >= t0 && a <= t1 {
                            crowd.pending.push((
                                a,
                                b,
                                Walker::Track {
                                    track: k,
                                    shift,
                                    cursor: 0,
                                },
                            ));
                        }
                    }
                }
                crowd
                    .pending
                    .sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
                crowd.source = Source::Replay(r);
            }
            People::Calibration => crowd.source = Source::Calibration(plan_rates),
        }
        crowd
    }

    /// The next appearance of a model person strictly after `t` (Poisson, piecewise constant
    /// rate per bin), or `None` when no bin of the period has anyone.
    fn draw_after(m: &ModelPeople, mut t: f64, rng: &mut ChaCha8Rng) -> Option<(f64, usize)> {
        // At most one period of empty bins is skipped.
        let give_up = t + m.bins_of_day.period() + m.bins_of_day.bin_length();
        loop {
            let bin = &m.bins[m.bin_index(t)];
            let total = bin.last().map_or(0.0, |&(_, c)| c);
            let end = m.bins_of_day.next_boundary(t);
            if total > 0.0 {
                let gap = -(1.0 - rng.random::<f64>()).ln() / total;
                if t + gap < end {
                    let u = rng.random::<f64>() * total;
                    let k = bin.partition_point(|&(_, c)| c <= u).min(bin.len() - 1);
                    return Some((t + gap, bin[k].0));
                }
            }
            t = end;
            if t > give_up {
                return None;
            }
        }
    }

    /// The calibration rates, when this is a calibration crowd.
    pub fn calibration(&self) -> Option<&'a RateField> {
        match self.source {
            Source::Calibration(r) => Some(r),
            _ => None,
        }
    }

    /// Activates everyone who has appeared by `t` and drops who has vanished before it.
    fn advance(&mut self, t: f64) {
        if let Source::Model { people, rng, next } = &mut self.source {
            while let Some((at, cell)) = *next {
                if at > t {
                    break;
                }
                let p = people.place(cell, rng);
                self.active.push(Active {
                    id: self.next_id,
                    walker: Walker::Still {
                        at: p,
                        appear: at,
                        vanish: at + people.dwell,
                    },
                    vanish: at + people.dwell,
                    visible_since: None,
                });
                self.next_id += 1;
                *next = Self::draw_after(people, at, rng);
            }
        }
        while let Some((appear, vanish, w)) = self.pending.get(self.next) {
            if *appear > t {
                break;
            }
            self.active.push(Active {
                id: self.next_id,
                walker: w.clone(),
                vanish: *vanish,
                visible_since: None,
            });
            self.next_id += 1;
            self.next += 1;
        }
        self.active.retain(|a| a.vanish >= t);
    }

    /// Advances to time `t` and updates who is visible (`visible(position)`), returning the
    /// person found first among those visible for at least `confirm` seconds.
    pub(crate) fn observe(
        &mut self,
        t: f64,
        confirm: f64,
        mut visible: impl FnMut(Point) -> bool,
    ) -> Option<(u64, f64, Point)> {
        self.advance(t);
        let replay = match self.source {
            Source::Replay(r) => Some(r),
            _ => None,
        };
        let mut best: Option<(u64, f64, Point)> = None;
        for a in &mut self.active {
            let pos = match &mut a.walker {
                Walker::Truth(p) => p.position(t),
                Walker::Still { at, appear, vanish } => {
                    (t >= *appear && t <= *vanish).then_some(*at)
                }
                Walker::Track {
                    track,
                    shift,
                    cursor,
                } => replay.and_then(|r| r.tracks[*track].position(t - *shift, cursor)),
            };
            let seen = pos.is_some_and(&mut visible);
            if !seen {
                a.visible_since = None;
                continue;
            }
            let since = *a.visible_since.get_or_insert(t);
            if t - since >= confirm - 1e-9 {
                let when = since + confirm;
                if best.is_none_or(|(_, bt, _)| when < bt) {
                    best = pos.map(|p| (a.id, when, p));
                }
            }
        }
        best
    }

    /// Number of people currently active.
    pub fn active(&self) -> usize {
        self.active.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use person_search_core::model::ModelParams;

    #[test]
    fn model_draws_cross_bins_whose_length_is_not_whole_seconds() {
        // With 100.1 s bins, rounding used to put a bin's end at the current time, and the
        // draw never moved on (a hang). Every bin is busy here, so draws keep coming.
        let params = ModelParams {
            bin_length: 100.1,
            ..ModelParams::default()
        };
        let g = GridGeometry::new(4, 4, 1.0, [0.0; 3]).unwrap();
        let mut model = PeopleModel::new(g, &params).unwrap();
        for bin in 0..model.bins().count() {
            model.observe(5, bin, 1000.0, 10.0);
        }
        let people = ModelPeople::new(&model, 20.0, None);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut t = 0.0;
        for _ in 0..5_000 {
            let (next, cell) = Crowd::draw_after(&people, t, &mut rng).unwrap();
            assert!(next > t && cell == 5, "{t} -> {next} in cell {cell}");
            t = next;
        }
        assert!(t > 20.0 * 100.1, "the draws crossed many bins (t = {t})");
    }
}
