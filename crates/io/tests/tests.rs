//! Integration tests of the file formats (one test binary).

mod datasets;
mod fuzz;
mod fuzz_corpus;
mod fuzz_mutate;
mod logs;
mod map;
mod model_file;
mod rosbag;
mod util;
