//! The seed paper's field protocol: windows of consecutive images within each traverse, a budget
//! returned from each window by every method, every return scored against the true labels.

use super::metrics::boundary_distance_along;
use super::score::{agreement, check_truth, score_methods_with, MethodOutcome, Scored};
use super::EvalError;
use crate::hmm::{adapt_transitions, posterior_chain, viterbi, AdaptParams, Evidence, Hmm};
use crate::novelty::NoveltyBasis;
use crate::select::{Budget, Constraints, Method, NoveltyInput, Prepared};
use rayon::prelude::*;
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};
use std::ops::Range;

/// Parameters of the field protocol.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldParams {
    /// Images per window (default 50, as in the seed paper's traverses).
    pub window: usize,
    /// First images of consecutive windows are this far apart (default: `window`, no overlap).
    pub stride: Option<usize>,
    /// Images returned per window (default 10).
    pub budget: usize,
    /// Methods compared, in this order (default: all five).
    pub methods: Vec<Method>,
    /// Seed of the random method; window `w` uses `seed ^ w` (default 0).
    pub seed: u64,
    /// Re-estimate the transitions on each window before selecting
    /// ([`crate::hmm::adapt_transitions`]; default `None`: the model as given).
    pub adapt: Option<AdaptParams>,
    /// Images of each window's optimal return picked for their novelty first
    /// ([`crate::select::run_with_novelty`]; default 0: the plain optimum). Needs
    /// [`FieldData::novelty`].
    pub novelty_budget: usize,
}

impl Default for FieldParams {
    fn default() -> Self {
        Self {
            window: 50,
            stride: None,
            budget: 10,
            methods: Method::ALL.to_vec(),
            seed: 0,
            adapt: None,
            novelty_budget: 0,
        }
    }
}

impl FieldParams {
    /// Checks `window >= 1`, `budget <= window`, `stride >= 1`, at least one method and
    /// `novelty_budget <= budget`.
    pub fn validate(&self) -> Result<(), EvalError> {
        let bad = |name, reason: String| Err(EvalError::InvalidParameter { name, reason });
        if self.window == 0 {
            return bad("--window", "must be at least 1".into());
        }
        if self.budget > self.window {
            return bad(
                "--budget",
                format!(
                    "{} images cannot be returned from windows of {}",
                    self.budget, self.window
                ),
            );
        }
        if self.stride == Some(0) {
            return bad("--stride", "must be at least 1".into());
        }
        if self.methods.is_empty() {
            return bad("--methods", "give at least one method".into());
        }
        if self.novelty_budget > self.budget {
            return bad(
                "--novelty-budget",
                format!(
                    "{} novel images do not fit in a budget of {}",
                    self.novelty_budget, self.budget
                ),
            );
        }
        if let Some(a) = &self.adapt {
            a.validate()?;
        }
        Ok(())
    }

    /// The stride in effect.
    pub fn stride(&self) -> usize {
        self.stride.unwrap_or(self.window)
    }
}

/// A traverse within the sequence: a name (e.g. the site) and its rows.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Segment {
    /// Name, e.g. the value of the manifest's segment column.
    pub name: String,
    /// Its rows of the whole sequence.
    pub rows: Range<usize>,
}

/// The windows of `window` images, `stride` apart, that fit inside each segment (none ever
/// crosses a segment boundary), in order, with the index of their segment.
pub fn windows(segments: &[Segment], window: usize, stride: usize) -> Vec<(usize, Range<usize>)> {
    let mut out = Vec::new();
    for (s, seg) in segments.iter().enumerate() {
        let mut w = seg.rows.start;
        while window > 0 && stride > 0 && w + window <= seg.rows.end {
            out.push((s, w..w + window));
            w += stride;
        }
    }
    out
}

/// One window's results.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowResult {
    /// 0-based window number.
    pub window: usize,
    /// Name of its segment.
    pub segment: String,
    /// Its first row of the whole sequence.
    pub first_row: usize,
    /// Fraction of its images whose classification is the truth.
    pub classification_accuracy: f64,
    /// Fraction of its images whose Viterbi state is the truth.
    pub viterbi_accuracy: f64,
    /// Every method's return, with `selected` as rows of the whole sequence.
    pub outcomes: Vec<MethodOutcome>,
}

/// Means over the windows of one method's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSummary {
    /// Mean `ER` (bits).
    pub expected_residual_entropy_bits: f64,
    /// Mean realised residual entropy (bits).
    pub realised_residual_entropy_bits: f64,
    /// Mean posterior label error after the return.
    pub label_error: f64,
    /// Mean boundary distance over the windows with a true boundary (images); `None` if none
    /// had one.
    pub boundary_distance: Option<f64>,
    /// Windows with at least one true boundary.
    pub windows_with_boundary: usize,
    /// Mean boundary distance in metres along the track over the windows with a true
    /// boundary; `None` without the images' positions ([`FieldData::along_track_m`]) or a
    /// boundary.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boundary_distance_m: Option<f64>,
}

/// The protocol's summary: what `evaluate-traverses --json` prints and `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldSummary {
    /// Number of windows.
    pub windows: usize,
    /// Images per window.
    pub window: usize,
    /// Stride between windows.
    pub stride: usize,
    /// Images returned per window.
    pub budget: usize,
    /// Images in the sequence.
    pub images: usize,
    /// Images inside at least one window.
    pub images_in_windows: usize,
    /// Mean over windows of the classification accuracy.
    pub classification_accuracy: f64,
    /// Mean over windows of the Viterbi state-estimation accuracy.
    pub viterbi_accuracy: f64,
    /// Per method, in the order of [`FieldParams::methods`], keyed by method name.
    #[serde(serialize_with = "ordered_map")]
    pub methods: Vec<(Method, MethodSummary)>,
    /// Seed of the random method.
    pub seed: u64,
}

fn ordered_map<S: Serializer>(v: &[(Method, MethodSummary)], s: S) -> Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(v.len()))?;
    for (k, x) in v {
        m.serialize_entry(k.name(), x)?;
    }
    m.end()
}

/// The whole protocol's results.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldReport {
    /// One entry per window.
    pub windows: Vec<WindowResult>,
    /// Means over the windows.
    pub summary: FieldSummary,
    /// Whether the images' along-track positions were given (the boundary distances are then
    /// also in metres, and `windows.csv` has a `boundary_distance_m` column).
    pub along_track: bool,
}

/// A classified, labelled sequence for the field protocol.
#[derive(Debug, Clone, Copy)]
pub struct FieldData<'a> {
    /// Evidence per image (from the classifications, soft or hard, with any known labels).
    pub evidence: &'a Evidence,
    /// The classifier's label per image, a state index.
    pub classification: &'a [usize],
    /// The true state per image.
    pub truth: &'a [usize],
    /// The traverses the sequence is cut into; no window crosses from one to the next.
    pub segments: &'a [Segment],
    /// Each image's distance along its track in metres (non-decreasing within a segment), when
    /// the images' positions are known: the boundary distances are then also given in metres.
    pub along_track_m: Option<&'a [f64]>,
    /// The novelty model and each image's feature vector, for [`Method::Demud`] and
    /// [`FieldParams::novelty_budget`].
    pub novelty: Option<(&'a NoveltyBasis, &'a [Vec<f64>])>,
}

/// Runs the field protocol on a classified, labelled sequence: `evidence` (from the
/// classifications, soft or hard, with any known labels), `classification` (the classifier's
/// label per image, a state index), `truth` (the true state per image), cut into `segments`.
/// Windows are scored in parallel; the result does not depend on the thread count. The same
/// as [`evaluate_field_data`] without positions.
///
/// # Errors
/// [`EvalError::InvalidParameter`] for bad parameters or when no segment holds a whole window;
/// [`EvalError::Shape`] for inputs of different lengths; model and selection errors otherwise.
///
/// # Complexity
/// Per window of `w` images: `O(w^2 d^3)` for the segment costs plus the methods' selections and
/// one forward-backward pass each.
pub fn evaluate_field(
    hmm: &Hmm,
    evidence: &Evidence,
    classification: &[usize],
    truth: &[usize],
    segments: &[Segment],
    params: &FieldParams,
) -> Result<FieldReport, EvalError> {
    let data =
        FieldData { evidence, classification, truth, segments, along_track_m: None, novelty: None };
    evaluate_field_data(hmm, &data, params)
}

/// The field protocol on [`FieldData`]: as [`evaluate_field`], and with
/// [`FieldData::along_track_m`] every method's boundary distance also in metres along the
/// track ([`MethodOutcome::boundary_distance_m`]).
///
/// # Errors
/// As [`evaluate_field`]; [`EvalError::Shape`] also for an along-track table of another
/// length, or one that is not finite and non-decreasing within each segment.
pub fn evaluate_field_data(
    hmm: &Hmm,
    data: &FieldData<'_>,
    params: &FieldParams,
) -> Result<FieldReport, EvalError> {
    let FieldData { evidence, classification, truth, segments, along_track_m, novelty } = *data;
    params.validate()?;
    let n = evidence.len();
    check_truth(truth, n)?;
    if classification.len() != n || classification.iter().any(|&c| c >= hmm.n_states()) {
        return Err(EvalError::Shape {
            what: "classification",
            expected: format!("one state index below {} per image ({n})", hmm.n_states()),
            got: format!("{} labels", classification.len()),
        });
    }
    let needs_novelty = params.novelty_budget > 0 || params.methods.contains(&Method::Demud);
    match novelty {
        None if needs_novelty => {
            return Err(EvalError::InvalidParameter {
                name: "--novelty-budget",
                reason: "demud and a novelty budget need a classifier with a novelty model".into(),
            })
        }
        Some((_, f)) if f.len() != n => {
            return Err(EvalError::Shape {
                what: "features",
                expected: format!("one feature vector per image ({n})"),
                got: format!("{} vectors", f.len()),
            })
        }
        _ => {}
    }
    if let Some(s) = segments.iter().find(|s| s.rows.end > n || s.rows.start > s.rows.end) {
        return Err(EvalError::Shape {
            what: "segment",
            expected: format!("rows within 0..{n}"),
            got: format!("{:?} for {:?}", s.rows, s.name),
        });
    }
    if let Some(along) = along_track_m {
        check_along_track(along, n, segments)?;
    }
    let wins = windows(segments, params.window, params.stride());
    if wins.is_empty() {
        return Err(EvalError::InvalidParameter {
            name: "--window",
            reason: format!(
                "no segment has {} consecutive images; use a smaller --window",
                params.window
            ),
        });
    }
    let results = wins
        .par_iter()
        .enumerate()
        .map(|(wi, (s, rows))| {
            let mut w = score_window(hmm, data, params, wi, &segments[*s], rows)?;
            if let Some(along) = along_track_m {
                for o in &mut w.outcomes {
                    let local: Vec<usize> = o.selected.iter().map(|s| s - rows.start).collect();
                    o.boundary_distance_m =
                        boundary_distance_along(&truth[rows.clone()], &local, &along[rows.clone()]);
                }
            }
            Ok(w)
        })
        .collect::<Result<Vec<_>, EvalError>>()?;
    let mut covered = vec![false; n];
    wins.iter().for_each(|(_, r)| covered[r.clone()].iter_mut().for_each(|c| *c = true));
    let summary = summarise(&results, params, n, covered.iter().filter(|&&c| c).count());
    Ok(FieldReport { windows: results, summary, along_track: along_track_m.is_some() })
}

/// Checks one finite along-track distance per image, non-decreasing within each segment.
fn check_along_track(along: &[f64], n: usize, segments: &[Segment]) -> Result<(), EvalError> {
    let bad = |got: String| EvalError::Shape {
        what: "along-track distances",
        expected: format!("{n} finite metres, non-decreasing within each traverse"),
        got,
    };
    if along.len() != n {
        return Err(bad(format!("{} values", along.len())));
    }
    if let Some(t) = along.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!("{} at image {t}", along[t])));
    }
    for seg in segments {
        let r = seg.rows.clone();
        if let Some(t) = (r.start + 1..r.end).find(|&t| along[t] < along[t - 1]) {
            return Err(bad(format!("{} after {} at image {t}", along[t], along[t - 1])));
        }
    }
    Ok(())
}

fn score_window(
    hmm: &Hmm,
    data: &FieldData<'_>,
    params: &FieldParams,
    wi: usize,
    segment: &Segment,
    rows: &Range<usize>,
) -> Result<WindowResult, EvalError> {
    let ev = data.evidence.window(rows.clone())?;
    let adapted = match &params.adapt {
        Some(a) => Some(adapt_transitions(hmm, &ev, a)?.hmm),
        None => None,
    };
    let hmm = adapted.as_ref().unwrap_or(hmm);
    let chain = posterior_chain(hmm, &ev)?;
    let vit = viterbi(hmm, &ev)?;
    let t = &data.truth[rows.clone()];
    let novelty = data.novelty.map(|(basis, f)| NoveltyInput {
        basis,
        features: &f[rows.clone()],
        budget: params.novelty_budget as f64,
        top: 3,
    });
    let prepared = Prepared::new(&chain);
    let scored = Scored {
        hmm,
        evidence: &ev,
        prepared: &prepared,
        truth: Some(t),
        budget: &Budget::Count(params.budget),
        constraints: &Constraints::default(),
        seed: params.seed ^ wi as u64,
    };
    let mut outcomes = score_methods_with(&scored, &params.methods, novelty.as_ref())?;
    for o in &mut outcomes {
        o.selected.iter_mut().chain(o.novel.iter_mut()).for_each(|s| *s += rows.start);
    }
    Ok(WindowResult {
        window: wi,
        segment: segment.name.clone(),
        first_row: rows.start,
        classification_accuracy: agreement(&data.classification[rows.clone()], t),
        viterbi_accuracy: agreement(&vit.states, t),
        outcomes,
    })
}

fn summarise(
    results: &[WindowResult],
    params: &FieldParams,
    images: usize,
    images_in_windows: usize,
) -> FieldSummary {
    let nw = results.len() as f64;
    let mean = |f: &dyn Fn(&WindowResult) -> f64| results.iter().map(f).sum::<f64>() / nw;
    let methods = params
        .methods
        .iter()
        .enumerate()
        .map(|(j, &m)| {
            let of = |f: fn(&MethodOutcome) -> Option<f64>| {
                results.iter().filter_map(|w| f(&w.outcomes[j])).collect::<Vec<_>>()
            };
            let avg = |v: Vec<f64>| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let bd = of(|o| o.boundary_distance);
            let bdm = of(|o| o.boundary_distance_m);
            let summary = MethodSummary {
                expected_residual_entropy_bits: mean(&|w| {
                    w.outcomes[j].expected_residual_entropy_bits
                }),
                realised_residual_entropy_bits: avg(of(|o| o.realised_residual_entropy_bits)),
                label_error: avg(of(|o| o.label_error)),
                windows_with_boundary: bd.len(),
                boundary_distance: (!bd.is_empty()).then(|| avg(bd)),
                boundary_distance_m: (!bdm.is_empty()).then(|| avg(bdm)),
            };
            (m, summary)
        })
        .collect();
    FieldSummary {
        windows: results.len(),
        window: params.window,
        stride: params.stride(),
        budget: params.budget,
        images,
        images_in_windows,
        classification_accuracy: mean(&|w| w.classification_accuracy),
        viterbi_accuracy: mean(&|w| w.viterbi_accuracy),
        methods,
        seed: params.seed,
    }
}

impl FieldReport {
    /// `windows.csv`: one row per window and method (`window, segment, first_row, method,
    /// selected` (space-separated rows), `expected_residual_entropy_bits,
    /// realised_residual_entropy_bits, label_error, boundary_distance` (empty without a
    /// boundary), `classification_accuracy, viterbi_accuracy`, and with the images' positions
    /// `boundary_distance_m`), quoted by the CSV rules, so segment names with commas, quotes or
    /// any Unicode read back unchanged.
    pub fn windows_csv(&self) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec![
            "window",
            "segment",
            "first_row",
            "method",
            "selected",
            "expected_residual_entropy_bits",
            "realised_residual_entropy_bits",
            "label_error",
            "boundary_distance",
            "classification_accuracy",
            "viterbi_accuracy",
        ];
        if self.along_track {
            header.push("boundary_distance_m");
        }
        let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
        // Writing to memory cannot fail: errors are I/O errors of the sink.
        let _ = w.write_record(&header);
        for win in &self.windows {
            for o in &win.outcomes {
                let sel: Vec<String> = o.selected.iter().map(|s| s.to_string()).collect();
                let mut record = vec![
                    win.window.to_string(),
                    win.segment.clone(),
                    win.first_row.to_string(),
                    o.method.name().to_owned(),
                    sel.join(" "),
                    o.expected_residual_entropy_bits.to_string(),
                    opt(o.realised_residual_entropy_bits),
                    opt(o.label_error),
                    opt(o.boundary_distance),
                    win.classification_accuracy.to_string(),
                    win.viterbi_accuracy.to_string(),
                ];
                if self.along_track {
                    record.push(opt(o.boundary_distance_m));
                }
                let _ = w.write_record(record);
            }
        }
        w.into_inner().unwrap_or_default()
    }
}
