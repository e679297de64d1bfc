//! The built-in demo world (docs/design.md §11): a university ground floor with people and a patrolling
//! robot, generated deterministically from a seed.
//!
//! - [`World::generate`] draws the building ([`Building`]: the 50 m × 25 m occupancy grid at
//!   0.05 m, rooms, named help locations, the patrol route) and its truth people process
//!   ([`Truth`]).
//! - [`TruthSampler`] resolves a truth against a map and samples the [`Person`]s present in a
//!   time window, each with a time-parameterised trajectory ([`Person::position`]). This is what
//!   the field-trial simulator uses. [`TruthSampler::expected_rates`] estimates the truth's
//!   event rates per cell and hour in the people model's own units ([`TruthRates`]).
//! - [`Patrol`] is the robot that patrols the floor on working days and logs its poses and the
//!   people tracks its perception produces ([`DayLog`]).
//! - [`generate_demo`] runs all of it for N days (what `person-search world demo` writes).
//!
//! # Time
//! All times are seconds since 00:00 of the first day: day k (k = 0, 1, …) spans
//! `[86400 k, 86400 (k + 1))`, so the time of day of any log time t is `t mod 86400` and the
//! model's hour bin is ⌊(t mod 86400) / 3600⌋. Every day is a working day.
//!
//! ```
//! use person_search_sim::world::{TruthSampler, World};
//! use rand::SeedableRng;
//!
//! let world = World::generate(1);
//! assert_eq!(world.grid().geometry().width(), 1000);
//! let stor = world.place("stor").unwrap();
//! let sampler = TruthSampler::new(world.truth(), world.grid())?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! // The people in the building around 12:30 on the first day.
//! let people = sampler.sample(12.5 * 3600.0, 12.5 * 3600.0 + 200.0, &mut rng);
//! assert!(!people.is_empty());
//! let t = 12.5 * 3600.0 + 100.0;
//! let near_stor = people
//!     .iter()
//!     .filter_map(|p| p.position(t))
//!     .filter(|q| q.distance(stor.point()) < 2.0)
//!     .count();
//! assert!(near_stor < people.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod building;
mod demo;
mod patrol;
mod people;
mod rates;
mod rng;
mod scenario;
mod truth;
mod truth_rates;

use thiserror::Error;

use person_search_core::grid::{OccupancyGrid, Point};
use person_search_core::planning::PlanError;

pub use building::{
    Building, HEIGHT_M, NamedPlace, RESOLUTION, Rect, Room, RoomKind, WIDTH_M, Waypoint,
};
pub use demo::{Demo, DemoLearnError, DemoParams, DemoStage, MAX_DAYS, generate_demo};
pub use patrol::{DayLog, Patrol, PatrolParams, PerceptionParams};
pub use people::{PathCache, Person, StayInfo, TruthSampler};
pub use rates::RateParams;
pub use truth::{
    Area, AreaKind, DAY_S, Dwell, Endpoint, EndpointKind, Flow, MAX_PERSONS_PER_DAY, ProfilePoint,
    Stay, TRUTH_SCHEMA, TimeConvention, Truth, Walking, Weighted,
};
pub use truth_rates::TruthRates;

/// Errors of the demo world.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum WorldError {
    /// A truth process that does not validate.
    #[error("invalid truth process: {0}")]
    BadTruth(String),
    /// A point of the world (endpoint, seat, waypoint) that does not fit the map.
    #[error("{what} at {point} {reason}")]
    Place {
        /// What the point is.
        what: String,
        /// Where it is.
        point: Point,
        /// What is wrong.
        reason: String,
    },
    /// Invalid generation parameters.
    #[error("{0}")]
    BadParams(String),
    /// Planning failed.
    #[error(transparent)]
    Plan(#[from] PlanError),
}

/// The demo world: the building and its truth people process.
#[derive(Debug, Clone)]
pub struct World {
    seed: u64,
    building: Building,
    truth: Truth,
}

impl World {
    /// The world for a seed (the CLI's default seed is 1).
    ///
    /// # Complexity
    /// Drawing 500 000 cells; a few milliseconds.
    pub fn generate(seed: u64) -> Self {
        let building = Building::generate(seed);
        let truth = scenario::demo_truth(&building, seed);
        Self {
            seed,
            building,
            truth,
        }
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The building.
    pub fn building(&self) -> &Building {
        &self.building
    }

    /// The occupancy grid (1000 × 500 cells at 0.05 m, origin `[0, 0, 0]`).
    pub fn grid(&self) -> &OccupancyGrid {
        &self.building.grid
    }

    /// The named help locations.
    pub fn places(&self) -> &[NamedPlace] {
        &self.building.places
    }

    /// A named help location.
    pub fn place(&self, name: &str) -> Option<&NamedPlace> {
        self.building.places.iter().find(|p| p.name == name)
    }

    /// The truth people process (without expected rates).
    pub fn truth(&self) -> &Truth {
        &self.truth
    }

    /// Whether the straight line between two points crosses no wall (furniture does not block
    /// the view).
    pub fn line_of_sight(&self, a: Point, b: Point) -> bool {
        patrol::line_of_sight(self.building.grid.geometry(), &self.building.opaque, a, b)
    }
}

#[cfg(test)]
mod tests;
