//! # person-search-report
//!
//! Pictures and pages of person-search: SVG maps, heat maps and plots, and the HTML report.
