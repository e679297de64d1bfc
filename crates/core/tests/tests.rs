//! Integration tests of the core library (one test binary).

mod planner;
mod planning;
