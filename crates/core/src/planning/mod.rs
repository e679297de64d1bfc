//! Path planning on the inflated occupancy grid: the planning space, A* between two points and
//! Dijkstra distance fields from one point.

mod radix;
mod search;
mod space;

pub use search::{
    AStar, DIAGONAL, DistanceField, GridPath, PlannedPath, STRAIGHT, UNREACHED, cost_to_m,
};
pub use space::{NO_COMPONENT, PlanError, PlanningSpace, Snapped};
