//! Transitions that adapt to the traverse being planned: MAP-EM re-estimation of `A` and `pi`
//! with the evidence fixed and a Dirichlet prior centred on the training model.
//!
//! # Model and prior
//!
//! The training model gives `pi_0` and `A_0`. On today's traverse, with evidence
//! `e_t(x) = P(Y_t | X_t = x)` held fixed (emission rows or soft likelihoods, known labels
//! included), the transition matrix and initial distribution are re-estimated under independent
//! Dirichlet priors centred on the training values, with one *prior strength* `kappa >= 0`
//! (pseudo-counts per row):
//!
//! ```text
//! A(u, .) ~ Dirichlet(kappa A_0(u, .) + 1),     pi ~ Dirichlet(kappa pi_0 + 1).
//! ```
//!
//! `kappa` is the number of training transitions out of each state that the prior is worth: the
//! MAP estimate (the mode of the posterior) is the training row pulled toward today's counts,
//!
//! ```text
//! A(u, v) = (n(u, v) + kappa A_0(u, v)) / (sum_w n(u, w) + kappa),
//! pi(v)   = (m(v)    + kappa pi_0(v))   / (sum_w m(w)    + kappa),
//! ```
//!
//! so `kappa = 0` is plain EM (maximum likelihood), `kappa = +inf` returns the training model,
//! and `n(u, .)` transitions out of `u` weigh as much as the prior when `n = kappa`.
//!
//! # EM (Rabiner 1989, section III.C; MAP form: Gauvain & Lee 1994)
//!
//! E-step, from the pairwise posteriors of the current model
//! ([`super::PosteriorChain::pairwise`]):
//!
//! ```text
//! n(u, v) = sum_{t >= 1, t not a segment start} xi_t(u, v),
//! m(v)    = sum_{t = 0 or t a segment start}     gamma_t(v),
//!
//! xi_t(u, v) = P(X_{t-1} = u, X_t = v | Y),   gamma_t(v) = P(X_t = v | Y).
//! ```
//!
//! A segment start ([`Evidence::set_segment_starts`]) begins an independent traverse: nothing
//! is counted into it as a transition, and it counts toward `pi` like image 0. Known labels are
//! part of the evidence ([`Evidence::set_known`]), so their `gamma` and `xi` are exact
//! indicators. The M-step is the formula above; a row with no expected count and `kappa = 0`
//! (`sum_w n(u, w) = 0`, a state never left) keeps the training row.
//!
//! Each iteration does not decrease the log posterior (up to a constant)
//!
//! ```text
//! L(pi, A) = ln P(Y | pi, A, e) - kappa sum_u KL(A_0(u, .) || A(u, .)) - kappa KL(pi_0 || pi),
//! ```
//!
//! which is `ln P(Y | pi, A) + sum kappa A_0 ln A + sum kappa pi_0 ln pi` shifted so that the
//! penalty is `0` at the training model (and `0` for `kappa = inf` there); [`AdaptedFit`]
//! returns it per iteration. The iteration stops when an iteration gains no more than
//! [`AdaptParams::tolerance`] nats, or after [`AdaptParams::max_iter`] re-estimations.
//!
//! # Choosing `kappa` ([`choose_prior_strength`])
//!
//! Adaptation never sees the true labels, so adapting on a labelled segment's evidence and
//! scoring the adapted posterior against that segment's labels is an honest held-out check of
//! the unsupervised procedure (the labels play the role of a test set).
//!
//! # References
//! * L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
//!   recognition", Proc. IEEE 77(2), 1989.
//! * J.-L. Gauvain, C.-H. Lee, "Maximum a posteriori estimation for multivariate Gaussian
//!   mixture observations of Markov chains", IEEE Trans. Speech Audio Proc. 2(2), 1994.
//! * L. Breiman, J. Friedman, R. Olshen, C. Stone, *Classification and Regression Trees*, 1984
//!   (the one-standard-error rule used by [`choose_prior_strength`]).

use super::{posterior_chain, Evidence, Hmm, HmmError};
use crate::Matrix;

/// Parameters of [`adapt_transitions`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptParams {
    /// Prior strength `kappa`: Dirichlet pseudo-counts per row of `A` (and for `pi`) centred on
    /// the training model (see the [module docs](self)). `>= 0`, `f64::INFINITY` allowed and
    /// meaning "off" (the training model is returned unchanged). Default `100.0`.
    pub prior_strength: f64,
    /// Maximum number of re-estimations (at least 1). Default `200`.
    pub max_iter: usize,
    /// Convergence threshold (nats) on the gain of the log posterior from one iteration to the
    /// next. Finite and `>= 0`. Default `1e-6`.
    pub tolerance: f64,
}

impl Default for AdaptParams {
    fn default() -> Self {
        Self { prior_strength: 100.0, max_iter: 200, tolerance: 1e-6 }
    }
}

impl AdaptParams {
    /// The parameters with prior strength `kappa` and the default iteration settings.
    pub fn with_strength(kappa: f64) -> Self {
        Self { prior_strength: kappa, ..Self::default() }
    }

    /// Checks that `prior_strength` is `>= 0` (not NaN; `+inf` allowed), `max_iter >= 1`, and
    /// `tolerance` finite and `>= 0`.
    ///
    /// # Errors
    /// [`HmmError::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<(), HmmError> {
        check_strength(self.prior_strength)?;
        super::estimate::check_iterations(self.max_iter, self.tolerance)
    }
}

fn check_strength(kappa: f64) -> Result<(), HmmError> {
    if kappa.is_nan() || kappa < 0.0 {
        return Err(HmmError::InvalidParameter {
            name: "prior_strength",
            reason: format!("must be a number >= 0 (or infinity for off), got {kappa}"),
        });
    }
    Ok(())
}

/// Result of [`adapt_transitions`].
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptedFit {
    /// The adapted model: the training model's states, symbols and emission matrix, with the
    /// re-estimated `pi` and `A`.
    pub hmm: Hmm,
    /// Number of re-estimations made (`0` for `kappa = inf`).
    pub iterations: usize,
    /// Whether the iteration stopped on the tolerance (always true for `kappa = inf`) rather
    /// than on `max_iter`.
    pub converged: bool,
    /// `ln P(Y | pi, A)` (nats) of the training model and after each re-estimation:
    /// `iterations + 1` entries, the last one that of [`AdaptedFit::hmm`].
    pub log_likelihood: Vec<f64>,
    /// The log posterior `L(pi, A)` of the [module docs](self) at the same points;
    /// non-decreasing (up to rounding).
    pub log_posterior: Vec<f64>,
}

/// Expected sufficient statistics of one E-step (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionCounts {
    /// `m(v)`: expected number of segments (image 0 and every segment start) beginning in `v`.
    pub initial: Vec<f64>,
    /// `n(u, v)`: expected number of transitions `u -> v` within segments, `d x d`.
    pub transition: Matrix,
    /// `ln P(Y | hmm)` in nats.
    pub log_likelihood: f64,
}

/// The E-step alone: expected initial and transition counts of `hmm` given `ev`, from the
/// pairwise posteriors. Nothing is counted into a segment start; each one counts toward
/// `initial`. Counts are additive over independent traverses: the counts of a sequence with
/// segment starts are the sums of the counts of its pieces.
///
/// # Errors
/// Those of [`posterior_chain`] (shape mismatch, impossible evidence).
///
/// # Complexity
/// `O(T d^2)` time and memory (one forward-backward pass and the posterior chain).
///
/// ```
/// use downlink_core::hmm::{expected_transition_counts, Evidence, Hmm};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let mut ev = Evidence::from_symbols(&hmm, &[0, 0, 1]).unwrap();
/// ev.set_known(1, 0).unwrap();
/// ev.set_known(2, 1).unwrap();
/// let c = expected_transition_counts(&hmm, &ev).unwrap();
/// // X_1 = 0 and X_2 = 1 are known: the transition 1 -> 2 is exactly one count of 0 -> 1.
/// // Image 0 carries no label, so the transition 0 -> 1 is split over u, and in total the
/// // counts are 2 transitions and 1 segment start.
/// let total: f64 = c.transition.as_slice().iter().sum();
/// approx::assert_abs_diff_eq!(total, 2.0, epsilon = 1e-12);
/// approx::assert_abs_diff_eq!(c.transition.get(1, 1), 0.0, epsilon = 1e-12);
/// approx::assert_abs_diff_eq!(c.initial.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
/// ```
pub fn expected_transition_counts(hmm: &Hmm, ev: &Evidence) -> Result<TransitionCounts, HmmError> {
    let d = hmm.n_states();
    let chain = posterior_chain(hmm, ev)?;
    let mut initial = chain.marginals().row(0).to_vec();
    let mut transition = Matrix::zeros(d, d);
    for t in 1..chain.len() {
        if ev.starts_segment(t) {
            for (m, g) in initial.iter_mut().zip(chain.marginals().row(t)) {
                *m += g;
            }
        } else {
            for (n, p) in transition.as_mut_slice().iter_mut().zip(chain.pairwise(t)) {
                *n += p;
            }
        }
    }
    Ok(TransitionCounts { initial, transition, log_likelihood: chain.log_likelihood() })
}

/// Re-estimates the transition matrix `A` and initial distribution `pi` of `hmm` on the
/// traverse `ev` by MAP-EM with the evidence fixed and a Dirichlet prior of strength
/// `params.prior_strength` centred on `hmm` (see the [module docs](self) for the model, the
/// recurrences and the objective).
///
/// With `prior_strength = inf` the training model is returned unchanged (`iterations = 0`).
///
/// # Errors
/// * [`AdaptParams::validate`]'s errors;
/// * those of [`expected_transition_counts`] (evidence with a different number of states,
///   impossible evidence under the training model).
///
/// # Complexity
/// `O(I T d^2)` time for at most `I = max_iter` iterations over `T` images and `d` states;
/// `O(T d^2)` memory.
///
/// ```
/// use downlink_core::hmm::{adapt_transitions, AdaptParams, Evidence, Hmm};
/// // Training model: stay 0.9. Today the classifier (right 95%) switches at every image.
/// let hmm = Hmm::symmetric(2, 0.9, 0.95).unwrap();
/// let obs: Vec<usize> = (0..200).map(|t| t % 2).collect();
/// let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
/// let fit = adapt_transitions(&hmm, &ev, &AdaptParams::with_strength(10.0)).unwrap();
/// assert!(fit.converged);
/// // The adapted model switches far more often than the training model ...
/// assert!(fit.hmm.transition().get(0, 1) > 0.8);
/// // ... and each EM step raised the log posterior.
/// assert!(fit.log_posterior.windows(2).all(|w| w[1] >= w[0] - 1e-9));
/// // Off: the training model itself.
/// let off = adapt_transitions(&hmm, &ev, &AdaptParams::with_strength(f64::INFINITY)).unwrap();
/// assert_eq!(off.hmm, hmm);
/// ```
pub fn adapt_transitions(
    hmm: &Hmm,
    ev: &Evidence,
    params: &AdaptParams,
) -> Result<AdaptedFit, HmmError> {
    params.validate()?;
    let kappa = params.prior_strength;
    let mut counts = expected_transition_counts(hmm, ev)?;
    let mut log_likelihood = vec![counts.log_likelihood];
    let mut log_posterior = vec![counts.log_likelihood];
    if kappa == f64::INFINITY {
        return Ok(AdaptedFit {
            hmm: hmm.clone(),
            iterations: 0,
            converged: true,
            log_likelihood,
            log_posterior,
        });
    }
    let mut current = hmm.clone();
    let mut iterations = 0;
    let mut converged = false;
    while iterations < params.max_iter {
        let next = m_step(hmm, &counts, kappa)?;
        let next_counts = expected_transition_counts(&next, ev)?;
        let objective = next_counts.log_likelihood - kappa * penalty(hmm, &next);
        let previous = log_posterior[log_posterior.len() - 1];
        current = next;
        counts = next_counts;
        iterations += 1;
        log_likelihood.push(counts.log_likelihood);
        log_posterior.push(objective);
        if objective - previous <= params.tolerance {
            converged = true;
            break;
        }
    }
    Ok(AdaptedFit { hmm: current, iterations, converged, log_likelihood, log_posterior })
}

/// M-step: `row(v) = (n(v) + kappa prior(v)) / (sum n + kappa)`, or the prior row when that
/// total is not a positive normal number.
fn m_step(prior: &Hmm, counts: &TransitionCounts, kappa: f64) -> Result<Hmm, HmmError> {
    let d = prior.n_states();
    let mut pi = counts.initial.clone();
    shrink_row(&mut pi, prior.initial(), kappa);
    let mut a = counts.transition.clone();
    for u in 0..d {
        shrink_row(a.row_mut(u), prior.transition().row(u), kappa);
    }
    let emission = prior.emission().map(|b| (prior.symbols().to_vec(), b.clone()));
    Hmm::new(prior.states().to_vec(), pi, a, emission)
}

fn shrink_row(row: &mut [f64], prior: &[f64], kappa: f64) {
    let total = row.iter().sum::<f64>() + kappa;
    if total >= f64::MIN_POSITIVE && total.is_finite() {
        for (r, p) in row.iter_mut().zip(prior) {
            *r = (*r + kappa * p) / total;
        }
    } else {
        row.copy_from_slice(prior);
    }
}

/// `sum_u KL(A_0(u, .) || A(u, .)) + KL(pi_0 || pi)` in nats (terms with `A_0 = 0` are 0).
fn penalty(prior: &Hmm, hmm: &Hmm) -> f64 {
    let kl = |p: &[f64], q: &[f64]| {
        p.iter().zip(q).filter(|(p, _)| **p > 0.0).map(|(p, q)| p * (p / q).ln()).sum::<f64>()
    };
    let d = prior.n_states();
    let mut s = kl(prior.initial(), hmm.initial());
    for u in 0..d {
        s += kl(prior.transition().row(u), hmm.transition().row(u));
    }
    s
}

/// The default grid of prior strengths for [`choose_prior_strength`]; the last entry, `+inf`,
/// is "off".
pub const DEFAULT_STRENGTH_GRID: [f64; 8] =
    [1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0, f64::INFINITY];

/// Posterior probabilities of the true label below this floor are scored as the floor by
/// [`choose_prior_strength`], so that one confidently wrong image costs at most
/// `ln(1e-6) = -13.8` nats instead of `-inf`.
pub const LOG_SCORE_FLOOR: f64 = 1e-6;

/// The held-out score of one prior strength (see [`choose_prior_strength`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrengthScore {
    /// The prior strength `kappa` (`+inf` = off).
    pub prior_strength: f64,
    /// Fraction of images whose posterior argmax (after adapting on their own segment's
    /// evidence) is the true label, pooled over all segments.
    pub accuracy: f64,
    /// Mean over all images of `ln max(P(X_t = truth_t | Y), LOG_SCORE_FLOOR)` (nats).
    pub mean_log_prob: f64,
    /// Standard error of `mean_log_prob` (sample standard deviation over images / sqrt(N)).
    pub standard_error: f64,
}

/// Result of [`choose_prior_strength`].
#[derive(Debug, Clone, PartialEq)]
pub struct StrengthChoice {
    /// One score per grid entry, in the order given.
    pub scores: Vec<StrengthScore>,
    /// Index into `scores` of the chosen strength.
    pub best: usize,
}

impl StrengthChoice {
    /// The chosen prior strength (`+inf` = adaptation off).
    pub fn prior_strength(&self) -> f64 {
        self.scores[self.best].prior_strength
    }
}

/// Chooses the prior strength `kappa` of [`adapt_transitions`] by a held-out check on labelled
/// segments `(evidence, truth)`: for each `kappa` of `grid` and each segment, the training
/// model is adapted on that segment's evidence alone (the labels are never seen; default
/// `max_iter` and `tolerance`), and the adapted posterior marginals are scored against the
/// labels by accuracy and mean log probability of the truth (see [`StrengthScore`]).
///
/// This is the cross-validation criterion: since adaptation is unsupervised, the labels of the
/// segment adapted on are held-out data for it.
///
/// The choice is by the mean log probability (a proper scoring rule) with the
/// one-standard-error rule (Breiman et al. 1984): among the strengths whose score is within one
/// standard error of the best score, the largest (the most conservative; `+inf` = off) wins.
/// Exact ties therefore go to the larger `kappa`.
///
/// # Errors
/// * [`HmmError::InvalidParameter`] for an empty or invalid `grid` (a NaN or negative entry);
/// * [`HmmError::EmptySequence`] for no segments;
/// * [`HmmError::Shape`] when a truth vector's length differs from its evidence's,
///   [`HmmError::UnknownState`] for a label `>= d`;
/// * those of [`adapt_transitions`].
///
/// # Complexity
/// `O(G I T d^2)` time for `G` grid entries, at most `I` EM iterations and `T` images in total.
///
/// ```
/// use downlink_core::hmm::{choose_prior_strength, Evidence, Hmm};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// // A segment whose evidence matches its labels: every strength gets it all right.
/// let truth = vec![0, 0, 0, 1, 1, 1];
/// let ev = Evidence::from_symbols(&hmm, &truth).unwrap();
/// let choice = choose_prior_strength(&hmm, &[(ev, truth)], &[10.0, f64::INFINITY]).unwrap();
/// assert_eq!(choice.scores.len(), 2);
/// assert_eq!(choice.scores[1].accuracy, 1.0);
/// ```
pub fn choose_prior_strength(
    hmm: &Hmm,
    segments: &[(Evidence, Vec<usize>)],
    grid: &[f64],
) -> Result<StrengthChoice, HmmError> {
    if grid.is_empty() {
        return Err(HmmError::InvalidParameter {
            name: "grid",
            reason: "at least one prior strength is needed".to_string(),
        });
    }
    for &kappa in grid {
        check_strength(kappa)?;
    }
    if segments.is_empty() {
        return Err(HmmError::EmptySequence);
    }
    let d = hmm.n_states();
    for (ev, truth) in segments {
        if truth.len() != ev.len() {
            return Err(HmmError::Shape {
                what: "truth",
                expected: format!("{} labels (one per image)", ev.len()),
                got: truth.len().to_string(),
            });
        }
        if let Some(t) = truth.iter().position(|&x| x >= d) {
            return Err(HmmError::UnknownState { t, state: truth[t], states: d });
        }
    }
    let mut scores = Vec::with_capacity(grid.len());
    for &kappa in grid {
        let params = AdaptParams::with_strength(kappa);
        let mut logs = Vec::new();
        let mut correct = 0usize;
        for (ev, truth) in segments {
            let fit = adapt_transitions(hmm, ev, &params)?;
            let post = super::posterior(&fit.hmm, ev)?;
            for (t, &x) in truth.iter().enumerate() {
                let row = post.marginals.row(t);
                if argmax(row) == x {
                    correct += 1;
                }
                logs.push(row[x].max(LOG_SCORE_FLOOR).ln());
            }
        }
        let n = logs.len() as f64;
        let mean = logs.iter().sum::<f64>() / n;
        let var = if logs.len() > 1 {
            logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        scores.push(StrengthScore {
            prior_strength: kappa,
            accuracy: correct as f64 / n,
            mean_log_prob: mean,
            standard_error: (var / n).sqrt(),
        });
    }
    let mut top = 0;
    for (i, s) in scores.iter().enumerate() {
        if s.mean_log_prob > scores[top].mean_log_prob {
            top = i;
        }
    }
    let threshold = scores[top].mean_log_prob - scores[top].standard_error;
    let mut best = top;
    for (i, s) in scores.iter().enumerate() {
        if s.mean_log_prob >= threshold && s.prior_strength > scores[best].prior_strength {
            best = i;
        }
    }
    Ok(StrengthChoice { scores, best })
}

/// Index of the largest entry (the first on ties).
fn argmax(row: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in row.iter().enumerate() {
        if v > row[best] {
            best = i;
        }
    }
    best
}
