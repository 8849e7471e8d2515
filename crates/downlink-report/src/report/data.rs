//! [`ReportData`] and its parts: everything the report shows, as plain values.

use super::Thumbnail;
use downlink_core::select::PrefixPoint;

/// One image of the traverse, as the report shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportImage {
    /// Index of the image along the traverse (0-based); strictly ascending over
    /// [`ReportData::images`].
    pub index: usize,
    /// File name (or path) of the image, shown as given (escaped).
    pub file: String,
    /// A small version of the image ([`thumbnail()`](super::thumbnail())); `None` draws a grey
    /// placeholder.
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
    /// The image's novelty percentile in `[0, 100]` when the classifier has a novelty model:
    /// drawn as the novelty track when every image has one.
    pub novelty: Option<f64>,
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
/// Checked by [`render_html`](super::render_html): at least one state (at most 8) and one
/// image; per-state vectors of the right length holding probabilities that sum to 1 (within
/// `1e-3`, so that rounded values pass); state indices in range; finite, non-negative entropies
/// of at most `log2(states)` bits (within `1e-6`); image indices strictly ascending; every
/// selected index of a score among the images; if a score is named [`ReportData::method`], its
/// selection equal to the images flagged `selected`; priorities and reasons on returned images
/// only, the priorities, when given, `1..=k` each once, the reasons one line each; and the
/// prefix curve empty or of `k + 1` points, point `j` for `j` images, with finite, non-negative
/// bits and costs that never fall.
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
