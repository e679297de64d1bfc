//! Integration tests of the SBT crate (one test binary), after docs/sbt-math.md §12.

#![expect(
    clippy::unreadable_literal,
    reason = "reference values are copied digit for digit from docs/sbt-math.md"
)]

mod compositions;
mod engines;
mod json;
mod properties;
mod uniformization;
mod util;
mod worked_examples;
