//! Executing person-search trees on a robot, and simulated field trials (paper §V-B, docs/evaluation.md §2).
//!
//! ```text
//! Plan ──executable_tree──▶ Tree<SearchLeaf> ──runtime::Executor──▶ ticks the leaves
//!                                 │                                       │
//!   leaves: WaitForPerson, SearchPath, ReturnTo ──act through──▶ dyn Robot (robot.rs)
//!                                                                         │
//!                         Simulator (sim.rs): map, motion, navigation failures, perception
//!                                    └── Crowd (people.rs): truth / model / replay / calibration
//! trials.rs: for every help location, every strategy plans online and runs K times
//! ```
//!
//! - [`robot`]: the small [`Robot`](robot::Robot) interface the leaves act through (clock, pose,
//!   navigate along a path or to a goal, stop, wait at a place, "is a person found"); a real
//!   robot can implement it over Nav2 and a people tracker.
//! - [`leaves`]: the leaves with BehaviorTree.CPP semantics and
//!   [`executable_tree`](leaves::executable_tree), the executable form of a plan's tree.
//! - [`sim`]: the [`Simulator`](sim::Simulator), a [`Robot`](robot::Robot) in a simulated
//!   world.
//! - [`people`]: where the simulated people come from.
//! - [`scripted`]: a scripted robot for conformance tests of the leaves.
//! - [`trials`]: the field trials of the paper's Table I, in parallel and deterministic.
//! - [`calibration`]: the trials' predictions against the realised outcomes (gaps, binomial
//!   intervals, Brier scores, reliability bins).
//!
//! ```
//! use person_search_sim::execution::leaves::{SearchLeaf, WaitForPerson};
//! use person_search_sim::execution::robot::{Found, NavGoal, NavState, Robot, RobotPose};
//! use person_search_core::runtime::{Executor, Status};
//! use person_search_sbt::Tree;
//!
//! /// A robot that stands still; a person turns up at t = 4 s.
//! struct Still(f64);
//! impl Robot for Still {
//!     fn now(&self) -> f64 { self.0 }
//!     fn pose(&self) -> RobotPose { RobotPose::default() }
//!     fn navigate(&mut self, _: &NavGoal<'_>) {}
//!     fn navigation(&self) -> NavState { NavState::Idle }
//!     fn stop(&mut self) {}
//!     fn wait_at(&mut self, _: RobotPose) {}
//!     fn person_found(&self) -> Option<Found> {
//!         (self.0 >= 4.0).then(|| Found { person: 1, time: 4.0, position: Default::default() })
//!     }
//! }
//!
//! let wait = WaitForPerson::new("W_P0", RobotPose::default(), 10.0);
//! let mut ex = Executor::new(Tree::Leaf(SearchLeaf::Wait(wait)));
//! let mut robot = Still(0.0);
//! assert_eq!(ex.run(&mut robot, 100, |r| r.0 += 1.0), Status::Success);
//! assert_eq!(robot.0, 4.0);
//! ```

pub mod calibration;
pub mod leaves;
pub mod people;
pub mod robot;
pub mod scripted;
pub mod sim;
pub mod trials;

/// SplitMix64 finaliser: a bijective mix of 64 bits.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seed derived from a base seed and labels (stream, place, run, …): runs never share a
/// stream and never depend on the order (or thread) in which they are simulated.
pub fn mix_seed(seed: u64, labels: &[u64]) -> u64 {
    labels
        .iter()
        .fold(splitmix(seed), |acc, &l| splitmix(splitmix(acc) ^ l))
}
