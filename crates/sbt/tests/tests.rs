//! Integration tests of the SBT crate (one test binary), after SBT-MATH §7.

#![expect(
    clippy::unreadable_literal,
    reason = "reference values are copied digit for digit from SBT-MATH.md"
)]

mod compositions;
mod engines;
mod json;
mod properties;
mod uniformization;
mod util;
mod worked_examples;
