//! # person-search-io
//!
//! File formats of person-search: ROS `map_server` maps ([`map`]), image decoding ([`image`])
//! and atomic output ([`atomic`]).

pub mod atomic;
pub mod bt_xml;
pub mod image;
pub mod map;
