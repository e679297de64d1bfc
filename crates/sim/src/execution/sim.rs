//! The simulated robot and world (docs/evaluation.md §2.3): a [`Simulator`] implements [`Robot`] over a map, a
//! [`Crowd`] of people and a seeded generator.
//!
//! # Time
//! The clock advances in fixed steps of [`SimParams::dt`] (default 0.1 s) by
//! [`Simulator::step`]; the executor ticks the tree once per step. Events inside a step
//! (arrival, a navigation failure, a person found) carry their exact time.
//!
//! # Motion
//! The robot drives along polylines at [`SimParams::speed`] (default v̄ = 0.5 m/s), turning
//! on the spot in no time. A search leaf's planned path is followed as given when it starts
//! within [`SimParams::rejoin`] of the robot (the robot jumps the small gap); otherwise, and for
//! the return, the robot plans its own route from where it is: the Dijkstra field from the
//! help location for the way back, A* on the planning space for any other goal.
//!
//! Navigation fails at the hazard 1/l_fail per metre driven ([`SimParams::l_fail`]): the
//! distance to the next failure is drawn when a navigation starts, and when it is reached the
//! robot stops where it is and the navigation reports [`NavFailure::Aborted`]. The next leaf
//! starts from there: a search re-plans its route to its goal from the robot's position (its
//! planned path no longer starts at the robot), a wait waits where the robot stopped, the
//! return drives back from there.
//!
//! # Perception
//! At the end of every step each present person is *visible* when within
//! [`SimParams::detection_radius`] of the robot, inside the field of view
//! ([`SimParams::fov_deg`], default 360°) and, unless [`Sight::None`], not hidden behind a
//! wall ([`Sight`]). A person visible in consecutive steps for
//! [`SimParams::confirm_time`] (default 3 s) is *found* (the paper's rule, §V-B); the robot
//! reports the person found first among those currently confirmed.
//!
//! # Calibration mode
//! With a calibration crowd ([`super::people::People::Calibration`]) the world follows the
//! analysis' own assumptions exactly: during step k the robot finds a person at the rate
//! μ = Σ λ over the cells whose centre lies within r of the robot's position at the start of the
//! step (the planning bin's admissible rates, the same disc sums as the actions' μ_w and μ_k),
//! at an exponentially distributed time inside the step; no dwell, no 3 s rule. A person found
//! after the leaf's deadline is forgotten when the next action starts (the analysis never
//! reports such an event), and each action starts where the plan assumes it does: after a
//! navigation failure the next search starts at its planned start and the next wait at its
//! place (the robot is moved there). With [`SimParams::dt`] equal to the analysis' Δt, the
//! success curve of a tree then matches the `schedule` engine's p_s,T(t).

use std::f64::consts::PI;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::people::Crowd;
use super::robot::{Found, NavFailure, NavGoal, NavState, Robot, RobotPose};
use person_search_core::actions::polyline_length;
use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
use person_search_core::planning::{AStar, DistanceField, PlanningSpace};
pub use person_search_core::sight::Sight;
use person_search_core::sight::Sightlines;

/// Parameters of the simulated robot and its perception (plain data, paper defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// Time step in seconds (default: 0.1; at most 0.1).
    pub dt: f64,
    /// Driving speed in m/s (default: 0.5, the paper's v̄).
    pub speed: f64,
    /// Mean distance between navigation failures in metres (default: 100, the paper's
    /// l_fail).
    pub l_fail: f64,
    /// Detection radius r in metres (default: 2). Not read from configuration files: `trials`
    /// uses the planner's r, so that plans and simulation agree.
    #[serde(skip)]
    pub detection_radius: f64,
    /// How long a person must stay visible to count as found, seconds (default: 3).
    pub confirm_time: f64,
    /// Field of view in degrees, centred on the heading (default: 360, all around).
    pub fov_deg: f64,
    /// What blocks the view (default: walls).
    pub sight: Sight,
    /// Longest run in seconds; a tree still running then is stopped and the run fails
    /// (default: 1800).
    pub max_time: f64,
    /// How far a planned path may start from the robot and still be followed as given, in
    /// metres (default: 0.25).
    pub rejoin: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt: 0.1,
            speed: 0.5,
            l_fail: 100.0,
            detection_radius: 2.0,
            confirm_time: 3.0,
            fov_deg: 360.0,
            sight: Sight::Walls,
            max_time: 1800.0,
            rejoin: 0.25,
        }
    }
}

impl SimParams {
    /// Checks every field.
    ///
    /// # Errors
    /// A message naming the first invalid field and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1 + 1e-12) {
            return Err(format!(
                "dt = {} (expected a time step in (0, 0.1] seconds)",
                self.dt
            ));
        }
        for (name, v) in [
            ("speed", self.speed),
            ("l_fail", self.l_fail),
            ("detection_radius", self.detection_radius),
            ("max_time", self.max_time),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} (expected a positive number)"));
            }
        }
        for (name, v) in [("confirm_time", self.confirm_time), ("rejoin", self.rejoin)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v} (expected a number >= 0)"));
            }
        }
        let min_l_fail = person_search_core::actions::MIN_L_FAIL;
        if self.l_fail < min_l_fail {
            return Err(format!(
                "l_fail = {} (expected at least {min_l_fail} m, as the planner's)",
                self.l_fail
            ));
        }
        let max_radius = person_search_core::actions::MAX_DETECTION_RADIUS;
        if self.detection_radius > max_radius {
            return Err(format!(
                "detection_radius = {} (expected at most {max_radius} m, as the planner's)",
                self.detection_radius
            ));
        }
        let max_speed = person_search_core::actions::MAX_SPEED;
        if self.speed > max_speed {
            return Err(format!(
                "speed = {} (expected at most {max_speed} m/s)",
                self.speed
            ));
        }
        if !(self.fov_deg.is_finite() && self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return Err(format!(
                "fov_deg = {} (expected degrees in (0, 360])",
                self.fov_deg
            ));
        }
        if self.max_time / self.dt > 1e8 {
            return Err(format!(
                "max_time = {} s at dt = {} s is more than 10⁸ steps",
                self.max_time, self.dt
            ));
        }
        Ok(())
    }
}

/// The static side of the simulated world: the robot's planning space and what blocks the
/// view. Built once per map and shared by all runs.
#[derive(Debug, Clone)]
pub struct SimWorld<'a> {
    space: &'a PlanningSpace,
    geometry: GridGeometry,
    /// What blocks the view.
    sight: Sightlines,
    /// Free cells of the map (where people can stand).
    free: Arc<Vec<bool>>,
}

impl<'a> SimWorld<'a> {
    /// The world of `grid` with the robot's planning space `space` (built on the same grid).
    ///
    /// # Panics
    /// If `space` is not built on `grid`'s geometry.
    pub fn new(grid: &OccupancyGrid, space: &'a PlanningSpace, sight: Sight) -> Self {
        let geometry = *grid.geometry();
        assert_eq!(
            (geometry.width(), geometry.height()),
            (space.geometry().width(), space.geometry().height()),
            "the planning space is built on the map"
        );
        let sight = Sightlines::new(grid, sight);
        let free = Arc::new(grid.cells().iter().map(|c| *c == Occupancy::Free).collect());
        Self {
            space,
            geometry,
            sight,
            free,
        }
    }

    /// The robot's planning space.
    pub fn space(&self) -> &PlanningSpace {
        self.space
    }

    /// The map's free cells (shared), for placing model people.
    pub fn free_cells(&self) -> (GridGeometry, Arc<Vec<bool>>) {
        (self.geometry, Arc::clone(&self.free))
    }

    /// Whether the straight line from `a` to `b` crosses no opaque cell (the cells of the two
    /// end points, and cells outside the map, do not count).
    pub fn line_of_sight(&self, a: Point, b: Point) -> bool {
        self.sight.line_of_sight(a, b)
    }

    /// The sight lines of the world.
    pub fn sightlines(&self) -> &Sightlines {
        &self.sight
    }
}

/// A navigation in progress.
#[derive(Debug, Clone)]
struct Drive {
    path: Vec<Point>,
    /// Index of the current segment's first point.
    seg: usize,
    /// Metres driven along the current segment.
    along: f64,
    /// Metres left until the next navigation failure.
    to_failure: f64,
}

/// The simulated robot in its world.
#[derive(Debug)]
pub struct Simulator<'w> {
    world: &'w SimWorld<'w>,
    home: Option<&'w DistanceField>,
    params: SimParams,
    crowd: Crowd<'w>,
    rng: ChaCha8Rng,
    t0: f64,
    steps: u64,
    pose: RobotPose,
    state: NavState,
    drive: Option<Drive>,
    odometer: f64,
    found: Option<Found>,
    astar: Option<AStar>,
    calibration_found: u64,
}

impl<'w> Simulator<'w> {
    /// A robot at `start` at clock time `t0` in `world`, with the people of `crowd`, its
    /// random choices (navigation failures, calibration finds) seeded by `seed`. `home` is the
    /// Dijkstra field from the help location (the return's route), when known.
    pub fn new(
        world: &'w SimWorld<'w>,
        home: Option<&'w DistanceField>,
        params: SimParams,
        crowd: Crowd<'w>,
        t0: f64,
        start: RobotPose,
        seed: u64,
    ) -> Self {
        Self {
            world,
            home,
            params,
            crowd,
            rng: ChaCha8Rng::seed_from_u64(seed),
            t0,
            steps: 0,
            pose: start,
            state: NavState::Idle,
            drive: None,
            odometer: 0.0,
            found: None,
            astar: None,
            calibration_found: 0,
        }
    }

    /// Metres driven so far.
    pub fn odometer(&self) -> f64 {
        self.odometer
    }

    /// Steps simulated so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The parameters.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    fn calibrating(&self) -> bool {
        self.crowd.calibration().is_some()
    }

    fn exp(&mut self, rate: f64) -> f64 {
        if rate <= 0.0 {
            return f64::INFINITY;
        }
        -(1.0 - self.rng.random::<f64>()).ln() / rate
    }

    /// A route from the robot's position to `goal`, planned by the robot.
    fn own_route(&mut self, goal: Point) -> Option<Vec<Point>> {
        let space = self.world.space;
        let g = *space.geometry();
        let from = self.pose.position;
        let mut points = match self.home {
            Some(field) if g.index_centre(field.source()).distance(goal) < 1e-6 => {
                let region = space.component(field.source());
                let start = space.snap("robot", from, 1.0, Some(region)).ok()?;
                let path = field.path_to_source(space, start.cell)?;
                path.polyline(&g)
            }
            _ => {
                let astar = self.astar.get_or_insert_with(|| AStar::new(g.len()));
                let planned = astar.between(space, from, goal, 1.0).ok()?;
                planned.points
            }
        };
        if points.first().is_none_or(|p| p.distance(from) > 1e-9) {
            points.insert(0, from);
        }
        Some(points)
    }

    /// Advances the clock by one step: the robot drives, the people move and are observed.
    pub fn step(&mut self) {
        let dt = self.params.dt;
        let t = self.now();
        let start = self.pose.position;
        if self.state == NavState::Driving {
            self.drive_step(t, dt);
        }
        self.steps += 1;
        let t1 = self.now();
        if let Some(rates) = self.crowd.calibration() {
            if self.found.is_none() {
                let mu = rates.disc_sum(start, self.params.detection_radius);
                let tau = self.exp(mu);
                if tau < dt {
                    self.calibration_found += 1;
                    self.found = Some(Found {
                        person: self.calibration_found,
                        time: t + tau,
                        position: start,
                    });
                }
            }
        } else {
            let pose = self.pose;
            let p = self.params;
            let r2 = p.detection_radius * p.detection_radius;
            let half_fov = p.fov_deg.to_radians() / 2.0;
            let world = self.world;
            let seen = self.crowd.observe(t1, p.confirm_time, |q| {
                let d2 = pose.position.distance_sq(q);
                if d2 > r2 {
                    return false;
                }
                if half_fov < PI - 1e-12 && d2 > 0.0 {
                    let bearing = (q.y - pose.position.y).atan2(q.x - pose.position.x);
                    let off = (bearing - pose.yaw + PI).rem_euclid(2.0 * PI) - PI;
                    if off.abs() > half_fov {
                        return false;
                    }
                }
                world.line_of_sight(pose.position, q)
            });
            self.found = seen.map(|(person, time, position)| Found {
                person,
                time,
                position,
            });
        }
    }

    fn drive_step(&mut self, t: f64, dt: f64) {
        let speed = self.params.speed;
        let Some(d) = self.drive.as_mut() else {
            self.state = NavState::Idle;
            return;
        };
        let mut budget = speed * dt;
        let mut travelled = 0.0;
        let mut outcome = None;
        while budget > 0.0 {
            if d.seg + 1 >= d.path.len() {
                outcome = Some(NavState::Arrived {
                    at: t + travelled / speed,
                });
                break;
            }
            let (a, b) = (d.path[d.seg], d.path[d.seg + 1]);
            let seg_len = a.distance(b);
            let left = seg_len - d.along;
            let mv = budget.min(left).min(d.to_failure);
            d.along += mv;
            d.to_failure -= mv;
            budget -= mv;
            travelled += mv;
            if seg_len > 0.0 {
                self.pose.yaw = (b.y - a.y).atan2(b.x - a.x);
            }
            self.pose.position = if seg_len > 0.0 {
                a.lerp(b, (d.along / seg_len).min(1.0))
            } else {
                b
            };
            if d.to_failure <= 0.0 {
                outcome = Some(NavState::Failed {
                    at: t + travelled / speed,
                    reason: NavFailure::Aborted,
                });
                break;
            }
            if d.along >= seg_len - 1e-12 {
                d.seg += 1;
                d.along = 0.0;
                self.pose.position = b;
                if d.seg + 1 >= d.path.len() {
                    outcome = Some(NavState::Arrived {
                        at: t + travelled / speed,
                    });
                    break;
                }
            }
        }
        self.odometer += travelled;
        if let Some(o) = outcome {
            self.state = o;
            self.drive = None;
        }
    }
}

impl Robot for Simulator<'_> {
    fn now(&self) -> f64 {
        self.t0 + self.steps as f64 * self.params.dt
    }

    fn pose(&self) -> RobotPose {
        self.pose
    }

    fn navigate(&mut self, goal: &NavGoal<'_>) {
        let now = self.now();
        let calibrating = self.calibrating();
        if calibrating {
            self.found = None;
        }
        let given = goal.path.filter(|p| !p.is_empty()).and_then(|p| {
            let off = p[0].distance(self.pose.position);
            (calibrating || off <= self.params.rejoin).then(|| p.to_vec())
        });
        let route = match given {
            Some(p) => {
                // Jump the small gap to the path's start (calibration: to the planned start).
                self.pose.position = p[0];
                Some(p)
            }
            None => self.own_route(goal.goal),
        };
        let Some(path) = route else {
            self.drive = None;
            self.state = NavState::Failed {
                at: now,
                reason: NavFailure::NoRoute,
            };
            return;
        };
        if polyline_length(&path) <= 1e-9 {
            self.drive = None;
            self.state = NavState::Arrived { at: now };
            return;
        }
        let to_failure = self.exp(1.0 / self.params.l_fail);
        self.drive = Some(Drive {
            path,
            seg: 0,
            along: 0.0,
            to_failure,
        });
        self.state = NavState::Driving;
    }

    fn navigation(&self) -> NavState {
        self.state
    }

    fn stop(&mut self) {
        self.drive = None;
        self.state = NavState::Idle;
    }

    fn wait_at(&mut self, place: RobotPose) {
        self.stop();
        if self.calibrating() {
            self.found = None;
            self.pose = place;
        } else if self.pose.position.distance(place.position) <= self.params.rejoin {
            self.pose.yaw = place.yaw;
        }
    }

    fn person_found(&self) -> Option<Found> {
        self.found
    }
}
