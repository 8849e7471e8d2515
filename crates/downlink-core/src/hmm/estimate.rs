//! Parameter estimation for [`Hmm`]: supervised counts, Baum-Welch, and choosing the number of
//! states by AIC/BIC.
//!
//! # Supervised counts ([`fit_supervised`])
//!
//! When the true labels of whole traverses are known (the seed paper's training traverses), the
//! maximum-likelihood model is the table of empirical frequencies. With `L` labelled sequences
//! `x^(l)_0..x^(l)_{T_l - 1}`, optional symbols `y^(l)_t` and a pseudocount `c`:
//!
//! ```text
//! pi(x)   = (#{l : x^(l)_0 = x}                       + c) / (L                        + d c)
//! A(u, v) = (#{(l, t) : x^(l)_{t-1} = u, x^(l)_t = v} + c) / (#{(l, t) : x^(l)_{t-1} = u} + d c)
//! B(x, y) = (#{(l, t) : x^(l)_t = x, y^(l)_t = y}     + c) / (#{(l, t) : x^(l)_t = x}     + m c)
//! ```
//!
//! Every sequence is a separate traverse (or segment): no transition is counted from the last
//! image of one sequence to the first image of the next.
//!
//! # Baum-Welch ([`baum_welch`])
//!
//! Expectation-maximisation for unlabelled symbol sequences (Rabiner 1989, section III.C, with
//! the multiple-sequence form of section V.B). The E-step runs the scaled
//! [`forward_backward`] on every sequence and forms
//!
//! ```text
//! gamma_t(x)  = P(X_t = x | Y)                ∝ alpha_t(x) beta_t(x)
//! xi_t(u, v)  = P(X_{t-1} = u, X_t = v | Y)   ∝ alpha_{t-1}(u) A(u, v) B(v, y_t) beta_t(v)
//! ```
//!
//! (each normalised to sum to 1 over its states, so the scale factors cancel); the M-step sets
//!
//! ```text
//! pi(x)   ∝ sum_l gamma^(l)_0(x)                         + c
//! A(u, v) ∝ sum_l sum_{t >= 1} xi^(l)_t(u, v)            + c
//! B(x, y) ∝ sum_l sum_{t : y^(l)_t = y} gamma^(l)_t(x)   + c
//! ```
//!
//! with the pseudocount `c` ([`BaumWelchParams::pseudocount`]). With `c = 0` this is maximum
//! likelihood and `ln P(Y)` never decreases from one iteration to the next; with `c > 0` it is
//! the MAP estimate under a symmetric Dirichlet(`1 + c`) prior on every row, and the quantity
//! that never decreases is the penalised objective `ln P(Y) + c sum ln(theta)` (sum over every
//! entry of `pi`, `A` and `B`), which is also the one the stopping rule watches.
//!
//! EM finds a local optimum only, so it is restarted from several random points and the best
//! final log-likelihood wins.
//!
//! # Model order ([`select_n_states`])
//!
//! With `p` free parameters ([`Hmm::n_free_parameters`]), maximised log-likelihood `ln L` and
//! `N` observations in total:
//!
//! ```text
//! AIC = 2 p - 2 ln L           (Akaike 1974)
//! BIC = p ln N - 2 ln L        (Schwarz 1978)
//! ```
//!
//! and the number of states with the smallest criterion is chosen.
//!
//! # Numeric stability
//!
//! Forward-backward is scaled, so long traverses do not underflow. A state whose expected
//! occupancy is zero (below the smallest normal `f64`) carries no information for the M-step:
//! with `c = 0` its row keeps its previous value (the EM objective does not depend on it, so
//! monotonicity is kept). No NaN can be produced.
//!
//! # References
//! * L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
//!   recognition", Proc. IEEE 77(2), 1989.
//! * H. Akaike, "A new look at the statistical model identification", IEEE Trans. Automatic
//!   Control 19(6), 1974.
//! * G. Schwarz, "Estimating the dimension of a model", Annals of Statistics 6(2), 1978.
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (the seed paper).

use super::{forward_backward, Evidence, Hmm, HmmError};
use crate::Matrix;
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;

// ---------------------------------------------------------------------------------------------
// Supervised counts
// ---------------------------------------------------------------------------------------------

/// Parameters of [`fit_supervised`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SupervisedParams {
    /// Pseudocount `c` added to every count before the rows are normalised. Default `1.0`
    /// (Laplace smoothing: a transition never seen in training keeps a small positive
    /// probability). `0.0` gives the plain maximum-likelihood frequencies.
    pub pseudocount: f64,
}

impl Default for SupervisedParams {
    fn default() -> Self {
        Self { pseudocount: 1.0 }
    }
}

impl SupervisedParams {
    /// Checks that the pseudocount is finite and `>= 0`.
    pub fn validate(&self) -> Result<(), HmmError> {
        check_pseudocount(self.pseudocount)
    }
}

/// One labelled traverse (or segment of a traverse) for [`fit_supervised`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LabelledSequence {
    /// True state index per image.
    pub states: Vec<usize>,
    /// Observed symbol index per image (same length as `states`), when an emission matrix is
    /// to be estimated.
    pub symbols: Option<Vec<usize>>,
}

/// Estimates a model from labelled sequences by counting (see the [module docs](self)):
/// `pi` from the first label of each sequence, `A` from consecutive label pairs within a
/// sequence, and, when `symbols` (the alphabet) is given, `B` from `(label, symbol)` pairs.
/// Every count gets `params.pseudocount` added and every row is normalised.
///
/// A row whose total (count plus pseudocounts) is zero, which needs `pseudocount = 0` and a
/// state that never occurs (as a first label, as the origin of a transition, or at all), is set
/// to the **uniform** distribution: there is no data about it, and the model stays valid.
///
/// # Errors
/// * [`HmmError::InvalidParameter`] for a bad pseudocount, an empty alphabet, or a mismatch
///   between `symbols` and the sequences (an alphabet is given but a sequence has no symbols, or
///   the other way round);
/// * [`HmmError::TooFewStates`] for fewer than 2 states;
/// * [`HmmError::EmptySequence`] when there are no sequences or one of them is empty;
/// * [`HmmError::UnknownState`] / [`HmmError::UnknownSymbol`] for an index out of range, where
///   `t` counts images over all sequences in order (the index in their concatenation);
/// * [`HmmError::Shape`] when a sequence has a different number of symbols than labels;
/// * [`HmmError::DuplicateName`] from [`Hmm::new`].
///
/// # Complexity
/// `O(T + d^2 + d m)` time for `T` images in total, `O(d^2 + d m)` memory.
///
/// ```
/// use downlink_core::hmm::estimate::{fit_supervised, LabelledSequence, SupervisedParams};
/// use approx::assert_abs_diff_eq;
/// let names = vec!["rock".to_string(), "sand".to_string()];
/// let seqs = [
///     LabelledSequence { states: vec![0, 0, 1], symbols: None },
///     LabelledSequence { states: vec![1, 1], symbols: None },
/// ];
/// let hmm = fit_supervised(names, None, &seqs, &SupervisedParams { pseudocount: 1.0 }).unwrap();
/// // Transitions 0->0, 0->1 (first sequence) and 1->1 (second; none across the two).
/// // Row 0: (1 + 1, 1 + 1) / (2 + 2) = (1/2, 1/2); row 1: (0 + 1, 1 + 1) / (1 + 2) = (1/3, 2/3).
/// assert_abs_diff_eq!(hmm.transition().get(0, 1), 0.5, epsilon = 1e-15);
/// assert_abs_diff_eq!(hmm.transition().get(1, 1), 2.0 / 3.0, epsilon = 1e-15);
/// // First labels 0 and 1: pi = (1 + 1, 1 + 1) / (2 + 2).
/// assert_abs_diff_eq!(hmm.initial()[0], 0.5, epsilon = 1e-15);
/// ```
pub fn fit_supervised(
    states: Vec<String>,
    symbols: Option<Vec<String>>,
    sequences: &[LabelledSequence],
    params: &SupervisedParams,
) -> Result<Hmm, HmmError> {
    params.validate()?;
    let d = states.len();
    if d < 2 {
        return Err(HmmError::TooFewStates(d));
    }
    let m = match &symbols {
        Some(s) if s.is_empty() => {
            return Err(HmmError::InvalidParameter {
                name: "symbols",
                reason: "the symbol alphabet is empty".to_string(),
            })
        }
        Some(s) => s.len(),
        None => 0,
    };
    crate::limits::check_model_size(d, m as u128)?;
    if sequences.is_empty() {
        return Err(HmmError::EmptySequence);
    }
    let mut pi = vec![0.0; d];
    let mut a = Matrix::zeros(d, d);
    let mut b = Matrix::zeros(d, m);
    let mut offset = 0;
    for (l, seq) in sequences.iter().enumerate() {
        let xs = &seq.states;
        if xs.is_empty() {
            return Err(HmmError::EmptySequence);
        }
        if let Some(t) = xs.iter().position(|&x| x >= d) {
            return Err(HmmError::UnknownState { t: offset + t, state: xs[t], states: d });
        }
        match (&symbols, &seq.symbols) {
            (Some(_), Some(ys)) => {
                if ys.len() != xs.len() {
                    return Err(HmmError::Shape {
                        what: "symbols",
                        expected: format!("{} symbols (one per label) in sequence {l}", xs.len()),
                        got: ys.len().to_string(),
                    });
                }
                if let Some(t) = ys.iter().position(|&y| y >= m) {
                    return Err(HmmError::UnknownSymbol {
                        t: offset + t,
                        symbol: ys[t],
                        symbols: m,
                    });
                }
                for (&x, &y) in xs.iter().zip(ys) {
                    b.set(x, y, b.get(x, y) + 1.0);
                }
            }
            (Some(_), None) => {
                return Err(HmmError::InvalidParameter {
                    name: "sequences",
                    reason: format!(
                        "sequence {l} has no symbols, but a symbol alphabet was given (every \
                         sequence then needs one symbol per label)"
                    ),
                })
            }
            (None, Some(_)) => {
                return Err(HmmError::InvalidParameter {
                    name: "symbols",
                    reason: format!("sequence {l} has symbols, but no symbol alphabet was given"),
                })
            }
            (None, None) => {}
        }
        pi[xs[0]] += 1.0;
        for w in xs.windows(2) {
            a.set(w[0], w[1], a.get(w[0], w[1]) + 1.0);
        }
        offset += xs.len();
    }
    let c = params.pseudocount;
    smooth_or_uniform(&mut pi, c);
    for u in 0..d {
        smooth_or_uniform(a.row_mut(u), c);
    }
    let emission = match symbols {
        Some(names) => {
            for x in 0..d {
                smooth_or_uniform(b.row_mut(x), c);
            }
            Some((names, b))
        }
        None => None,
    };
    Hmm::new(states, pi, a, emission)
}

/// `row <- (row + c) / sum(row + c)`, or uniform when that sum is zero.
fn smooth_or_uniform(row: &mut [f64], c: f64) {
    let total: f64 = row.iter().sum::<f64>() + c * row.len() as f64;
    if total > 0.0 && total.is_finite() {
        row.iter_mut().for_each(|v| *v = (*v + c) / total);
    } else {
        let k = row.len() as f64;
        row.fill(1.0 / k);
    }
}

fn check_pseudocount(c: f64) -> Result<(), HmmError> {
    if c.is_finite() && c >= 0.0 {
        Ok(())
    } else {
        Err(HmmError::InvalidParameter {
            name: "pseudocount",
            reason: format!("must be a finite number >= 0, got {c}"),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Baum-Welch
// ---------------------------------------------------------------------------------------------

/// Parameters of [`baum_welch`] (and, except `n_states`, of [`select_n_states`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BaumWelchParams {
    /// Number of hidden states `d` (at least 2). Default `2`.
    pub n_states: usize,
    /// Number of random starting points (at least 1); the best final log-likelihood wins.
    /// Default `5`.
    pub restarts: usize,
    /// Maximum number of EM iterations (re-estimations) per restart (at least 1). Default `500`.
    pub max_iter: usize,
    /// Convergence threshold on the gain of the objective (the log-likelihood, in nats, when
    /// `pseudocount = 0`) from one iteration to the next: a restart stops as soon as an
    /// iteration gains no more than this. Finite and `>= 0`. Default `1e-8`.
    pub tolerance: f64,
    /// Pseudocount `c` added to every expected count (MAP smoothing under a Dirichlet(`1 + c`)
    /// prior). Finite and `>= 0`. Default `0.0` (maximum likelihood).
    pub pseudocount: f64,
}

impl Default for BaumWelchParams {
    fn default() -> Self {
        Self { n_states: 2, restarts: 5, max_iter: 500, tolerance: 1e-8, pseudocount: 0.0 }
    }
}

impl BaumWelchParams {
    /// Checks `2 <= n_states <= 1024` ([`super::MAX_SYMMETRIC_STATES`]), `restarts >= 1`, `max_iter >= 1`, and that `tolerance` and
    /// `pseudocount` are finite and `>= 0`.
    pub fn validate(&self) -> Result<(), HmmError> {
        if self.n_states < 2 {
            return Err(HmmError::TooFewStates(self.n_states));
        }
        if self.n_states > super::MAX_SYMMETRIC_STATES {
            return Err(HmmError::InvalidParameter {
                name: "n_states",
                reason: format!(
                    "at most {} states, got {}",
                    super::MAX_SYMMETRIC_STATES,
                    self.n_states
                ),
            });
        }
        self.validate_except_states()
    }

    fn validate_except_states(&self) -> Result<(), HmmError> {
        if self.restarts == 0 {
            return Err(HmmError::InvalidParameter {
                name: "restarts",
                reason: "at least one restart is needed".to_string(),
            });
        }
        check_iterations(self.max_iter, self.tolerance)?;
        check_pseudocount(self.pseudocount)
    }
}

/// Checks the stopping rule of an EM loop: `max_iter >= 1` and `tolerance` finite and `>= 0`
/// (shared by [`BaumWelchParams`] and [`super::AdaptParams`]).
pub(crate) fn check_iterations(max_iter: usize, tolerance: f64) -> Result<(), HmmError> {
    if max_iter == 0 {
        return Err(HmmError::InvalidParameter {
            name: "max_iter",
            reason: "at least one iteration is needed".to_string(),
        });
    }
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(HmmError::InvalidParameter {
            name: "tolerance",
            reason: format!("must be a finite number >= 0, got {tolerance}"),
        });
    }
    Ok(())
}

/// Result of [`baum_welch`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BaumWelchFit {
    /// The fitted model (of the winning restart), states named `"0".."d-1"`.
    pub hmm: Hmm,
    /// `ln P(Y | hmm)` in nats, summed over the sequences; equal to the last entry of `trace`.
    pub log_likelihood: f64,
    /// Number of EM re-estimations of the winning restart (`trace.len() - 1`).
    pub iterations: usize,
    /// Whether the winning restart stopped on the tolerance rather than on `max_iter`.
    pub converged: bool,
    /// Log-likelihood of the winning restart before the first re-estimation (the random start)
    /// and after each one: `iterations + 1` entries, non-decreasing when `pseudocount = 0`.
    pub trace: Vec<f64>,
    /// Final log-likelihood of every restart, in the order the starting points were drawn.
    pub restart_log_likelihoods: Vec<f64>,
}

/// Fits a `params.n_states`-state model to unlabelled symbol sequences by Baum-Welch EM (see
/// the [module docs](self) for the recurrences), restarted `params.restarts` times.
///
/// `sequences` holds symbol indices into `symbols`; each sequence is a separate traverse (its
/// own `X_0 ~ pi`, no transition across sequences). Every restart starts from a random model
/// whose `pi` and rows of `A` and `B` are independent uniforms in `(0, 1]`, normalised. All
/// starting points are drawn from `rng` first, in order, and the restarts then run in parallel,
/// so the result depends on the seed only, not on the number of threads. The restart with the
/// largest final log-likelihood wins (ties: the earliest).
///
/// Each restart alternates E-steps and M-steps until an iteration gains no more than
/// `params.tolerance` or `params.max_iter` re-estimations have been made; the reported
/// log-likelihood is always that of the returned model.
///
/// # Errors
/// * parameter errors of [`BaumWelchParams::validate`];
/// * [`HmmError::InvalidParameter`] for an empty alphabet, [`HmmError::DuplicateName`] for a
///   repeated symbol name;
/// * [`HmmError::EmptySequence`] when there are no sequences or one of them is empty;
/// * [`HmmError::UnknownSymbol`] for an index `>= symbols.len()`, `t` counting images over all
///   sequences in order.
///
/// # Complexity
/// `O(R I (T d^2 + d m))` time for `R` restarts of at most `I` iterations, `T` observations in
/// total, `d` states and `m` symbols (forward-backward and the `xi` sums are `O(T d^2)` per
/// iteration, the emission counts `O(T d)`, the M-step `O(d^2 + d m)`); `O(T_max d)` memory per
/// restart running at the same time, for the longest sequence `T_max`.
///
/// ```
/// use downlink_core::hmm::estimate::{baum_welch, BaumWelchParams};
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let symbols = vec!["dark".to_string(), "light".to_string()];
/// // Only "dark" is ever seen. After one re-estimation every state emits "dark" with
/// // probability 1 (the expected count of "light" is zero), so P(Y) = 1 and ln P(Y) = 0;
/// // the next iteration gains nothing and EM stops.
/// let fit = baum_welch(symbols, &[vec![0; 6]], &BaumWelchParams::default(), &mut rng).unwrap();
/// approx::assert_abs_diff_eq!(fit.log_likelihood, 0.0, epsilon = 1e-12);
/// assert!(fit.converged);
/// assert_eq!(fit.iterations, 2);
/// assert!(fit.trace[0] < 0.0); // the random start
/// assert_eq!(fit.restart_log_likelihoods.len(), 5);
/// ```
pub fn baum_welch<R: Rng + ?Sized>(
    symbols: Vec<String>,
    sequences: &[Vec<usize>],
    params: &BaumWelchParams,
    rng: &mut R,
) -> Result<BaumWelchFit, HmmError> {
    params.validate()?;
    check_sequences(&symbols, sequences)?;
    let d = params.n_states;
    let m = symbols.len();
    crate::limits::check_baum_welch(&fit_size(params, d..=d, sequences, m))?;
    let names: Vec<String> = (0..d).map(|i| i.to_string()).collect();
    let starts = (0..params.restarts)
        .map(|_| random_model(&names, &symbols, m, rng))
        .collect::<Result<Vec<_>, _>>()?;
    let mut runs = starts
        .into_par_iter()
        .map(|start| run_em(start, sequences, params))
        .collect::<Result<Vec<_>, _>>()?;
    let restart_log_likelihoods: Vec<f64> = runs.iter().map(|r| r.log_likelihood).collect();
    let mut best = 0;
    for (i, &ll) in restart_log_likelihoods.iter().enumerate() {
        if ll > restart_log_likelihoods[best] {
            best = i;
        }
    }
    // `runs` has `params.restarts >= 1` entries and `best` indexes one of them.
    let run = runs.swap_remove(best);
    Ok(BaumWelchFit {
        hmm: run.hmm,
        log_likelihood: run.log_likelihood,
        iterations: run.iterations,
        converged: run.converged,
        trace: run.trace,
        restart_log_likelihoods,
    })
}

/// Validates an alphabet and unlabelled symbol sequences; returns the number of observations.
fn check_sequences(symbols: &[String], sequences: &[Vec<usize>]) -> Result<usize, HmmError> {
    let m = symbols.len();
    if m == 0 {
        return Err(HmmError::InvalidParameter {
            name: "symbols",
            reason: "the symbol alphabet is empty".to_string(),
        });
    }
    if sequences.is_empty() {
        return Err(HmmError::EmptySequence);
    }
    let mut offset = 0;
    for seq in sequences {
        if seq.is_empty() {
            return Err(HmmError::EmptySequence);
        }
        if let Some(t) = seq.iter().position(|&y| y >= m) {
            return Err(HmmError::UnknownSymbol { t: offset + t, symbol: seq[t], symbols: m });
        }
        offset += seq.len();
    }
    Ok(offset)
}

/// A random row: independent uniforms in `(0, 1]`, normalised.
fn random_row<R: Rng + ?Sized>(k: usize, rng: &mut R) -> Vec<f64> {
    let mut row: Vec<f64> = (0..k).map(|_| 1.0 - rng.gen::<f64>()).collect();
    let z: f64 = row.iter().sum();
    row.iter_mut().for_each(|v| *v /= z);
    row
}

/// A random starting model: `pi`, then the rows of `A`, then the rows of `B`.
fn random_model<R: Rng + ?Sized>(
    names: &[String],
    symbols: &[String],
    m: usize,
    rng: &mut R,
) -> Result<Hmm, HmmError> {
    let d = names.len();
    let pi = random_row(d, rng);
    let mut a = Matrix::zeros(d, d);
    for u in 0..d {
        a.row_mut(u).copy_from_slice(&random_row(d, rng));
    }
    let mut b = Matrix::zeros(d, m);
    for x in 0..d {
        b.row_mut(x).copy_from_slice(&random_row(m, rng));
    }
    Hmm::new(names.to_vec(), pi, a, Some((symbols.to_vec(), b)))
}

/// One EM run from a starting model.
struct EmRun {
    hmm: Hmm,
    log_likelihood: f64,
    iterations: usize,
    converged: bool,
    trace: Vec<f64>,
}

fn run_em(
    start: Hmm,
    sequences: &[Vec<usize>],
    params: &BaumWelchParams,
) -> Result<EmRun, HmmError> {
    let c = params.pseudocount;
    let mut hmm = start;
    let mut trace = Vec::new();
    let mut previous = f64::NEG_INFINITY;
    let mut iterations = 0;
    let mut converged = false;
    loop {
        let counts = expected_counts(&hmm, sequences)?;
        trace.push(counts.log_likelihood);
        let objective = counts.log_likelihood + log_prior(&hmm, c);
        if iterations > 0 && objective - previous <= params.tolerance {
            converged = true;
            break;
        }
        if iterations == params.max_iter {
            break;
        }
        hmm = reestimate(&hmm, &counts, c)?;
        previous = objective;
        iterations += 1;
    }
    let log_likelihood = trace.last().copied().unwrap_or(f64::NEG_INFINITY);
    Ok(EmRun { hmm, log_likelihood, iterations, converged, trace })
}

/// `c sum ln(theta)` over every entry of `pi`, `A` and `B` (zero when `c = 0`).
fn log_prior(hmm: &Hmm, c: f64) -> f64 {
    if c <= 0.0 {
        return 0.0;
    }
    let ln_sum = |v: &[f64]| v.iter().map(|p| p.ln()).sum::<f64>();
    let mut s = ln_sum(hmm.initial()) + ln_sum(hmm.transition().as_slice());
    if let Some(b) = hmm.emission() {
        s += ln_sum(b.as_slice());
    }
    c * s
}

/// Expected sufficient statistics of the Baum-Welch E-step ([`expected_counts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Counts {
    /// `sum over sequences of gamma_0(x)`: the posteriors of each sequence's first image.
    pub pi: Vec<f64>,
    /// `sum_t xi_t(u, v)`: the expected transitions, `d x d`.
    pub a: Matrix,
    /// `sum_{t: Y_t = y} gamma_t(x)`: the posteriors summed per symbol, `d x m`.
    pub b: Matrix,
    /// `ln P(Y)` in nats, summed over the sequences.
    pub log_likelihood: f64,
}

/// The E-step of Baum-Welch (Rabiner 1989, eqs. 37-40a) over all sequences of symbol indices:
/// `gamma_t ∝ alpha_t beta_t` and `xi_t(u, v) ∝ alpha_{t-1}(u) A(u, v) e_t(v) beta_t(v)`,
/// summed into [`Counts`]. A front end with its own M-step (hmmlearn's priors, say) calls this.
///
/// # Complexity
/// `O(T d^2)` time and `O(T d + d m)` memory.
///
/// # Errors
/// [`HmmError`] for a symbol outside the model's alphabet or impossible evidence.
pub fn expected_counts(hmm: &Hmm, sequences: &[Vec<usize>]) -> Result<Counts, HmmError> {
    let d = hmm.n_states();
    let m = hmm.symbols().len();
    let a = hmm.transition();
    let mut counts = Counts {
        pi: vec![0.0; d],
        a: Matrix::zeros(d, d),
        b: Matrix::zeros(d, m),
        log_likelihood: 0.0,
    };
    let mut g = vec![0.0; d];
    let mut w = vec![0.0; d];
    let mut xi = vec![0.0; d * d];
    for seq in sequences {
        let ev = Evidence::from_symbols(hmm, seq)?;
        let fb = forward_backward(hmm, &ev)?;
        counts.log_likelihood += fb.log_likelihood;
        for (t, &y) in seq.iter().enumerate() {
            // gamma_t ∝ alpha_t beta_t.
            let (al, be) = (fb.alpha.row(t), fb.beta.row(t));
            let mut z = 0.0;
            for ((gx, a), b) in g.iter_mut().zip(al).zip(be) {
                *gx = a * b;
                z += *gx;
            }
            if z > 0.0 {
                for (x, gx) in g.iter().enumerate() {
                    let p = gx / z;
                    counts.b.set(x, y, counts.b.get(x, y) + p);
                    if t == 0 {
                        counts.pi[x] += p;
                    }
                }
            }
            if t == 0 {
                continue;
            }
            // xi_t(u, v) ∝ alpha_{t-1}(u) A(u, v) e_t(v) beta_t(v).
            let prev = fb.alpha.row(t - 1);
            for v in 0..d {
                w[v] = ev.at(t, v) * be[v];
            }
            let mut z = 0.0;
            for u in 0..d {
                for v in 0..d {
                    let p = prev[u] * a.get(u, v) * w[v];
                    xi[u * d + v] = p;
                    z += p;
                }
            }
            if z > 0.0 {
                let acc = counts.a.as_mut_slice();
                for (s, p) in acc.iter_mut().zip(&xi) {
                    *s += p / z;
                }
            }
        }
    }
    Ok(counts)
}

/// M-step, with the pseudocount; a row without expected occupancy keeps its previous value.
fn reestimate(hmm: &Hmm, counts: &Counts, c: f64) -> Result<Hmm, HmmError> {
    let d = hmm.n_states();
    let mut pi = counts.pi.clone();
    smooth_or_keep(&mut pi, c, hmm.initial());
    let mut a = counts.a.clone();
    for u in 0..d {
        smooth_or_keep(a.row_mut(u), c, hmm.transition().row(u));
    }
    let mut b = counts.b.clone();
    if let Some(prev_b) = hmm.emission() {
        for x in 0..d {
            smooth_or_keep(b.row_mut(x), c, prev_b.row(x));
        }
    }
    Hmm::new(hmm.states().to_vec(), pi, a, Some((hmm.symbols().to_vec(), b)))
}

/// `row <- (row + c) / sum(row + c)`, or `previous` when that sum is not a positive normal
/// number (no expected occupancy).
fn smooth_or_keep(row: &mut [f64], c: f64, previous: &[f64]) {
    let total: f64 = row.iter().sum::<f64>() + c * row.len() as f64;
    if total >= f64::MIN_POSITIVE && total.is_finite() {
        row.iter_mut().for_each(|v| *v = (*v + c) / total);
    } else {
        row.copy_from_slice(previous);
    }
}

// ---------------------------------------------------------------------------------------------
// Model order
// ---------------------------------------------------------------------------------------------

/// Information criterion for [`select_n_states`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Criterion {
    /// Akaike's criterion `AIC = 2 p - 2 ln L` (Akaike 1974).
    Aic,
    /// Schwarz's Bayesian criterion `BIC = p ln N - 2 ln L` (Schwarz 1978).
    Bic,
}

/// One row of the score table of [`select_n_states`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelScore {
    /// Number of states `d`.
    pub n_states: usize,
    /// Maximised log-likelihood `ln L` (nats) of the best restart.
    pub log_likelihood: f64,
    /// Number of free parameters `p = (d-1) + d(d-1) + d(m-1)`.
    pub n_parameters: usize,
    /// `2 p - 2 ln L`.
    pub aic: f64,
    /// `p ln N - 2 ln L`, `N` the total number of observations.
    pub bic: f64,
}

impl ModelScore {
    /// The value of `criterion` for this row.
    pub fn value(&self, criterion: Criterion) -> f64 {
        match criterion {
            Criterion::Aic => self.aic,
            Criterion::Bic => self.bic,
        }
    }
}

/// The sizes of a Baum-Welch run for [`crate::limits::check_baum_welch`].
fn fit_size(
    params: &BaumWelchParams,
    states: RangeInclusive<usize>,
    sequences: &[Vec<usize>],
    symbols: usize,
) -> crate::limits::FitSize {
    crate::limits::FitSize {
        states: states.collect(),
        restarts: params.restarts,
        max_iter: params.max_iter,
        images: sequences.iter().map(Vec::len).sum(),
        symbols,
    }
}

/// Fits every number of states in `states` with [`baum_welch`] (using `params`, whose
/// `n_states` is ignored) and returns the fit with the smallest `criterion` (ties: fewer
/// states) together with the score table, one [`ModelScore`] per number of states in order.
/// The fits draw their starting points from `rng` one after the other, smallest `d` first.
///
/// `d = 1` may be included, as the null model "no Markov structure": its maximum-likelihood
/// fit is closed-form, the symbol frequencies `B(0, y) = (n_y + c) / (N + m c)`, with
/// `p = m - 1` and no restarts. An [`Hmm`] needs at least two states, so when `d = 1` wins the
/// returned fit holds the equivalent two-state model: `pi = (1, 0)`, `A = I` (state `"1"` is
/// never reached) and both rows of `B` equal to the frequencies; it has the same
/// log-likelihood. Check `scores` (or [`ModelScore::value`]) for the chosen `d`.
///
/// # Errors
/// * [`HmmError::InvalidParameter`] for an empty range or one that contains `0`, and the
///   errors of [`baum_welch`].
///
/// # Complexity
/// The sum of the [`baum_welch`] costs: `O(R I (T D^3 + D^2 m))` time for states up to `D`
/// (`sum_{d <= D} d^2 = O(D^3)`).
///
/// ```
/// use downlink_core::hmm::estimate::{select_n_states, BaumWelchParams, Criterion};
/// use approx::assert_abs_diff_eq;
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let symbols = vec!["a".to_string(), "b".to_string()];
/// // A strictly alternating sequence: perfectly explained by two states that swap.
/// let seq: Vec<usize> = (0..40).map(|t| t % 2).collect();
/// let (fit, scores) = select_n_states(
///     symbols, &[seq], 1..=2, Criterion::Bic, &BaumWelchParams::default(), &mut rng,
/// ).unwrap();
/// // One state: frequencies (1/2, 1/2), ln L = 40 ln(1/2), p = 1, BIC = ln 40 - 2 ln L.
/// assert_abs_diff_eq!(scores[0].log_likelihood, 40.0 * 0.5f64.ln(), epsilon = 1e-9);
/// assert_abs_diff_eq!(scores[0].bic, 40f64.ln() + 80.0 * 2f64.ln(), epsilon = 1e-9);
/// // Two states: p = 1 + 2 + 2 = 5; ln L close to 0, so BIC about 5 ln 40 = 18.4 < 59.1.
/// assert_eq!(scores[1].n_parameters, 5);
/// assert_abs_diff_eq!(scores[1].log_likelihood, 0.0, epsilon = 1e-9);
/// assert!(scores[1].bic < scores[0].bic);
/// assert_abs_diff_eq!(fit.log_likelihood, scores[1].log_likelihood, epsilon = 1e-12);
/// ```
pub fn select_n_states<R: Rng + ?Sized>(
    symbols: Vec<String>,
    sequences: &[Vec<usize>],
    states: RangeInclusive<usize>,
    criterion: Criterion,
    params: &BaumWelchParams,
    rng: &mut R,
) -> Result<(BaumWelchFit, Vec<ModelScore>), HmmError> {
    if states.is_empty() || *states.start() == 0 || *states.end() > super::MAX_SYMMETRIC_STATES {
        return Err(HmmError::InvalidParameter {
            name: "states",
            reason: format!(
                "the range of state counts must be non-empty, start at 1 or more and end at {} or \
                 less, got {}..={}",
                super::MAX_SYMMETRIC_STATES,
                states.start(),
                states.end()
            ),
        });
    }
    params.validate_except_states()?;
    let n_obs = check_sequences(&symbols, sequences)?;
    let m = symbols.len();
    crate::limits::check_baum_welch(&fit_size(params, states.clone(), sequences, m))?;
    let mut fits: Vec<BaumWelchFit> = Vec::new();
    let mut scores = Vec::new();
    for d in states {
        let fit = if d == 1 {
            one_state_fit(&symbols, sequences, params.pseudocount)?
        } else {
            let p = BaumWelchParams { n_states: d, ..*params };
            baum_welch(symbols.clone(), sequences, &p, rng)?
        };
        let n_parameters = (d - 1) + d * (d - 1) + d * (m - 1);
        let (p, ll) = (n_parameters as f64, fit.log_likelihood);
        scores.push(ModelScore {
            n_states: d,
            log_likelihood: ll,
            n_parameters,
            aic: 2.0 * p - 2.0 * ll,
            bic: p * (n_obs as f64).ln() - 2.0 * ll,
        });
        fits.push(fit);
    }
    let mut best = 0;
    for (i, s) in scores.iter().enumerate() {
        if s.value(criterion) < scores[best].value(criterion) {
            best = i;
        }
    }
    // The range is non-empty, so `fits` has an entry per score and `best` indexes one.
    let fit = fits.swap_remove(best);
    Ok((fit, scores))
}

/// The closed-form one-state fit, embedded in a two-state [`Hmm`] whose state 1 is unreachable.
fn one_state_fit(
    symbols: &[String],
    sequences: &[Vec<usize>],
    c: f64,
) -> Result<BaumWelchFit, HmmError> {
    let m = symbols.len();
    let mut n = vec![0.0; m];
    for &y in sequences.iter().flatten() {
        n[y] += 1.0;
    }
    let mut freq = n.clone();
    smooth_or_uniform(&mut freq, c);
    let log_likelihood: f64 =
        n.iter().zip(&freq).filter(|(k, _)| **k > 0.0).map(|(k, p)| k * p.ln()).sum();
    let names = vec!["0".to_string(), "1".to_string()];
    let mut eye = Matrix::zeros(2, 2);
    eye.set(0, 0, 1.0);
    eye.set(1, 1, 1.0);
    let mut b = Matrix::zeros(2, m);
    b.row_mut(0).copy_from_slice(&freq);
    b.row_mut(1).copy_from_slice(&freq);
    let hmm = Hmm::new(names, vec![1.0, 0.0], eye, Some((symbols.to_vec(), b)))?;
    Ok(BaumWelchFit {
        hmm,
        log_likelihood,
        iterations: 0,
        converged: true,
        trace: vec![log_likelihood],
        restart_log_likelihoods: vec![log_likelihood],
    })
}
