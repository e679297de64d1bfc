//! Learning the found-person layer ([`super::found`]) from a robot's logs or fixed sensors
//! (`docs/found-model.md` derives the estimators and lists their assumptions).
//!
//! 1. **Watches.** On the learner's step grid (Δσ, shifted time as in [`super::learn`]), a
//!    model cell is *watched* during step k when its whole detection zone was in view of the
//!    observer: for a robot, its centre lies within `training_range − r` of the robot's pose
//!    at the step's middle and every point of the zone (the centre and 16 points at r/2 and r,
//!    as far as they are on the grid and in view from the centre) is in line of sight from the
//!    robot; a fixed sensor watches every mask cell all the time. Consecutive watched steps
//!    make a watch.
//! 2. **Tracks** are replayed on a grid of [`FoundParams::sample`] seconds, linearly
//!    interpolated between points at most [`FoundParams::max_gap`] apart (longer gaps: the
//!    person is not seen).
//! 3. **Waiting.** For every cell, the *visibility runs* of every track relative to a virtual
//!    observer at the cell's centre (within r and in line of sight, sample after sample). A run
//!    of at least τ starting at s inside a watch, at least `lead` after the watch began and τ
//!    before it ends, is an arrival. Arrival times u at which some run covers [u, u + τ] are
//!    "someone findable is there". Exposure: the same eligible part of every watch.
//! 4. **Searching.** For every cell, heading and step k, a virtual robot crosses the cell's
//!    centre at the step's middle u_c at v̄; the pass is usable when every cell the virtual
//!    robot is in over [u_c − H, u_c + h] (H = h + τ + lead) was watched at that time. A track
//!    whose visibility run relative to the moving virtual robot first reaches τ within
//!    [u_c − h, u_c + h] is one find; every usable pass adds 2h seconds of exposure.
//!
//! Every count goes to the time bin of the step it falls in, as in the occurrence layer.

use std::collections::HashMap;

use rayon::prelude::*;

use super::PeopleModel;
use super::field::for_each_disc_row;
use super::found::{FoundLayer, FoundParams, HEADINGS, heading_vector};
use super::learn::{PoseCursor, check_mask, check_poses};
use super::learn_input::{LearnError, LearnParams, Pose, TrackPoint};
use crate::grid::{GridGeometry, Point};
use crate::sight::Sightlines;

/// What learning the found layer did (for the command's report).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct FoundStats {
    /// Tracks replayed.
    pub tracks: usize,
    /// Cell-seconds of waiting exposure.
    pub wait_exposure: f64,
    /// Arrivals counted.
    pub arrivals: f64,
    /// Search finds counted.
    pub search_finds: f64,
    /// Cells observed for waiting in at least one bin.
    pub observed_cells: usize,
    /// How much a second search pass through a cell finds after a first that found nobody,
    /// at the lags of [`REVISIT_LAGS`] (pooled over the bins).
    pub revisit: RevisitStats,
}

/// Lags between two virtual search passes of the same cell at which [`RevisitStats`] compares
/// them, seconds: the times a tree takes to come back to a stretch it searched (a wait of a
/// few tens of seconds, a search to a nearby place and back).
pub const REVISIT_LAGS: [f64; 4] = [10.0, 20.0, 40.0, 80.0];

/// Do people stay? Over all pairs of usable virtual search passes of one cell, the second
/// `lag` seconds after the first ([`REVISIT_LAGS`]): how often the second finds someone after
/// a first that found nobody, against how often it would if the two passes were independent.
/// The expectation is taken per cell and pair of headings (the first pass's empty pairs times
/// that stratum's share of second passes with a find) and summed, so that busy and quiet cells
/// pooled together do not make passes look dependent (the observed-over-expected ratio of a
/// Mantel–Haenszel test; pooled over time, see below). About 1 where people pass by at a
/// steady rate (each pass is a fresh chance); far below 1 where they sit or stand (a stretch
/// searched in vain stays empty), and below 1 too where they come in bursts with quiet spells
/// between (a pass that found nobody was most likely made in a quiet spell, and so is the next
/// one soon after: about 0.8 for ten-minute bursts every half hour). The search law, composing
/// a tree's searches as independent, knows neither (`docs/found-model.md`, "Searching a
/// stretch twice"). `None` where no second pass found anyone.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct RevisitStats {
    /// Both passes in the same heading, per lag.
    pub same_heading: [RevisitRatio; 4],
    /// The second pass in one of the seven other headings, per lag.
    pub other_heading: [RevisitRatio; 4],
}

/// One lag's comparison in [`RevisitStats`].
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct RevisitRatio {
    /// Pairs of usable passes.
    pub pairs: f64,
    /// Pairs whose first pass found nobody.
    pub first_empty: f64,
    /// Pairs whose second pass found someone.
    pub second_found: f64,
    /// Pairs whose first pass found nobody and whose second found someone.
    pub found_after_empty: f64,
    /// The same count expected if the passes were independent within each cell and pair of
    /// headings.
    pub expected_after_empty: f64,
    /// `found_after_empty / expected_after_empty`.
    pub ratio: Option<f64>,
}

impl RevisitRatio {
    fn finish(mut self) -> Self {
        self.ratio = (self.expected_after_empty > 0.0)
            .then(|| self.found_after_empty / self.expected_after_empty);
        self
    }
}

/// Counts [`RevisitStats`] from the usable passes' step intervals (per cell and heading) and
/// the sorted, deduplicated finds `(step, cell, bin, heading)`.
fn revisit_stats(
    usable: &[Vec<(i64, i64)>],
    finds: &[(i64, usize, usize, usize)],
    ds: f64,
) -> RevisitStats {
    let mut found: Vec<Vec<i64>> = vec![Vec::new(); usable.len()];
    for &(k, c, _, d) in finds {
        found[c * HEADINGS + d].push(k);
    }
    // Finds of a pass list inside sorted intervals (both sorted).
    let inside = |ks: &[i64], iv: &[(i64, i64)], shift: i64| -> f64 {
        iv.iter()
            .map(|&(a, b)| {
                let lo = ks.partition_point(|&k| k < a + shift);
                let hi = ks.partition_point(|&k| k <= b + shift);
                (hi - lo) as f64
            })
            .sum()
    };
    let mut out = RevisitStats::default();
    for (i, &lag) in REVISIT_LAGS.iter().enumerate() {
        let l = ((lag / ds).round() as i64).max(1);
        for c in 0..usable.len() / HEADINGS {
            for d1 in 0..HEADINGS {
                let u1 = &usable[c * HEADINGS + d1];
                if u1.is_empty() {
                    continue;
                }
                for d2 in 0..HEADINGS {
                    let u2: Vec<(i64, i64)> = usable[c * HEADINGS + d2]
                        .iter()
                        .map(|&(a, b)| (a - l, b - l))
                        .collect();
                    // First passes k with a usable second pass at k + l.
                    let both = intersect(u1, &u2);
                    if both.is_empty() {
                        continue;
                    }
                    let (f1, f2) = (&found[c * HEADINGS + d1], &found[c * HEADINGS + d2]);
                    let pairs: f64 = both.iter().map(|&(a, b)| (b - a + 1) as f64).sum();
                    let first = inside(f1, &both, 0);
                    let second = inside(f2, &both, l);
                    // Pairs with a find at both passes.
                    let twice: f64 = both
                        .iter()
                        .map(|&(a, b)| {
                            let lo = f1.partition_point(|&k| k < a);
                            let hi = f1.partition_point(|&k| k <= b);
                            f1[lo..hi]
                                .iter()
                                .filter(|&&k| f2.binary_search(&(k + l)).is_ok())
                                .count() as f64
                        })
                        .sum();
                    let x = if d1 == d2 {
                        &mut out.same_heading[i]
                    } else {
                        &mut out.other_heading[i]
                    };
                    x.pairs += pairs;
                    x.first_empty += pairs - first;
                    x.second_found += second;
                    x.found_after_empty += second - twice;
                    x.expected_after_empty += (pairs - first) * second / pairs;
                }
            }
        }
        out.same_heading[i] = out.same_heading[i].finish();
        out.other_heading[i] = out.other_heading[i].finish();
    }
    out
}

/// Longest piece of a watch over which the spread of the counts over time is measured,
/// seconds: a rate is taken as constant within five minutes.
const SPREAD_WINDOW: f64 = 300.0;

/// Length of the alternating blocks of time that split the log into two halves for
/// cross-fitting the local priors' shapes ([`FoundLayer::cross_fit_local_shapes`]), seconds:
/// long against the few seconds a person takes from one cell's disc to a neighbour's, so the
/// halves rarely share a person; short against a bin, so both halves see the same hours.
const SPLIT_BLOCK: f64 = 60.0;

/// The counts of the whole log and of its two halves (alternating [`SPLIT_BLOCK`]s).
struct Tally {
    layer: FoundLayer,
    halves: [FoundLayer; 2],
    /// Step length, seconds.
    ds: f64,
}

impl Tally {
    fn new(f: &FoundParams, cells: usize, bins: usize, ds: f64) -> Result<Self, LearnError> {
        let half = FoundParams {
            min_exposure: f.min_exposure / 2.0,
            ..*f
        };
        let new = |p: &FoundParams| FoundLayer::new(*p, cells, bins).map_err(LearnError::Param);
        Ok(Self {
            layer: new(f)?,
            halves: [new(&half)?, new(&half)?],
            ds,
        })
    }

    /// Applies `add` to the counts of (cell, bin) for step `k`, in the whole and in its half.
    fn add(
        &mut self,
        cell: usize,
        bin: usize,
        k: i64,
        add: impl Fn(&mut super::found::FoundCounts),
    ) {
        add(self.layer.at_mut(cell, bin));
        let half = ((k as f64 * self.ds / SPLIT_BLOCK).floor() as i64).rem_euclid(2) as usize;
        add(self.halves[half].at_mut(cell, bin));
    }
}

/// Watched step intervals `[a, b]` (inclusive, absolute step indices) of every model cell.
type Watches = Vec<Vec<(i64, i64)>>;

/// The learner's inputs shared by the robot and static cases.
struct Setup<'a> {
    model: &'a PeopleModel,
    sight: &'a Sightlines,
    free: &'a [bool],
    learn: &'a LearnParams,
    found: &'a FoundParams,
}

/// The zone points of every cell: its centre and 16 points at r/2 and r, those in view from
/// the centre.
fn zone_points(g: &GridGeometry, sight: &Sightlines, r: f64) -> Vec<Vec<Point>> {
    (0..g.len())
        .map(|c| {
            let centre = g.index_centre(c);
            let mut pts = vec![centre];
            for rho in [0.5, 1.0] {
                for d in 0..HEADINGS {
                    let a = d as f64 * std::f64::consts::FRAC_PI_4;
                    let p = Point::new(centre.x + rho * r * a.cos(), centre.y + rho * r * a.sin());
                    // Outside the grid is outside the world: nobody can be there.
                    if g.index_of(p).is_some() && sight.line_of_sight(centre, p) {
                        pts.push(p);
                    }
                }
            }
            pts
        })
        .collect()
}

fn push_step(w: &mut Vec<(i64, i64)>, k: i64) {
    match w.last_mut() {
        Some(last) if last.1 + 1 == k => last.1 = k,
        _ => w.push((k, k)),
    }
}

/// Learns the found layer from a mobile robot's logs and stores it in `model` (replacing any
/// found layer it had). `sight` holds the map's sight lines (what blocks the view), `free` the
/// model cells in free space.
///
/// # Errors
/// Invalid parameters, no poses, a non-finite or unsorted pose, a bad track point, or a mask of
/// the wrong length.
pub fn learn_found_from_robot(
    model: &mut PeopleModel,
    sight: &Sightlines,
    free: &[bool],
    poses: &[Pose],
    tracks: &[TrackPoint],
    learn: &LearnParams,
    found: &FoundParams,
) -> Result<FoundStats, LearnError> {
    learn.validate()?;
    found.validate().map_err(LearnError::Param)?;
    check_mask(model, free)?;
    check_poses(poses)?;
    let g = *model.geometry();
    let r = found.detection_radius;
    let reach = learn.training_range - r;
    let zones = zone_points(&g, sight, r);
    let (k0, k1) = step_span(poses[0].t, poses[poses.len() - 1].t, learn)?;
    let mut watches: Watches = vec![Vec::new(); g.len()];
    let mut cursor = PoseCursor::new(poses, learn.max_pose_gap);
    let mut cache: HashMap<(i64, i64, usize), bool> = HashMap::new();
    let q = 0.25;
    if reach >= 0.0 {
        for k in k0..=k1 {
            let middle = (k as f64 + 0.5) * learn.step - learn.time_offset;
            let Some(robot) = cursor.at_monotone(middle) else {
                continue;
            };
            let key = ((robot.x / q).floor() as i64, (robot.y / q).floor() as i64);
            for_each_disc_row(&g, robot, reach, |j, lo, hi| {
                for c in j * g.width() + lo..=j * g.width() + hi {
                    if !free[c] {
                        continue;
                    }
                    let seen = *cache
                        .entry((key.0, key.1, c))
                        .or_insert_with(|| zones[c].iter().all(|&z| sight.line_of_sight(robot, z)));
                    if seen {
                        push_step(&mut watches[c], k);
                    }
                }
            });
        }
    }
    let setup = Setup {
        model,
        sight,
        free,
        learn,
        found,
    };
    let (layer, stats) = count(&setup, &watches, tracks)?;
    model.set_found(layer).map_err(LearnError::Param)?;
    Ok(stats)
}

/// Learns the found layer from fixed sensors (every step of `span`, default the tracks' first
/// to last time, watches every cell of `mask`: the sensors see the whole map) and stores it in
/// `model`.
///
/// # Errors
/// Invalid parameters, a mask of the wrong length, no tracks and no span, or a bad track point.
pub fn learn_found_static(
    model: &mut PeopleModel,
    sight: &Sightlines,
    mask: &[bool],
    tracks: &[TrackPoint],
    span: Option<(f64, f64)>,
    learn: &LearnParams,
    found: &FoundParams,
) -> Result<FoundStats, LearnError> {
    learn.validate()?;
    found.validate().map_err(LearnError::Param)?;
    check_mask(model, mask)?;
    let g = *model.geometry();
    let (start, end) = if let Some((s, e)) = span {
        if !(s.is_finite() && e.is_finite() && s <= e) {
            return Err(LearnError::BadSpan { start: s, end: e });
        }
        (s, e)
    } else {
        {
            if tracks.is_empty() {
                return Err(LearnError::NoSpan);
            }
            if let Some(k) = tracks.iter().position(|p| !p.t.is_finite()) {
                return Err(LearnError::BadTrackPoint { index: k });
            }
            let lo = tracks.iter().map(|p| p.t).fold(f64::INFINITY, f64::min);
            let hi = tracks.iter().map(|p| p.t).fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        }
    };
    let (k0, k1) = step_span(start, end, learn)?;
    // A fixed sensor watches its whole map: every mask cell, over the whole span (zone points
    // on occupied cells hold nobody, and points off the grid are outside the world).
    let watches: Watches = (0..g.len())
        .map(|c| if mask[c] { vec![(k0, k1)] } else { Vec::new() })
        .collect();
    let setup = Setup {
        model,
        sight,
        free: mask,
        learn,
        found,
    };
    let (layer, stats) = count(&setup, &watches, tracks)?;
    model.set_found(layer).map_err(LearnError::Param)?;
    Ok(stats)
}

fn step_span(first: f64, last: f64, learn: &LearnParams) -> Result<(i64, i64), LearnError> {
    let k = |t: f64| ((t + learn.time_offset) / learn.step).floor();
    let (a, b) = (k(first), k(last));
    let n = b - a + 1.0;
    if !(n.is_finite() && n <= (1u64 << 40) as f64) {
        return Err(LearnError::TooManySteps { steps: n });
    }
    Ok((a as i64, b as i64))
}

/// Whether step `k` lies in one of the sorted, disjoint intervals.
fn contains(w: &[(i64, i64)], k: i64) -> bool {
    let i = w.partition_point(|iv| iv.1 < k);
    i < w.len() && w[i].0 <= k
}

/// Intersection of two sorted interval lists.
fn intersect(a: &[(i64, i64)], b: &[(i64, i64)]) -> Vec<(i64, i64)> {
    let (mut i, mut j) = (0, 0);
    let mut out = Vec::new();
    while i < a.len() && j < b.len() {
        let lo = a[i].0.max(b[j].0);
        let hi = a[i].1.min(b[j].1);
        if lo <= hi {
            out.push((lo, hi));
        }
        if a[i].1 < b[j].1 {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// One track resampled on the replay grid: sample index of the first sample, positions (None
/// across gaps).
struct Resampled {
    first: i64,
    points: Vec<Option<Point>>,
}

impl Resampled {
    fn at(&self, m: i64) -> Option<Point> {
        let i = m - self.first;
        if i < 0 {
            return None;
        }
        self.points.get(i as usize).copied().flatten()
    }

    fn last(&self) -> i64 {
        self.first + self.points.len() as i64 - 1
    }
}

/// The tracks grouped by id (id order, each in time order), in shifted time, resampled.
fn resample(
    tracks: &[TrackPoint],
    learn: &LearnParams,
    found: &FoundParams,
) -> Result<Vec<Resampled>, LearnError> {
    if let Some(k) = tracks
        .iter()
        .position(|p| !(p.t.is_finite() && p.x.is_finite() && p.y.is_finite()))
    {
        return Err(LearnError::BadTrackPoint { index: k });
    }
    let mut order: Vec<usize> = (0..tracks.len()).collect();
    order.sort_by_key(|&k| tracks[k].track);
    let dt = found.sample;
    let mut raw: Vec<Vec<&TrackPoint>> = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let id = tracks[order[start]].track;
        let mut end = start + 1;
        while end < order.len() && tracks[order[end]].track == id {
            end += 1;
        }
        let pts: Vec<&TrackPoint> = order[start..end].iter().map(|&k| &tracks[k]).collect();
        for (n, w) in pts.windows(2).enumerate() {
            if w[1].t < w[0].t {
                return Err(LearnError::UnsortedTrack {
                    track: id,
                    index: order[start + n + 1],
                });
            }
        }
        start = end;
        raw.push(pts);
    }
    let chains = stitch(raw, found);
    let mut out = Vec::new();
    for pts in chains {
        let t = |p: &TrackPoint| p.t + learn.time_offset;
        let (t0, t1) = (t(pts[0]), t(pts[pts.len() - 1]));
        let (m0, m1) = ((t0 / dt).ceil() as i64, (t1 / dt).floor() as i64);
        if m1 < m0 || m1 - m0 > 10_000_000 {
            continue;
        }
        let mut points = Vec::with_capacity((m1 - m0 + 1) as usize);
        let mut i = 0;
        for m in m0..=m1 {
            let s = m as f64 * dt;
            while i + 1 < pts.len() && t(pts[i + 1]) <= s {
                i += 1;
            }
            let a = pts[i];
            let p = if i + 1 >= pts.len() || t(a) == s {
                Some(Point::new(a.x, a.y))
            } else {
                let b = pts[i + 1];
                let (ta, tb) = (t(a), t(b));
                let bridged = a.track != b.track;
                if tb - ta > found.max_gap && !bridged {
                    None
                } else {
                    let f = if tb > ta { (s - ta) / (tb - ta) } else { 0.0 };
                    Some(Point::new(a.x, a.y).lerp(Point::new(b.x, b.y), f))
                }
            };
            points.push(p);
        }
        out.push(Resampled { first: m0, points });
    }
    Ok(out)
}

/// Joins tracks into chains (see [`FoundParams::join_gap`]): in order of start time, a track
/// continues the chain whose last track ended closest before it (at most `join_gap` earlier,
/// within `join_distance`); ties go to the earlier chain. Gaps inside a chain are bridged.
fn stitch<'a>(mut raw: Vec<Vec<&'a TrackPoint>>, found: &FoundParams) -> Vec<Vec<&'a TrackPoint>> {
    raw.sort_by(|a, b| a[0].t.total_cmp(&b[0].t).then(a[0].track.cmp(&b[0].track)));
    if found.join_gap <= 0.0 {
        return raw;
    }
    let mut chains: Vec<Vec<&'a TrackPoint>> = Vec::new();
    // Chains that may still be continued: (end time, chain index), by end time.
    let mut open: Vec<(f64, usize)> = Vec::new();
    for tr in raw {
        let (t0, p0) = (tr[0].t, Point::new(tr[0].x, tr[0].y));
        open.retain(|&(end, _)| end >= t0 - found.join_gap);
        let best = open
            .iter()
            .enumerate()
            .filter(|(_, (end, c))| {
                let last = chains[*c][chains[*c].len() - 1];
                *end <= t0 && Point::new(last.x, last.y).distance(p0) <= found.join_distance
            })
            .max_by(|a, b| a.1.0.total_cmp(&b.1.0).then(b.1.1.cmp(&a.1.1)))
            .map(|(i, _)| i);
        let end = tr[tr.len() - 1].t;
        if let Some(i) = best {
            let c = open[i].1;
            chains[c].extend(tr);
            open[i].0 = end;
        } else {
            chains.push(tr);
            open.push((end, chains.len() - 1));
        }
    }
    chains
}

fn count(
    s: &Setup<'_>,
    watches: &Watches,
    tracks: &[TrackPoint],
) -> Result<(FoundLayer, FoundStats), LearnError> {
    let g = *s.model.geometry();
    let bins = *s.model.bins();
    let (f, l) = (s.found, s.learn);
    let ds = l.step;
    let mut tally = Tally::new(f, g.len(), bins.count(), ds)?;
    let tau = f.confirm_time;
    let r = f.detection_radius;
    let r2 = r * r;
    let bin_of_step = |k: i64| bins.bin_of(k as f64 * ds);
    let step_of = |t: f64| (t / ds).floor() as i64;
    let eps = 1e-9;
    let tracks = resample(tracks, l, f)?;
    let dt = f.sample;
    let mut stats = FoundStats {
        tracks: tracks.len(),
        ..FoundStats::default()
    };
    // Waiting. F(u) = 1 when some person has been visible from the cell's centre throughout
    // [u − τ, u]: a run [s, e] of at least τ makes F = 1 on [s + τ, e].
    let mut on: Vec<Vec<(f64, f64, bool)>> = vec![Vec::new(); g.len()];
    // When each person first came into view of each cell (for the spread over time).
    let mut visits: Vec<Vec<f64>> = vec![Vec::new(); g.len()];
    let stitched = f.join_gap > 0.0;
    let w = g.width();
    // Membership marks instead of searching lists (a disc holds πr²/cell² cells): `seen_at[c]`
    // is the number of the last sample that saw cell c, `visited_by[c]` / `arrived_by[c]` the
    // number (from 1) of the last track that came into view of / arrived at it.
    let mut seen_at: Vec<u64> = vec![0; g.len()];
    let mut sample_no: u64 = 0;
    let mut visited_by: Vec<u32> = vec![0; g.len()];
    let mut arrived_by: Vec<u32> = vec![0; g.len()];
    for (tr, track_no) in tracks.iter().zip(1u32..) {
        // Open runs: cell -> (start sample, last visible sample).
        let mut open: HashMap<usize, (i64, i64)> = HashMap::new();
        let mut seen: Vec<usize> = Vec::new();
        // A person arrives at a cell once per visit: only the first run of a (stitched) track
        // at a cell can be an arrival (position noise makes someone sitting at the edge of the
        // disc drop out of it and come back). With stitching on (the logs come from a tracker
        // that loses people), only a track that began outside the disc arrives: one that
        // begins inside it is a person the tracker (re)acquired. With stitching off (the tracks
        // are the people, as in a replay) a track may begin anywhere. Every run counts as
        // presence.
        let first = tr.points.iter().flatten().next().copied();
        let mut close = |c: usize, (a, b): (i64, i64)| {
            let (start, last) = (a as f64 * dt, b as f64 * dt);
            if last - start + eps >= tau {
                let entered = arrived_by[c] != track_no
                    && (!stitched || first.is_none_or(|p| p.distance_sq(g.index_centre(c)) > r2));
                arrived_by[c] = track_no;
                on[c].push((start + tau, last, entered));
            }
        };
        for m in tr.first..=tr.last() {
            seen.clear();
            sample_no += 1;
            if let Some(x) = tr.at(m) {
                for_each_disc_row(&g, x, r, |j, lo, hi| {
                    let row = (j * w + lo..=j * w + hi)
                        .filter(|&c| s.free[c] && s.sight.line_of_sight(g.index_centre(c), x));
                    for c in row {
                        seen.push(c);
                        seen_at[c] = sample_no;
                    }
                });
            }
            let mut ended: Vec<(usize, (i64, i64))> = open
                .iter()
                .filter(|&(&c, run)| {
                    seen_at[c] != sample_no && (m - run.1) as f64 * dt > f.flicker + eps
                })
                .map(|(&c, &run)| (c, run))
                .collect();
            ended.sort_unstable();
            for (c, run) in ended {
                open.remove(&c);
                close(c, run);
            }
            for &c in &seen {
                if visited_by[c] != track_no {
                    visited_by[c] = track_no;
                    visits[c].push(m as f64 * dt);
                }
                open.entry(c).and_modify(|run| run.1 = m).or_insert((m, m));
            }
        }
        let mut rest: Vec<(usize, (i64, i64))> = open.into_iter().collect();
        rest.sort_unstable();
        for (c, run) in rest {
            close(c, run);
        }
    }
    // Per watch [w0, w1]: the eligible times U = [w0 + lead + τ, w1] (F there depends only on
    // what was watched); exposure |U|, present-seconds |U ∩ {F = 1}|, arrivals = the times F
    // turns on inside U.
    // Per piece of a watch (cell, bin, people who came into view, seconds), for `dispersion`.
    let mut per_watch: Vec<(usize, usize, f64, f64)> = Vec::new();
    for (c, spans) in on.iter_mut().enumerate() {
        spans.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.2.cmp(&a.2)));
        visits[c].sort_by(f64::total_cmp);
        let mut merged: Vec<(f64, f64, bool)> = Vec::new();
        for &(a, b, entered) in spans.iter() {
            match merged.last_mut() {
                Some(last) if a <= last.1 + 1e-9 => last.1 = last.1.max(b),
                _ => merged.push((a, b, entered)),
            }
        }
        for &(wa, wb) in &watches[c] {
            let (lo, hi) = (wa as f64 * ds + f.lead + tau, (wb + 1) as f64 * ds);
            add_span(lo, hi, ds, |k, secs| {
                tally.add(c, bin_of_step(k), k, |x| x.wait_exposure += secs);
            });
            // Pieces of at most `SPREAD_WINDOW` seconds, for the spread over time.
            let pieces = ((hi - lo) / SPREAD_WINDOW).ceil().max(1.0) as usize;
            let piece = (hi - lo) / pieces as f64;
            for &(a, b, entered) in &merged {
                if b < lo || a > hi {
                    continue;
                }
                add_span(a.max(lo), b.min(hi), ds, |k, secs| {
                    tally.add(c, bin_of_step(k), k, |x| x.wait_present += secs);
                });
                if entered && a > lo && a <= hi {
                    let k = step_of(a);
                    tally.add(c, bin_of_step(k), k, |x| x.wait_n += 1.0);
                }
            }
            if hi > lo {
                let v = &visits[c];
                for q in 0..pieces {
                    let (start, end) = (lo + q as f64 * piece, lo + (q + 1) as f64 * piece);
                    let n = (v.partition_point(|&t| t < end) - v.partition_point(|&t| t < start))
                        as f64;
                    per_watch.push((c, bin_of_step(step_of(start)), n, piece));
                }
            }
        }
    }
    let dispersion = dispersion(&per_watch, bins.count());
    // Searching.
    let h = f.half_crossing(g.resolution());
    let big_h = h + tau + f.lead;
    let back = (big_h / ds).ceil() as i64;
    let ahead = (h / ds).ceil() as i64;
    // Usable passes of every (cell, heading): the intersection of the shifted watches of the
    // cells the virtual robot is in.
    let mut usable: Vec<Vec<(i64, i64)>> = vec![Vec::new(); g.len() * HEADINGS];
    for c in 0..g.len() {
        if watches[c].is_empty() {
            continue;
        }
        let centre = g.index_centre(c);
        for d in 0..HEADINGS {
            let (ux, uy) = grid_heading(&g, d);
            let mut acc: Option<Vec<(i64, i64)>> = None;
            let mut ok = true;
            for j in -back..=ahead {
                let off = j as f64 * ds * f.speed;
                let p = Point::new(centre.x + off * ux, centre.y + off * uy);
                let Some(cj) = g.index_of(p) else {
                    ok = false;
                    break;
                };
                if !s.free[cj] {
                    ok = false;
                    break;
                }
                let shifted: Vec<(i64, i64)> =
                    watches[cj].iter().map(|&(a, b)| (a - j, b - j)).collect();
                acc = Some(match acc {
                    None => shifted,
                    Some(prev) => intersect(&prev, &shifted),
                });
                if acc.as_ref().is_some_and(Vec::is_empty) {
                    break;
                }
            }
            if !ok {
                continue;
            }
            let list = acc.unwrap_or_default();
            for &(a, b) in &list {
                for k in a..=b {
                    tally.add(c, bin_of_step(k), k, |x| x.search_exposure[d] += 2.0 * h);
                }
            }
            usable[c * HEADINGS + d] = list;
        }
    }
    let reach = r + f.speed * h;
    // Tracks are independent: each one's finds are collected in parallel, then sorted (the
    // result does not depend on the threads).
    let finds: Vec<Vec<(i64, usize, usize, usize)>> = tracks
        .par_iter()
        .map(|tr| {
            let mut out: Vec<(i64, usize, usize, usize)> = Vec::new();
            let mut cands: Vec<usize> = Vec::new();
            {
                let (ta, tb) = (tr.first as f64 * dt, tr.last() as f64 * dt);
                // Passes whose counting window [u_c − h, u_c + h) overlaps the track. The
                // window is half open: a pass adds 2h seconds of exposure, and a find on a
                // sample exactly at u_c + h belongs to the next cell's pass (with a closed
                // window both counted it, whenever u_c ± h fell on the sample grid: search
                // hazards 6/5 of the truth with 0.5 m cells).
                let k_lo = step_of(ta - h - 0.5 * ds);
                let k_hi = step_of(tb + h);
                for k in k_lo..=k_hi {
                    let uc = (k as f64 + 0.5) * ds;
                    let (m_lo, m_hi) = (
                        ((uc - big_h) / dt).ceil() as i64,
                        ((uc + h) / dt - 1e-9).ceil() as i64 - 1,
                    );
                    cands.clear();
                    let (c_lo, c_hi) = (((uc - h) / dt).ceil() as i64, m_hi);
                    for m in c_lo..=c_hi {
                        if let Some(x) = tr.at(m) {
                            for_each_disc_row(&g, x, reach, |j, lo, hi| {
                                cands.extend(j * w + lo..=j * w + hi);
                            });
                        }
                    }
                    if cands.is_empty() {
                        continue;
                    }
                    cands.sort_unstable();
                    cands.dedup();
                    for &c in &cands {
                        let centre = g.index_centre(c);
                        for d in 0..HEADINGS {
                            if !contains(&usable[c * HEADINGS + d], k) {
                                continue;
                            }
                            let (ux, uy) = grid_heading(&g, d);
                            let mut run: Option<f64> = None;
                            let mut last_seen = f64::NEG_INFINITY;
                            for m in m_lo..=m_hi {
                                let u = m as f64 * dt;
                                let off = (u - uc) * f.speed;
                                let q = Point::new(centre.x + off * ux, centre.y + off * uy);
                                let visible = tr.at(m).is_some_and(|x| {
                                    x.distance_sq(q) <= r2 && s.sight.line_of_sight(q, x)
                                });
                                if !visible {
                                    if u - last_seen > f.flicker + eps {
                                        run = None;
                                    }
                                    continue;
                                }
                                last_seen = u;
                                let since = *run.get_or_insert(u);
                                if u - since + eps >= tau {
                                    if u >= uc - h - eps {
                                        out.push((k, c, bin_of_step(k), d));
                                    }
                                    break;
                                }
                            }
                        }
                    }
                }
            }
            out
        })
        .collect();
    // A pass finds someone or nobody: people who come by together (a group, a queue) make
    // one find, not one each, because the robot stops at the first; counting every person
    // would treat a group of three as three independent chances (`docs/found-model.md`,
    // "Searching").
    let mut finds: Vec<(i64, usize, usize, usize)> = finds.into_iter().flatten().collect();
    finds.sort_unstable();
    finds.dedup();
    stats.revisit = revisit_stats(&usable, &finds, ds);
    for (k, c, b, d) in finds {
        tally.add(c, b, k, |x| x.search_n[d] += 1.0);
        stats.search_finds += 1.0;
    }
    let Tally {
        mut layer,
        mut halves,
        ..
    } = tally;
    for b in 0..bins.count() {
        for c in 0..g.len() {
            let x = layer.at(c, b);
            stats.arrivals += x.wait_n;
            stats.wait_exposure += x.wait_exposure;
        }
    }
    let search_dispersion = dispersion.clone();
    for half in &mut halves {
        half.finish(dispersion.clone(), search_dispersion.clone())
            .map_err(LearnError::Param)?;
        half.localize(&g);
    }
    layer
        .finish(dispersion, search_dispersion)
        .map_err(LearnError::Param)?;
    layer.localize(&g);
    layer.cross_fit_local_shapes(&halves);
    stats.observed_cells = (0..g.len())
        .filter(|&c| (0..bins.count()).any(|b| layer.wait(c, b).observed))
        .count();
    Ok((layer, stats))
}

/// The squared coefficient of variation d of the people rates over time, per bin: how much
/// busier some times are than others (lunch, lectures). From the pieces of at most
/// [`SPREAD_WINDOW`] seconds of every watch, `(cell, bin, people who came into view, seconds)`:
/// people come one by one (unlike track pieces or search finds, which one person makes many
/// of), so when the rate during a piece is the cell's rate times a time factor of mean 1 and
/// variance d, the counts vary between pieces by d·m² beyond Poisson (see [`spread_term`]; 0
/// when the data show no extra spread). Waits and searches share the factor.
fn dispersion(watches: &[(usize, usize, f64, f64)], bins: usize) -> Vec<f64> {
    // Per (cell, bin): people, seconds and squared seconds over all its pieces.
    let mut totals: HashMap<(usize, usize), Totals> = HashMap::new();
    for &(c, b, n, e) in watches {
        let t = totals.entry((c, b)).or_default();
        t.n += n;
        t.e += e;
        t.e2 += e * e;
    }
    let mut terms: Vec<Vec<SpreadTerm>> = vec![Vec::new(); bins];
    for &(c, b, n, e) in watches {
        terms[b].extend(spread_term(n, e, totals[&(c, b)]));
    }
    terms.iter().map(|t| solve_spread(t)).collect()
}

/// The sums over all pieces of one (cell, bin) that [`spread_term`] leaves one piece out of.
#[derive(Debug, Clone, Copy, Default)]
struct Totals {
    /// People who came into view.
    n: f64,
    /// Seconds watched.
    e: f64,
    /// Σ of the pieces' squared seconds.
    e2: f64,
}

/// One piece's part of the moment equation of the spread (see [`spread_term`]).
#[derive(Debug, Clone, Copy)]
struct SpreadTerm {
    /// (n − m)² − m − m·r: estimates d·(λe)²·(1 + s).
    excess: f64,
    /// m² − m·r: estimates (λe)²·(1 + d·s).
    scale: f64,
    /// s = S/(E − e)².
    s: f64,
}

/// One piece (n people in e seconds, of a cell with the totals `t`). With the cell's rate λ,
/// a time factor Z of mean 1 and variance d per piece, the leave-one-out expectation
/// m = (N − n)·e/(E − e) of λe, r = e/(E − e) and s = S/(E − e)² (S: the other pieces' squared
/// seconds, whose own factors make m vary too):
///
///   E[(n − m)²] = Var n + Var m = λe + d(λe)² + λe·r + d(λe)²·s,
///   E[m²]       = (λe)² + Var m = (λe)²·(1 + d·s) + λe·r.
///
/// So (n − m)² − m − m·r estimates d(λe)²(1 + s) and m² − m·r estimates (λe)²(1 + d·s),
/// without the downward bias of fitting the cell's rate to the same piece nor the upward one of
/// taking m as exact (by K/(K − 1) for K equal pieces: 2 on a six-minute log cut in two).
/// `None` for a piece with nothing to compare against.
fn spread_term(n: f64, e: f64, t: Totals) -> Option<SpreadTerm> {
    let rest = t.e - e;
    if rest <= 0.0 || e <= 0.0 || t.n - n <= 0.0 {
        return None;
    }
    let r = e / rest;
    let m = (t.n - n) * r;
    Some(SpreadTerm {
        excess: (n - m).powi(2) - m - m * r,
        scale: m * m - m * r,
        s: (t.e2 - e * e).max(0.0) / (rest * rest),
    })
}

/// The d in [0, 100] that solves Σ excess = d · Σ scale·(1 + s)/(1 + d·s) (the moment
/// equations of [`spread_term`] summed over the pieces), by bisection (the right side grows
/// with d); 0 when the data show no extra spread.
fn solve_spread(terms: &[SpreadTerm]) -> f64 {
    const MAX: f64 = 100.0;
    let excess: f64 = terms.iter().map(|t| t.excess).sum();
    let implied = |d: f64| -> f64 {
        d * terms
            .iter()
            .map(|t| t.scale * (1.0 + t.s) / (1.0 + d * t.s))
            .sum::<f64>()
    };
    let at_max = implied(MAX);
    // Also 0 for NaN sums (no finite data), as for no extra spread.
    if excess.is_nan() || excess <= 0.0 || at_max.is_nan() || at_max <= 0.0 {
        return 0.0;
    }
    if at_max <= excess {
        return MAX;
    }
    let (mut lo, mut hi) = (0.0, MAX);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if implied(mid) < excess {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The unit vector of heading `d` in the world frame of grid `g` (headings are in the grid's
/// own frame).
fn grid_heading(g: &GridGeometry, d: usize) -> (f64, f64) {
    let (x, y) = heading_vector(d);
    let yaw = g.frame().yaw_to_world(y.atan2(x));
    (yaw.cos(), yaw.sin())
}

/// Calls `add(step, seconds)` for the part of `[lo, hi]` in every step of length `ds`.
fn add_span(lo: f64, hi: f64, ds: f64, mut add: impl FnMut(i64, f64)) {
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        return;
    }
    let mut k = (lo / ds).floor() as i64;
    loop {
        let (a, b) = (k as f64 * ds, (k + 1) as f64 * ds);
        let part = hi.min(b) - lo.max(a);
        if part > 0.0 {
            add(k, part);
        }
        if b >= hi {
            break;
        }
        k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A Poisson draw by inversion (small means).
    fn poisson(rng: &mut ChaCha8Rng, mean: f64) -> f64 {
        let (mut k, mut p) = (0.0, (-mean).exp());
        let mut cum = p;
        let u: f64 = rng.random();
        while u > cum {
            k += 1.0;
            p *= mean / k;
            cum += p;
        }
        k
    }

    /// The spread of a known time factor is recovered from few pieces per cell: a six- or
    /// twelve-minute log cut into two or three pieces, as the replayed camera logs are. Before
    /// the variance of the leave-one-out expectation was counted, the estimate was about
    /// K/(K − 1) times the truth (2 × with two pieces).
    #[test]
    fn the_spread_of_the_time_factor_is_unbiased_with_two_or_three_pieces() {
        let d = 0.25;
        for pieces in [2usize, 3] {
            let mut rng = ChaCha8Rng::seed_from_u64(7 + pieces as u64);
            let mut watches = Vec::new();
            for cell in 0..4000 {
                let lambda = 0.01 + 0.02 * (cell % 5) as f64;
                for _ in 0..pieces {
                    // A factor of mean 1 and variance d: 1 ± √d.
                    let z = if rng.random::<bool>() { 1.5 } else { 0.5 };
                    let e = 300.0;
                    watches.push((cell, 0, poisson(&mut rng, lambda * z * e), e));
                }
            }
            let got = dispersion(&watches, 1)[0];
            assert!(
                (got - d).abs() < 0.03,
                "{pieces} pieces: d = {got}, truth {d}"
            );
        }
    }
}
