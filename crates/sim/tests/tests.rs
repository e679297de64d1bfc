//! Integration tests of the simulation (one test binary).

mod calibration;
mod evaluate;
mod execution;
mod office;
