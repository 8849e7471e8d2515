//! Checks a [`ReportData`] and derives what the page needs, the traverse chart above all.

use super::{ReportData, ReportError, ReportImage};
use crate::chart::traverse::{among, probabilities, SLACK};
use crate::chart::{ChartError, FieldNames, TraverseChart};
use std::collections::BTreeSet;
use std::fmt::Write;

/// At most this many other methods get a row of their picks in the chart.
const MAX_COMPARISON_ROWS: usize = 4;

/// What the page derives from valid data.
#[derive(Debug, Clone)]
pub(crate) struct View {
    /// Colour state of each image's classification, `None` when it cannot be told.
    pub class_state: Vec<Option<usize>>,
    /// Probability of the classified state, when `class_probabilities` is given.
    pub class_prob: Vec<Option<f64>>,
    /// Whether any image has a known truth.
    pub has_truth: bool,
    /// Image indices flagged `selected`, ascending.
    pub selected: Vec<usize>,
    /// The traverse chart, checked; its `hover` holds the tool tip of every image.
    pub chart: TraverseChart,
}

/// Checks `data` (see [`ReportData`]) and returns the derived [`View`].
pub(crate) fn check(data: &ReportData) -> Result<View, ReportError> {
    let (class_state, class_prob): (Vec<_>, Vec<_>) =
        data.images.iter().map(|img| classified(img, &data.states)).unzip();
    let selected: Vec<usize> = data.images.iter().filter(|i| i.selected).map(|i| i.index).collect();
    let mut chart = TraverseChart {
        states: data.states.clone(),
        index: data.images.iter().map(|i| i.index).collect(),
        posterior: data.images.iter().map(|i| i.posterior.clone()).collect(),
        classification: class_state.clone(),
        viterbi: Some(data.images.iter().map(|i| i.viterbi).collect()),
        truth: Some(data.images.iter().map(|i| i.truth).collect()),
        entropy: Some(
            data.images.iter().map(|i| (i.entropy_before_bits, i.entropy_after_bits)).collect(),
        ),
        novelty: data.images.iter().map(|i| i.novelty).collect(),
        selected: selected.clone(),
        selected_label: data.method.clone(),
        // Set once every score is checked, so that errors name the score.
        comparisons: Vec::new(),
        hover: None,
        link_rows: true,
        names: FieldNames::Records,
    };
    chart.check()?;
    let d = data.states.len();
    for (pos, img) in data.images.iter().enumerate() {
        if !img.class_probabilities.is_empty() {
            let field = format!("images[{pos}].class_probabilities");
            probabilities(&field, &img.class_probabilities, d)?;
        }
        if let Some(t) = &img.thumbnail {
            let reason = if t.mime != "image/jpeg" && t.mime != "image/png" {
                format!("mime type {:?}, expected image/jpeg or image/png", t.mime)
            } else if t.width == 0 || t.height == 0 || t.bytes.is_empty() {
                format!("{} x {} pixels, {} bytes", t.width, t.height, t.bytes.len())
            } else {
                continue;
            };
            return Err(ReportError::InvalidThumbnail { image: pos, reason });
        }
    }
    bits("prior_residual_entropy_bits", data.prior_residual_entropy_bits)?;
    for (name, v) in [
        ("classification_accuracy", data.classification_accuracy),
        ("viterbi_accuracy", data.viterbi_accuracy),
    ] {
        v.map_or(Ok(()), |v| fraction(name, v))?;
    }
    for (k, score) in data.scores.iter().enumerate() {
        let field = |name: &str| format!("scores[{k}].{name}");
        bits(&field("expected_residual_entropy_bits"), score.expected_residual_entropy_bits)?;
        if let Some(v) = score.realised_residual_entropy_bits {
            bits(&field("realised_residual_entropy_bits"), v)?;
        }
        if let Some(v) = score.label_error {
            fraction(&field("label_error"), v)?;
        }
        among(&field("selected"), &score.selected, &chart.index)?;
        if score.method == data.method {
            let in_scores: BTreeSet<usize> = score.selected.iter().copied().collect();
            let in_images: BTreeSet<usize> = selected.iter().copied().collect();
            if let Some(&first_difference) = in_scores.symmetric_difference(&in_images).next() {
                return Err(ReportError::SelectionMismatch {
                    method: data.method.clone(),
                    in_scores: in_scores.len(),
                    in_images: in_images.len(),
                    first_difference,
                });
            }
        }
    }
    super::priority::check(data)?;
    chart.comparisons = data
        .scores
        .iter()
        .filter(|s| s.method != data.method)
        .take(MAX_COMPARISON_ROWS)
        .map(|s| (s.method.clone(), s.selected.clone()))
        .collect();
    chart.hover = Some((0..data.images.len()).map(|pos| title(data, &class_prob, pos)).collect());
    let has_truth = data.images.iter().any(|i| i.truth.is_some());
    Ok(View { class_state, class_prob, has_truth, selected, chart })
}

/// `v` is a finite number of bits `>= 0`.
fn bits(field: &str, v: f64) -> Result<(), ChartError> {
    check_value(field, v, v.is_finite() && v >= -SLACK, "a finite number of bits >= 0")
}

/// `v` is a fraction in `[0, 1]`.
fn fraction(field: &str, v: f64) -> Result<(), ChartError> {
    check_value(
        field,
        v,
        v.is_finite() && (-SLACK..=1.0 + SLACK).contains(&v),
        "a fraction in [0, 1]",
    )
}

/// [`ChartError::InvalidValue`] unless `ok`.
fn check_value(field: &str, value: f64, ok: bool, expected: &str) -> Result<(), ChartError> {
    if ok {
        Ok(())
    } else {
        Err(ChartError::InvalidValue { field: field.into(), value, expected: expected.into() })
    }
}

/// The state a classification stands for, and its probability when given: the state named by
/// `classification` (after an optional leading `~`), else the most probable state of
/// `class_probabilities` (ties to the lowest index), else none.
fn classified(img: &ReportImage, states: &[String]) -> (Option<usize>, Option<f64>) {
    let name = img.classification.strip_prefix('~').unwrap_or(&img.classification);
    // Probabilities of the wrong length are reported by `check`, after the chart's checks.
    let probs: &[f64] =
        if img.class_probabilities.len() == states.len() { &img.class_probabilities } else { &[] };
    if let Some(s) = states.iter().position(|s| s == name) {
        return (Some(s), probs.get(s).copied());
    }
    let mut best = None;
    for (s, &p) in probs.iter().enumerate() {
        if best.is_none_or(|(_, q)| p > q) {
            best = Some((s, p));
        }
    }
    (best.map(|b| b.0), best.map(|b| b.1))
}

/// The tool tip of an image (thumbnail and chart column): file, classification, posterior,
/// Viterbi state, truth, entropy, whether it is returned (with its place in the send order) and
/// why. For checked data.
fn title(data: &ReportData, class_prob: &[Option<f64>], pos: usize) -> String {
    let img = &data.images[pos];
    let name = |s: usize| data.states.get(s).map_or("?", String::as_str);
    let mut t = format!("image {} — {}\nclassified: {}", img.index, img.file, img.classification);
    if let Some(p) = class_prob[pos] {
        let _ = write!(t, " (p = {p:.2})");
    }
    let post: Vec<String> =
        data.states.iter().zip(&img.posterior).map(|(s, p)| format!("{s} {p:.2}")).collect();
    let _ = write!(t, "\nposterior: {}\nViterbi: {}", post.join(" · "), name(img.viterbi));
    if let Some(tr) = img.truth {
        let _ = write!(t, " · truth: {}", name(tr));
    }
    let _ =
        write!(t, "\nentropy: {:.3} → {:.3} bits", img.entropy_before_bits, img.entropy_after_bits);
    if img.selected {
        let _ = write!(t, "\nRETURNED by {}", data.method);
        if let Some(p) = img.priority {
            let _ = write!(t, ", sent {}", ordinal(p));
        }
    }
    if let Some(v) = img.novelty {
        let _ = write!(t, "\nnovelty: percentile {v:.1}");
    }
    if let Some(r) = &img.reason {
        let _ = write!(t, "\nwhy: {r}");
    }
    t
}

/// `1st`, `2nd`, `3rd`, `4th`, ..., `11th`, ..., `21st`.
fn ordinal(n: usize) -> String {
    let suffix = match (n % 10, n % 100) {
        (_, 11..=13) => "th",
        (1, _) => "st",
        (2, _) => "nd",
        (3, _) => "rd",
        _ => "th",
    };
    format!("{n}{suffix}")
}
