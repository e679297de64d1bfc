//! Integration tests of the simulation (one test binary).

mod calibration;
mod evaluate;
mod execution;
mod fuzz;
#[path = "../../io/tests/fuzz_mutate.rs"]
mod fuzz_mutate;
#[path = "../../core/tests/office.rs"]
mod office;
mod world;
