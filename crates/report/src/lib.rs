//! # person-search-report
//!
//! Pictures and pages of person-search: SVG maps, heat maps and plots, and the HTML report.
//!
//! - [`svg`]: a tiny deterministic SVG builder;
//! - [`heatmap`]: rate heat maps of the people model over an occupancy map;
//! - [`html`]: the self-contained HTML page of the demo report;
//! - [`plan_svg`]: the picture of a plan (route, waits, places over the heat map);
//! - [`plots`]: box plots of success probabilities and times per strategy.

pub mod heatmap;
pub mod html;
pub mod plan_svg;
pub mod plots;
pub mod svg;
