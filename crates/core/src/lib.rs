//! # person-search-core
//!
//! The domain logic of person-search, free of files and command lines:
//!
//! - [`grid`]: occupancy grids and the transform between grid cells and the world frame;
//! - [`model`]: the people occurrence model (Gamma–Poisson rates per cell and time bin) and
//!   learning it from robot logs or fixed sensors;
//! - [`planning`]: the inflated planning space, A* paths and Dijkstra distance fields.
//!
//! The demo world, the simulator, the field trials and the model-based evaluation are in the
//! `person-search-sim` crate, which depends on this one (never the other way round).
//!
//! ```
//! use person_search_core::grid::{GridGeometry, Occupancy, OccupancyGrid, Point};
//! use person_search_core::planning::{AStar, PlanningSpace};
//!
//! // A 10 m × 4 m room at 0.1 m per cell, all free.
//! let geometry = GridGeometry::new(100, 40, 0.1, [0.0, 0.0, 0.0])?;
//! let grid = OccupancyGrid::from_cells(geometry, vec![Occupancy::Free; 4000])?;
//! let space = PlanningSpace::new(&grid, 0.3)?;
//! let path = AStar::new(geometry.len()).between(
//!     &space, Point::new(1.0, 2.0), Point::new(9.0, 2.0), 0.5)?;
//! assert!((path.length - 8.0).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod actions;
pub mod grid;
pub mod model;
pub mod planner;
pub mod planning;
pub mod runtime;
pub mod sight;
pub mod stats;
pub mod tsp;
