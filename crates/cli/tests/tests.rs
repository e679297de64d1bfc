//! End-to-end tests of the `person-search` binary (one test binary, a module per command).

mod analyze;
mod btcpp;
mod btcpp_cpp;
mod config;
mod demo;
mod evaluate;
mod hostile;
mod import_transform;
mod imports;
mod learn_columns;
mod learn_tz;
mod map;
mod model_commands;
mod plan;
mod real_maps;
mod rosbag;
mod trials;
mod util;
mod world;
