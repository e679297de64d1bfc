//! Integration tests of the core library (one test binary).

mod evaluate;
mod execution;
mod planner;
mod planning;
