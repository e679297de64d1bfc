//! Sampling the truth people process on a map: persons with time-parameterised trajectories.
//!
//! [`TruthSampler::new`] resolves a [`Truth`] against an occupancy grid once (the people's
//! planning space, one Dijkstra field per endpoint, the seats); [`TruthSampler::sample`] then
//! draws the persons present in a time window. Walking paths are the shortest paths of the
//! people's planning space (the map inflated by [`Walking::radius`](super::Walking::radius)),
//! so nobody walks through a wall; each person keeps their own lateral offset from the path
//! wherever the clearance allows it.

use std::collections::HashMap;
use std::sync::Arc;

use rand::Rng;

use super::WorldError;
use super::rng::{day_label, exp1, normal, pick_cumulative, sub_rng, unit};
use super::truth::{Dwell, Truth};
use person_search_core::grid::{
    GridGeometry, Occupancy, OccupancyGrid, Point, squared_distance_transform,
};
use person_search_core::planning::{DistanceField, PlanningSpace};

/// Spacing of the points of a walking path, metres.
const PATH_STEP: f64 = 0.2;
/// Largest distance an endpoint or seat may be moved to fit the people's planning space, metres.
const MAX_SNAP: f64 = 0.5;
/// Time a person takes to settle on their seat (and to get up), seconds.
const SETTLE_S: f64 = 1.0;
/// Shortest stay under [`Dwell::Until`], seconds.
const MIN_UNTIL_STAY_S: f64 = 60.0;

/// A walking path resampled at [`PATH_STEP`], from a cell to an endpoint, with what the person
/// needs to walk beside it: the left normal and the room for a lateral offset at each point.
#[derive(Debug)]
struct LegPath {
    points: Vec<Point>,
    normals: Vec<Point>,
    /// Largest lateral offset at each point, metres (clearance minus the walking clearance).
    room: Vec<f64>,
    /// Length in metres (the path's octile cost).
    length: f64,
}

impl LegPath {
    fn new(polyline: &[Point], length: f64, room_at: impl Fn(Point) -> f64) -> Self {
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

    fn offset_point(&self, k: usize, offset: f64) -> Point {
        let r = self.room[k];
        let o = offset.clamp(-r, r);
        let p = self.points[k];
        let n = self.normals[k];
        Point::new(p.x + n.x * o, p.y + n.y * o)
    }

    /// The point at arc length `s` from the start, `offset` metres to the left.
    fn at(&self, s: f64, offset: f64) -> Point {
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
/// Passing the same cache to repeated [`TruthSampler::sample_with_cache`] calls avoids planning
/// the same paths again; it never changes the result.
#[derive(Debug, Default, Clone)]
pub struct PathCache {
    paths: HashMap<(usize, usize), Arc<LegPath>>,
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
struct Leg {
    path: Arc<LegPath>,
    /// Walk the path from its end (the endpoint) to its start.
    reversed: bool,
    t0: f64,
    speed: f64,
    offset: f64,
}

impl Leg {
    fn end_time(&self) -> f64 {
        self.t0 + self.path.length / self.speed
    }

    fn position(&self, t: f64) -> Point {
        let len = self.path.length;
        let s = ((t - self.t0) * self.speed).clamp(0.0, len);
        let s = if self.reversed { len - s } else { s };
        self.path.at(s, self.offset)
    }

    fn start_point(&self) -> Point {
        self.position(self.t0)
    }

    fn end_point(&self) -> Point {
        self.position(self.end_time())
    }
}

/// Where and when a person stayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StayInfo {
    /// Index of the area in [`Truth::areas`].
    pub area: usize,
    /// Index of the seat in the area.
    pub seat: usize,
    /// Where the person sat.
    pub at: Point,
    /// When they arrived at the seat.
    pub arrive: f64,
    /// When they left it.
    pub leave: f64,
}

/// A person of the truth process: appears at one time, follows a trajectory, disappears.
#[derive(Debug, Clone)]
pub struct Person {
    id: u64,
    flow: usize,
    origin: usize,
    destination: usize,
    appear: f64,
    vanish: f64,
    walk_in: Leg,
    stay: Option<StayInfo>,
    walk_out: Option<Leg>,
}

impl Person {
    /// Index of the person in its sample (0, 1, ... in order of appearance).
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Index of the person's flow in [`Truth::flows`].
    pub fn flow(&self) -> usize {
        self.flow
    }

    /// Index of the endpoint where the person appears, in [`Truth::endpoints`].
    pub fn origin(&self) -> usize {
        self.origin
    }

    /// Index of the endpoint where the person disappears.
    pub fn destination(&self) -> usize {
        self.destination
    }

    /// When the person appears, seconds.
    pub fn appear(&self) -> f64 {
        self.appear
    }

    /// When the person disappears, seconds.
    pub fn vanish(&self) -> f64 {
        self.vanish
    }

    /// Where and when the person stayed, if they did.
    pub fn stay(&self) -> Option<&StayInfo> {
        self.stay.as_ref()
    }

    /// Whether the person is present at time `t` (appear ≤ t ≤ vanish).
    pub fn is_present(&self, t: f64) -> bool {
        t >= self.appear && t <= self.vanish
    }

    /// Whether the person sits (is in their stay, not walking) at time `t`.
    pub fn is_seated(&self, t: f64) -> bool {
        self.stay.is_some_and(|s| t >= s.arrive && t <= s.leave)
    }

    /// Position at time `t` in the map frame, or `None` when the person is not present.
    ///
    /// # Complexity
    /// O(1).
    pub fn position(&self, t: f64) -> Option<Point> {
        if !self.is_present(t) {
            return None;
        }
        let Some(stay) = &self.stay else {
            return Some(self.walk_in.position(t));
        };
        if t < stay.arrive {
            return Some(self.walk_in.position(t));
        }
        if t > stay.leave {
            return Some(self.walk_out.as_ref().map_or(stay.at, |l| l.position(t)));
        }
        let settle = SETTLE_S.min(0.5 * (stay.leave - stay.arrive));
        if settle > 0.0 && t < stay.arrive + settle {
            let from = self.walk_in.end_point();
            return Some(from.lerp(stay.at, (t - stay.arrive) / settle));
        }
        if settle > 0.0 && t > stay.leave - settle {
            let to = self.walk_out.as_ref().map_or(stay.at, Leg::start_point);
            return Some(stay.at.lerp(to, (t - (stay.leave - settle)) / settle));
        }
        Some(stay.at)
    }

    /// The times at which the person starts and stops walking or sitting, in order: appear,
    /// (arrive, leave,) vanish.
    pub fn phases(&self) -> Vec<f64> {
        let mut v = vec![self.appear];
        if let Some(s) = &self.stay {
            v.push(s.arrive);
            v.push(s.leave);
        }
        v.push(self.vanish);
        v
    }
}

#[cfg(test)]
impl Person {
    /// A person standing still at `at` from `appear` to `vanish` (for tests of the robot).
    pub(crate) fn stationary(id: u64, at: Point, appear: f64, vanish: f64) -> Self {
        let path = Arc::new(LegPath {
            points: vec![at],
            normals: vec![Point::default()],
            room: vec![0.0],
            length: 0.0,
        });
        Self {
            id,
            flow: 0,
            origin: 0,
            destination: 0,
            appear,
            vanish,
            walk_in: Leg {
                path,
                reversed: false,
                t0: appear,
                speed: 1.0,
                offset: 0.0,
            },
            stay: None,
            walk_out: None,
        }
    }
}

/// A seat, fitted to the people's planning space.
#[derive(Debug, Clone, Copy)]
struct Seat {
    point: Point,
    cell: usize,
}

/// A linear piece of a profile, in rates per second.
#[derive(Debug, Clone, Copy)]
struct Piece {
    s0: f64,
    len: f64,
    r0: f64,
    r1: f64,
    cum0: f64,
}

impl Piece {
    fn area(&self) -> f64 {
        0.5 * (self.r0 + self.r1) * self.len
    }

    /// The time `x` into the piece at which the cumulative intensity reaches `a`.
    fn invert(&self, a: f64) -> f64 {
        let k = (self.r1 - self.r0) / self.len;
        let disc = (self.r0 * self.r0 + 2.0 * k * a).max(0.0);
        let den = self.r0 + disc.sqrt();
        let x = if den > 0.0 { 2.0 * a / den } else { 0.0 };
        x.clamp(0.0, self.len)
    }
}

#[derive(Debug, Clone)]
struct ResolvedFlow {
    pieces: Vec<Piece>,
    total: f64,
    origins: Vec<usize>,
    origin_cum: Vec<f64>,
    destinations: Vec<(usize, f64)>,
    stay: Option<(usize, Dwell)>,
    return_to_origin: f64,
}

/// A person before their paths are planned.
#[derive(Debug, Clone)]
struct Plan {
    flow: usize,
    day: i64,
    index: u32,
    appear: f64,
    origin: usize,
    destination: usize,
    speed: f64,
    offsets: [f64; 2],
    /// Seat choice and jitter, unit draws.
    seat_u: f64,
    jitter: Point,
    /// Dwell draws: a standard normal and a unit uniform.
    dwell_z: f64,
    dwell_u: f64,
    returns: bool,
}

/// A [`Truth`] resolved against a map, ready to sample persons.
///
/// Immutable after construction, so one sampler can serve many threads.
#[derive(Debug, Clone)]
pub struct TruthSampler {
    truth: Truth,
    geometry: GridGeometry,
    space: PlanningSpace,
    /// Clearance of each cell (distance to the nearest blocked cell centre), metres.
    clearance: Vec<f32>,
    fields: Vec<DistanceField>,
    endpoint_cells: Vec<usize>,
    seats: Vec<Vec<Seat>>,
    flows: Vec<ResolvedFlow>,
    max_lifetime: f64,
}

impl TruthSampler {
    /// Resolves `truth` on `grid`: builds the people's planning space, fits every endpoint and
    /// seat to it and computes one Dijkstra field per endpoint.
    ///
    /// # Errors
    /// [`WorldError::BadTruth`] when the truth does not validate, [`WorldError::Place`] when an
    /// endpoint or seat is outside the map, in an obstacle or cannot be reached from the first
    /// endpoint.
    ///
    /// # Complexity
    /// One Dijkstra over the map per endpoint.
    pub fn new(truth: &Truth, grid: &OccupancyGrid) -> Result<Self, WorldError> {
        truth.validate()?;
        let geometry = *grid.geometry();
        let walking = &truth.walking;
        let space = PlanningSpace::new(grid, walking.radius)
            .map_err(|e| WorldError::BadTruth(format!("walking.radius: {e}")))?;
        let clearance = clearance_field(grid);
        let mut endpoint_cells = Vec::with_capacity(truth.endpoints.len());
        let mut component = None;
        for e in &truth.endpoints {
            let p = Point::new(e.x, e.y);
            let cell = snap_into(&space, &format!("endpoint {:?}", e.name), p, component)?;
            component.get_or_insert(space.component(cell));
            endpoint_cells.push(cell);
        }
        let mut seats = Vec::with_capacity(truth.areas.len());
        for a in &truth.areas {
            let mut list = Vec::with_capacity(a.seats.len());
            for (k, s) in a.seats.iter().enumerate() {
                let p = Point::new(s[0], s[1]);
                let what = format!("seat {k} of area {:?}", a.name);
                if grid.at(p) != Occupancy::Free {
                    return Err(WorldError::Place {
                        what,
                        point: p,
                        reason: "is not in free space".into(),
                    });
                }
                let cell = snap_into(&space, &what, p, component)?;
                list.push(Seat { point: p, cell });
            }
            seats.push(list);
        }
        let fields: Vec<DistanceField> = endpoint_cells
            .iter()
            .map(|&c| DistanceField::compute(&space, c))
            .collect();
        let flows = truth
            .flows
            .iter()
            .map(|f| resolve_flow(truth, f))
            .collect::<Vec<_>>();
        let mut sampler = Self {
            truth: truth.clone(),
            geometry,
            space,
            clearance,
            fields,
            endpoint_cells,
            seats,
            flows,
            max_lifetime: 0.0,
        };
        sampler.max_lifetime = sampler.compute_max_lifetime();
        Ok(sampler)
    }

    /// The process.
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// The people's planning space.
    pub fn space(&self) -> &PlanningSpace {
        &self.space
    }

    /// An upper bound on how long any person is present, seconds: persons overlapping a window
    /// appeared at most this long before it.
    pub fn max_lifetime(&self) -> f64 {
        self.max_lifetime
    }

    /// The walking distance from endpoint `endpoint` to the cell containing `p`, metres, or
    /// `None` when it is not reachable.
    pub fn walking_distance(&self, endpoint: usize, p: Point) -> Option<f64> {
        self.fields.get(endpoint)?.distance_at(p)
    }

    fn compute_max_lifetime(&self) -> f64 {
        let mut targets: Vec<usize> = self.endpoint_cells.clone();
        targets.extend(self.seats.iter().flatten().map(|s| s.cell));
        let longest = self
            .fields
            .iter()
            .flat_map(|f| targets.iter().filter_map(move |&c| f.distance_m(c)))
            .fold(0.0, f64::max);
        let walk = 2.0 * longest / self.truth.walking.speed_min + 2.0 * SETTLE_S;
        let period = self.truth.time.period;
        let dwell = self
            .truth
            .flows
            .iter()
            .map(|f| match f.stay.as_ref().map(|s| &s.dwell) {
                None => 0.0,
                Some(Dwell::LogNormal { max_s, .. }) => *max_s,
                Some(Dwell::Until {
                    time_of_day_s,
                    spread_s,
                }) => {
                    let first = f.profile.first().map_or(0.0, |p| p.at);
                    let until = if *time_of_day_s >= first {
                        time_of_day_s - first
                    } else {
                        time_of_day_s + period - first
                    };
                    (until + spread_s).max(MIN_UNTIL_STAY_S)
                        + longest / self.truth.walking.speed_min
                }
            })
            .fold(0.0, f64::max);
        walk + dwell + 1.0
    }

    /// The persons present at some time in `[t_start, t_end]`, in order of appearance (ties by
    /// flow), with ids 0, 1, ... in that order.
    ///
    /// Deterministic for the state of `rng`: it draws one `u64` from it, from which every flow
    /// and day derives its own stream, so nothing depends on the order of generation. Persons
    /// are generated for whole days (every day from `t_start − max_lifetime` to `t_end`), so
    /// two windows sampled from the same generator state agree on the persons they have in
    /// common (exactly so when no stay lasts past midnight, as in the demo; otherwise seats
    /// taken the evening before may differ).
    pub fn sample<R: Rng + ?Sized>(&self, t_start: f64, t_end: f64, rng: &mut R) -> Vec<Person> {
        self.sample_with_cache(t_start, t_end, rng, &mut PathCache::default())
    }

    /// [`Self::sample`] reusing (and extending) a cache of walking paths.
    pub fn sample_with_cache<R: Rng + ?Sized>(
        &self,
        t_start: f64,
        t_end: f64,
        rng: &mut R,
        cache: &mut PathCache,
    ) -> Vec<Person> {
        let base = rng.next_u64();
        self.sample_seeded(base, t_start, t_end, cache)
    }

    /// [`Self::sample`] from an explicit base seed.
    pub fn sample_seeded(
        &self,
        base: u64,
        t_start: f64,
        t_end: f64,
        cache: &mut PathCache,
    ) -> Vec<Person> {
        if !(t_start.is_finite() && t_end.is_finite()) || t_end < t_start {
            return Vec::new();
        }
        let period = self.truth.time.period;
        let first_day = ((t_start - self.max_lifetime) / period).floor() as i64;
        let last_day = (t_end / period).floor() as i64;
        let mut plans = Vec::new();
        for day in first_day..=last_day {
            for f in 0..self.flows.len() {
                self.plan_day(base, f, day, &mut plans);
            }
        }
        plans.sort_by(|a, b| {
            a.appear
                .total_cmp(&b.appear)
                .then(a.flow.cmp(&b.flow))
                .then(a.day.cmp(&b.day))
                .then(a.index.cmp(&b.index))
        });
        let mut busy: Vec<Vec<f64>> = self
            .seats
            .iter()
            .map(|s| vec![f64::NEG_INFINITY; s.len()])
            .collect();
        let mut people = Vec::new();
        for plan in &plans {
            if let Some(mut p) = self.realise(plan, &mut busy, t_start, t_end, cache) {
                p.id = people.len() as u64;
                people.push(p);
            }
        }
        people
    }

    /// Draws the plans of flow `f` for one day.
    fn plan_day(&self, base: u64, f: usize, day: i64, out: &mut Vec<Plan>) {
        let flow = &self.flows[f];
        if flow.total <= 0.0 {
            return;
        }
        let mut rng = sub_rng(base, &[f as u64, day_label(day)]);
        let day_start = day as f64 * self.truth.time.period;
        let w = &self.truth.walking;
        let mut u = 0.0;
        let mut piece = 0;
        let mut index = 0u32;
        loop {
            u += exp1(&mut rng);
            if u >= flow.total {
                break;
            }
            while piece + 1 < flow.pieces.len()
                && u >= flow.pieces[piece].cum0 + flow.pieces[piece].area()
            {
                piece += 1;
            }
            let pc = flow.pieces[piece];
            let appear = day_start + pc.s0 + pc.invert(u - pc.cum0);
            // A fixed number of draws per person keeps the streams aligned.
            let origin_u = unit(&mut rng);
            let dest_u = unit(&mut rng);
            let return_u = unit(&mut rng);
            let speed_z = normal(&mut rng);
            let off1 = normal(&mut rng);
            let off2 = normal(&mut rng);
            let dwell_z = normal(&mut rng);
            let dwell_u = unit(&mut rng);
            let seat_u = unit(&mut rng);
            let jitter_a = unit(&mut rng);
            let jitter_r = unit(&mut rng);
            index += 1;
            let origin = flow.origins[pick_cumulative(&flow.origin_cum, origin_u)];
            let returns = flow.stay.is_some() && return_u < flow.return_to_origin;
            let destination = if returns {
                origin
            } else {
                // Walkers never end where they started.
                let exclude = flow.stay.is_none();
                let Some(d) = pick_destination(&flow.destinations, origin, exclude, dest_u) else {
                    continue;
                };
                d
            };
            let speed = (w.speed_mean + w.speed_sd * speed_z).clamp(w.speed_min, w.speed_max);
            let lat = |z: f64| (w.lateral_sd * z).clamp(-w.lateral_max, w.lateral_max);
            let r = w.seat_jitter * jitter_r.sqrt();
            let ang = std::f64::consts::TAU * jitter_a;
            out.push(Plan {
                flow: f,
                day,
                index,
                appear,
                origin,
                destination,
                speed,
                offsets: [lat(off1), lat(off2)],
                seat_u,
                jitter: Point::new(r * ang.cos(), r * ang.sin()),
                dwell_z,
                dwell_u,
                returns,
            });
        }
    }

    /// Times the plan, assigns its seat and, when it overlaps the window, builds the person.
    fn realise(
        &self,
        plan: &Plan,
        busy: &mut [Vec<f64>],
        t_start: f64,
        t_end: f64,
        cache: &mut PathCache,
    ) -> Option<Person> {
        let flow = &self.flows[plan.flow];
        let Some((area, dwell)) = &flow.stay else {
            let from = self.endpoint_cells[plan.origin];
            let len = self.fields[plan.destination].distance_m(from)?;
            let vanish = plan.appear + len / plan.speed;
            if plan.appear > t_end || vanish < t_start {
                return None;
            }
            let path = self.leg_path(plan.destination, from, cache);
            let walk_in = Leg {
                path,
                reversed: false,
                t0: plan.appear,
                speed: plan.speed,
                offset: plan.offsets[0],
            };
            return Some(Person {
                id: 0,
                flow: plan.flow,
                origin: plan.origin,
                destination: plan.destination,
                appear: plan.appear,
                vanish,
                walk_in,
                stay: None,
                walk_out: None,
            });
        };
        let area = *area;
        let seats = &self.seats[area];
        let free: Vec<usize> = (0..seats.len())
            .filter(|&k| busy[area][k] <= plan.appear)
            .collect();
        let seat = if free.is_empty() {
            // Full: share the seat that frees first.
            (0..seats.len())
                .min_by(|&a, &b| busy[area][a].total_cmp(&busy[area][b]))
                .unwrap_or(0)
        } else {
            free[((plan.seat_u * free.len() as f64) as usize).min(free.len() - 1)]
        };
        let s = seats[seat];
        let l1 = self.fields[plan.origin].distance_m(s.cell)?;
        let l2 = self.fields[plan.destination].distance_m(s.cell)?;
        let arrive = plan.appear + l1 / plan.speed;
        let leave = match *dwell {
            Dwell::LogNormal {
                median_s,
                sigma,
                min_s,
                max_s,
            } => arrive + (median_s * (sigma * plan.dwell_z).exp()).clamp(min_s, max_s),
            Dwell::Until {
                time_of_day_s,
                spread_s,
            } => {
                let end = plan.day as f64 * self.truth.time.period
                    + time_of_day_s
                    + spread_s * plan.dwell_u;
                end.max(arrive + MIN_UNTIL_STAY_S)
            }
        };
        busy[area][seat] = leave;
        let vanish = leave + l2 / plan.speed;
        if plan.appear > t_end || vanish < t_start {
            return None;
        }
        let walk_in = Leg {
            path: self.leg_path(plan.origin, s.cell, cache),
            reversed: true,
            t0: plan.appear,
            speed: plan.speed,
            offset: plan.offsets[0],
        };
        let walk_out = Leg {
            path: self.leg_path(plan.destination, s.cell, cache),
            reversed: false,
            t0: leave,
            speed: plan.speed,
            offset: plan.offsets[1],
        };
        let at = self.seat_point(s.point, plan.jitter);
        Some(Person {
            id: 0,
            flow: plan.flow,
            origin: plan.origin,
            destination: if plan.returns {
                plan.origin
            } else {
                plan.destination
            },
            appear: plan.appear,
            vanish,
            walk_in,
            stay: Some(StayInfo {
                area,
                seat,
                at,
                arrive,
                leave,
            }),
            walk_out: Some(walk_out),
        })
    }

    /// The seat point moved by the person's jitter, when the moved point has the clearance.
    fn seat_point(&self, seat: Point, jitter: Point) -> Point {
        let moved = Point::new(seat.x + jitter.x, seat.y + jitter.y);
        let room = |p: Point| {
            self.geometry
                .index_of(p)
                .map_or(0.0, |k| f64::from(self.clearance[k]))
        };
        if room(moved) >= self.truth.walking.radius {
            moved
        } else {
            seat
        }
    }

    /// The path from `cell` to endpoint `endpoint` (cached).
    fn leg_path(&self, endpoint: usize, cell: usize, cache: &mut PathCache) -> Arc<LegPath> {
        cache
            .paths
            .entry((endpoint, cell))
            .or_insert_with(|| {
                let field = &self.fields[endpoint];
                let grid_path = field
                    .path_to_source(&self.space, cell)
                    .expect("cells are checked reachable before their paths are built");
                let polyline = grid_path.polyline(&self.geometry);
                let length = grid_path.length_m(self.geometry.resolution());
                let margin = self.truth.walking.clearance;
                Arc::new(LegPath::new(&polyline, length, |p| {
                    self.geometry
                        .index_of(p)
                        .map_or(0.0, |k| (f64::from(self.clearance[k]) - margin).max(0.0))
                }))
            })
            .clone()
    }
}

/// Distance from each cell centre to the nearest non-free cell centre (the map's border counts
/// as blocked), metres.
fn clearance_field(grid: &OccupancyGrid) -> Vec<f32> {
    let g = grid.geometry();
    let (w, h) = (g.width(), g.height());
    let mut blocked: Vec<bool> = grid.cells().iter().map(|c| *c != Occupancy::Free).collect();
    for i in 0..w {
        blocked[i] = true;
        blocked[(h - 1) * w + i] = true;
    }
    for j in 0..h {
        blocked[j * w] = true;
        blocked[j * w + w - 1] = true;
    }
    let res = g.resolution();
    squared_distance_transform(w, h, &blocked)
        .into_iter()
        .map(|d2| (d2.sqrt() * res) as f32)
        .collect()
}

/// Fits a point to the planning space (within [`MAX_SNAP`]), in `component` when given.
fn snap_into(
    space: &PlanningSpace,
    what: &str,
    p: Point,
    component: Option<u32>,
) -> Result<usize, WorldError> {
    match space.snap(what, p, MAX_SNAP, component) {
        Ok(s) => Ok(s.cell),
        Err(e) => {
            let reachable_elsewhere =
                component.is_some() && space.snap(what, p, MAX_SNAP, None).is_ok();
            Err(WorldError::Place {
                what: what.into(),
                point: p,
                reason: if reachable_elsewhere {
                    "cannot be reached from the first endpoint".into()
                } else {
                    e.to_string()
                },
            })
        }
    }
}

fn resolve_flow(truth: &Truth, f: &super::truth::Flow) -> ResolvedFlow {
    let endpoint = |name: &str| {
        truth
            .endpoints
            .iter()
            .position(|e| e.name == name)
            .expect("validated")
    };
    let mut pieces = Vec::new();
    let mut cum = 0.0;
    for w in f.profile.windows(2) {
        let len = w[1].at - w[0].at;
        if len <= 0.0 {
            continue;
        }
        let p = Piece {
            s0: w[0].at,
            len,
            r0: w[0].per_hour / 3600.0,
            r1: w[1].per_hour / 3600.0,
            cum0: cum,
        };
        cum += p.area();
        pieces.push(p);
    }
    let mut origin_cum = Vec::new();
    let mut acc = 0.0;
    for o in &f.origins {
        acc += o.weight;
        origin_cum.push(acc);
    }
    ResolvedFlow {
        pieces,
        total: cum,
        origins: f.origins.iter().map(|o| endpoint(&o.endpoint)).collect(),
        origin_cum,
        destinations: f
            .destinations
            .iter()
            .map(|d| (endpoint(&d.endpoint), d.weight))
            .collect(),
        stay: f.stay.as_ref().map(|s| {
            let area = truth
                .areas
                .iter()
                .position(|a| a.name == s.area)
                .expect("validated");
            (area, s.dwell.clone())
        }),
        return_to_origin: f.return_to_origin,
    }
}

/// A destination drawn by weight, optionally never `origin`; `None` when nothing is left.
fn pick_destination(list: &[(usize, f64)], origin: usize, exclude: bool, u: f64) -> Option<usize> {
    let ok = |d: usize| !(exclude && d == origin);
    let total: f64 = list.iter().filter(|(d, _)| ok(*d)).map(|(_, w)| w).sum();
    if total <= 0.0 {
        return None;
    }
    let target = u * total;
    let mut acc = 0.0;
    let mut last = None;
    for &(d, w) in list.iter().filter(|(d, _)| ok(*d)) {
        acc += w;
        last = Some(d);
        if target < acc {
            return Some(d);
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::super::truth::{
        Area, AreaKind, Endpoint, EndpointKind, Flow, ProfilePoint, Stay, TRUTH_SCHEMA,
        TimeConvention, Walking, Weighted,
    };
    use super::*;
    use person_search_core::grid::GridGeometry;

    /// A 12 m × 6 m room with a wall across the middle and a door in it.
    fn room() -> OccupancyGrid {
        let g = GridGeometry::new(240, 120, 0.05, [0.0; 3]).unwrap();
        let mut cells = vec![Occupancy::Free; g.len()];
        for j in 0..120 {
            for i in 0..240 {
                let wall_outer = i < 4 || j < 4 || i >= 236 || j >= 116;
                let wall_mid = (118..122).contains(&i) && !(20..50).contains(&j);
                if wall_outer || wall_mid {
                    cells[g.index(i, j)] = Occupancy::Occupied;
                }
            }
        }
        OccupancyGrid::from_cells(g, cells).unwrap()
    }

    fn truth(stay: bool) -> Truth {
        let ep = |name: &str, x, y| Endpoint {
            name: name.into(),
            kind: EndpointKind::Entrance,
            x,
            y,
        };
        let w = |e: &str| Weighted {
            endpoint: e.into(),
            weight: 1.0,
        };
        Truth {
            schema: TRUTH_SCHEMA.into(),
            description: String::new(),
            seed: 0,
            time: TimeConvention::default(),
            walking: Walking::default(),
            endpoints: vec![ep("west", 1.0, 4.5), ep("east", 11.0, 4.5)],
            areas: vec![Area {
                name: "bench".into(),
                kind: AreaKind::SittingArea,
                seats: vec![[3.0, 1.0], [4.0, 1.0]],
            }],
            flows: vec![Flow {
                name: "f".into(),
                profile: vec![
                    ProfilePoint {
                        at: 0.0,
                        per_hour: 120.0,
                    },
                    ProfilePoint {
                        at: 7200.0,
                        per_hour: 120.0,
                    },
                ],
                origins: vec![w("west"), w("east")],
                stay: stay.then(|| Stay {
                    area: "bench".into(),
                    dwell: Dwell::LogNormal {
                        median_s: 120.0,
                        sigma: 0.3,
                        min_s: 30.0,
                        max_s: 300.0,
                    },
                }),
                destinations: vec![w("west"), w("east")],
                return_to_origin: 0.0,
            }],
            expected: None,
        }
    }

    #[test]
    fn walkers_stay_in_free_space_and_cross_the_door() {
        let grid = room();
        let s = TruthSampler::new(&truth(false), &grid).unwrap();
        let mut rng = sub_rng(3, &[]);
        let people = s.sample(0.0, 7200.0, &mut rng);
        // About 240 persons in two hours.
        assert!((180..300).contains(&people.len()), "{}", people.len());
        for p in &people {
            assert_ne!(p.origin(), p.destination());
            let mut t = p.appear();
            while t <= p.vanish() {
                let q = p.position(t).unwrap();
                assert_eq!(
                    grid.at(q),
                    Occupancy::Free,
                    "person {} at {q} (t {t})",
                    p.id()
                );
                t += 0.05;
            }
            // They cross the wall at x = 6 through the door (y in 1..2.5).
            let a = p.position(p.appear()).unwrap();
            let b = p.position(p.vanish()).unwrap();
            assert!((a.x - 6.0).signum() != (b.x - 6.0).signum());
            assert!(p.position(p.appear() - 0.1).is_none());
            assert!(p.position(p.vanish() + 0.1).is_none());
        }
        // Walking speeds are plausible: the straight-line distance over the time.
        for p in &people {
            let a = p.position(p.appear()).unwrap();
            let b = p.position(p.vanish()).unwrap();
            let v = a.distance(b) / (p.vanish() - p.appear());
            assert!(v < 1.75, "speed {v}");
        }
    }

    #[test]
    fn same_seed_same_people_and_windows_agree() {
        let grid = room();
        let s = TruthSampler::new(&truth(true), &grid).unwrap();
        let a = s.sample_seeded(11, 0.0, 7200.0, &mut PathCache::default());
        let b = s.sample_seeded(11, 0.0, 7200.0, &mut PathCache::default());
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(&b) {
            assert_eq!(p.appear(), q.appear());
            assert_eq!(p.position(p.appear() + 3.0), q.position(q.appear() + 3.0));
        }
        // A sub-window sees the same persons (those overlapping it).
        let sub = s.sample_seeded(11, 3000.0, 3100.0, &mut PathCache::default());
        let overlapping: Vec<_> = a
            .iter()
            .filter(|p| p.appear() <= 3100.0 && p.vanish() >= 3000.0)
            .collect();
        assert_eq!(sub.len(), overlapping.len());
        for (p, q) in sub.iter().zip(overlapping) {
            assert_eq!(p.appear(), q.appear());
            assert_eq!(p.position(3050.0), q.position(3050.0));
        }
        let c = s.sample_seeded(12, 0.0, 7200.0, &mut PathCache::default());
        assert!(c.len() != a.len() || c[0].appear() != a[0].appear());
    }

    #[test]
    fn sitters_sit_on_free_seats() {
        let grid = room();
        let s = TruthSampler::new(&truth(true), &grid).unwrap();
        let people = s.sample_seeded(5, 0.0, 7200.0, &mut PathCache::default());
        assert!(!people.is_empty());
        for p in &people {
            let st = p.stay().unwrap();
            assert!(st.arrive >= p.appear() && st.leave >= st.arrive && p.vanish() >= st.leave);
            let d = st.leave - st.arrive;
            assert!((30.0..=300.0 + 1e-9).contains(&d), "dwell {d}");
            let mid = 0.5 * (st.arrive + st.leave);
            assert!(p.is_seated(mid));
            assert!(p.position(mid).unwrap().distance(st.at) < 1e-9);
            assert!(st.at.distance(Point::new(3.0 + st.seat as f64, 1.0)) <= 0.1 + 1e-9);
            let mut t = p.appear();
            while t <= p.vanish() {
                assert_eq!(grid.at(p.position(t).unwrap()), Occupancy::Free);
                t += 0.1;
            }
        }
        assert!(s.max_lifetime() >= 300.0);
    }

    #[test]
    fn unreachable_seat_is_refused() {
        let grid = room();
        let mut t = truth(true);
        t.areas[0].seats.push([0.05, 0.05]);
        let e = TruthSampler::new(&t, &grid).unwrap_err().to_string();
        assert!(e.contains("seat 2"), "{e}");
    }

    #[test]
    fn arrivals_follow_the_profile() {
        let p = Piece {
            s0: 0.0,
            len: 100.0,
            r0: 0.0,
            r1: 2.0,
            cum0: 0.0,
        };
        assert!((p.area() - 100.0).abs() < 1e-12);
        // Cumulative intensity x^2/100: half the mass is reached at x = sqrt(5000).
        assert!((p.invert(50.0) - 5000f64.sqrt()).abs() < 1e-9);
        assert!((p.invert(100.0) - 100.0).abs() < 1e-9);
        let flat = Piece {
            s0: 0.0,
            len: 10.0,
            r0: 1.0,
            r1: 1.0,
            cum0: 0.0,
        };
        assert!((flat.invert(4.0) - 4.0).abs() < 1e-12);
    }
}
