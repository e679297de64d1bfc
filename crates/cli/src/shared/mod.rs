//! What the command modules share, so that no command module imports another: loading the
//! world a command plans in, reading the CSV logs, parsing flag values, the configuration and its flags, and the
//! output files of a plan and of an evaluation (written by their commands and by `demo`), and
//! the check that an output file is none of the inputs.

pub mod config;
pub mod config_flags;
pub mod evaluation_files;
pub mod logs;
pub mod parse;
pub mod paths;
pub mod plan_files;
pub mod threads;
pub mod world;
