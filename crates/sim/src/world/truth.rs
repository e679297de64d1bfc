//! The truth people process as data: where people appear, where they sit and for how long, and
//! how the intensity of each flow of people follows the time of day.
//!
//! A [`Truth`] is plain, serialisable data (`truth.json`, schema [`TRUTH_SCHEMA`]). It says
//! nothing about geometry beyond named points: [`TruthSampler`](super::TruthSampler) combines it
//! with the occupancy map to plan the walking paths and sample people.
//!
//! # The process
//! Each [`Flow`] is an inhomogeneous Poisson process of *persons* over the time of day, with a
//! piecewise-linear intensity ([`Flow::profile`], persons per hour), repeated every day (every
//! day is a working day). A person of a flow
//! 1. appears at an origin [`Endpoint`] (an entrance, a lift, an office desk), drawn by weight;
//! 2. walks along the shortest path of the people's planning space, at their own speed, keeping
//!    their own lateral offset from the path where there is room;
//! 3. if the flow has a [`Stay`], sits (or stands) at a free seat of the stay's [`Area`] for the
//!    [`Dwell`] time, then walks on;
//! 4. walks to a destination endpoint (back to the origin with probability
//!    [`Flow::return_to_origin`]) and disappears there.

use serde::{Deserialize, Serialize};

use super::WorldError;
use super::truth_rates::TruthRates;

/// The `schema` value of a truth file.
pub const TRUTH_SCHEMA: &str = "person-search/truth/1";

/// Seconds in a day: the period of every flow's profile.
pub const DAY_S: f64 = 86_400.0;

/// Largest expected number of persons of one flow per day (a sanity bound for hand-edited
/// files; the demo's busiest flow has a few hundred).
pub const MAX_PERSONS_PER_DAY: f64 = 100_000.0;

/// The truth people process of a world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Truth {
    /// Always [`TRUTH_SCHEMA`].
    pub schema: String,
    /// What the process describes, for people reading the file.
    pub description: String,
    /// The seed the world was generated from.
    pub seed: u64,
    /// The time convention of the process and of the logs generated from it.
    pub time: TimeConvention,
    /// How people walk.
    pub walking: Walking,
    /// Where people appear and disappear.
    pub endpoints: Vec<Endpoint>,
    /// Where people stay for a while.
    pub areas: Vec<Area>,
    /// The flows of people.
    pub flows: Vec<Flow>,
    /// The expected event and occupancy rates per cell and hour (a Monte Carlo estimate), when
    /// they were computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expected: Option<TruthRates>,
}

/// The time convention: times are seconds since a stated start, and the process repeats with a
/// period.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeConvention {
    /// What t = 0 is, in words.
    pub origin: String,
    /// Period of the process in seconds (86400: the time of day).
    pub period: f64,
}

impl Default for TimeConvention {
    fn default() -> Self {
        Self {
            origin: "t is seconds since 00:00 of the first day; day k (k = 0, 1, ...) spans \
                     [86400 k, 86400 (k + 1)); every day is a working day"
                .into(),
            period: DAY_S,
        }
    }
}

/// How people walk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walking {
    /// Radius by which obstacles are inflated for the people's paths, metres (default 0.25).
    pub radius: f64,
    /// Smallest distance a person keeps from an obstacle when walking off the path to their
    /// lateral offset, metres (default 0.3).
    pub clearance: f64,
    /// Mean walking speed, m/s (default 1.3).
    pub speed_mean: f64,
    /// Standard deviation of the walking speed between people, m/s (default 0.12).
    pub speed_sd: f64,
    /// Smallest walking speed, m/s (default 0.9).
    pub speed_min: f64,
    /// Largest walking speed, m/s (default 1.7).
    pub speed_max: f64,
    /// Standard deviation of a person's lateral offset from the shortest path, metres
    /// (default 0.35).
    pub lateral_sd: f64,
    /// Largest lateral offset, metres (default 0.8).
    pub lateral_max: f64,
    /// Radius of the disc around a seat in which a person actually sits, metres (default 0.1).
    pub seat_jitter: f64,
}

impl Default for Walking {
    fn default() -> Self {
        Self {
            radius: 0.25,
            clearance: 0.3,
            speed_mean: 1.3,
            speed_sd: 0.12,
            speed_min: 0.9,
            speed_max: 1.7,
            lateral_sd: 0.35,
            lateral_max: 0.8,
            seat_jitter: 0.1,
        }
    }
}

/// What an endpoint is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndpointKind {
    /// A building entrance.
    Entrance,
    /// A lift (people from and to other floors).
    Lift,
    /// A desk in an office.
    Office,
    /// Anything else.
    Other,
}

/// A point where people appear and disappear.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Endpoint {
    /// Unique name.
    pub name: String,
    /// What it is.
    pub kind: EndpointKind,
    /// x in the map frame, metres.
    pub x: f64,
    /// y in the map frame, metres.
    pub y: f64,
}

/// What an area is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AreaKind {
    /// Seats of a lecture hall.
    LectureHall,
    /// Tables of the cafeteria.
    Cafeteria,
    /// The queue in front of the cafeteria counter.
    Counter,
    /// A sitting area.
    SittingArea,
    /// Toilets.
    Toilets,
    /// A storage room.
    Storage,
    /// Anything else.
    Other,
}

/// A set of seats where people stay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// Unique name.
    pub name: String,
    /// What it is.
    pub kind: AreaKind,
    /// Seat positions `[x, y]` in the map frame, metres. A person takes a seat nobody else has
    /// taken, when there is one.
    pub seats: Vec<[f64; 2]>,
}

/// One point of a flow's intensity profile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilePoint {
    /// Time of day, seconds in [0, 86400].
    pub at: f64,
    /// Intensity at that time, persons per hour.
    pub per_hour: f64,
}

/// An endpoint with a weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weighted {
    /// Name of an [`Endpoint`].
    pub endpoint: String,
    /// Relative weight (> 0).
    pub weight: f64,
}

/// How long a person stays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Dwell {
    /// Log-normal duration, clamped to `[min_s, max_s]`.
    LogNormal {
        /// Median duration, seconds.
        median_s: f64,
        /// Standard deviation of the logarithm.
        sigma: f64,
        /// Shortest duration, seconds.
        min_s: f64,
        /// Longest duration, seconds.
        max_s: f64,
    },
    /// Until a time of day (a lecture's end) plus a uniform delay in `[0, spread_s]`; at least
    /// 60 s after arriving.
    Until {
        /// Time of day, seconds in [0, 86400].
        time_of_day_s: f64,
        /// Largest extra delay, seconds.
        spread_s: f64,
    },
}

/// Where and how long the people of a flow stay.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stay {
    /// Name of an [`Area`].
    pub area: String,
    /// How long.
    pub dwell: Dwell,
}

/// A flow of people: an inhomogeneous Poisson process of persons over the time of day.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Flow {
    /// Unique name.
    pub name: String,
    /// Intensity over the time of day: linear between consecutive points, 0 before the first
    /// and after the last point. Points are sorted by time.
    pub profile: Vec<ProfilePoint>,
    /// Where the people appear.
    pub origins: Vec<Weighted>,
    /// Where they stay on the way, if anywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stay: Option<Stay>,
    /// Where they disappear (never at their origin when they do not stay anywhere).
    pub destinations: Vec<Weighted>,
    /// Probability that a person who stayed returns to their origin instead of drawing a
    /// destination (0 without a stay).
    #[serde(default)]
    pub return_to_origin: f64,
}

impl Flow {
    /// Expected number of persons per day: the integral of the profile.
    pub fn persons_per_day(&self) -> f64 {
        self.profile
            .windows(2)
            .map(|w| 0.5 * (w[0].per_hour + w[1].per_hour) * (w[1].at - w[0].at) / 3600.0)
            .sum()
    }

    /// Intensity at a time of day, persons per hour.
    pub fn per_hour_at(&self, time_of_day: f64) -> f64 {
        for w in self.profile.windows(2) {
            if time_of_day >= w[0].at && time_of_day <= w[1].at && w[1].at > w[0].at {
                let f = (time_of_day - w[0].at) / (w[1].at - w[0].at);
                return w[0].per_hour + f * (w[1].per_hour - w[0].per_hour);
            }
        }
        0.0
    }
}

fn bad(what: impl Into<String>) -> WorldError {
    WorldError::BadTruth(what.into())
}

fn finite_nonneg(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

impl Truth {
    /// Checks that the process is well formed: the schema, unique names, references that
    /// resolve, sorted profiles with finite non-negative values, positive weights and sane
    /// dwell and walking parameters.
    ///
    /// # Errors
    /// [`WorldError::BadTruth`] naming the first problem found.
    pub fn validate(&self) -> Result<(), WorldError> {
        if self.schema != TRUTH_SCHEMA {
            return Err(bad(format!(
                "schema is {:?}, expected {TRUTH_SCHEMA:?}",
                self.schema
            )));
        }
        if !(self.time.period.is_finite() && self.time.period > 0.0) {
            return Err(bad(format!(
                "time.period is {}, expected a positive number of seconds",
                self.time.period
            )));
        }
        self.validate_walking()?;
        let mut names = std::collections::BTreeSet::new();
        for e in &self.endpoints {
            if !names.insert(("endpoint", e.name.as_str())) {
                return Err(bad(format!("endpoint name {:?} is used twice", e.name)));
            }
            if !(e.x.is_finite() && e.y.is_finite()) {
                return Err(bad(format!(
                    "endpoint {:?} has a non-finite position",
                    e.name
                )));
            }
        }
        for a in &self.areas {
            if !names.insert(("area", a.name.as_str())) {
                return Err(bad(format!("area name {:?} is used twice", a.name)));
            }
            if a.seats.is_empty() {
                return Err(bad(format!("area {:?} has no seats", a.name)));
            }
            if a.seats.iter().flatten().any(|v| !v.is_finite()) {
                return Err(bad(format!("area {:?} has a non-finite seat", a.name)));
            }
        }
        for f in &self.flows {
            if !names.insert(("flow", f.name.as_str())) {
                return Err(bad(format!("flow name {:?} is used twice", f.name)));
            }
            self.validate_flow(f)?;
        }
        Ok(())
    }

    fn validate_walking(&self) -> Result<(), WorldError> {
        let w = &self.walking;
        let all = [
            ("radius", w.radius),
            ("clearance", w.clearance),
            ("speed_sd", w.speed_sd),
            ("lateral_sd", w.lateral_sd),
            ("lateral_max", w.lateral_max),
            ("seat_jitter", w.seat_jitter),
        ];
        for (name, v) in all {
            if !finite_nonneg(v) {
                return Err(bad(format!(
                    "walking.{name} is {v}, expected a number >= 0"
                )));
            }
        }
        if !(w.speed_min.is_finite()
            && w.speed_min > 0.0
            && w.speed_min <= w.speed_mean
            && w.speed_mean <= w.speed_max
            && w.speed_max.is_finite())
        {
            return Err(bad(format!(
                "walking speeds are invalid (expected 0 < speed_min {} <= speed_mean {} <= \
                 speed_max {})",
                w.speed_min, w.speed_mean, w.speed_max
            )));
        }
        Ok(())
    }

    fn validate_flow(&self, f: &Flow) -> Result<(), WorldError> {
        let name = &f.name;
        if f.profile.len() < 2 {
            return Err(bad(format!(
                "flow {name:?}: the profile needs at least two points"
            )));
        }
        for w in f.profile.windows(2) {
            if w[1].at < w[0].at {
                return Err(bad(format!("flow {name:?}: profile times are not sorted")));
            }
        }
        for p in &f.profile {
            if !(finite_nonneg(p.per_hour) && finite_nonneg(p.at) && p.at <= self.time.period) {
                return Err(bad(format!(
                    "flow {name:?}: profile point ({}, {}) is invalid (expected 0 <= at <= {} \
                     and per_hour >= 0)",
                    p.at, p.per_hour, self.time.period
                )));
            }
        }
        let per_period = f.persons_per_day() * self.time.period / DAY_S;
        if per_period > MAX_PERSONS_PER_DAY {
            return Err(bad(format!(
                "flow {name:?}: {per_period:.0} persons per period is more than the \
                 {MAX_PERSONS_PER_DAY} a flow may have"
            )));
        }
        let endpoint_ok = |w: &Weighted| self.endpoints.iter().any(|e| e.name == w.endpoint);
        for (what, list) in [("origins", &f.origins), ("destinations", &f.destinations)] {
            if list.is_empty() {
                return Err(bad(format!("flow {name:?}: no {what}")));
            }
            for w in list {
                if !endpoint_ok(w) {
                    return Err(bad(format!(
                        "flow {name:?}: {what} name the unknown endpoint {:?}",
                        w.endpoint
                    )));
                }
                if !(w.weight.is_finite() && w.weight > 0.0) {
                    return Err(bad(format!(
                        "flow {name:?}: weight {} of {:?} is not positive",
                        w.weight, w.endpoint
                    )));
                }
            }
        }
        if !(0.0..=1.0).contains(&f.return_to_origin) {
            return Err(bad(format!(
                "flow {name:?}: return_to_origin {} is not a probability",
                f.return_to_origin
            )));
        }
        match &f.stay {
            None => {
                if f.return_to_origin > 0.0 {
                    return Err(bad(format!(
                        "flow {name:?}: return_to_origin needs a stay (a walker cannot end where \
                         they started)"
                    )));
                }
                let single_same = f.origins.len() == 1
                    && f.destinations.len() == 1
                    && f.origins[0].endpoint == f.destinations[0].endpoint;
                if single_same {
                    return Err(bad(format!(
                        "flow {name:?}: its only origin is its only destination"
                    )));
                }
            }
            Some(stay) => {
                if !self.areas.iter().any(|a| a.name == stay.area) {
                    return Err(bad(format!(
                        "flow {name:?}: the stay names the unknown area {:?}",
                        stay.area
                    )));
                }
                validate_dwell(name, &stay.dwell, self.time.period)?;
            }
        }
        Ok(())
    }
}

fn validate_dwell(name: &str, d: &Dwell, period: f64) -> Result<(), WorldError> {
    match *d {
        Dwell::LogNormal {
            median_s,
            sigma,
            min_s,
            max_s,
        } => {
            if !(median_s.is_finite()
                && median_s > 0.0
                && finite_nonneg(sigma)
                && finite_nonneg(min_s)
                && min_s <= max_s
                && max_s.is_finite()
                && max_s <= period)
            {
                return Err(bad(format!(
                    "flow {name:?}: log-normal dwell (median {median_s}, sigma {sigma}, min \
                     {min_s}, max {max_s}) is invalid (expected median > 0, sigma >= 0, 0 <= min \
                     <= max <= one period)"
                )));
            }
        }
        Dwell::Until {
            time_of_day_s,
            spread_s,
        } => {
            if !(finite_nonneg(time_of_day_s)
                && time_of_day_s <= period
                && finite_nonneg(spread_s)
                && spread_s <= period)
            {
                return Err(bad(format!(
                    "flow {name:?}: dwell until {time_of_day_s} s (spread {spread_s} s) is \
                     invalid"
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Truth {
        Truth {
            schema: TRUTH_SCHEMA.into(),
            description: String::new(),
            seed: 0,
            time: TimeConvention::default(),
            walking: Walking::default(),
            endpoints: vec![
                Endpoint {
                    name: "a".into(),
                    kind: EndpointKind::Entrance,
                    x: 1.0,
                    y: 1.0,
                },
                Endpoint {
                    name: "b".into(),
                    kind: EndpointKind::Lift,
                    x: 9.0,
                    y: 1.0,
                },
            ],
            areas: vec![Area {
                name: "s".into(),
                kind: AreaKind::SittingArea,
                seats: vec![[5.0, 3.0]],
            }],
            flows: vec![Flow {
                name: "f".into(),
                profile: vec![
                    ProfilePoint {
                        at: 3600.0,
                        per_hour: 0.0,
                    },
                    ProfilePoint {
                        at: 7200.0,
                        per_hour: 10.0,
                    },
                    ProfilePoint {
                        at: 10800.0,
                        per_hour: 10.0,
                    },
                ],
                origins: vec![Weighted {
                    endpoint: "a".into(),
                    weight: 1.0,
                }],
                stay: None,
                destinations: vec![Weighted {
                    endpoint: "b".into(),
                    weight: 1.0,
                }],
                return_to_origin: 0.0,
            }],
            expected: None,
        }
    }

    #[test]
    fn profile_integral_and_interpolation() {
        let t = tiny();
        let f = &t.flows[0];
        assert!((f.persons_per_day() - 15.0).abs() < 1e-12);
        assert_eq!(f.per_hour_at(5400.0), 5.0);
        assert_eq!(f.per_hour_at(100.0), 0.0);
        assert_eq!(f.per_hour_at(20_000.0), 0.0);
        t.validate().unwrap();
    }

    #[test]
    fn validation_names_the_problem() {
        let mut t = tiny();
        t.flows[0].origins[0].endpoint = "nowhere".into();
        let e = t.validate().unwrap_err().to_string();
        assert!(e.contains("nowhere"), "{e}");

        let mut t = tiny();
        t.flows[0].profile.swap(0, 2);
        assert!(t.validate().unwrap_err().to_string().contains("sorted"));

        let mut t = tiny();
        t.flows[0].return_to_origin = 0.5;
        assert!(t.validate().unwrap_err().to_string().contains("stay"));

        let mut t = tiny();
        t.flows[0].destinations[0].endpoint = "a".into();
        assert!(
            t.validate()
                .unwrap_err()
                .to_string()
                .contains("only origin")
        );

        let mut t = tiny();
        t.schema = "person-search/truth/0".into();
        assert!(t.validate().unwrap_err().to_string().contains("schema"));

        let mut t = tiny();
        t.flows[0].stay = Some(Stay {
            area: "s".into(),
            dwell: Dwell::LogNormal {
                median_s: 60.0,
                sigma: 0.5,
                min_s: 100.0,
                max_s: 10.0,
            },
        });
        assert!(t.validate().unwrap_err().to_string().contains("log-normal"));

        let mut t = tiny();
        t.flows[0].profile[1].per_hour = 1e9;
        assert!(
            t.validate()
                .unwrap_err()
                .to_string()
                .contains("persons per period")
        );

        let mut t = tiny();
        t.walking.speed_min = 2.0;
        assert!(t.validate().unwrap_err().to_string().contains("speeds"));
    }
}
