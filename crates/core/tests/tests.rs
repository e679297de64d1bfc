//! Integration tests of the core library (one test binary).

mod found;
mod opt;
mod planner;
mod planning;
