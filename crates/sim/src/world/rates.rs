//! The truth's expected rates per cell and time bin, in the people model's own units.
//!
//! The people model (docs/design.md §5) counts *track events*: a track is cut into segments (a new one when
//! the person has moved more than 1 m from the segment's first position or the segment has lasted
//! 20 s) and each segment is one event at its first position and time. [`TruthRates`] applies
//! the same rule to the *true* trajectories of the truth process, sampled every 0.2 s, with a
//! perfect sensor that sees everybody everywhere: `event_rate` is then the rate a model learned
//! from perfect observation converges to. `occupancy` is the mean number of persons in the cell.
//! Both are Monte Carlo estimates over [`RateParams::days`] simulated days.

use super::people::{PathCache, Person, TruthSampler};
use super::rng::{STREAM_RATES, sub_seed};
use super::truth_rates::TruthRates;
use person_search_core::grid::Point;
use person_search_core::model::TimeBins;

/// How the expected rates are estimated.
#[derive(Debug, Clone, PartialEq)]
pub struct RateParams {
    /// Cell side, metres (default 1, the model's default).
    pub cell_size: f64,
    /// Time bin, seconds (default 3600).
    pub bin_length: f64,
    /// Simulated days (default 20).
    pub days: usize,
    /// Sampling step of the walking trajectories, seconds (default 0.2).
    pub step: f64,
    /// A segment ends when the person is farther than this from its first position, metres
    /// (default 1).
    pub split_distance: f64,
    /// A segment ends when it has lasted this long, seconds (default 20).
    pub split_duration: f64,
}

impl Default for RateParams {
    fn default() -> Self {
        Self {
            cell_size: 1.0,
            bin_length: 3600.0,
            days: 20,
            step: 0.2,
            split_distance: 1.0,
            split_duration: 20.0,
        }
    }
}

/// Rounds to 4 significant digits (the estimate is not more precise, and the file stays small).
fn round4(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return if x.is_finite() { 0.0 } else { x };
    }
    let e = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(3 - e);
    (x * scale).round() / scale
}

struct Accumulator<'a> {
    r: &'a TruthRates,
    bins: TimeBins,
    events: Vec<Vec<f64>>,
    occupancy: Vec<Vec<f64>>,
}

impl Accumulator<'_> {
    fn cell(&self, p: Point) -> Option<usize> {
        self.r.cell_of(p).map(|(i, j)| j * self.r.width + i)
    }

    fn event(&mut self, t: f64, p: Point) {
        if let Some(c) = self.cell(p) {
            let b = self.bins.bin_of(t);
            self.events[b][c] += 1.0;
        }
    }

    fn presence(&mut self, p: Point, mut t0: f64, t1: f64) {
        let Some(c) = self.cell(p) else { return };
        while t0 < t1 {
            let b = self.bins.bin_of(t0);
            let e = t1.min(self.bins.next_boundary(t0));
            self.occupancy[b][c] += e - t0;
            t0 = e;
        }
    }
}

/// Runs the segmentation over one person's trajectory within `[w0, w1)`.
fn walk_person(acc: &mut Accumulator<'_>, p: &Person, w0: f64, w1: f64, params: &RateParams) {
    let t_first = p.appear().max(w0);
    let t_last = p.vanish().min(w1);
    if t_last <= t_first {
        return;
    }
    let (still0, still1) = p.stay().map_or((f64::INFINITY, f64::INFINITY), |s| {
        let settle = 1f64.min(0.5 * (s.leave - s.arrive));
        (s.arrive + settle, s.leave - settle)
    });
    let mut seg: Option<(f64, Point)> = None;
    let mut t = t_first;
    while t < t_last {
        let Some(q) = p.position(t) else { break };
        let new_segment = seg.is_none_or(|(t0, p0)| {
            q.distance(p0) > params.split_distance || t - t0 >= params.split_duration
        });
        if new_segment {
            seg = Some((t, q));
            acc.event(t, q);
        }
        let mut next = t + params.step;
        if t >= still0 && t < still1 {
            // Sitting still: nothing changes until the segment's duration runs out or the person
            // gets up.
            let seg_end = seg.map_or(next, |(t0, _)| t0 + params.split_duration);
            next = next.max(seg_end.min(still1));
        }
        let next = next.min(t_last);
        acc.presence(q, t, next);
        if next <= t {
            break;
        }
        t = next;
    }
}

impl TruthSampler {
    /// Estimates the expected event rates and occupancy per cell and bin by simulating
    /// `params.days` days of the process (each day an independent sample of the window
    /// `[86400 d, 86400 (d + 1))`, seeded from `(seed, d)`), with a perfect sensor.
    ///
    /// The cells are aligned with the map origin (the world-axis bounds of a rotated map) and
    /// cover the whole map.
    ///
    /// # Panics
    /// If `params` has a non-positive cell size, bin length, step or split duration, or a bin
    /// length that does not divide the period.
    pub fn expected_rates(&self, params: &RateParams, seed: u64) -> TruthRates {
        assert!(params.cell_size > 0.0 && params.bin_length > 0.0 && params.step > 0.0);
        assert!(params.split_duration > 0.0);
        let period = self.truth().time.period;
        let bins = (period / params.bin_length).round() as usize;
        assert!(
            bins >= 1 && (bins as f64 * params.bin_length - period).abs() < 1e-6,
            "bin length must divide the period"
        );
        let geometry = self.space().geometry();
        let (min, max) = geometry.world_bounds();
        let origin = if geometry.frame().is_rotated() {
            [min.x, min.y]
        } else {
            let o = geometry.origin();
            [o[0], o[1]]
        };
        let width = ((max.x - origin[0]) / params.cell_size - 1e-9)
            .ceil()
            .max(1.0) as usize;
        let height = ((max.y - origin[1]) / params.cell_size - 1e-9)
            .ceil()
            .max(1.0) as usize;
        let cells = width * height;
        let mut rates = TruthRates {
            definition: "event_rate: expected track events per second (segments of the true \
                         trajectories sampled every 0.2 s, a new segment after 1 m or 20 s, one \
                         event at each segment's first position), as seen by a perfect sensor; \
                         occupancy: mean number of persons in the cell"
                .into(),
            cell_size: params.cell_size,
            origin,
            width,
            height,
            bin_length: params.bin_length,
            period,
            days: params.days,
            event_rate: vec![vec![0.0; cells]; bins],
            occupancy: vec![vec![0.0; cells]; bins],
        };
        let mut acc = Accumulator {
            bins: TimeBins::new(params.bin_length, period).expect("checked above"),
            events: vec![vec![0.0; cells]; bins],
            occupancy: vec![vec![0.0; cells]; bins],
            r: &rates,
        };
        let mut cache = PathCache::default();
        for d in 0..params.days {
            let w0 = d as f64 * period;
            let w1 = w0 + period;
            let base = sub_seed(seed, &[STREAM_RATES, d as u64]);
            for p in self.sample_seeded(base, w0, w1, &mut cache) {
                walk_person(&mut acc, &p, w0, w1, params);
            }
        }
        let exposure = (params.days.max(1) as f64) * params.bin_length;
        let events = std::mem::take(&mut acc.events);
        let occupancy = std::mem::take(&mut acc.occupancy);
        for (b, row) in events.iter().enumerate() {
            for (c, &n) in row.iter().enumerate() {
                rates.event_rate[b][c] = round4(n / exposure);
                rates.occupancy[b][c] = round4(occupancy[b][c] / exposure);
            }
        }
        rates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding() {
        assert_eq!(round4(0.0), 0.0);
        assert_eq!(round4(0.000_123_456), 0.000_123_5);
        assert_eq!(round4(98_765.0), 98_770.0);
        assert_eq!(round4(-1.234_56), -1.235);
    }

    #[test]
    fn lookups() {
        let r = TruthRates {
            definition: String::new(),
            cell_size: 1.0,
            origin: [0.0, 0.0],
            width: 3,
            height: 2,
            bin_length: 3600.0,
            period: 86_400.0,
            days: 1,
            event_rate: (0..24).map(|b| vec![f64::from(b); 6]).collect(),
            occupancy: vec![vec![0.5; 6]; 24],
        };
        assert_eq!(r.cell_of(Point::new(2.5, 1.5)), Some((2, 1)));
        assert_eq!(r.cell_of(Point::new(3.0, 0.0)), None);
        assert_eq!(r.bin_of(86_400.0 + 3.5 * 3600.0), 3);
        assert_eq!(r.event_rate_at(Point::new(0.2, 0.2), 5), Some(5.0));
        assert_eq!(r.occupancy_at(Point::new(0.2, 0.2), 5), Some(0.5));
        // Centres within 1 m of (1.5, 0.5): (0.5,0.5), (1.5,0.5), (2.5,0.5), (1.5,1.5).
        assert_eq!(r.event_rate_in_disc(Point::new(1.5, 0.5), 1.0, 2), 8.0);
    }
}
