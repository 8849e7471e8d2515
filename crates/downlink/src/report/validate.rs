//! Checks a [`ReportData`] and derives what the drawing code needs.

use super::palette::MAX_STATES;
use super::{ReportData, ReportError, ReportImage};
use std::collections::BTreeSet;

/// Probabilities may sum to 1 within this (rounded inputs, e.g. three decimals, pass).
const SUM_TOLERANCE: f64 = 1e-3;
/// Single probabilities and entropies may leave their range by this much (rounding).
const SLACK: f64 = 1e-6;

/// What the drawing code derives from valid data.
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
}

/// Checks `data` (see [`ReportData`]) and returns the derived [`View`].
pub(crate) fn check(data: &ReportData) -> Result<View, ReportError> {
    let d = data.states.len();
    if d == 0 {
        return Err(ReportError::Empty { field: "states".into() });
    }
    if d > MAX_STATES {
        return Err(ReportError::TooManyStates { states: d, max: MAX_STATES });
    }
    if data.images.is_empty() {
        return Err(ReportError::Empty { field: "images".into() });
    }
    let max_entropy = (d as f64).log2();
    let mut class_state = Vec::with_capacity(data.images.len());
    let mut class_prob = Vec::with_capacity(data.images.len());
    for (pos, img) in data.images.iter().enumerate() {
        if pos > 0 {
            let previous = data.images[pos - 1].index;
            if img.index <= previous {
                return Err(ReportError::NotInTraverseOrder {
                    position: pos,
                    index: img.index,
                    previous,
                });
            }
        }
        let field = |name: &str| format!("images[{pos}].{name}");
        check_distribution(&field("posterior"), &img.posterior, d, false)?;
        check_distribution(&field("class_probabilities"), &img.class_probabilities, d, true)?;
        if img.viterbi >= d {
            return Err(ReportError::StateOutOfRange {
                field: field("viterbi"),
                value: img.viterbi,
                limit: d,
            });
        }
        if let Some(t) = img.truth {
            if t >= d {
                return Err(ReportError::StateOutOfRange {
                    field: field("truth"),
                    value: t,
                    limit: d,
                });
            }
        }
        for (name, v) in [
            ("entropy_before_bits", img.entropy_before_bits),
            ("entropy_after_bits", img.entropy_after_bits),
        ] {
            if !(v.is_finite() && v >= -SLACK && v <= max_entropy + SLACK) {
                return Err(ReportError::InvalidValue {
                    field: field(name),
                    value: v,
                    expected: format!("an entropy in [0, log2({d})] bits"),
                });
            }
        }
        if let Some(t) = &img.thumbnail {
            if t.mime != "image/jpeg" && t.mime != "image/png" {
                return Err(ReportError::InvalidThumbnail {
                    image: pos,
                    reason: format!("mime type {:?}, expected image/jpeg or image/png", t.mime),
                });
            }
            if t.width == 0 || t.height == 0 || t.bytes.is_empty() {
                return Err(ReportError::InvalidThumbnail {
                    image: pos,
                    reason: format!("{} x {} pixels, {} bytes", t.width, t.height, t.bytes.len()),
                });
            }
        }
        let (s, p) = classified(img, &data.states);
        class_state.push(s);
        class_prob.push(p);
    }
    non_negative("prior_residual_entropy_bits", data.prior_residual_entropy_bits)?;
    for (name, v) in [
        ("classification_accuracy", data.classification_accuracy),
        ("viterbi_accuracy", data.viterbi_accuracy),
    ] {
        if let Some(v) = v {
            fraction(name, v)?;
        }
    }
    let indices: BTreeSet<usize> = data.images.iter().map(|i| i.index).collect();
    let selected: Vec<usize> = data.images.iter().filter(|i| i.selected).map(|i| i.index).collect();
    for (k, score) in data.scores.iter().enumerate() {
        let field = |name: &str| format!("scores[{k}].{name}");
        non_negative(
            &field("expected_residual_entropy_bits"),
            score.expected_residual_entropy_bits,
        )?;
        if let Some(v) = score.realised_residual_entropy_bits {
            non_negative(&field("realised_residual_entropy_bits"), v)?;
        }
        if let Some(v) = score.label_error {
            fraction(&field("label_error"), v)?;
        }
        if let Some(&index) = score.selected.iter().find(|i| !indices.contains(i)) {
            return Err(ReportError::UnknownImage {
                score: k,
                method: score.method.clone(),
                index,
            });
        }
        if score.method == data.method {
            let in_scores: BTreeSet<usize> = score.selected.iter().copied().collect();
            let in_images: BTreeSet<usize> = selected.iter().copied().collect();
            if in_scores != in_images {
                let first_difference =
                    *in_scores.symmetric_difference(&in_images).next().expect("sets differ");
                return Err(ReportError::SelectionMismatch {
                    method: data.method.clone(),
                    in_scores: in_scores.len(),
                    in_images: in_images.len(),
                    first_difference,
                });
            }
        }
    }
    let has_truth = data.images.iter().any(|i| i.truth.is_some());
    Ok(View { class_state, class_prob, has_truth, selected })
}

/// A probability vector of `d` entries summing to 1 (or empty, when `may_be_empty`).
fn check_distribution(
    field: &str,
    p: &[f64],
    d: usize,
    may_be_empty: bool,
) -> Result<(), ReportError> {
    if p.is_empty() && may_be_empty {
        return Ok(());
    }
    if p.len() != d {
        return Err(ReportError::LengthMismatch { field: field.into(), expected: d, got: p.len() });
    }
    for (s, &v) in p.iter().enumerate() {
        if !(v.is_finite() && (-SLACK..=1.0 + SLACK).contains(&v)) {
            return Err(ReportError::InvalidValue {
                field: format!("{field}[{s}]"),
                value: v,
                expected: "a probability in [0, 1]".into(),
            });
        }
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        return Err(ReportError::NotNormalised {
            field: field.into(),
            sum,
            tolerance: SUM_TOLERANCE,
        });
    }
    Ok(())
}

/// A finite value `>= 0`.
fn non_negative(field: &str, v: f64) -> Result<(), ReportError> {
    if v.is_finite() && v >= -SLACK {
        Ok(())
    } else {
        Err(ReportError::InvalidValue {
            field: field.into(),
            value: v,
            expected: "a finite number of bits >= 0".into(),
        })
    }
}

/// A fraction in `[0, 1]`.
fn fraction(field: &str, v: f64) -> Result<(), ReportError> {
    if v.is_finite() && (-SLACK..=1.0 + SLACK).contains(&v) {
        Ok(())
    } else {
        Err(ReportError::InvalidValue {
            field: field.into(),
            value: v,
            expected: "a fraction in [0, 1]".into(),
        })
    }
}

/// The state a classification stands for, and its probability when given: the state named by
/// `classification` (after an optional leading `~`), else the most probable state of
/// `class_probabilities` (ties to the lowest index), else none.
fn classified(img: &ReportImage, states: &[String]) -> (Option<usize>, Option<f64>) {
    let name = img.classification.strip_prefix('~').unwrap_or(&img.classification);
    let probs = &img.class_probabilities;
    if let Some(s) = states.iter().position(|s| s == name) {
        return (Some(s), probs.get(s).copied());
    }
    if probs.is_empty() {
        return (None, None);
    }
    let mut best = 0;
    for (s, &p) in probs.iter().enumerate() {
        if p > probs[best] {
            best = s;
        }
    }
    (Some(best), Some(probs[best]))
}
