//! Track filtering and segmentation: raw people tracks → track events (docs/design.md §5, paper §V).

use serde::Serialize;

use super::learn_input::{LearnError, LearnParams, TrackPoint};
use crate::grid::Point;

/// Slack for the time and distance comparisons of the filters, so that a track sampled every
/// 0.1 s for 3 s counts as 3 s despite rounding.
pub(crate) const EPS: f64 = 1e-9;

/// One track event: the first point of a track segment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackEvent {
    /// Time of the segment's first point, seconds (log time).
    pub t: f64,
    /// The raw track it came from.
    pub track: u64,
    /// Position of the segment's first point, metres.
    pub position: Point,
}

/// What the track filter did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct TrackStats {
    /// Track points read.
    pub points: usize,
    /// Distinct raw tracks.
    pub tracks: usize,
    /// Tracks observed for at least the minimum duration within range (kept).
    pub kept: usize,
    /// Tracks dropped because they were observed for less than the minimum duration.
    pub short: usize,
    /// Segments of the kept tracks, i.e. track events.
    pub events: usize,
}

/// Turns raw track points into track events.
///
/// - A track is every point with the same `track` id; its points must be in time order (ties
///   allowed).
/// - `in_range[k]` says whether point `k` was within the training range of the observer (robot
///   learning: within `training_range` of the interpolated robot pose; static observers: inside
///   the observed mask). The observed duration of a track is the sum of the intervals between
///   consecutive points that are *both* in range; a track counts only if that is at least
///   `min_track_duration` (minus 10⁻⁹ s of rounding slack).
/// - A counted track is cut into segments over *all* its points: a point starts a new segment
///   when it is more than `segment_distance` metres from the segment's first point or at least
///   `segment_duration` seconds after it. Each segment is one event, at its first point.
///
/// Events are returned sorted by time, then track id, then position along the track.
///
/// # Errors
/// [`LearnError::UnsortedTrack`] when a track's points go back in time, and
/// [`LearnError::BadTrackPoint`] for a non-finite value.
///
/// # Panics
/// If `in_range` does not have one entry per point.
pub fn track_events(
    points: &[TrackPoint],
    in_range: &[bool],
    params: &LearnParams,
) -> Result<(Vec<TrackEvent>, TrackStats), LearnError> {
    assert_eq!(points.len(), in_range.len(), "one in_range flag per point");
    if let Some(k) = points
        .iter()
        .position(|p| !(p.t.is_finite() && p.x.is_finite() && p.y.is_finite()))
    {
        return Err(LearnError::BadTrackPoint { index: k });
    }
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by_key(|&k| points[k].track); // stable: keeps each track's order
    let mut stats = TrackStats {
        points: points.len(),
        ..TrackStats::default()
    };
    let mut events = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let id = points[order[start]].track;
        let mut end = start + 1;
        while end < order.len() && points[order[end]].track == id {
            end += 1;
        }
        let track = &order[start..end];
        stats.tracks += 1;
        let mut observed = 0.0;
        for pair in track.windows(2) {
            let (a, b) = (&points[pair[0]], &points[pair[1]]);
            if b.t < a.t {
                return Err(LearnError::UnsortedTrack {
                    track: id,
                    index: pair[1],
                });
            }
            if in_range[pair[0]] && in_range[pair[1]] {
                observed += b.t - a.t;
            }
        }
        if observed + EPS < params.min_track_duration {
            stats.short += 1;
        } else {
            stats.kept += 1;
            let mut first = &points[track[0]];
            events.push(event(first));
            for &k in &track[1..] {
                let p = &points[k];
                let moved = Point::new(p.x, p.y).distance(Point::new(first.x, first.y));
                if moved > params.segment_distance + EPS
                    || p.t - first.t + EPS >= params.segment_duration
                {
                    first = p;
                    events.push(event(first));
                }
            }
        }
        start = end;
    }
    events.sort_by(|a, b| a.t.total_cmp(&b.t).then(a.track.cmp(&b.track)));
    stats.events = events.len();
    Ok((events, stats))
}

fn event(p: &TrackPoint) -> TrackEvent {
    TrackEvent {
        t: p.t,
        track: p.track,
        position: Point::new(p.x, p.y),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pt(t: f64, track: u64, x: f64, y: f64) -> TrackPoint {
        TrackPoint { t, track, x, y }
    }

    fn events(points: &[TrackPoint]) -> (Vec<TrackEvent>, TrackStats) {
        track_events(points, &vec![true; points.len()], &LearnParams::default()).unwrap()
    }

    #[test]
    fn short_tracks_are_dropped() {
        // 2.8 s, 3.0 s (sampled every 0.1 s, so the sum rounds below 3) and 3.2 s.
        let mut pts = Vec::new();
        for k in 0..=28 {
            pts.push(pt(f64::from(k) * 0.1, 1, 0.0, 0.0));
        }
        for k in 0..=30 {
            pts.push(pt(f64::from(k) * 0.1, 2, 5.0, 0.0));
        }
        for k in 0..=8 {
            pts.push(pt(f64::from(k) * 0.4, 3, 9.0, 0.0));
        }
        pts.sort_by(|a, b| a.t.total_cmp(&b.t));
        let (ev, st) = events(&pts);
        assert_eq!((st.tracks, st.kept, st.short, st.events), (3, 2, 1, 2));
        assert_eq!(ev.iter().map(|e| e.track).collect::<Vec<_>>(), vec![2, 3]);
        assert_eq!(st.points, 29 + 31 + 9);
    }

    #[test]
    fn observed_time_counts_only_in_range_intervals() {
        // 10 s long, but in range only from 0 to 2 s and 8 to 10 s: 4 s in total, kept; with
        // a 5 s minimum it is dropped.
        let pts: Vec<_> = (0..=10).map(|k| pt(f64::from(k), 7, 0.0, 0.0)).collect();
        let in_range: Vec<bool> = (0..=10).map(|k| k <= 2 || k >= 8).collect();
        let p = LearnParams::default();
        let (_, st) = track_events(&pts, &in_range, &p).unwrap();
        assert_eq!(st.kept, 1);
        let p5 = LearnParams {
            min_track_duration: 5.0,
            ..p
        };
        let (_, st) = track_events(&pts, &in_range, &p5).unwrap();
        assert_eq!(st.short, 1);
        // Alternating in/out: no interval has both ends in range.
        let alt: Vec<bool> = (0..=10).map(|k| k % 2 == 0).collect();
        let (ev, st) = track_events(&pts, &alt, &p).unwrap();
        assert_eq!((st.kept, ev.len()), (0, 0));
    }

    #[test]
    fn sitter_is_split_every_20_seconds() {
        // Sitting still (small jitter) from 0 to 65 s at 2.5 Hz: segments at 0, 20, 40, 60.
        let pts: Vec<_> = (0..=162)
            .map(|k| {
                let t = f64::from(k) * 0.4;
                pt(t, 4, 3.0 + 0.05 * (t * 1.3).sin(), 1.0 + 0.05 * t.cos())
            })
            .collect();
        let (ev, st) = events(&pts);
        assert_eq!(st.events, 4);
        let times: Vec<f64> = ev.iter().map(|e| e.t).collect();
        for (got, want) in times.iter().zip([0.0, 20.0, 40.0, 60.0]) {
            assert!((got - want).abs() < 1e-9, "{times:?}");
        }
        assert!(ev.iter().all(|e| (e.position.x - 3.0).abs() < 0.06));
    }

    #[test]
    fn walker_is_split_every_metre() {
        // Walking at 0.75 m/s along +x, sampled every 0.4 s (0.3 m steps): a new segment starts
        // at the first point more than 1 m from the segment's start, i.e. every 4 samples
        // (1.2 m), at x = 0, 1.2, 2.4, ...
        let pts: Vec<_> = (0..=40)
            .map(|k| pt(f64::from(k) * 0.4, 9, f64::from(k) * 0.3, 2.0))
            .collect();
        let (ev, _) = events(&pts);
        let xs: Vec<f64> = ev.iter().map(|e| e.position.x).collect();
        assert_eq!(xs.len(), 11, "{xs:?}");
        for (k, x) in xs.iter().enumerate() {
            assert!((x - k as f64 * 1.2).abs() < 1e-9, "{xs:?}");
        }
        // Exactly 1 m is not "more than 1 m": a walker with 0.5 m steps splits every 3 samples.
        let pts: Vec<_> = (0..=12)
            .map(|k| pt(f64::from(k), 2, f64::from(k) * 0.5, 0.0))
            .collect();
        let (ev, _) = events(&pts);
        let xs: Vec<f64> = ev.iter().map(|e| e.position.x).collect();
        assert_eq!(xs, vec![0.0, 1.5, 3.0, 4.5, 6.0]);
    }

    #[test]
    fn events_are_sorted_and_bad_tracks_refused() {
        let pts = vec![
            pt(0.0, 5, 0.0, 0.0),
            pt(0.0, 2, 9.0, 0.0),
            pt(4.0, 5, 0.0, 0.0),
            pt(4.0, 2, 9.0, 0.0),
        ];
        let (ev, _) = events(&pts);
        assert_eq!(ev.iter().map(|e| e.track).collect::<Vec<_>>(), vec![2, 5]);
        let back = vec![pt(1.0, 5, 0.0, 0.0), pt(0.5, 5, 0.0, 0.0)];
        assert_eq!(
            track_events(&back, &[true, true], &LearnParams::default()),
            Err(LearnError::UnsortedTrack { track: 5, index: 1 })
        );
        let nan = vec![pt(1.0, 5, f64::NAN, 0.0)];
        assert_eq!(
            track_events(&nan, &[true], &LearnParams::default()),
            Err(LearnError::BadTrackPoint { index: 0 })
        );
        let (ev, st) = events(&[]);
        assert!(ev.is_empty() && st.tracks == 0);
    }
}
