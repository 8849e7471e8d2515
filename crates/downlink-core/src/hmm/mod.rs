//! Hidden Markov models over an ordered traverse.
//!
//! Notation (seed paper, Rabiner 1989): hidden labels `X_0..X_{T-1}` over `d` states, initial
//! distribution `pi(x) = P(X_0 = x)`, transition matrix `A(u, v) = P(X_t = v | X_{t-1} = u)`
//! (rows = from), and per-image evidence `e_t(x) = P(Y_t | X_t = x)`: a row of the emission matrix
//! `B(x, y) = P(Y = y | X = x)` for a discrete classification, or a soft likelihood vector.
//!
//! * [`Hmm`]: the model, validated once at construction.
//! * [`Evidence`]: per-image likelihoods, from symbols, soft likelihoods, and known labels.
//! * [`forward_backward`] / [`posterior`]: scaled forward-backward (log-likelihood, marginals);
//!   [`forward_scales`] and [`forward_log_likelihood`], the forward pass alone.
//! * [`posterior_chain`]: the posterior `P(X | C)` as an inhomogeneous Markov chain, the input of
//!   [`crate::select`].
//! * [`viterbi`]: the most probable label sequence.
//! * [`estimate`]: supervised counts, Baum-Welch, AIC/BIC.
//! * [`adapt`]: [`adapt_transitions`], MAP-EM re-estimation of `A` and `pi` on today's
//!   traverse with a Dirichlet prior centred on the training model; [`choose_prior_strength`]
//!   picks the prior's strength.
//! * [`mixing`]: a second source of per-image state probabilities (a map) mixed into the
//!   evidence with a trust weight, and the weight a traverse supports.
//!
//! # References
//! * L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
//!   recognition", Proc. IEEE 77(2), 1989.
//! * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (the seed paper).

pub mod adapt;
mod chain;
mod error;
pub mod estimate;
mod evidence;
mod forward_backward;
pub mod mixing;
mod model;
mod sample;
mod viterbi;

pub use adapt::{
    adapt_transitions, choose_prior_strength, expected_transition_counts, AdaptParams, AdaptedFit,
    StrengthChoice, StrengthScore, TransitionCounts, DEFAULT_STRENGTH_GRID, LOG_SCORE_FLOOR,
};
pub use chain::{posterior_chain, PosteriorChain};
pub use error::HmmError;
pub use evidence::Evidence;
pub use forward_backward::{
    forward_backward, forward_log_likelihood, forward_scales, posterior, ForwardBackward, Posterior,
};
pub use mixing::{
    fit_mixing_weight, mixed_factors, mixed_log_likelihood, MixingFit, MixingFitParams,
};
pub use model::{Hmm, MAX_SYMMETRIC_STATES};
pub use sample::{sample, Sample, MAX_SAMPLE_LENGTH};
pub use viterbi::{viterbi, ViterbiPath};

/// Tolerance on the row sums of stochastic matrices and on the sum of the initial distribution.
pub const STOCHASTIC_TOLERANCE: f64 = 1e-6;
