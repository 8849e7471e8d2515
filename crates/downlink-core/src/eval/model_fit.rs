//! Does the model fit the traverse? The likelihood envelope of the seed paper's closing
//! remark ("if the traverse likelihood lies within the envelope of its training data, the agent
//! can be more confident that its targeted sampling is improving performance").
//!
//! # The statistic
//! The forward pass gives, for every image, the predictive log-likelihood
//!
//! ```text
//! l_t = ln P(Y_t | Y_0 .. Y_{t-1}) = ln c_t,
//! ```
//!
//! its scale factor (Rabiner 1989). Their mean over the traverse, `L = (1/T) sum_t l_t`, is low
//! when the labels change more often than the transitions expect or the classifications agree
//! with each other less than the emissions expect; the mean over each window of `w` consecutive
//! images (`[k w, (k + 1) w)`, the last one shorter) shows where.
//!
//! # The parametric bootstrap
//! Without training traverses to compare with, the null distribution of the statistic is drawn
//! from the model itself: `B` traverses of the same length are sampled from it
//! ([`sample`](crate::hmm::sample())), each scored in the same way, and the one-sided p-value of
//! an observed value `L` is
//!
//! ```text
//! p = (1 + #{b : L_b <= L}) / (1 + B),
//! ```
//!
//! the exact level of a Monte Carlo test (Davison and Hinkley, "Bootstrap methods and their
//! application", 1997, section 4.2): when the world is the model, `P(p <= alpha) <= alpha`. Each
//! window is tested against the same window of the replicates. Replicate `b` draws from its own
//! ChaCha8 stream (`seed`, stream `b`), so the answer depends on the seed only, not on the
//! number of threads.
//!
//! # Complexity
//! `O(T d^2)` for the statistic, `O(B T (d^2 + m))` for the bootstrap (`m` symbols), parallel
//! over replicates, with `B T d^2` capped at [`MAX_FIT_WORK`]; `O(T d + B T / w)` memory.

use super::EvalError;
use crate::hmm::{forward_scales, sample, Evidence, Hmm, HmmError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Parameters of the model-fit check, validated by [`FitCheckParams::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitCheckParams {
    /// Images per window, `w >= 1` (default 20).
    pub window: usize,
    /// Level of the test, in `(0, 1)` (default 0.05).
    pub alpha: f64,
    /// Bootstrap replicates `B`, 19 to 100,000 (default 999; fewer for long traverses:
    /// [`FitCheckParams::replicates_for`]).
    pub replicates: usize,
    /// Seed of the replicates (default 0).
    pub seed: u64,
}

impl Default for FitCheckParams {
    fn default() -> Self {
        Self { window: 20, alpha: 0.05, replicates: 999, seed: 0 }
    }
}

/// The work of the bootstrap is capped at this many multiply-adds, `B T d^2`: a long traverse
/// gets fewer replicates (never fewer than 19, the fewest that can reach `p < 0.05`), so that the
/// check stays a fraction of a second beside the posterior it accompanies.
pub const MAX_FIT_WORK: f64 = 2e8;

impl FitCheckParams {
    /// The replicates used for a traverse of `len` images and `d` states: `replicates`, or fewer
    /// when `B T d^2` would exceed [`MAX_FIT_WORK`] (at least 19).
    ///
    /// ```
    /// use downlink_core::eval::FitCheckParams;
    /// let p = FitCheckParams::default();
    /// assert_eq!(p.replicates_for(200, 3), 999);
    /// assert_eq!(p.replicates_for(1_000_000, 3), 22);
    /// assert_eq!(p.replicates_for(100_000_000, 3), 19);
    /// ```
    pub fn replicates_for(&self, len: usize, d: usize) -> usize {
        let per = (len as f64) * (d * d) as f64;
        let affordable = (MAX_FIT_WORK / per.max(1.0)).floor() as usize;
        self.replicates.min(affordable.max(19))
    }

    /// Checks every field; errors name the command-line flag.
    ///
    /// ```
    /// use downlink_core::eval::FitCheckParams;
    /// let p = FitCheckParams { alpha: f64::NAN, ..FitCheckParams::default() };
    /// assert_eq!(p.validate().unwrap_err().to_string(), "--fit-alpha: expected a level in (0, 1), got NaN");
    /// ```
    pub fn validate(&self) -> Result<(), EvalError> {
        let bad = |name: &'static str, reason: String| EvalError::InvalidParameter { name, reason };
        if self.window == 0 {
            return Err(bad("--fit-window", "expected at least 1 image".into()));
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return Err(bad(
                "--fit-alpha",
                format!("expected a level in (0, 1), got {}", self.alpha),
            ));
        }
        if !(19..=100_000).contains(&self.replicates) {
            return Err(bad(
                "--fit-replicates",
                format!("expected 19 to 100000 replicates, got {}", self.replicates),
            ));
        }
        Ok(())
    }
}

/// How the null distribution was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FitMethod {
    /// Traverses sampled from the model ([module docs](self)).
    Bootstrap,
}

/// The outcome of a model-fit check (the `model_fit` object of the command line's `--json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelFit {
    /// How the null distribution was obtained.
    pub method: FitMethod,
    /// Images per window.
    pub window: usize,
    /// Level of the test.
    pub alpha: f64,
    /// The mean predictive log-likelihood of the traverse, nats per image.
    pub statistic: f64,
    /// The p-value of the traverse's mean: the test that decides the warning.
    pub p_value: f64,
    /// One p-value per window, in order.
    pub p_values: Vec<f64>,
    /// The windows whose p-value is below `alpha`.
    pub outside: Vec<usize>,
    /// Whether any window is outside.
    pub any_outside: bool,
}

impl ModelFit {
    /// Whether the traverse as a whole lies outside the envelope (`p_value < alpha`).
    pub fn misfit(&self) -> bool {
        self.p_value < self.alpha
    }
}

/// The predictive log-likelihood `ln P(Y_t | Y_0 .. Y_{t-1})` of every image, in nats (its sum
/// is the log-likelihood of the traverse).
///
/// ```
/// use downlink_core::eval::predictive_log_likelihoods;
/// use downlink_core::hmm::{Evidence, Hmm};
/// // Uniform start, classifier right 90%: the first image is 0.5 likely whatever it shows.
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[1, 1]).unwrap();
/// let l = predictive_log_likelihoods(&hmm, &ev).unwrap();
/// assert!((l[0] - 0.5f64.ln()).abs() < 1e-12);
/// // After a 1 the state is 1 with 0.9, stays with 0.9: P(Y = 1) = 0.82 * 0.9 + 0.18 * 0.1.
/// assert!((l[1] - (0.82f64 * 0.9 + 0.18 * 0.1).ln()).abs() < 1e-12);
/// ```
///
/// # Errors
/// Those of the forward pass ([`forward_scales`]).
pub fn predictive_log_likelihoods(hmm: &Hmm, ev: &Evidence) -> Result<Vec<f64>, HmmError> {
    let mut l: Vec<f64> = forward_scales(hmm, ev)?.iter().map(|c| c.ln()).collect();
    for &(t, steps) in ev.rescaled_rows() {
        l[t] -= f64::from(steps) * Evidence::RESCALE_LN;
    }
    Ok(l)
}

/// The mean of `values` over each window `[k w, (k + 1) w)` (the last one shorter), in order.
pub fn window_means(values: &[f64], window: usize) -> Vec<f64> {
    values.chunks(window.max(1)).map(|c| c.iter().sum::<f64>() / c.len() as f64).collect()
}

/// The traverse mean and the window means of the predictive log-likelihoods.
fn statistics(hmm: &Hmm, obs: &[usize], window: usize) -> Result<(f64, Vec<f64>), HmmError> {
    let l = predictive_log_likelihoods(hmm, &Evidence::from_symbols(hmm, obs)?)?;
    Ok((l.iter().sum::<f64>() / l.len() as f64, window_means(&l, window)))
}

/// `(1 + #{null <= x}) / (1 + B)`.
fn lower_p(x: f64, null: impl Iterator<Item = f64>) -> f64 {
    let (mut below, mut n) = (0usize, 0usize);
    for v in null {
        n += 1;
        below += usize::from(v <= x);
    }
    (1 + below) as f64 / (1 + n) as f64
}

/// The model-fit check of discrete classifications `obs` (symbol indices) against `hmm`, by the
/// parametric bootstrap of the [module docs](self).
///
/// # Errors
/// [`EvalError::InvalidParameter`] for invalid `params`; the model's and the evidence's errors
/// (no emission matrix, an unknown symbol, an empty traverse).
pub fn bootstrap_fit(
    hmm: &Hmm,
    obs: &[usize],
    params: &FitCheckParams,
) -> Result<ModelFit, EvalError> {
    params.validate()?;
    let (statistic, windows) = statistics(hmm, obs, params.window)?;
    let replicates: Vec<(f64, Vec<f64>)> = (0..params.replicates_for(obs.len(), hmm.n_states()))
        .into_par_iter()
        .map(|b| {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream(b as u64);
            let s = sample(hmm, obs.len(), &mut rng)?;
            statistics(hmm, &s.symbols, params.window)
        })
        .collect::<Result<_, HmmError>>()?;
    let p_value = lower_p(statistic, replicates.iter().map(|r| r.0));
    let p_values: Vec<f64> = windows
        .iter()
        .enumerate()
        .map(|(k, &w)| lower_p(w, replicates.iter().map(|r| r.1[k])))
        .collect();
    let outside: Vec<usize> = (0..p_values.len()).filter(|&k| p_values[k] < params.alpha).collect();
    Ok(ModelFit {
        method: FitMethod::Bootstrap,
        window: params.window,
        alpha: params.alpha,
        statistic,
        p_value,
        any_outside: !outside.is_empty(),
        p_values,
        outside,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Matrix;

    /// A symmetric model with the given stay probability and accuracy.
    fn model(d: usize, stay: f64, accuracy: f64) -> Hmm {
        Hmm::symmetric(d, stay, accuracy).unwrap()
    }

    /// The rate at which the traverse-level test rejects, over `n` worlds drawn from `world`
    /// and checked against `believed`.
    fn rejection_rate(believed: &Hmm, world: &Hmm, t: usize, n: usize) -> f64 {
        let params = FitCheckParams { replicates: 199, ..FitCheckParams::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let rejected = (0..n)
            .filter(|&i| {
                let s = sample(world, t, &mut rng).unwrap();
                let p = FitCheckParams { seed: 1000 + i as u64, ..params.clone() };
                bootstrap_fit(believed, &s.symbols, &p).unwrap().misfit()
            })
            .count();
        rejected as f64 / n as f64
    }

    /// When the world is the model, the test rejects at about its level (200 worlds: the
    /// binomial standard error at 0.05 is 0.015); when the world switches four times as often,
    /// or the classifier is 20 points worse than the model says, it rejects nearly always.
    #[test]
    fn level_and_power_at_t_200() {
        let believed = model(3, 0.95, 0.85);
        let null = rejection_rate(&believed, &believed, 200, 200);
        assert!(null <= 1.5 * 0.05 + 0.02, "false alarms {null}");
        let switching = model(3, 0.80, 0.85);
        let s = rejection_rate(&believed, &switching, 200, 60);
        assert!(s >= 0.9, "switching detected {s}");
        let worse = model(3, 0.95, 0.65);
        let w = rejection_rate(&believed, &worse, 200, 60);
        assert!(w >= 0.9, "worse classifier detected {w}");
    }

    #[test]
    fn predictive_terms_sum_to_the_log_likelihood_even_for_tiny_rows() {
        let hmm = model(2, 0.9, 0.8);
        let lik = Matrix::from_rows(&[[5e-324, 1e-323], [0.3, 0.6], [1e-300, 2e-300]]).unwrap();
        let ev = Evidence::from_likelihoods(&hmm, lik).unwrap();
        let l = predictive_log_likelihoods(&hmm, &ev).unwrap();
        // The forward pass carries the rescaling back into its log-likelihood.
        let total = crate::hmm::forward_backward(&hmm, &ev).unwrap().log_likelihood;
        let sum: f64 = l.iter().sum();
        assert!((sum - total).abs() < 1e-9 * total.abs(), "{sum} vs {total}");
        assert!(l[0] < -700.0);
    }

    #[test]
    fn windows_and_determinism() {
        assert_eq!(window_means(&[1.0, 3.0, 5.0, 7.0, 9.0], 2), vec![2.0, 6.0, 9.0]);
        let hmm = model(2, 0.9, 0.9);
        let obs: Vec<usize> = (0..45).map(|t| usize::from(t % 7 == 0)).collect();
        let p = FitCheckParams { window: 10, replicates: 99, ..FitCheckParams::default() };
        let a = bootstrap_fit(&hmm, &obs, &p).unwrap();
        assert_eq!(a.p_values.len(), 5);
        let b = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| bootstrap_fit(&hmm, &obs, &p).unwrap());
        assert_eq!(a, b);
        assert!(a.p_values.iter().all(|&v| v > 0.0 && v <= 1.0));
        assert_eq!(a.any_outside, !a.outside.is_empty());
    }
}
