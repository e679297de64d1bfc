//! Learning the model from a robot's logs or from fixed sensors (docs/design.md §5).
//!
//! **Steps.** Time is cut into observation steps of Δσ = [`LearnParams::step`] seconds on a fixed
//! grid: step `k` covers `[k·Δσ, (k+1)·Δσ)` of *shifted* time `s = t + time_offset` (log time
//! plus [`LearnParams::time_offset`], so that `s` is seconds since midnight, or Unix time). A step
//! belongs to the time bin of its start `k·Δσ`. With the defaults (Δσ = 1 s, bins of 3600 s,
//! period 86 400 s) every bin boundary is a step boundary, so no step straddles two bins; when
//! `bin_length` is not a multiple of Δσ, a straddling step counts wholly to the bin in which it
//! starts. A track event belongs to the step containing its time, hence to the same bin as that
//! step's observation time: α and β of a bin always count the same seconds.
//!
//! **Robot.** For step `k` the robot pose is interpolated linearly at the step's middle
//! `(k + ½)·Δσ`. The observed cells D_σ are the cells whose centre lies within `training_range`
//! of that pose (the test of [`super::for_each_disc_row`]) and that are in free space (`free`
//! mask, see [`free_cells`]). Each gets β += Δσ, and α += c, the number of track events in that
//! cell during the step. When the middle of the step falls before the first pose, after the last
//! one, or between two poses more than `max_pose_gap` apart, the step observes nothing.
//!
//! **Static observers.** The observed region is a fixed mask of cells over the whole span (by
//! default from the first to the last track point): every step of the span observes the mask.

use serde::Serialize;

use super::field::for_each_disc_row;
use super::learn_input::{LearnError, LearnParams, Pose, TrackPoint};
use super::tracks::{TrackStats, track_events};
use super::{ModelError, PeopleModel};
use crate::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};

/// What learning did (for the command's report).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LearnStats {
    /// Observation steps between the first and the last pose (or over the static span).
    pub steps: u64,
    /// Steps that observed cells.
    pub observed_steps: u64,
    /// Steps that fell into a pose gap (or before/after the poses) and observed nothing.
    pub gap_steps: u64,
    /// Sum over steps of the number of observed cells × Δσ (cell-seconds).
    pub cell_seconds: f64,
    /// The track filter's counts.
    pub tracks: TrackStats,
    /// Events added to α (in an observed cell during their step).
    pub counted_events: usize,
    /// Events whose cell was not observed during their step (out of range, not free, a gap).
    pub unobserved_events: usize,
    /// Events outside the model grid.
    pub outside_events: usize,
    /// Track points outside the model grid.
    pub outside_points: usize,
    /// First and last step start (shifted time, seconds), when there was a step.
    pub span: Option<(f64, f64)>,
}

/// Which model cells are free space: a cell is free when the map cell under its centre is free
/// (docs/design.md §5: observed cells have their centre on free map space). Cells whose centre lies
/// outside the map are not free.
pub fn free_cells(map: &OccupancyGrid, geometry: &GridGeometry) -> Vec<bool> {
    (0..geometry.len())
        .map(|k| map.at(geometry.index_centre(k)) == Occupancy::Free)
        .collect()
}

/// A grid for tracks without a map (the zara01 and Edinburgh scenes): unrotated, over the
/// tracks' bounding box with one cell of margin on every side, its origin on a multiple of
/// `cell_size`. Use it with an all-true mask for static learning.
///
/// # Errors
/// No tracks, an invalid cell size, or a box too large for a grid.
pub fn grid_over_tracks(tracks: &[TrackPoint], cell_size: f64) -> Result<GridGeometry, LearnError> {
    if !(cell_size.is_finite() && cell_size > 0.0) {
        return Err(LearnError::Param(ModelError::BadParam {
            name: "cell_size",
            value: cell_size,
            expected: "a positive finite number",
        }));
    }
    if tracks.is_empty() {
        return Err(LearnError::NoSpan);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (k, p) in tracks.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(LearnError::BadTrackPoint { index: k });
        }
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let x0 = (lo[0] / cell_size).floor() * cell_size - cell_size;
    let y0 = (lo[1] / cell_size).floor() * cell_size - cell_size;
    let w = ((hi[0] - x0) / cell_size).floor() + 2.0;
    let h = ((hi[1] - y0) / cell_size).floor() + 2.0;
    let side = crate::grid::MAX_GRID_SIDE as f64;
    let (w, h) = (w.min(side + 1.0) as usize, h.min(side + 1.0) as usize);
    GridGeometry::new(w, h, cell_size, [x0, y0, 0.0])
        .map_err(|e| LearnError::Param(ModelError::Grid(e)))
}

/// Linear interpolation of the robot's position over a time-sorted pose list.
pub(super) struct PoseCursor<'a> {
    poses: &'a [Pose],
    max_gap: f64,
    i: usize,
}

impl<'a> PoseCursor<'a> {
    pub(super) fn new(poses: &'a [Pose], max_gap: f64) -> Self {
        Self {
            poses,
            max_gap,
            i: 0,
        }
    }

    /// Position at `t` for non-decreasing `t` across calls (amortised O(1)).
    pub(super) fn at_monotone(&mut self, t: f64) -> Option<Point> {
        let p = self.poses;
        while self.i + 1 < p.len() && p[self.i + 1].t <= t {
            self.i += 1;
        }
        interpolate(p, self.i, t, self.max_gap)
    }
}

/// Position at `t` by binary search (any order of queries).
fn pose_at(poses: &[Pose], t: f64, max_gap: f64) -> Option<Point> {
    let i = poses.partition_point(|p| p.t <= t).checked_sub(1)?;
    interpolate(poses, i, t, max_gap)
}

/// `i` is the last pose with `t_i <= t`.
fn interpolate(p: &[Pose], i: usize, t: f64, max_gap: f64) -> Option<Point> {
    let a = p.get(i)?;
    if t < a.t {
        return None;
    }
    if t == a.t {
        return Some(Point::new(a.x, a.y));
    }
    let b = p.get(i + 1)?;
    if b.t - a.t > max_gap {
        return None;
    }
    let f = (t - a.t) / (b.t - a.t);
    Some(Point::new(a.x, a.y).lerp(Point::new(b.x, b.y), f))
}

pub(super) fn check_poses(poses: &[Pose]) -> Result<(), LearnError> {
    if poses.is_empty() {
        return Err(LearnError::NoPoses);
    }
    for (k, p) in poses.iter().enumerate() {
        if !(p.t.is_finite() && p.x.is_finite() && p.y.is_finite()) {
            return Err(LearnError::BadPose { index: k });
        }
        if k > 0 && p.t <= poses[k - 1].t {
            return Err(LearnError::UnsortedPoses {
                index: k,
                t: p.t,
                previous: poses[k - 1].t,
            });
        }
    }
    Ok(())
}

fn step_index(t: f64, params: &LearnParams) -> f64 {
    ((t + params.time_offset) / params.step).floor()
}

fn step_range(first: f64, last: f64, params: &LearnParams) -> Result<(i64, i64), LearnError> {
    let (k0, k1) = (step_index(first, params), step_index(last, params));
    let n = k1 - k0 + 1.0;
    if !(n.is_finite() && n <= (1u64 << 40) as f64) {
        return Err(LearnError::TooManySteps { steps: n });
    }
    Ok((k0 as i64, k1 as i64))
}

/// Learns from a mobile robot's logs (docs/design.md §5), adding to `model`.
///
/// `free` marks the model cells in free space ([`free_cells`]); `poses` must be in strictly
/// increasing time order; `tracks` in any order (each track's own points in time order).
/// `progress(done, total)` is called now and then with the number of steps done.
///
/// # Errors
/// Invalid parameters, no poses, a non-finite or unsorted pose, a bad track point, or a mask
/// of the wrong length.
pub fn learn_from_robot(
    model: &mut PeopleModel,
    free: &[bool],
    poses: &[Pose],
    tracks: &[TrackPoint],
    params: &LearnParams,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<LearnStats, LearnError> {
    params.validate()?;
    check_mask(model, free)?;
    check_poses(poses)?;
    let geometry = *model.geometry();
    let range = params.training_range;
    // Which track points were within range of the robot.
    let in_range: Vec<bool> = tracks
        .iter()
        .map(|p| {
            pose_at(poses, p.t, params.max_pose_gap)
                .is_some_and(|r| r.distance_sq(Point::new(p.x, p.y)) <= range * range)
        })
        .collect();
    let (events, track_stats) = track_events(tracks, &in_range, params)?;
    let mut stats = LearnStats {
        tracks: track_stats,
        outside_points: count_outside(&geometry, tracks),
        ..LearnStats::default()
    };
    let (k0, k1) = step_range(poses[0].t, poses[poses.len() - 1].t, params)?;
    let total = (k1 - k0 + 1) as u64;
    stats.steps = total;
    stats.span = Some((k0 as f64 * params.step, k1 as f64 * params.step));
    let mut cursor = PoseCursor::new(poses, params.max_pose_gap);
    // Events before the first step, and (after the loop) after the last one, are unobserved.
    let mut next_event = events.partition_point(|e| step_index(e.t, params) < k0 as f64);
    let (before, after_start) = (
        next_event,
        events.partition_point(|e| step_index(e.t, params) <= k1 as f64),
    );
    for e in events[..before].iter().chain(&events[after_start..]) {
        if geometry.index_of(e.position).is_some() {
            stats.unobserved_events += 1;
        } else {
            stats.outside_events += 1;
        }
    }
    let w = geometry.width();
    let rc2 = (range / geometry.resolution()).powi(2);
    for (n, k) in (k0..=k1).enumerate() {
        if n % 4096 == 0 {
            progress(n as u64, total);
        }
        let start = k as f64 * params.step;
        let bin = model.bin_of(start);
        let middle = (k as f64 + 0.5) * params.step - params.time_offset;
        let pose = cursor.at_monotone(middle);
        // The events of this step (events are sorted by time).
        let first_event = next_event;
        while next_event < events.len() && step_index(events[next_event].t, params) <= k as f64 {
            next_event += 1;
        }
        let step_events = &events[first_event..next_event];
        let Some(robot) = pose else {
            stats.gap_steps += 1;
            for e in step_events {
                if geometry.index_of(e.position).is_some() {
                    stats.unobserved_events += 1;
                } else {
                    stats.outside_events += 1;
                }
            }
            continue;
        };
        stats.observed_steps += 1;
        let mut cells = 0usize;
        for_each_disc_row(&geometry, robot, range, |j, lo, hi| {
            let (a, b) = (j * w + lo, j * w + hi);
            for (c, _) in free[a..=b].iter().enumerate().filter(|(_, f)| **f) {
                model.observe(a + c, bin, params.step, 0.0);
                cells += 1;
            }
        });
        stats.cell_seconds += cells as f64 * params.step;
        let (gx, gy) = geometry.world_to_grid(robot);
        for e in step_events {
            let Some((i, j)) = geometry.cell_of(e.position) else {
                stats.outside_events += 1;
                continue;
            };
            let dx = i as f64 + 0.5 - gx;
            let dy = j as f64 + 0.5 - gy;
            let c = geometry.index(i, j);
            if dx * dx + dy * dy <= rc2 && free[c] {
                model.observe(c, bin, 0.0, 1.0);
                stats.counted_events += 1;
            } else {
                stats.unobserved_events += 1;
            }
        }
    }
    progress(total, total);
    Ok(stats)
}

/// Learns from a static observer (fixed cameras: ETH/UCY, Edinburgh), adding to `model`.
///
/// Every step of `span` (log times `[start, end]`; default: the first to the last track point)
/// observes the cells of `mask` (typically [`free_cells`], or all cells when there is no map):
/// each gets β += Δσ per step, and α += 1 per track event in it during the span. A track point
/// is "within range" when it lies in a mask cell.
///
/// # Errors
/// Invalid parameters, a mask of the wrong length, no tracks and no span, or a bad track point.
pub fn learn_static(
    model: &mut PeopleModel,
    mask: &[bool],
    tracks: &[TrackPoint],
    span: Option<(f64, f64)>,
    params: &LearnParams,
) -> Result<LearnStats, LearnError> {
    params.validate()?;
    check_mask(model, mask)?;
    let geometry = *model.geometry();
    let in_range: Vec<bool> = tracks
        .iter()
        .map(|p| {
            geometry
                .index_of(Point::new(p.x, p.y))
                .is_some_and(|c| mask[c])
        })
        .collect();
    let (events, track_stats) = track_events(tracks, &in_range, params)?;
    let (start, end) = if let Some((s, e)) = span {
        if !(s.is_finite() && e.is_finite() && s <= e) {
            return Err(LearnError::BadSpan { start: s, end: e });
        }
        (s, e)
    } else {
        if tracks.is_empty() {
            return Err(LearnError::NoSpan);
        }
        let lo = tracks.iter().map(|p| p.t).fold(f64::INFINITY, f64::min);
        let hi = tracks.iter().map(|p| p.t).fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let (k0, k1) = step_range(start, end, params)?;
    // Steps per bin; then every mask cell gets Δσ per step of each bin.
    let mut steps_per_bin = vec![0u64; model.bins().count()];
    for k in k0..=k1 {
        steps_per_bin[model.bin_of(k as f64 * params.step)] += 1;
    }
    let observed: Vec<usize> = (0..mask.len()).filter(|&c| mask[c]).collect();
    for (bin, &n) in steps_per_bin.iter().enumerate() {
        if n > 0 {
            let seconds = n as f64 * params.step;
            for &c in &observed {
                model.observe(c, bin, seconds, 0.0);
            }
        }
    }
    let mut stats = LearnStats {
        steps: (k1 - k0 + 1) as u64,
        observed_steps: (k1 - k0 + 1) as u64,
        cell_seconds: observed.len() as f64 * (k1 - k0 + 1) as f64 * params.step,
        tracks: track_stats,
        outside_points: count_outside(&geometry, tracks),
        span: Some((k0 as f64 * params.step, k1 as f64 * params.step)),
        ..LearnStats::default()
    };
    for e in &events {
        let k = step_index(e.t, params);
        match geometry.index_of(e.position) {
            None => stats.outside_events += 1,
            Some(c) if mask[c] && k >= k0 as f64 && k <= k1 as f64 => {
                model.observe(c, model.bin_of(k * params.step), 0.0, 1.0);
                stats.counted_events += 1;
            }
            Some(_) => stats.unobserved_events += 1,
        }
    }
    Ok(stats)
}

pub(super) fn check_mask(model: &PeopleModel, mask: &[bool]) -> Result<(), LearnError> {
    if mask.len() == model.cell_count() {
        Ok(())
    } else {
        Err(LearnError::MaskLength {
            got: mask.len(),
            expected: model.cell_count(),
        })
    }
}

fn count_outside(geometry: &GridGeometry, tracks: &[TrackPoint]) -> usize {
    tracks
        .iter()
        .filter(|p| geometry.index_of(Point::new(p.x, p.y)).is_none())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{GridGeometry, Occupancy, OccupancyGrid};
    use crate::model::ModelParams;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn pose(t: f64, x: f64, y: f64) -> Pose {
        Pose { t, x, y, yaw: None }
    }

    fn free_map(w: usize, h: usize) -> OccupancyGrid {
        let g = GridGeometry::new(w, h, 0.5, [0.0; 3]).unwrap();
        OccupancyGrid::from_cells(g, vec![Occupancy::Free; w * h]).unwrap()
    }

    fn no_progress() -> impl FnMut(u64, u64) {
        |_, _| {}
    }

    #[test]
    fn grid_over_tracks_covers_them_with_a_margin() {
        let pts = [
            TrackPoint {
                t: 0.0,
                track: 1,
                x: -7.4,
                y: 5.0,
            },
            TrackPoint {
                t: 1.0,
                track: 1,
                x: 6.4,
                y: 20.7,
            },
        ];
        let g = grid_over_tracks(&pts, 1.0).unwrap();
        assert_eq!(g.origin(), [-9.0, 4.0, 0.0]);
        for p in pts {
            let (i, j) = g.cell_of(Point::new(p.x, p.y)).unwrap();
            assert!(i >= 1 && j >= 1 && i + 1 < g.width() && j + 1 < g.height());
        }
        assert_eq!(grid_over_tracks(&[], 1.0), Err(LearnError::NoSpan));
        assert!(grid_over_tracks(&pts, 0.0).is_err());
        let far = [pts[0], TrackPoint { x: 1e9, ..pts[1] }];
        assert!(grid_over_tracks(&far, 1.0).is_err());
    }

    #[test]
    fn pose_interpolation_and_gaps() {
        let poses = [
            pose(0.0, 0.0, 0.0),
            pose(1.0, 1.0, 0.0),
            pose(10.0, 10.0, 2.0),
        ];
        let at = |t| pose_at(&poses, t, 2.0);
        assert_eq!(at(0.0), Some(Point::new(0.0, 0.0)));
        assert_eq!(at(0.25), Some(Point::new(0.25, 0.0)));
        assert_eq!(at(1.0), Some(Point::new(1.0, 0.0)));
        assert_eq!(at(5.0), None, "9 s gap > 2 s limit");
        assert_eq!(
            at(10.0),
            Some(Point::new(10.0, 2.0)),
            "a pose's own time is known"
        );
        assert_eq!(at(10.5), None, "after the last pose");
        assert_eq!(at(-0.1), None, "before the first pose");
        assert_eq!(pose_at(&poses, 5.5, 9.0), Some(Point::new(5.5, 1.0)));
        let mut c = PoseCursor::new(&poses, 2.0);
        let got: Vec<_> = [-1.0, 0.0, 0.5, 3.0, 10.0, 11.0]
            .iter()
            .map(|&t| c.at_monotone(t))
            .collect();
        let want: Vec<_> = [-1.0, 0.0, 0.5, 3.0, 10.0, 11.0]
            .iter()
            .map(|&t| at(t))
            .collect();
        assert_eq!(got, want);
    }

    #[test]
    fn bad_poses_are_refused() {
        let map = free_map(4, 4);
        let mut m = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        let free = free_cells(&map, m.geometry());
        let p = LearnParams::default();
        let run = |m: &mut PeopleModel, poses: &[Pose]| {
            learn_from_robot(m, &free, poses, &[], &p, &mut no_progress())
        };
        assert_eq!(run(&mut m, &[]), Err(LearnError::NoPoses));
        assert!(matches!(
            run(&mut m, &[pose(1.0, 0.0, 0.0), pose(1.0, 1.0, 0.0)]),
            Err(LearnError::UnsortedPoses { index: 1, .. })
        ));
        assert_eq!(
            run(&mut m, &[pose(1.0, f64::NAN, 0.0)]),
            Err(LearnError::BadPose { index: 0 })
        );
        assert!(matches!(
            LearnParams { step: 1e-6, ..p }.validate(),
            Err(LearnError::Param(ModelError::BadParam { name: "step", .. }))
        ));
        let bad = LearnParams { step: 0.0, ..p };
        assert!(matches!(
            learn_from_robot(
                &mut m,
                &free,
                &[pose(0.0, 0.0, 0.0)],
                &[],
                &bad,
                &mut no_progress()
            ),
            Err(LearnError::Param(_))
        ));
        assert!(matches!(
            learn_from_robot(
                &mut m,
                &[true],
                &[pose(0.0, 0.0, 0.0)],
                &[],
                &p,
                &mut no_progress()
            ),
            Err(LearnError::MaskLength {
                got: 1,
                expected: 4
            })
        ));
        // A pose log in milliseconds by mistake is refused rather than stepped through.
        let huge = [pose(0.0, 0.0, 0.0), pose(1e13, 0.0, 0.0)];
        assert!(matches!(
            run(&mut m, &huge),
            Err(LearnError::TooManySteps { .. })
        ));
        assert_eq!(
            m,
            PeopleModel::over_map(&map, &ModelParams::default()).unwrap()
        );
    }

    /// A robot standing still across midnight: exact α and β per bin.
    #[test]
    fn robot_steps_across_midnight() {
        let map = free_map(20, 2); // 10 m × 1 m
        let mut m = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        assert_eq!((m.geometry().width(), m.geometry().height()), (10, 1));
        let free = free_cells(&map, m.geometry());
        let poses: Vec<_> = (0..=100)
            .map(|k| pose(f64::from(k) * 0.1, 0.5, 0.5))
            .collect();
        let p = LearnParams {
            training_range: 1.0,
            time_offset: 86_400.0 - 5.0, // log time 0 is 23:59:55
            ..LearnParams::default()
        };
        // A sitter in cell 1 from t = 2 to 6 (23:59:57: bin 23), one in cell 0 from 7 to 10
        // (00:00:02: bin 0), one in cell 3 (out of range), one that is too short.
        let mut tracks = Vec::new();
        for k in 0..=8 {
            let t = 2.0 + f64::from(k) * 0.5;
            tracks.push(TrackPoint {
                t,
                track: 1,
                x: 1.4,
                y: 0.5,
            });
            tracks.push(TrackPoint {
                t,
                track: 3,
                x: 3.5,
                y: 0.5,
            });
        }
        for k in 0..=6 {
            let t = 7.0 + f64::from(k) * 0.5;
            tracks.push(TrackPoint {
                t,
                track: 2,
                x: 0.6,
                y: 0.4,
            });
        }
        tracks.push(TrackPoint {
            t: 8.0,
            track: 4,
            x: 0.6,
            y: 0.4,
        });
        tracks.sort_by(|a, b| a.t.total_cmp(&b.t));
        let mut calls = Vec::new();
        let st = learn_from_robot(&mut m, &free, &poses, &tracks, &p, &mut |d, t| {
            calls.push((d, t));
        })
        .unwrap();
        // Steps 86395..=86405 of shifted time; the last one's middle (t = 10.5) is after the
        // last pose.
        assert_eq!((st.steps, st.observed_steps, st.gap_steps), (11, 10, 1));
        assert_eq!(calls.last(), Some(&(11, 11)));
        for cell in [0, 1] {
            assert_eq!(m.beta(cell, 23), 6.0, "5 s before midnight");
            assert_eq!(m.beta(cell, 0), 6.0, "5 s after midnight");
            assert_eq!(m.beta(cell, 1), 1.0);
        }
        assert_eq!(m.beta(2, 23), 1.0, "centre 2 m away");
        assert_eq!(m.alpha(1, 23), 2.0, "{st:?}");
        assert_eq!(m.alpha(0, 0), 2.0);
        assert_eq!(m.alpha(0, 23) + m.alpha(1, 0) + m.alpha(3, 23), 3.0);
        assert_eq!((st.counted_events, st.unobserved_events), (2, 0));
        assert_eq!(
            (st.tracks.kept, st.tracks.short),
            (2, 2),
            "track 3 is out of range"
        );
        assert_eq!(st.cell_seconds, 20.0);
    }

    /// Steps that straddle a bin boundary count wholly to the bin they start in.
    #[test]
    fn straddling_steps_go_to_their_start_bin() {
        let map = free_map(2, 2);
        let params = ModelParams {
            bin_length: 10.0,
            period: 20.0,
            ..ModelParams::default()
        };
        let mut m = PeopleModel::over_map(&map, &params).unwrap();
        let free = free_cells(&map, m.geometry());
        let poses: Vec<_> = (0..=30).map(|k| pose(f64::from(k), 0.5, 0.5)).collect();
        let p = LearnParams {
            step: 3.0,
            ..LearnParams::default()
        };
        learn_from_robot(&mut m, &free, &poses, &[], &p, &mut no_progress()).unwrap();
        // Step starts 0, 3, ..., 30. Bin 0 (s mod 20 < 10): 0, 3, 6, 9, 21, 24, 27; bin 1:
        // 12, 15, 18 (30 is in bin 1 but its middle, 31.5, is after the last pose).
        assert_eq!(m.beta(0, 0), 1.0 + 21.0);
        assert_eq!(m.beta(0, 1), 1.0 + 9.0);
    }

    #[test]
    fn occupied_cells_are_never_observed() {
        let g = GridGeometry::new(4, 2, 1.0, [0.0; 3]).unwrap();
        let mut cells = vec![Occupancy::Free; 8];
        cells[1] = Occupancy::Occupied;
        cells[2] = Occupancy::Unknown;
        let map = OccupancyGrid::from_cells(g, cells).unwrap();
        let mut m = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        let free = free_cells(&map, m.geometry());
        assert_eq!(free, vec![true, false, false, true, true, true, true, true]);
        let poses: Vec<_> = (0..=100).map(|k| pose(f64::from(k), 2.0, 1.0)).collect();
        learn_from_robot(
            &mut m,
            &free,
            &poses,
            &[],
            &LearnParams::default(),
            &mut no_progress(),
        )
        .unwrap();
        assert_eq!(m.beta(1, 0), 1.0);
        assert_eq!(m.beta(2, 0), 1.0);
        assert_eq!(m.beta(0, 0), 101.0);
    }

    #[test]
    fn static_learning_counts_the_span_per_bin() {
        let map = free_map(6, 6); // 3 m × 3 m, 3 × 3 model cells
        let mut m = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        let mut mask = vec![true; 9];
        mask[8] = false;
        // One sitter in cell 0 from 3590 s to 3630 s: events at 3590 (bin 0) and 3610 (bin 1)
        // and 3630 (bin 1, the last point starts a segment); one in the masked-out cell 8.
        let mut tracks = Vec::new();
        for k in 0..=40 {
            let t = 3590.0 + f64::from(k);
            tracks.push(TrackPoint {
                t,
                track: 1,
                x: 0.5,
                y: 0.5,
            });
            tracks.push(TrackPoint {
                t,
                track: 2,
                x: 2.5,
                y: 2.5,
            });
        }
        let st = learn_static(&mut m, &mask, &tracks, None, &LearnParams::default()).unwrap();
        assert_eq!(st.steps, 41);
        assert_eq!(m.beta(0, 0), 1.0 + 10.0);
        assert_eq!(m.beta(0, 1), 1.0 + 31.0);
        assert_eq!(m.beta(8, 1), 1.0);
        assert_eq!(m.alpha(0, 0), 2.0);
        assert_eq!(m.alpha(0, 1), 3.0);
        assert_eq!(m.alpha(8, 1), 1.0);
        assert_eq!(
            st.tracks.short, 1,
            "the sitter in the masked cell is never in range"
        );
        assert_eq!(st.counted_events, 3);
        // An explicit span.
        let mut m2 = PeopleModel::over_map(&map, &ModelParams::default()).unwrap();
        learn_static(
            &mut m2,
            &mask,
            &[],
            Some((0.0, 99.5)),
            &LearnParams::default(),
        )
        .unwrap();
        assert_eq!(m2.beta(4, 0), 101.0);
        assert_eq!(
            learn_static(&mut m2, &mask, &[], None, &LearnParams::default()),
            Err(LearnError::NoSpan)
        );
        assert!(matches!(
            learn_static(
                &mut m2,
                &mask,
                &[],
                Some((5.0, 1.0)),
                &LearnParams::default()
            ),
            Err(LearnError::BadSpan { .. })
        ));
    }

    /// Exponential inter-arrival times: a homogeneous Poisson process of `rate` on [a, b).
    fn poisson_times(rng: &mut ChaCha8Rng, rate: f64, a: f64, b: f64) -> Vec<f64> {
        let mut out = Vec::new();
        let mut t = a;
        loop {
            t += -(1.0 - rng.random::<f64>()).ln() / rate;
            if t >= b {
                return out;
            }
            out.push(t);
        }
    }

    /// Recovery: a robot patrolling a 30 m × 12 m floor for 4 hours (with a 20-minute pose
    /// gap) among people appearing at known rates learns rates inside its posterior's own 3σ.
    #[test]
    fn recovers_known_poisson_rates() {
        let mut rng = ChaCha8Rng::seed_from_u64(2021);
        let map = free_map(60, 24);
        let params = ModelParams::default();
        let mut model = PeopleModel::over_map(&map, &params).unwrap();
        let g = *model.geometry();
        assert_eq!((g.width(), g.height()), (30, 12));
        let free = free_cells(&map, &g);
        // Truth: a base rate per cell (1 person per 100 s .. per 2000 s), scaled per hour.
        let base: Vec<f64> = (0..g.len()).map(|_| rng.random_range(5e-4..1e-2)).collect();
        let hour_factor = [1.0, 2.0, 0.5, 1.5];
        let (t0, t1) = (8.0 * 3600.0, 12.0 * 3600.0); // 08:00 to 12:00, log time = time of day
        let truth = |cell: usize, bin: usize| base[cell] * hour_factor[bin - 8];
        // Robot: waits 10 minutes at each waypoint, drives at 0.5 m/s between them, 10 Hz.
        let waypoints = [
            Point::new(4.3, 3.2),
            Point::new(12.2, 8.1),
            Point::new(17.6, 4.4),
            Point::new(8.1, 6.9),
        ];
        let (gap_a, gap_b) = (10.0 * 3600.0, 10.0 * 3600.0 + 1200.0);
        let mut poses = Vec::new();
        let (mut t, mut at, mut next): (f64, Point, usize) = (t0, waypoints[0], 1);
        let push = |t: f64, p: Point, poses: &mut Vec<Pose>| {
            if !(gap_a..gap_b).contains(&t) {
                poses.push(pose(t, p.x, p.y));
            }
        };
        while t < t1 {
            let wait_end = (t + 600.0).min(t1);
            while t < wait_end {
                push(t, at, &mut poses);
                t += 0.1;
            }
            let goal = waypoints[next % waypoints.len()];
            let travel = at.distance(goal) / 0.5;
            let start = t;
            while t < start + travel && t < t1 {
                push(t, at.lerp(goal, (t - start) / travel), &mut poses);
                t += 0.1;
            }
            at = goal;
            next += 1;
        }
        // People: every cell, every hour, a Poisson stream of sitters (4 s at 2 Hz, near the
        // cell centre), whether or not the robot is there.
        let mut tracks = Vec::new();
        let mut id = 0u64;
        for cell in 0..g.len() {
            let c = g.index_centre(cell);
            for bin in 8..12 {
                let (a, b) = (bin as f64 * 3600.0, (bin + 1) as f64 * 3600.0);
                for start in poisson_times(&mut rng, truth(cell, bin), a, b) {
                    id += 1;
                    let (dx, dy) = (rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
                    for k in 0..=8 {
                        tracks.push(TrackPoint {
                            t: start + f64::from(k) * 0.5,
                            track: id,
                            x: c.x + dx,
                            y: c.y + dy,
                        });
                    }
                }
            }
        }
        tracks.sort_by(|a, b| a.t.total_cmp(&b.t));
        let st = learn_from_robot(
            &mut model,
            &free,
            &poses,
            &tracks,
            &LearnParams::default(),
            &mut no_progress(),
        )
        .unwrap();
        // The 20-minute gap observed nothing (up to the steps at its two ends).
        assert!((1199..=1201).contains(&st.gap_steps), "{}", st.gap_steps);
        assert!(
            model.beta_bin(10).iter().all(|&b| b <= 2401.0),
            "40 minutes of poses at 10:xx"
        );
        let (mut checked, mut inside) = (0, 0);
        for cell in 0..g.len() {
            for bin in 8..12 {
                let p = model.posterior(cell, bin);
                if p.observed_seconds >= 600.0 {
                    checked += 1;
                    let sigma = p.alpha.sqrt() / p.beta;
                    if (p.rate - truth(cell, bin)).abs() <= 3.0 * sigma {
                        inside += 1;
                    }
                }
            }
            // Cells the robot never came near stay at the prior and are unobserved.
            let centre = g.index_centre(cell);
            let nearest = waypoints
                .iter()
                .map(|w| w.distance(centre))
                .fold(f64::INFINITY, f64::min);
            if centre.x > 23.0 {
                assert!(nearest > 5.0);
                for bin in 0..24 {
                    assert_eq!((model.alpha(cell, bin), model.beta(cell, bin)), (1.0, 1.0));
                    assert!(!model.is_observed(cell, bin));
                    assert_eq!(model.admissible_rate(cell, bin), 0.0);
                }
            }
        }
        assert!(
            checked > 400,
            "{checked} (cell, bin) pairs observed for 10 minutes"
        );
        let share = f64::from(inside) / f64::from(checked);
        assert!(share >= 0.97, "{inside} of {checked} inside 3σ");
        // Bins outside the logs stay at the prior.
        assert!((0..g.len()).all(|c| model.beta(c, 7) == 1.0 && model.beta(c, 12) == 1.0));
        assert!(st.counted_events > 1000);
    }
}
