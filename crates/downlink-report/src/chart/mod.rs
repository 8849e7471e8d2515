//! The chart core shared by the figures ([`crate::plot`], feature `plot`) and the report
//! ([`crate::report`]): everything about a picture that does not depend on how it is drawn.
//!
//! * [`palette`]: one colour per state (Okabe-Ito), viridis and blue-white-red maps, greys.
//! * [`ticks`]: nice tick steps and number labels of every axis.
//! * [`bin`]: neighbouring images binned into pixel columns (mean, majority, runs).
//! * [`escape`]: XML/HTML escaping of every text from the data.
//! * [`ChartError`]: what is wrong with the input of a chart; [`crate::plot::PlotError`] and
//!   [`crate::report::ReportError`] wrap it.
//! * [`geometry`]: the layout of the traverse chart ([`TraverseLayout`]): canvas, margins, one
//!   track per state, rows, the x of image `t`, pixel columns.
//! * [`traverse`]: the traverse chart's input ([`TraverseChart`]), its checks, and the chart
//!   composed as a [`Scene`].
//! * [`map`]: the map panel ([`MapChart`]): unit polygons, the track, the images and the
//!   returned ones, boundary crossings, scale bar and north arrow.
//! * [`scene`]: a drawing as shapes in pixels, written as SVG here and painted as PNG by
//!   [`crate::plot`].
//!
//! The report's Fig. 9 chart and [`crate::plot::traverse_svg`] / [`crate::plot::traverse_png`]
//! are the same [`Scene`] of a [`TraverseChart`], so an image sits at the same x and a state's
//! track at the same rectangle in all three at the same width ([`WIDTH`]). Nothing here
//! depends on `plotters`.
//!
//! ```
//! use downlink_report::chart::{TraverseChart, WIDTH};
//! let chart = TraverseChart {
//!     states: vec!["bedrock".into(), "sand".into()],
//!     index: (0..4).collect(),
//!     posterior: vec![vec![0.9, 0.1], vec![0.8, 0.2], vec![0.3, 0.7], vec![0.1, 0.9]],
//!     classification: vec![Some(0), Some(0), Some(1), Some(1)],
//!     selected: vec![2],
//!     ..TraverseChart::default()
//! };
//! let layout = chart.layout(WIDTH);
//! // The 956 px image axis starts at x = 172; image 2 of 4 is centred at 172 + 2.5 * 239.
//! assert!((layout.x(2) - 769.5).abs() < 1e-9);
//! let svg = chart.scene(WIDTH).unwrap().inline_svg("chart");
//! assert!(svg.contains(r#"x1="769.5""#)); // the line at the returned image
//! ```

pub mod bin;
mod error;
pub mod escape;
pub mod geometry;
pub mod map;
pub mod palette;
pub mod scene;
pub mod ticks;
pub mod traverse;

pub use error::ChartError;
pub use geometry::{TraverseLayout, WIDTH};
pub use map::MapChart;
pub use scene::Scene;
pub use traverse::{FieldNames, TraverseChart};
