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
//!
//! A plan for the eight-image traverse of `downlink-core`'s example (two units, the classifier
//! right 90 %), two images returned, written as `plan.csv` and as the report:
//!
//! ```
//! use downlink_core::hmm::{Evidence, Hmm};
//! use downlink_core::select::Budget;
//! use downlink_report::plan::{make_plan, PlanInput};
//!
//! let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
//! let obs = [0, 0, 0, 0, 1, 1, 1, 1];
//! let input = PlanInput {
//!     files: (0..8).map(|t| format!("img{t}.png")).collect(),
//!     classification: obs.to_vec(),
//!     budget: Budget::Count(2),
//!     ..PlanInput::new(&hmm, Evidence::from_symbols(&hmm, &obs).unwrap())
//! };
//! let plan = make_plan(&input).unwrap();
//! assert_eq!(plan.selected_files, ["img3.png", "img4.png"]);
//! // 1.4619 bits left unknown with nothing returned, 0.4438 after the two.
//! assert!((plan.prior_residual_entropy_bits - 1.4619).abs() < 5e-5);
//! assert!((plan.expected_residual_entropy_bits - 0.4438).abs() < 5e-5);
//! let csv = String::from_utf8(plan.to_csv()).unwrap();
//! assert!(csv.starts_with("index,file,classification,posterior_0,posterior_1,viterbi,"));
//! assert_eq!(csv.lines().count(), 1 + 8); // a header and one row per image
//! let html = plan.render_report().unwrap();
//! assert!(html.starts_with("<!DOCTYPE html>") && html.contains("img3.png"));
//! ```
#![deny(missing_docs)]
#![warn(clippy::float_cmp)]
// Index loops mirror the recurrences in the docs (alpha_t(v) = sum_u ...).
#![allow(clippy::needless_range_loop)]

pub mod chart;
pub mod plan;
#[cfg(feature = "plot")]
pub mod plot;
pub mod report;
