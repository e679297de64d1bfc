//! # person-search-sim
//!
//! The simulation around the planner of [`person_search_core`]: the worlds the planner is tested
//! in and the experiments that measure it. A robot that only plans needs none of it.
//!
//! - [`world`]: the built-in demo world (a university ground floor), its truth people process
//!   and a patrolling robot that logs poses and people tracks.
//! - [`execution`]: executing trees on a robot (the robot interface, the leaves, a simulator),
//!   simulated field trials and the calibration of their predictions.
//! - [`evaluate`]: the model-based evaluation of the strategies from many start poses.
//! - [`files`]: the simulation's file formats (the demo world's files, evaluation and trial
//!   files, the configuration with its `[simulation]` section), on top of `person-search-io`.

pub mod evaluate;
pub mod execution;
pub mod files;
pub mod world;
