//! Sampling the truth people process on a map: persons with time-parameterised trajectories.
//!
//! [`TruthSampler::new`] resolves a [`Truth`] against an occupancy grid once (the people's
//! planning space, one Dijkstra field per endpoint, the seats); [`TruthSampler::sample`] then
//! draws the persons present in a time window. Walking paths are the shortest paths of the
//! people's planning space (the map inflated by [`Walking::radius`](super::Walking::radius)),
//! so nobody walks through a wall; each person keeps their own lateral offset from the path
//! wherever the clearance allows it.

use std::sync::Arc;

use rand::Rng;

mod flows;
mod path;
mod person;

#[cfg(test)]
use flows::Piece;
use flows::{ResolvedFlow, pick_destination, resolve_flow};
pub use path::PathCache;
use path::{Leg, LegPath};
use person::SETTLE_S;
pub use person::{Person, StayInfo};

use super::WorldError;
use super::rng::{day_label, exp1, normal, pick_cumulative, sub_rng, unit};
use super::truth::{Dwell, Truth};
use person_search_core::grid::{
    GridGeometry, Occupancy, OccupancyGrid, Point, squared_distance_transform,
};
use person_search_core::planning::{DistanceField, PlanningSpace};

/// Largest distance an endpoint or seat may be moved to fit the people's planning space, metres.
const MAX_SNAP: f64 = 0.5;
/// Shortest stay under [`Dwell::Until`], seconds.
const MIN_UNTIL_STAY_S: f64 = 60.0;

/// A seat, fitted to the people's planning space.
#[derive(Debug, Clone, Copy)]
struct Seat {
    point: Point,
    cell: usize,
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

#[cfg(test)]
mod tests;
