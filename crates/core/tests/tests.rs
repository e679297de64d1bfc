//! Integration tests of the core library (one test binary).

mod found;
mod office;
mod opt;
mod planner;
mod planning;
