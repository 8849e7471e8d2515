//! The ground report: one self-contained `report.html` for the scientists after a run.
//!
//! [`render_html`] turns a [`ReportData`] (everything the run knows, image by image) into a
//! single HTML page with no external resources (no scripts, fonts, style sheets or images are
//! fetched; thumbnails are embedded as `data:` URLs and the charts are inline SVG drawn here):
//!
//! * a header with the numbers that matter: how many images were returned, the expected
//!   residual entropy of the returned set against the empty set and the other methods, and,
//!   when the true labels are known, the classification and Viterbi accuracy;
//! * the traverse as thumbnails in traverse order, framed in the colour of the most likely
//!   (Viterbi) state, the returned ones with a thick dark frame;
//! * the traverse chart, after Fig. 9 of the seed paper: one track per state of
//!   `P(X_t = state | all classifications)`, the expected entropy of each image before and after
//!   the return, the classification as coloured marks, the Viterbi labels (and the truth, if
//!   known) as coloured bands, the images where Viterbi and truth disagree, the images the other
//!   methods would have returned, and a marker and line at every returned image;
//! * a bar chart and a table comparing the expected residual entropy `ER(S)` of the reported
//!   method with the other methods at the same budget (and the realised residual entropy and
//!   label error after the return, when the truth is known);
//! * the send order, when given: the expected residual entropy of the first `j` images sent
//!   against `j` (or their total cost), beside the least that any `j` images could leave, as a
//!   chart (`<svg id="priority">`) and a table;
//! * where the images were taken, when their positions are known: the track over the unit
//!   map (`<svg id="map">`, [`crate::chart::map`]) and the mapped boundary crossings against
//!   where the posterior places them; and the first and last returned images, large;
//! * a table of the returned images (index, send order, thumbnail, file, classification with
//!   its probability, posterior, Viterbi state, truth, entropy before and after the return, and
//!   why the image was chosen);
//! * a footer with the inputs and versions.
//!
//! Each state keeps one colour (the Okabe-Ito palette of the figures) in the chart, the bands,
//! the legend and the thumbnail frames. Every text from the data (file names above all) is
//! escaped for HTML. Traverses of thousands of images stay readable: the thumbnails sit in a
//! scrolling grid, and the chart bins neighbouring images into one column per pixel (posterior
//! and entropy averaged, marks and bands by majority) once there are more images than pixels.
//! Tool tips (image, file, classification, posterior) use the HTML `title` attribute and SVG
//! `<title>`, so the page needs no JavaScript.
//!
//! The page is deterministic: the same [`ReportData`] gives the same bytes (no time stamps, no
//! hash-map order), so a saved plan redraws to an identical `report.html`.
//!
//! This module reads nothing but the image files given to [`thumbnail()`]; the caller decides
//! where the page goes (e.g. [`downlink_core::io::write_atomic`]).
//!
//! Layout of the module:
//!
//! | file | what |
//! | --- | --- |
//! | `mod.rs` | [`render_html`] |
//! | `data.rs` | [`ReportData`] and its parts |
//! | `derive_view.rs` | the report's checks; builds the [`crate::chart::TraverseChart`] (checked there) |
//! | `html.rs` | the page: style sheet, header, thumbnails, tables; the charts as inline SVG |
//! | `bars.rs` | the bar chart of residual entropies, as a [`crate::chart::Scene`] |
//! | `map.rs` | the map section and the first and last returned images |
//! | `priority.rs` | the send order section: its prefix curve as a [`crate::chart::Scene`], its table |
//! | `thumbnail_encode.rs` | [`thumbnail()`], [`Thumbnail`], base64 `data:` URLs |
//! | `error.rs` | [`ReportError`], wrapping [`crate::chart::ChartError`] |
//!
//! The traverse chart, its colours, ticks, binning and escaping live in [`crate::chart`] and
//! are the same as in the figures of [`crate::plot`] (feature `plot`).
//!
//! ```
//! use downlink_report::chart::ChartError;
//! use downlink_report::report::{render_html, MethodScore, ReportData, ReportImage, ReportError};
//!
//! let image = |index: usize, p_sand: f64, selected: bool| ReportImage {
//!     index,
//!     file: format!("NLA_{index:03}.jpg"),
//!     thumbnail: None, // drawn as a grey placeholder
//!     classification: if p_sand > 0.5 { "sand".into() } else { "bedrock".into() },
//!     class_probabilities: vec![1.0 - p_sand, p_sand],
//!     posterior: vec![1.0 - p_sand, p_sand],
//!     viterbi: usize::from(p_sand > 0.5),
//!     truth: Some(usize::from(index >= 2)),
//!     selected,
//!     entropy_before_bits: 0.5,
//!     entropy_after_bits: if selected { 0.0 } else { 0.25 },
//!     priority: selected.then_some(1),
//!     reason: selected.then(|| "likely bedrock -> sand boundary between images 1 and 2".into()),
//!     novelty: None, // no novelty track
//! };
//! let data = ReportData {
//!     title: "Sol 12 drive".into(),
//!     states: vec!["bedrock".into(), "sand".into()],
//!     images: vec![image(0, 0.1, false), image(1, 0.3, true), image(2, 0.8, false)],
//!     method: "optimal".into(),
//!     budget: "1 image".into(),
//!     prior_residual_entropy_bits: 1.5,
//!     scores: vec![MethodScore {
//!         method: "optimal".into(),
//!         selected: vec![1],
//!         expected_residual_entropy_bits: 0.5,
//!         realised_residual_entropy_bits: Some(0.4),
//!         label_error: Some(0.0),
//!     }],
//!     classification_accuracy: Some(1.0),
//!     viterbi_accuracy: Some(1.0),
//!     inputs: vec![("model".into(), "model.toml".into())],
//!     priority_curve: vec![],
//!     cost_unit: None,
//!     map: None,
//!     highlights: vec![],
//! };
//! let html = render_html(&data).unwrap();
//! assert!(html.starts_with("<!DOCTYPE html>"));
//! assert!(html.contains("NLA_001.jpg") && html.contains("0.500")); // returned file, ER(S)
//! assert!(!html.contains("http://") && !html.contains("https://")); // nothing fetched
//!
//! // A posterior with the wrong number of states is an error, not a panic.
//! let mut bad = data.clone();
//! bad.images[2].posterior = vec![1.0];
//! assert!(matches!(
//!     render_html(&bad),
//!     Err(ReportError::Chart(ChartError::LengthMismatch { expected: 2, got: 1, .. }))
//! ));
//! ```

mod bars;
mod data;
mod derive_view;
mod error;
mod html;
mod map;
mod priority;
mod thumbnail_encode;

pub use data::{Highlight, MethodScore, ReportData, ReportImage, ReportMap};
pub use error::ReportError;
pub(crate) use thumbnail_encode::base64;
pub use thumbnail_encode::{thumbnail, Thumbnail};

/// Renders the report as one self-contained HTML5 page.
///
/// # Errors
/// [`ReportError`] describing the first inconsistency found (see [`ReportData`] for the
/// checks); nothing is rendered then.
///
/// # Complexity
/// `O(T d + size of the thumbnails)` time and output.
pub fn render_html(data: &ReportData) -> Result<String, ReportError> {
    let view = derive_view::check(data)?;
    html::page(data, &view)
}
