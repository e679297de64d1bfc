//! The people's walking paths: a shortest path resampled with room for a lateral offset
//! ([`LegPath`]), the cache of paths shared between samples ([`PathCache`]) and one walk along a
//! path ([`Leg`]).

use std::collections::HashMap;
use std::sync::Arc;

use person_search_core::grid::Point;

/// Spacing of the points of a walking path, metres.
const PATH_STEP: f64 = 0.2;

/// A walking path resampled at [`PATH_STEP`], from a cell to an endpoint, with what the person
/// needs to walk beside it: the left normal and the room for a lateral offset at each point.
#[derive(Debug)]
pub(super) struct LegPath {
    pub(super) points: Vec<Point>,
    pub(super) normals: Vec<Point>,
    /// Largest lateral offset at each point, metres (clearance minus the walking clearance).
    pub(super) room: Vec<f64>,
    /// Length in metres (the path's octile cost).
    pub(super) length: f64,
}

impl LegPath {
    pub(super) fn new(polyline: &[Point], length: f64, room_at: impl Fn(Point) -> f64) -> Self {
        let mut points = Vec::with_capacity((length / PATH_STEP) as usize + 2);
        if let Some(&first) = polyline.first() {
            points.push(first);
        }
        let mut next = PATH_STEP;
        let mut walked = 0.0;
        for w in polyline.windows(2) {
            let seg = w[0].distance(w[1]);
            while seg > 0.0 && next <= walked + seg + 1e-12 && next < length - 1e-9 {
                points.push(w[0].lerp(w[1], (next - walked) / seg));
                next += PATH_STEP;
            }
            walked += seg;
        }
        if polyline.len() > 1 {
            points.push(*polyline.last().unwrap_or(&Point::default()));
        }
        let n = points.len();
        let normals = (0..n)
            .map(|k| {
                let a = points[k.saturating_sub(2)];
                let b = points[(k + 2).min(n - 1)];
                let (dx, dy) = (b.x - a.x, b.y - a.y);
                let d = dx.hypot(dy);
                if d < 1e-9 {
                    Point::default()
                } else {
                    Point::new(-dy / d, dx / d)
                }
            })
            .collect();
        let room = points.iter().map(|&p| room_at(p)).collect();
        Self {
            points,
            normals,
            room,
            length,
        }
    }

    pub(super) fn offset_point(&self, k: usize, offset: f64) -> Point {
        let r = self.room[k];
        let o = offset.clamp(-r, r);
        let p = self.points[k];
        let n = self.normals[k];
        Point::new(p.x + n.x * o, p.y + n.y * o)
    }

    /// The point at arc length `s` from the start, `offset` metres to the left.
    pub(super) fn at(&self, s: f64, offset: f64) -> Point {
        let n = self.points.len();
        if n == 1 {
            return self.offset_point(0, offset);
        }
        let k = ((s / PATH_STEP).floor().max(0.0) as usize).min(n - 2);
        let s0 = k as f64 * PATH_STEP;
        let s1 = if k + 2 == n {
            self.length
        } else {
            (k + 1) as f64 * PATH_STEP
        };
        let f = if s1 > s0 {
            ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        self.offset_point(k, offset)
            .lerp(self.offset_point(k + 1, offset), f)
    }
}

/// Walking paths computed so far, shared between samples (keyed by endpoint and cell).
///
/// Passing the same cache to repeated [`TruthSampler::sample_with_cache`](super::TruthSampler::sample_with_cache) calls avoids planning
/// the same paths again; it never changes the result.
#[derive(Debug, Default, Clone)]
pub struct PathCache {
    pub(super) paths: HashMap<(usize, usize), Arc<LegPath>>,
}

impl PathCache {
    /// Number of cached paths.
    pub fn len(&self) -> usize {
        self.paths.len()
    }

    /// Whether nothing is cached.
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty()
    }
}

/// One walk of a person along a path.
#[derive(Debug, Clone)]
pub(super) struct Leg {
    pub(super) path: Arc<LegPath>,
    /// Walk the path from its end (the endpoint) to its start.
    pub(super) reversed: bool,
    pub(super) t0: f64,
    pub(super) speed: f64,
    pub(super) offset: f64,
}

impl Leg {
    pub(super) fn end_time(&self) -> f64 {
        self.t0 + self.path.length / self.speed
    }

    pub(super) fn position(&self, t: f64) -> Point {
        let len = self.path.length;
        let s = ((t - self.t0) * self.speed).clamp(0.0, len);
        let s = if self.reversed { len - s } else { s };
        self.path.at(s, self.offset)
    }

    pub(super) fn start_point(&self) -> Point {
        self.position(self.t0)
    }

    pub(super) fn end_point(&self) -> Point {
        self.position(self.end_time())
    }
}
