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
//! | `mod.rs` | [`ReportData`] and its parts, [`render_html`] |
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
mod derive_view;
mod error;
mod html;
mod map;
mod priority;
mod thumbnail_encode;

use downlink_core::select::PrefixPoint;
pub use error::ReportError;
pub(crate) use thumbnail_encode::base64;
pub use thumbnail_encode::{thumbnail, Thumbnail};

/// One image of the traverse, as the report shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportImage {
    /// Index of the image along the traverse (0-based); strictly ascending over
    /// [`ReportData::images`].
    pub index: usize,
    /// File name (or path) of the image, shown as given (escaped).
    pub file: String,
    /// A small version of the image ([`thumbnail()`]); `None` draws a grey placeholder.
    pub thumbnail: Option<Thumbnail>,
    /// The onboard classification: a state name, or `"~state"` for soft evidence. Its colour on
    /// the chart is that of the state it names (after an optional leading `~`), otherwise that of
    /// the most probable state of `class_probabilities`, otherwise grey.
    pub classification: String,
    /// The classifier's probability of each state, one per state; may be empty.
    pub class_probabilities: Vec<f64>,
    /// The posterior marginal `P(X_t | all Y)`, one probability per state, summing to 1.
    pub posterior: Vec<f64>,
    /// The state of this image on the Viterbi (most likely) path.
    pub viterbi: usize,
    /// The true state, when known (e.g. from the manifest).
    pub truth: Option<usize>,
    /// Whether the reported method returns this image.
    pub selected: bool,
    /// `H(X_t | Y)` in bits, before the return.
    pub entropy_before_bits: f64,
    /// Expected `H(X_t | X_S, Y)` in bits once the returned labels are known (0 for a returned
    /// image).
    pub entropy_after_bits: f64,
    /// Place of a returned image in the send order (1 = first), if there is one.
    pub priority: Option<usize>,
    /// Why a returned image was chosen, one line, if known.
    pub reason: Option<String>,
}

/// The score of one selection method at the report's budget.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodScore {
    /// Method name, e.g. `"optimal"`, `"periodic"`, `"random"`.
    pub method: String,
    /// The image indices ([`ReportImage::index`]) it returns.
    pub selected: Vec<usize>,
    /// `ER(selected)` in bits.
    pub expected_residual_entropy_bits: f64,
    /// `sum_{t not in S} H(X_t | X_S = truth_S, Y)` in bits, once the true labels of the
    /// returned images are seen (needs the truth).
    pub realised_residual_entropy_bits: Option<f64>,
    /// Fraction of all images whose most probable label after the return is wrong, in `[0, 1]`
    /// (needs the truth).
    pub label_error: Option<f64>,
}

/// Everything the report shows.
///
/// Checked by [`render_html`]: at least one state (at most 8) and one image; per-state vectors
/// of the right length holding probabilities that sum to 1 (within `1e-3`, so that rounded
/// values pass); state indices in range; finite, non-negative entropies of at most
/// `log2(states)` bits (within `1e-6`); image indices strictly ascending; every selected index of
/// a score among the images; if a score is named [`ReportData::method`], its selection equal
/// to the images flagged `selected`; priorities and reasons on returned images only, the
/// priorities, when given, `1..=k` each once, the reasons one line each; and the prefix curve
/// empty or of `k + 1` points, point `j` for `j` images, with finite, non-negative bits and
/// costs that never fall.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportData {
    /// Title of the page, e.g. the traverse's name.
    pub title: String,
    /// Name of each state (unit), in state-index order.
    pub states: Vec<String>,
    /// The images in traverse order.
    pub images: Vec<ReportImage>,
    /// The method whose selection is reported (the images flagged `selected`).
    pub method: String,
    /// The budget as the user gave it, e.g. `"10 images"` or `"5000 bytes"`.
    pub budget: String,
    /// `ER` of the empty set in bits: `sum_t H(X_t | Y)`.
    pub prior_residual_entropy_bits: f64,
    /// Scores of the methods at the same budget: the reported method first, then periodic,
    /// random and any others. Shown in this order.
    pub scores: Vec<MethodScore>,
    /// Fraction of images whose classification is the true state, when the truth is known.
    pub classification_accuracy: Option<f64>,
    /// Fraction of images whose Viterbi state is the true state, when the truth is known.
    pub viterbi_accuracy: Option<f64>,
    /// Inputs and versions for the footer, e.g. `("classifier", path)`, `("downlink", "0.1.0")`.
    pub inputs: Vec<(String, String)>,
    /// The prefix curve of the send order, `j = 0..=k` (empty for none): `ER` of the first `j`
    /// images sent, the least `ER` of any `j` images when known, their total cost under a cost
    /// budget ([`PrefixPoint`]).
    pub priority_curve: Vec<PrefixPoint>,
    /// The unit of [`PrefixPoint::cost`] (e.g. `"bytes"`) under a cost budget: the curve is
    /// then drawn against the cost sent; `None` draws it against the number of images.
    pub cost_unit: Option<String>,
    /// The map panel, when the images' positions are known (`None`: no map section).
    pub map: Option<ReportMap>,
    /// Large copies of the first and last returned images, for the seed paper's Fig. 10 view
    /// (empty: no such section).
    pub highlights: Vec<Highlight>,
}

/// The report's map: the panel's input, a line about the map, and every mapped crossing.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportMap {
    /// The map panel ([`crate::chart::MapChart`], checked when drawn).
    pub chart: crate::chart::MapChart,
    /// One sentence about the map: its file, coordinates and the trust of its evidence.
    pub about: String,
    /// Every crossing of a mapped boundary and where the posterior places it.
    pub crossings: Vec<downlink_map::CrossingReport>,
}

/// A returned image shown large.
#[derive(Debug, Clone, PartialEq)]
pub struct Highlight {
    /// Its index along the traverse.
    pub index: usize,
    /// The large copy.
    pub thumbnail: Thumbnail,
    /// Its caption (index, file, classification).
    pub caption: String,
}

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
