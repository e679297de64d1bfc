//! Integration tests of the file formats (one test binary).

mod map;
mod util;
