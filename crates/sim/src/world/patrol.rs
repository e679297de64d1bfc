//! The patrolling robot: drives a cyclic route through the building on working days, logs its
//! pose at 10 Hz and the people tracks its perception produces at 5 Hz.
//!
//! # Robot
//! Every day from [`PatrolParams::start_s`] to [`PatrolParams::end_s`] (default 8:00–18:00)
//! the robot leaves its dock, joins the patrol route at a random waypoint and follows the
//! route (skipping a waypoint with [`PatrolParams::skip_probability`]), driving the A* paths of
//! the robot's planning space (radius 0.3 m) at [`PatrolParams::speed`], turning on the spot
//! before each leg, and waiting at a waypoint with that waypoint's probability for a random
//! time. Its yaw is the direction to the path point 0.5 m ahead. Because the waits and skips
//! are random, the same places are seen at different times of day.
//!
//! # Perception (what a 360° lidar + tracker would report)
//! Every 1/[`PerceptionParams::rate`] s, each person within [`PerceptionParams::range`] of the
//! robot whose line of sight is not cut by a wall (furniture does not block: a 3-D lidar sees
//! over tables) is detected with a probability falling from `p_near` (up to `near_range`) to
//! `p_far` (at the range). On top of that:
//! - *short occlusions*: a person becomes hidden at the rate `occlusion_per_s` for a uniform
//!   time in `occlusion_s`;
//! - *track breaks*: a person not detected for more than `max_gap_s` who is detected again gets
//!   a new track id (so does a person who leaves the range and comes back), and the tracker
//!   switches a track's id spontaneously at the rate `id_switch_per_s`;
//! - *jitter*: reported positions carry an AR(1) error (standard deviation `noise_sd`,
//!   correlation `noise_corr` between consecutive detections);
//! - *false positives*: phantom tracks appear at the rate `false_positive_per_s` at a random
//!   visible free point within range and last an exponential time (mean
//!   `false_positive_mean_s`, at most 6 s).
//!
//! Missed detections produce no row (the tracker reports only matched tracks).

use std::collections::BTreeMap;
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::World;
use super::WorldError;
use super::building::{Rect, Waypoint};
use super::people::{PathCache, Person, TruthSampler};
use super::rng::{
    STREAM_PATROL, STREAM_PEOPLE, STREAM_PERCEPTION, chance, exp1, normal, sub_rng, sub_seed,
    uniform, unit,
};
use super::truth::{AreaKind, Dwell};
use person_search_core::grid::{
    GridGeometry, Occupancy, OccupancyGrid, Point, visit_segment_cells,
};
use person_search_core::model::{Pose, TrackPoint};
use person_search_core::planning::{AStar, PlanningSpace};

/// How the robot patrols.
#[derive(Debug, Clone, PartialEq)]
pub struct PatrolParams {
    /// Start of the working day, seconds after midnight (default 28800, 8:00).
    pub start_s: f64,
    /// End of the working day, seconds after midnight (default 64800, 18:00).
    pub end_s: f64,
    /// Driving speed, m/s (default 0.5).
    pub speed: f64,
    /// Turning speed on the spot, rad/s (default 0.8).
    pub turn_rate: f64,
    /// Pose log rate, Hz (default 10).
    pub pose_rate: f64,
    /// Probability of skipping the next waypoint of the route (default 0.1).
    pub skip_probability: f64,
    /// Robot radius for its planning space, metres (default 0.3).
    pub robot_radius: f64,
}

impl Default for PatrolParams {
    fn default() -> Self {
        Self {
            start_s: 8.0 * 3600.0,
            end_s: 18.0 * 3600.0,
            speed: 0.5,
            turn_rate: 0.8,
            pose_rate: 10.0,
            skip_probability: 0.1,
            robot_radius: 0.3,
        }
    }
}

/// What the robot's perception reports.
#[derive(Debug, Clone, PartialEq)]
pub struct PerceptionParams {
    /// Track output rate, Hz (default 5).
    pub rate: f64,
    /// Detection range, metres (default 5).
    pub range: f64,
    /// Whether walls block the view (default true).
    pub line_of_sight: bool,
    /// Detection probability per scan up to `near_range` (default 0.92).
    pub p_near: f64,
    /// Detection probability per scan at the range (default 0.6).
    pub p_far: f64,
    /// Range up to which `p_near` holds, metres (default 3).
    pub near_range: f64,
    /// Longest gap a track survives, seconds (default 1).
    pub max_gap_s: f64,
    /// Rate of spontaneous track id switches, per second of tracking (default 1/120).
    pub id_switch_per_s: f64,
    /// Rate at which a visible person becomes occluded, per second (default 0.05).
    pub occlusion_per_s: f64,
    /// Range of an occlusion's length, seconds (default 0.3–2.5).
    pub occlusion_s: [f64; 2],
    /// Standard deviation of the position error, metres (default 0.03).
    pub noise_sd: f64,
    /// Correlation of the position error between consecutive detections (default 0.8).
    pub noise_corr: f64,
    /// Rate of phantom tracks, per second (default 0.002).
    pub false_positive_per_s: f64,
    /// Mean duration of a phantom track, seconds (default 1.5).
    pub false_positive_mean_s: f64,
}

impl Default for PerceptionParams {
    fn default() -> Self {
        Self {
            rate: 5.0,
            range: 5.0,
            line_of_sight: true,
            p_near: 0.92,
            p_far: 0.6,
            near_range: 3.0,
            max_gap_s: 1.0,
            id_switch_per_s: 1.0 / 120.0,
            occlusion_per_s: 0.05,
            occlusion_s: [0.3, 2.5],
            noise_sd: 0.03,
            noise_corr: 0.8,
            false_positive_per_s: 0.002,
            false_positive_mean_s: 1.5,
        }
    }
}

/// The logs of one patrol day.
#[derive(Debug, Clone, PartialEq)]
pub struct DayLog {
    /// Day index (0 is the first day).
    pub day: usize,
    /// Robot poses at the pose rate, sorted by time, x and y rounded to the millimetre, yaw in
    /// (−π, π] rounded to 10⁻⁴ rad.
    pub poses: Vec<Pose>,
    /// Track rows, sorted by time, then track id, x and y rounded to the millimetre.
    pub tracks: Vec<TrackPoint>,
    /// Persons of the truth present during the patrol.
    pub people: usize,
    /// Of those, how many were detected at least once.
    pub people_seen: usize,
    /// Track ids used (including phantoms).
    pub tracks_started: u64,
    /// The first track id after this day.
    pub next_track_id: u64,
    /// Distance driven, metres.
    pub distance_m: f64,
}

/// A path of the robot, resampled every 0.1 m, with the heading at each point.
#[derive(Debug, Clone)]
struct RobotPath {
    points: Vec<Point>,
    yaw: Vec<f64>,
    length: f64,
}

const ROBOT_STEP: f64 = 0.1;
const LOOKAHEAD_POINTS: usize = 5;

impl RobotPath {
    fn new(polyline: &[Point], length: f64) -> Self {
        let mut points = vec![polyline[0]];
        let mut next = ROBOT_STEP;
        let mut walked = 0.0;
        for w in polyline.windows(2) {
            let seg = w[0].distance(w[1]);
            while seg > 0.0 && next <= walked + seg + 1e-12 && next < length - 1e-9 {
                points.push(w[0].lerp(w[1], (next - walked) / seg));
                next += ROBOT_STEP;
            }
            walked += seg;
        }
        if polyline.len() > 1 {
            points.push(polyline[polyline.len() - 1]);
        }
        let n = points.len();
        let mut yaw = vec![0.0; n];
        let mut last = None;
        for k in 0..n {
            let a = points[k];
            let b = points[(k + LOOKAHEAD_POINTS).min(n - 1)];
            let y = if a.distance(b) > 1e-6 {
                (b.y - a.y).atan2(b.x - a.x)
            } else {
                last.unwrap_or(0.0)
            };
            yaw[k] = y;
            last = Some(y);
        }
        // Points near the end look at the end: keep the heading they had before it.
        Self {
            points,
            yaw,
            length,
        }
    }

    fn index(&self, s: f64) -> usize {
        ((s / ROBOT_STEP).floor().max(0.0) as usize).min(self.points.len() - 1)
    }

    fn at(&self, s: f64) -> (Point, f64) {
        let n = self.points.len();
        let k = self.index(s);
        if k + 1 >= n {
            return (self.points[n - 1], self.yaw[n - 1]);
        }
        let s0 = k as f64 * ROBOT_STEP;
        let s1 = if k + 2 == n {
            self.length
        } else {
            (k + 1) as f64 * ROBOT_STEP
        };
        let f = if s1 > s0 {
            ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (self.points[k].lerp(self.points[k + 1], f), self.yaw[k])
    }
}

/// One piece of the robot's day.
#[derive(Debug, Clone)]
enum Motion {
    Turn {
        t0: f64,
        t1: f64,
        at: Point,
        yaw0: f64,
        delta: f64,
    },
    Drive {
        t0: f64,
        t1: f64,
        path: Arc<RobotPath>,
    },
    Wait {
        t1: f64,
        at: Point,
        yaw: f64,
    },
}

impl Motion {
    fn end(&self) -> f64 {
        match *self {
            Self::Turn { t1, .. } | Self::Drive { t1, .. } | Self::Wait { t1, .. } => t1,
        }
    }
}

/// π rounded down to 10⁻⁴ rad: logged yaws lie in [−YAW_LIMIT, YAW_LIMIT] ⊂ (−π, π].
const YAW_LIMIT: f64 = 31_415.0 / 10_000.0;

/// Rounds to a multiple of 1/`scale` (log values carry millimetres, not noise digits).
fn round_to(v: f64, scale: f64) -> f64 {
    (v * scale).round() / scale + 0.0
}

/// Wraps an angle to (−π, π].
fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f64::consts::PI { w - tau } else { w }
}

/// The patrolling robot of a world.
#[derive(Debug, Clone)]
pub struct Patrol {
    geometry: GridGeometry,
    grid: OccupancyGrid,
    opaque: Vec<bool>,
    space: PlanningSpace,
    waypoints: Vec<Waypoint>,
    dock: Point,
    legs: BTreeMap<(usize, usize), Arc<RobotPath>>,
    /// Rooms closed to the robot at times of day (lecture halls during lectures).
    closed: Vec<(Rect, f64, f64)>,
    params: PatrolParams,
    perception: PerceptionParams,
}

impl Patrol {
    /// The robot of `world`, with its paths between consecutive waypoints (and from the dock)
    /// planned once.
    ///
    /// # Errors
    /// [`WorldError::BadParams`] for invalid parameters, [`WorldError::Place`] when a waypoint
    /// is not reachable.
    pub fn new(
        world: &World,
        params: PatrolParams,
        perception: PerceptionParams,
    ) -> Result<Self, WorldError> {
        check_params(&params, &perception)?;
        let b = world.building();
        let grid = b.grid.clone();
        let space = PlanningSpace::new(&grid, params.robot_radius)?;
        let waypoints = b.patrol.clone();
        let n = waypoints.len();
        let dock = n;
        let at = |k: usize| if k == dock { b.dock } else { waypoints[k].at };
        let mut pairs: Vec<(usize, usize)> = (0..n).map(|i| (dock, i)).collect();
        for i in 0..n {
            pairs.push((i, (i + 1) % n));
            pairs.push((i, (i + 2) % n));
        }
        let mut astar = AStar::new(grid.geometry().len());
        let mut legs = BTreeMap::new();
        for (a, c) in pairs {
            let path =
                astar
                    .between(&space, at(a), at(c), 0.05)
                    .map_err(|e| WorldError::Place {
                        what: format!(
                            "patrol leg {} -> {}",
                            if a == dock { "dock" } else { waypoints[a].name },
                            waypoints[c].name
                        ),
                        point: at(c),
                        reason: e.to_string(),
                    })?;
            legs.insert((a, c), Arc::new(RobotPath::new(&path.points, path.length)));
        }
        let closed = lecture_closures(world);
        Ok(Self {
            geometry: *grid.geometry(),
            opaque: b.opaque.clone(),
            grid,
            space,
            waypoints,
            dock: b.dock,
            legs,
            closed,
            params,
            perception,
        })
    }

    /// Whether waypoint `k` lies in a room closed to the robot at time `t`.
    fn is_closed(&self, k: usize, t: f64) -> bool {
        let tod = t.rem_euclid(86_400.0);
        let at = self.waypoints[k].at;
        self.closed
            .iter()
            .any(|(r, a, b)| tod >= *a && tod <= *b && r.contains(at))
    }

    /// The path from waypoint (or dock, index `n`) `a` to waypoint `c`.
    fn leg(
        &self,
        a: usize,
        c: usize,
        extra: &mut BTreeMap<(usize, usize), Arc<RobotPath>>,
        astar: &mut Option<AStar>,
    ) -> Arc<RobotPath> {
        if let Some(p) = self.legs.get(&(a, c)) {
            return p.clone();
        }
        extra
            .entry((a, c))
            .or_insert_with(|| {
                let from = if a == self.waypoints.len() {
                    self.dock
                } else {
                    self.waypoints[a].at
                };
                let astar = astar.get_or_insert_with(|| AStar::new(self.geometry.len()));
                let path = astar
                    .between(&self.space, from, self.waypoints[c].at, 0.05)
                    .expect("all waypoints are reachable (checked when the patrol is built)");
                Arc::new(RobotPath::new(&path.points, path.length))
            })
            .clone()
    }

    /// The patrol parameters.
    pub fn params(&self) -> &PatrolParams {
        &self.params
    }

    /// The perception parameters.
    pub fn perception(&self) -> &PerceptionParams {
        &self.perception
    }

    /// Whether the straight line from `a` to `b` crosses no wall.
    pub fn line_of_sight(&self, a: Point, b: Point) -> bool {
        line_of_sight(&self.geometry, &self.opaque, a, b)
    }

    /// The robot's motions for day `day`.
    fn plan_day(&self, rng: &mut ChaCha8Rng, day: usize) -> Vec<Motion> {
        let dock = self.dock;
        let mut extra = BTreeMap::new();
        let mut astar = None;
        let p = &self.params;
        let day0 = day as f64 * 86_400.0;
        let end = day0 + p.end_s;
        let n = self.waypoints.len();
        let mut t = day0 + p.start_s;
        let mut cur = n;
        let mut pos = dock;
        let mut yaw = std::f64::consts::FRAC_PI_2;
        let mut next = ((unit(rng) * n as f64) as usize).min(n - 1);
        let mut out = Vec::new();
        while t < end {
            // Lecture halls are out of bounds during lectures: go on to the next waypoint.
            let mut guard = 0;
            while self.is_closed(next, t) && guard < n {
                next = (next + 1) % n;
                guard += 1;
            }
            if next == cur {
                next = (next + 1) % n;
            }
            let path = self.leg(cur, next, &mut extra, &mut astar);
            let delta = wrap(path.yaw[0] - yaw);
            let turn = delta.abs() / p.turn_rate;
            if turn > 0.0 {
                out.push(Motion::Turn {
                    t0: t,
                    t1: t + turn,
                    at: pos,
                    yaw0: yaw,
                    delta,
                });
                t += turn;
            }
            let drive = path.length / p.speed;
            out.push(Motion::Drive {
                t0: t,
                t1: t + drive,
                path: Arc::clone(&path),
            });
            t += drive;
            pos = path.points[path.points.len() - 1];
            yaw = path.yaw[path.yaw.len() - 1];
            let wp = &self.waypoints[next];
            if chance(rng, wp.wait_probability) {
                let w = uniform(rng, wp.wait_s[0], wp.wait_s[1]);
                out.push(Motion::Wait {
                    t1: t + w,
                    at: pos,
                    yaw,
                });
                t += w;
            }
            cur = next;
            next = if chance(rng, p.skip_probability) {
                (cur + 2) % n
            } else {
                (cur + 1) % n
            };
        }
        out
    }

    /// Simulates day `day` (0-based) of the patrol: the persons of the truth for the working
    /// day (stream `(seed, day)`), the robot's motion (stream `(seed, day)`), and what its
    /// perception reports. Track ids start at `first_track_id`.
    pub fn run_day(
        &self,
        sampler: &TruthSampler,
        day: usize,
        seed: u64,
        first_track_id: u64,
        cache: &mut PathCache,
    ) -> DayLog {
        let p = &self.params;
        let day0 = day as f64 * 86_400.0;
        let (w0, w1) = (day0 + p.start_s, day0 + p.end_s);
        let people =
            sampler.sample_seeded(sub_seed(seed, &[STREAM_PEOPLE, day as u64]), w0, w1, cache);
        let mut rng = sub_rng(seed, &[STREAM_PATROL, day as u64]);
        let motions = self.plan_day(&mut rng, day);
        let mut timeline = Timeline {
            motions: &motions,
            speed: p.speed,
            k: 0,
        };
        let mut poses = Vec::new();
        let k0 = (w0 * p.pose_rate).ceil() as i64;
        let k1 = (w1 * p.pose_rate).floor() as i64;
        let mut distance = 0.0;
        let mut last: Option<Point> = None;
        for k in k0..=k1 {
            let t = k as f64 / p.pose_rate;
            let (q, yaw) = timeline.pose(t);
            if let Some(l) = last {
                distance += l.distance(q);
            }
            last = Some(q);
            poses.push(Pose {
                t,
                x: round_to(q.x, 1e3),
                y: round_to(q.y, 1e3),
                // Rounding must not leave (−π, π].
                yaw: Some(round_to(wrap(yaw), 1e4).clamp(-YAW_LIMIT, YAW_LIMIT)),
            });
        }
        let mut rng = sub_rng(seed, &[STREAM_PERCEPTION, day as u64]);
        let mut timeline = Timeline {
            motions: &motions,
            speed: p.speed,
            k: 0,
        };
        let (tracks, next_id, seen) =
            self.perceive(&people, &mut timeline, w0, w1, first_track_id, &mut rng);
        DayLog {
            day,
            poses,
            tracks,
            people: people.len(),
            people_seen: seen,
            tracks_started: next_id - first_track_id,
            next_track_id: next_id,
            distance_m: distance,
        }
    }

    fn detection_probability(&self, d: f64) -> f64 {
        let c = &self.perception;
        if d <= c.near_range {
            c.p_near
        } else {
            let f = ((d - c.near_range) / (c.range - c.near_range).max(1e-9)).clamp(0.0, 1.0);
            c.p_near + f * (c.p_far - c.p_near)
        }
    }

    fn perceive(
        &self,
        people: &[Person],
        timeline: &mut Timeline<'_>,
        w0: f64,
        w1: f64,
        first_id: u64,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<TrackPoint>, u64, usize) {
        let c = &self.perception;
        let dt = 1.0 / c.rate;
        let mut next_id = first_id;
        let mut state = vec![Tracker::default(); people.len()];
        let mut active: Vec<usize> = Vec::new();
        let mut added = 0;
        let mut phantoms: Vec<Phantom> = Vec::new();
        let mut rows = Vec::new();
        let mut tick_rows: Vec<TrackPoint> = Vec::new();
        let k0 = (w0 * c.rate).ceil() as i64;
        let k1 = (w1 * c.rate).floor() as i64;
        for k in k0..=k1 {
            let t = k as f64 / c.rate;
            let (robot, _) = timeline.pose(t);
            while added < people.len() && people[added].appear() <= t {
                active.push(added);
                added += 1;
            }
            active.retain(|&i| people[i].vanish() >= t);
            tick_rows.clear();
            for &i in &active {
                let Some(q) = people[i].position(t) else {
                    continue;
                };
                let d = q.distance(robot);
                if d > c.range || (c.line_of_sight && !self.line_of_sight(robot, q)) {
                    continue;
                }
                let st = &mut state[i];
                if t < st.occluded_until {
                    continue;
                }
                if chance(rng, c.occlusion_per_s * dt) {
                    st.occluded_until = t + uniform(rng, c.occlusion_s[0], c.occlusion_s[1]);
                    continue;
                }
                if !chance(rng, self.detection_probability(d)) {
                    continue;
                }
                let id = match st.track {
                    Some(id)
                        if t - st.last_seen <= c.max_gap_s + 1e-9
                            && !chance(rng, c.id_switch_per_s * dt) =>
                    {
                        id
                    }
                    _ => {
                        next_id += 1;
                        next_id - 1
                    }
                };
                if st.track == Some(id) {
                    let a = c.noise_corr;
                    let s = c.noise_sd * (1.0 - a * a).max(0.0).sqrt();
                    st.noise = Point::new(
                        a * st.noise.x + s * normal(rng),
                        a * st.noise.y + s * normal(rng),
                    );
                } else {
                    st.track = Some(id);
                    st.noise = Point::new(c.noise_sd * normal(rng), c.noise_sd * normal(rng));
                }
                st.last_seen = t;
                st.seen = true;
                tick_rows.push(TrackPoint {
                    t,
                    track: id,
                    x: round_to(q.x + st.noise.x, 1e3),
                    y: round_to(q.y + st.noise.y, 1e3),
                });
            }
            // Phantoms.
            if chance(rng, c.false_positive_per_s * dt) {
                let ang = std::f64::consts::TAU * unit(rng);
                let r = uniform(rng, 0.5, c.range);
                let at = Point::new(robot.x + r * ang.cos(), robot.y + r * ang.sin());
                let life = (c.false_positive_mean_s * exp1(rng)).min(6.0);
                if self.grid.at(at) == Occupancy::Free && self.line_of_sight(robot, at) {
                    phantoms.push(Phantom {
                        id: next_id,
                        at,
                        until: t + life,
                    });
                    next_id += 1;
                }
            }
            // A phantom is a static thing the detector mistakes for a person: it is reported
            // only while it is in range and in view.
            phantoms.retain(|ph| ph.until >= t);
            for ph in &phantoms {
                let visible = ph.at.distance(robot) <= c.range
                    && (!c.line_of_sight || self.line_of_sight(robot, ph.at));
                if visible && chance(rng, 0.8) {
                    tick_rows.push(TrackPoint {
                        t,
                        track: ph.id,
                        x: round_to(ph.at.x + 0.05 * normal(rng), 1e3),
                        y: round_to(ph.at.y + 0.05 * normal(rng), 1e3),
                    });
                }
            }
            tick_rows.sort_by_key(|r| r.track);
            rows.extend_from_slice(&tick_rows);
        }
        let seen = state.iter().filter(|s| s.seen).count();
        (rows, next_id, seen)
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Tracker {
    track: Option<u64>,
    last_seen: f64,
    occluded_until: f64,
    noise: Point,
    seen: bool,
}

#[derive(Debug, Clone, Copy)]
struct Phantom {
    id: u64,
    at: Point,
    until: f64,
}

/// Evaluates the robot's pose along its motions for increasing times.
struct Timeline<'a> {
    motions: &'a [Motion],
    speed: f64,
    k: usize,
}

impl Timeline<'_> {
    fn pose(&mut self, t: f64) -> (Point, f64) {
        while self.k + 1 < self.motions.len() && self.motions[self.k].end() <= t {
            self.k += 1;
        }
        match &self.motions[self.k] {
            &Motion::Turn {
                t0,
                t1,
                at,
                yaw0,
                delta,
            } => {
                let f = if t1 > t0 {
                    ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                (at, yaw0 + f * delta)
            }
            Motion::Drive { t0, path, .. } => {
                path.at(((t - t0) * self.speed).clamp(0.0, path.length))
            }
            &Motion::Wait { at, yaw, .. } => (at, yaw),
        }
    }
}

/// Whether the segment from `a` to `b` crosses no opaque cell: every cell the segment touches
/// ([`visit_segment_cells`], exact), both ends included; leaving the map blocks the view.
pub(crate) fn line_of_sight(g: &GridGeometry, opaque: &[bool], a: Point, b: Point) -> bool {
    let (w, h) = (g.width() as i64, g.height() as i64);
    visit_segment_cells(g, a, b, |i, j| {
        i >= 0 && j >= 0 && i < w && j < h && !opaque[(j * w + i) as usize]
    })
}

/// The lecture halls' closing times: for each lecture flow (a stay in a lecture-hall area
/// until a time of day), the room of the same name as the area is closed from the end of the
/// arrivals to the end of the lecture plus its spread.
fn lecture_closures(world: &World) -> Vec<(Rect, f64, f64)> {
    let truth = world.truth();
    let mut out = Vec::new();
    for f in &truth.flows {
        let Some(stay) = &f.stay else { continue };
        let Dwell::Until {
            time_of_day_s,
            spread_s,
        } = stay.dwell
        else {
            continue;
        };
        let is_hall = truth
            .areas
            .iter()
            .any(|a| a.name == stay.area && a.kind == AreaKind::LectureHall);
        let room = world.building().rooms.iter().find(|r| r.name == stay.area);
        if let (true, Some(room), Some(last)) = (is_hall, room, f.profile.last()) {
            out.push((room.rect, last.at, time_of_day_s + spread_s));
        }
    }
    out
}

fn check_params(p: &PatrolParams, c: &PerceptionParams) -> Result<(), WorldError> {
    let bad = |s: String| Err(WorldError::BadParams(s));
    if !(p.start_s.is_finite() && p.end_s.is_finite() && 0.0 <= p.start_s && p.start_s < p.end_s)
        || p.end_s > 86_400.0
    {
        return bad(format!(
            "patrol hours {}..{} s are invalid (expected 0 <= start < end <= 86400)",
            p.start_s, p.end_s
        ));
    }
    for (name, v) in [
        ("speed", p.speed),
        ("turn rate", p.turn_rate),
        ("pose rate", p.pose_rate),
        ("perception rate", c.rate),
        ("detection range", c.range),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return bad(format!(
                "{name} {v} is invalid (expected a positive number)"
            ));
        }
    }
    for (name, v) in [
        ("skip probability", p.skip_probability),
        ("p_near", c.p_near),
        ("p_far", c.p_far),
        ("noise correlation", c.noise_corr),
    ] {
        if !(0.0..=1.0).contains(&v) {
            return bad(format!("{name} {v} is not a probability"));
        }
    }
    for (name, v) in [
        ("robot radius", p.robot_radius),
        ("near range", c.near_range),
        ("max gap", c.max_gap_s),
        ("id switch rate", c.id_switch_per_s),
        ("occlusion rate", c.occlusion_per_s),
        ("noise sd", c.noise_sd),
        ("false positive rate", c.false_positive_per_s),
        ("false positive duration", c.false_positive_mean_s),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return bad(format!("{name} {v} is invalid (expected a number >= 0)"));
        }
    }
    if !(c.occlusion_s[0] >= 0.0
        && c.occlusion_s[0] <= c.occlusion_s[1]
        && c.occlusion_s[1].is_finite())
    {
        return bad(format!(
            "occlusion length range {:?} is invalid",
            c.occlusion_s
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn waiting_at(at: Point) -> Vec<Motion> {
        vec![Motion::Wait {
            t1: 1e6,
            at,
            yaw: 0.0,
        }]
    }

    #[test]
    fn perception_of_a_still_person() {
        let world = World::generate(1);
        let perception = PerceptionParams {
            false_positive_per_s: 0.0,
            ..PerceptionParams::default()
        };
        let robot = Patrol::new(&world, PatrolParams::default(), perception).unwrap();
        let at = Point::new(21.5, 8.0);
        let people = vec![
            // In the lobby, 1.5 m away.
            Person::stationary(0, Point::new(23.0, 8.0), 1000.0, 1600.0),
            // In office 3, behind the wall, 2.5 m away.
            Person::stationary(1, Point::new(19.0, 8.0), 1000.0, 1600.0),
            // In the corridor, 6 m away.
            Person::stationary(2, Point::new(21.5, 14.0), 1000.0, 1600.0),
        ];
        assert!(!world.line_of_sight(at, Point::new(19.0, 8.0)));
        assert!(world.line_of_sight(at, Point::new(23.0, 8.0)));
        let motions = waiting_at(at);
        let mut timeline = Timeline {
            motions: &motions,
            speed: 0.5,
            k: 0,
        };
        let mut rng = sub_rng(4, &[]);
        let (rows, next_id, seen) =
            robot.perceive(&people, &mut timeline, 1000.0, 1600.0, 7, &mut rng);
        assert_eq!(seen, 1);
        // 3001 scans, detected with p = 0.92 when not occluded (about 6.5 % of the time).
        let n = rows.len() as f64;
        assert!((2300.0..2800.0).contains(&n), "{n} rows");
        assert!(rows.iter().all(|r| r.x > 22.5 && r.x < 23.5));
        assert!(
            rows.windows(2)
                .all(|w| (w[0].t, w[0].track) < (w[1].t, w[1].track))
        );
        // Breaks after occlusions longer than 1 s and spontaneous switches: some tens of ids.
        let ids = next_id - 7;
        assert!((8..70).contains(&ids), "{ids} track ids");
        assert_eq!(rows[0].track, 7);
        // Jitter of a few centimetres.
        let ex: Vec<f64> = rows.iter().map(|r| r.x - 23.0).collect();
        let mean = ex.iter().sum::<f64>() / n;
        let sd = (ex.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n).sqrt();
        assert!(
            mean.abs() < 0.01 && (0.02..0.04).contains(&sd),
            "mean {mean} sd {sd}"
        );
    }

    #[test]
    fn wrap_and_round() {
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-12);
        assert_eq!(round_to(1.234_56, 1e3), 1.235);
        assert_eq!(round_to(-0.000_1, 1e3).to_bits(), 0.0f64.to_bits());
    }

    #[test]
    fn bad_parameters_are_refused() {
        let world = World::generate(1);
        let e = Patrol::new(
            &world,
            PatrolParams {
                start_s: 20.0 * 3600.0,
                end_s: 8.0 * 3600.0,
                ..PatrolParams::default()
            },
            PerceptionParams::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("patrol hours"), "{e}");
        let e = Patrol::new(
            &world,
            PatrolParams::default(),
            PerceptionParams {
                p_near: 1.5,
                ..PerceptionParams::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("p_near"), "{e}");
    }
}
