//! # downlink-report
//!
//! The presentation layer of `downlink`: the plan of a traverse (`plan.json`, `plan.csv`,
//! thumbnails), the chart core shared by every figure, SVG and PNG figures (feature `plot`) and
//! the self-contained HTML report.
//!
//! * [`plan`]: a plan from a traverse, its evidence and the selection; its files, read back and
//!   checked;
//! * [`chart`]: scenes, scales, ticks and palettes, independent of the output format;
//! * [`plot`] (feature `plot`): the figures as SVG and PNG;
//! * [`report`]: `report.html`, one file with its figures and thumbnails inline.
#![deny(missing_docs)]
#![warn(clippy::float_cmp)]
// Index loops mirror the recurrences in the docs (alpha_t(v) = sum_u ...).
#![allow(clippy::needless_range_loop)]

pub mod chart;
pub mod plan;
#[cfg(feature = "plot")]
pub mod plot;
pub mod report;
