//! The simulation's file formats (docs/formats.md): the demo world's files ([`world`]:
//! `truth.json`, `places.json` and the `world/` folder), the evaluation's ([`eval_file`]), the
//! trials' and their calibration's ([`trials_file`]), and the configuration file with its
//! `[simulation]` section ([`config`]).
//!
//! They use `person-search-io` for what every format shares (atomic writes, size-limited input,
//! duplicate JSON keys, maps and logs); `person-search-io` itself knows nothing of the
//! simulation.

pub mod config;
pub mod eval_file;
pub mod trials_file;
pub mod world;
