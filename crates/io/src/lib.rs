//! # person-search-io
//!
//! File formats of person-search: ROS `map_server` maps ([`map`]), image decoding ([`image`])
//! and atomic output ([`atomic`]); robot logs as CSV ([`logs`]), dataset importers ([`import`])
//! and the people model file ([`model_file`]); the demo world's files ([`world`]); the size limits of every input file ([`input`]); duplicate JSON keys ([`json`]).

pub mod atomic;
pub mod bt_xml;
pub mod config;
pub mod eval_file;
pub mod image;
pub mod import;
pub mod input;
pub mod json;
pub mod logs;
pub mod map;
pub mod model_file;
pub mod plan_file;
pub mod rosbag;
pub mod trials_file;
pub mod world;
