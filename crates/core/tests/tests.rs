//! Integration tests of the core library (one test binary).

mod calibration;
mod evaluate;
mod execution;
mod found;
mod opt;
mod planner;
mod planning;
