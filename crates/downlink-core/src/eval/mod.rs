//! Scoring returns: in expectation under the model and, when the true labels are known, against
//! them — the seed paper's figures of merit, shared by the simulations ([`crate::sim`]), the
//! field protocol on labelled traverses ([`evaluate_field`]) and the end-to-end plan
//! (`downlink_report::plan`).
//!
//! * [`metrics`]: figures of merit of one returned subset (gap variance, realised residual
//!   entropy, label error, boundary distance).
//! * [`score_methods`]: every method on one traverse, the segment costs built once.
//! * [`evaluate_field`]: the field protocol (Thompson, Smith and Wettergreen, ICRA 2008,
//!   Section V): windows of consecutive images inside each traverse, a budget from each, every
//!   method scored against the truth; [`FieldReport::windows_csv`] and [`FieldSummary`] are its
//!   outputs.
//! * [`estimate_crossings`]: where the posterior places each mapped unit boundary along the
//!   track.
//! * [`bootstrap_fit`]: whether the model fits the traverse (the predictive log-likelihood and
//!   two directed likelihood ratios against a parametric bootstrap from the model, combined by
//!   a calibrated min-p), per traverse and per window; [`monte_carlo_fit`] with replicates from
//!   any source; the tests are defined in [`model_fit`](mod@model_fit).
//! * [`novelty_fit`]: whether the images look as familiar to the classifier as its training
//!   images did out of fold, joined to the likelihood test by [`ModelFit::with_novelty`]
//!   ([`novelty_fit`](mod@novelty_fit)).
//! * [`reasons`](mod@reasons): why each returned image was chosen, one line each, from the
//!   posterior around it.
//!
//! ```
//! use downlink_core::eval::{evaluate_field, FieldParams, Segment};
//! use downlink_core::hmm::{Evidence, Hmm};
//! use downlink_core::select::Method;
//! let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
//! let truth: Vec<usize> = (0..40).map(|t| usize::from(t >= 25)).collect();
//! let obs = truth.clone(); // a perfect classifier
//! let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
//! let segments = [Segment { name: "a,b".into(), rows: 0..20 }, Segment { name: "c".into(), rows: 20..40 }];
//! let params = FieldParams { window: 10, budget: 2, methods: vec![Method::Optimal, Method::Periodic], ..Default::default() };
//! let report = evaluate_field(&hmm, &ev, &obs, &truth, &segments, &params).unwrap();
//! assert_eq!(report.summary.windows, 4); // two windows per segment, none across them
//! assert_eq!(report.summary.classification_accuracy, 1.0);
//! let opt = &report.summary.methods[0].1;
//! let per = &report.summary.methods[1].1;
//! assert!(opt.expected_residual_entropy_bits <= per.expected_residual_entropy_bits + 1e-12);
//! ```

mod crossings;
mod error;
mod field;
pub mod metrics;
pub mod model_fit;
pub mod novelty_fit;
pub mod reasons;
mod score;

pub use crossings::{estimate_crossings, CrossingEstimate, MappedCrossing, MIN_CHANGE_WEIGHT};
pub use error::EvalError;
pub use field::{
    evaluate_field, evaluate_field_data, windows, FieldData, FieldParams, FieldReport,
    FieldSummary, MethodSummary, Segment, WindowResult,
};
pub use model_fit::{
    bootstrap_fit, envelope_fit, flatten_misfit, monte_carlo_fit, predictive_log_likelihoods,
    window_means, Envelope, FitCheckParams, FitComponent, FitDirection, FitMethod, ModelFit,
    TraverseTest, FIT_PASSES, FLATTEN_WEIGHT, MAX_FIT_WORK,
};
pub use novelty_fit::{novelty_fit, novelty_statistic, NoveltyFit};
pub use reasons::{
    change_probabilities, reasons, Reason, ReasonKind, BOUNDARY_PROBABILITY, UNCERTAIN_FRACTION,
};
pub use score::{agreement, score_methods, score_methods_with, MethodOutcome, Scored};
