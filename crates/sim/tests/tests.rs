//! Integration tests of the simulation (one test binary).

mod calibration;
mod evaluate;
mod execution;
mod fuzz;
mod office;
mod world;
