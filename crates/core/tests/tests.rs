//! Integration tests of the core library (one test binary).

mod evaluate;
mod planner;
mod planning;
