//! # person-search-io
//!
//! File formats of person-search: ROS `map_server` maps ([`map`]), image decoding ([`image`])
//! and atomic output ([`atomic`]); robot logs as CSV ([`logs`]), dataset importers ([`import`])
//! and the people model file ([`model_file`]); robot bags ([`rosbag`]); plans ([`plan_file`]) and
//! BehaviorTree.CPP trees ([`bt_xml`]); the configuration ([`config`]); the size limits of every
//! input file ([`input`]); duplicate JSON keys ([`json`]).
//!
//! The simulation's formats (the demo world's `truth.json` and `places.json`, the evaluation and
//! trial files, the configuration's `[simulation]` section) are in `person_search_sim::files`:
//! this crate does not depend on the simulator.

pub mod atomic;
pub mod bt_xml;
pub mod config;
pub mod image;
pub mod import;
pub mod input;
pub mod json;
pub mod logs;
pub mod map;
pub mod model_file;
pub mod plan_file;
pub mod rosbag;
