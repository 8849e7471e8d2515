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
//! its scale factor (Rabiner 1989). Their mean over the traverse, `L = (1/T) sum_t l_t`
//! ([`ModelFit::statistic`]), is low when the labels change more often than the transitions
//! expect or the classifications agree with each other less than the emissions expect; the mean
//! over each window of `w` consecutive images (`[k w, (k + 1) w)`, the last one shorter) shows
//! where.
//!
//! # The traverse-level test
//! `L` reacts to any misfit, but weakly to a moderate one. The traverse-level test adds two
//! components aimed at the two misfits that matter most to the posterior, each the
//! log-likelihood ratio per image of the traverse `Y` under an alternative model against the
//! model `(pi, A, B)`:
//!
//! ```text
//! S_1(Y) = -L                                                       (any misfit)
//! S_2(Y) = (1/T) [ln P(Y | pi, A_2, B) - ln P(Y | pi, A, B)]        (more switching)
//! S_3(Y) = (1/T) [ln P(Y | pi, A, B_lambda) - ln P(Y | pi, A, B)]   (a worse classifier)
//!
//! A_2(u, v) = f_u A(u, v) (v != u),  A_2(u, u) = 1 - f_u m_u,   m_u = sum_{v != u} A(u, v),
//!             f_u = min(2, (1 + m_u) / (2 m_u))
//! B_lambda  = (1 - lambda) B + lambda U,   U(x, y) = 1/m,   lambda = min(1/2, 0.12 / h),
//!             h = (1/d) sum_x max_y B(x, y) - 1/m
//! ```
//!
//! `A_2` switches twice as often as `A` (for rows that stay with probability `>= 2/3`; less
//! switchy rows move half-way to never staying); `B_lambda` mixes the emissions with the
//! uniform distribution over the `m` symbols so that their mean largest entry (the diagonal of
//! a symmetric model) drops by 0.12. Each component is larger the further the traverse departs
//! from the model in its direction ([`FitComponent`]); `S_3` is 0 for emissions that say
//! nothing (`h = 0`). Each costs one forward pass, `O(T d^2)`. The alternatives keep every
//! transition and emission the model allows possible, so the ratios are finite whenever the
//! traverse is possible under the model.
//!
//! # The Monte Carlo test
//! Without training traverses to compare with, the null distribution is drawn from the model
//! itself (the parametric bootstrap, [`bootstrap_fit`]): `B` traverses of the same length are
//! sampled from it ([`sample`](crate::hmm::sample())) and scored in the same way. Pool the
//! observed traverse (index 0) with the replicates (`1..B`): every component `k` gives every
//! member `i` the Monte Carlo p-value of its rank,
//!
//! ```text
//! p_k(i) = #{j in 0..B : S_k(j) >= S_k(i)} / (1 + B),
//! ```
//!
//! (`p_k(0)` is the component's own p-value, [`FitComponent::p_value`]), and the traverse-level
//! p-value ([`ModelFit::p_value`]) is that of the smallest of them, calibrated against the same
//! replicates (Tippett's combining function, the min-p of Westfall and Young):
//!
//! ```text
//! q(i) = min_k p_k(i),      p = #{i in 0..B : q(i) <= q(0)} / (1 + B).
//! ```
//!
//! When the world is the model the `1 + B` traverses are exchangeable, so `q(0)` is equally
//! likely to hold any rank among the `q(i)` and `P(p <= alpha) <= alpha` exactly, however the
//! components depend on each other: the exact level of a Monte Carlo test (Davison and Hinkley
//! 1997, section 4.2), with the multiplicity of the components paid for by the calibration
//! rather than by a Bonferroni bound. Each window is tested alone against the same window of
//! the replicates, by its mean predictive log-likelihood: `(1 + #{b : L_b <= L}) / (1 + B)`.
//!
//! The replicates may come from elsewhere ([`monte_carlo_fit`] takes them from a function);
//! the level holds whenever they and the observed traverse are exchangeable under the null
//! hypothesis. The bootstrap's replicate `b` draws from its own ChaCha8 stream (`seed`, stream
//! `b`), so the answer depends on the seed only, not on the number of threads.
//!
//! What it detects (`bench/model_fit_power.txt`: `B = 999`, `alpha = 0.05`, `T = 200`, the
//! rate of `p < alpha` averaged over symmetric models of 2 to 4 states, stay 0.9 and 0.95,
//! accuracy 0.8 and 0.9, 100 traverses each): false alarms 0.05 when the world is the model;
//! 0.99 when it switches four times as often (off-diagonal mass times 4) and 1.00 when the
//! classifier is 20 points less accurate (the emission diagonal 0.2 lower, the errors spread
//! evenly); 0.69 when it switches twice as often (0.57 for `L` alone) and 0.87 when the
//! classifier is 10 points less accurate. Shorter traverses say less: at `T = 50` the same
//! rates are 0.77, 0.82, 0.27 and 0.40.
//!
//! # The novelty half
//! Where the images' novelty percentiles and the training traverses' out-of-fold ones are
//! known, [`ModelFit::with_novelty`] joins a second test of whether the images look as
//! familiar as the training images did ([`novelty_fit`](super::novelty_fit)): a class the
//! classifier never saw can keep the classifications predictable and still show there.
//!
//! # Complexity
//! `O(T d^2)` for the statistics of one traverse ([`FIT_PASSES`] forward passes),
//! `O(B T (d^2 + m) + B log B)` for the test (`m` symbols), parallel over replicates, with
//! `P B T d^2` capped at [`MAX_FIT_WORK`]; `O(T d + B T / w)` memory.
//!
//! # References
//! * L. R. Rabiner, "A tutorial on hidden Markov models and selected applications in speech
//!   recognition", Proc. IEEE 77(2), 1989.
//! * A. C. Davison, D. V. Hinkley, "Bootstrap methods and their application", Cambridge
//!   University Press, 1997 (section 4.2, Monte Carlo tests).
//! * P. H. Westfall, S. S. Young, "Resampling-based multiple testing", Wiley, 1993 (min-p).
//! * F. Pesarin, "Multivariate permutation tests", Wiley, 2001 (the nonparametric combination
//!   of dependent tests on the same resamples; Tippett's combining function).

use super::EvalError;
use crate::hmm::{forward_log_likelihood, forward_scales, sample, Evidence, Hmm, HmmError};
use crate::Matrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of the model-fit check, validated by [`FitCheckParams::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitCheckParams {
    /// Images per window, `w >= 1` (default 20).
    pub window: usize,
    /// Level of the test, in `(0, 1)` (default 0.05).
    pub alpha: f64,
    /// Monte Carlo replicates `B`, 19 to 100,000 (default 999; fewer for long traverses:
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

/// The work of the Monte Carlo test is capped at this many multiply-adds, `P B T d^2` for the
/// [`FIT_PASSES`] forward passes of every replicate: a long traverse gets fewer replicates
/// (never fewer than 19, the fewest that can reach `p < 0.05`), so that the check stays a
/// fraction of a second beside the posterior it accompanies.
pub const MAX_FIT_WORK: f64 = 2e8;

/// Forward passes per scored traverse: the model and the two alternatives of the
/// [module docs](self), one per component of the traverse-level test.
pub const FIT_PASSES: usize = 3;

impl FitCheckParams {
    /// The replicates used for a traverse of `len` images and `d` states: `replicates`, or fewer
    /// when `P B T d^2` ([`FIT_PASSES`] forward passes per replicate) would exceed
    /// [`MAX_FIT_WORK`] (at least 19).
    ///
    /// ```
    /// use downlink_core::eval::FitCheckParams;
    /// let p = FitCheckParams::default();
    /// assert_eq!(p.replicates_for(200, 3), 999);
    /// assert_eq!(p.replicates_for(100_000, 3), 74);
    /// assert_eq!(p.replicates_for(1_000_000, 3), 19);
    /// ```
    pub fn replicates_for(&self, len: usize, d: usize) -> usize {
        let per = (len as f64) * (d * d) as f64 * FIT_PASSES as f64;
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitMethod {
    /// Traverses sampled from the model ([module docs](self)).
    Bootstrap,
    /// Traverses cut from the out-of-fold classifications of the training traverses
    /// ([`Envelope`], [`envelope_fit`]).
    Envelope,
}

impl FitMethod {
    /// The name of the method, as in JSON.
    pub fn name(self) -> &'static str {
        match self {
            FitMethod::Bootstrap => "bootstrap",
            FitMethod::Envelope => "envelope",
        }
    }
}

/// How the traverse-level p-value combines its components.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TraverseTest {
    /// The smallest component p-value, calibrated against the same replicates
    /// ([module docs](self)).
    MinP,
    /// The smaller of the likelihood test's min-p and the novelty test's p-value, times 2
    /// (Bonferroni; [`ModelFit::with_novelty`]).
    MinPAndNovelty,
}

/// A direction of misfit that one component of the traverse-level test looks in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitDirection {
    /// The classifications are less predictable than the model says (any misfit): the mean
    /// predictive log-likelihood is low.
    Predictive,
    /// The labels change more often than the transitions expect.
    MoreSwitching,
    /// The classifier is less accurate than the emissions say.
    WorseClassifier,
    /// The images look less like the classifier's training images than those did out of fold
    /// (their novelty percentiles are high): terrain the classifier was not trained on. Not one
    /// of [`FitDirection::ALL`]: added by [`ModelFit::with_novelty`].
    Novelty,
}

impl FitDirection {
    /// Every direction, in the order of [`ModelFit::components`].
    pub const ALL: [FitDirection; FIT_PASSES] =
        [FitDirection::Predictive, FitDirection::MoreSwitching, FitDirection::WorseClassifier];

    /// A few words for messages.
    pub fn describe(self) -> &'static str {
        match self {
            FitDirection::Predictive => "classifications less predictable than modelled",
            FitDirection::MoreSwitching => "labels changing more often than modelled",
            FitDirection::WorseClassifier => "classifier less accurate than modelled",
            FitDirection::Novelty => "images less like the training images than those were",
        }
    }
}

/// One component of the traverse-level test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitComponent {
    /// The direction of misfit it looks in.
    pub direction: FitDirection,
    /// Its statistic, nats per image, larger further from the model: `-L` for
    /// [`FitDirection::Predictive`], a log-likelihood ratio per image for the others.
    pub statistic: f64,
    /// Its own Monte Carlo p-value (before the combination).
    pub p_value: f64,
    /// How far the statistic lies beyond the replicates: its difference from their mean, in
    /// their standard deviations (0 when they do not vary).
    pub z_score: f64,
}

/// The outcome of a model-fit check (the `model_fit` object of the command line's `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelFit {
    /// How the null distribution was obtained.
    pub method: FitMethod,
    /// How the traverse-level p-value combines its components.
    pub traverse_test: TraverseTest,
    /// Images per window.
    pub window: usize,
    /// Level of the test.
    pub alpha: f64,
    /// The mean predictive log-likelihood of the traverse, `L`, nats per image.
    pub statistic: f64,
    /// The traverse-level p-value (the combined test): the one that decides the warning.
    pub p_value: f64,
    /// The components of the traverse-level test, in the order of [`FitDirection::ALL`].
    pub components: Vec<FitComponent>,
    /// One p-value per window (its mean predictive log-likelihood), in order.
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

    /// The component with the smallest p-value: the direction the traverse departs from the
    /// model in most clearly. Of equal p-values (all at the smallest possible, `1 / (1 + B)`, for
    /// a gross misfit) a directed component is preferred to [`FitDirection::Predictive`], then
    /// the larger z-score.
    pub fn strongest(&self) -> Option<&FitComponent> {
        let key =
            |c: &FitComponent| (c.p_value, c.direction == FitDirection::Predictive, -c.z_score);
        self.components.iter().min_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0).then(ka.1.cmp(&kb.1)).then(ka.2.total_cmp(&kb.2))
        })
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

/// Factor on the off-diagonal transition mass of the "more switching" alternative.
const MORE_SWITCHING: f64 = 2.0;
/// How far the "worse classifier" alternative lowers the emissions' mean largest probability.
const ACCURACY_DROP: f64 = 0.12;

/// The alternative models of the traverse-level test.
struct Alternatives {
    more: Hmm,
    worse: Option<Hmm>,
}

impl Alternatives {
    fn new(hmm: &Hmm) -> Result<Self, HmmError> {
        Ok(Self {
            more: with_switching(hmm, MORE_SWITCHING)?,
            worse: tempered(hmm, ACCURACY_DROP)?,
        })
    }
}

/// `hmm` with every row's off-diagonal transition mass `m_u` multiplied by `c >= 1` (the
/// diagonal takes the rest), but to at most `(1 + m_u) / 2`, so that staying stays possible.
fn with_switching(hmm: &Hmm, c: f64) -> Result<Hmm, HmmError> {
    let a = hmm.transition();
    let d = hmm.n_states();
    let mut out = a.clone();
    for u in 0..d {
        let off: f64 = (0..d).filter(|&v| v != u).map(|v| a.get(u, v)).sum();
        if off <= 0.0 {
            continue;
        }
        let target = (c * off).min(0.5 * (1.0 + off));
        let f = target / off;
        let row = out.row_mut(u);
        for (v, x) in row.iter_mut().enumerate() {
            if v != u {
                *x *= f;
            }
        }
        row[u] = (a.get(u, u) - (target - off)).max(0.0);
    }
    rebuild(hmm, out, hmm.emission().cloned())
}

/// `hmm` with its emissions tempered toward uninformative, `B' = (1 - lambda) B + lambda U`
/// (`U` uniform over the `m` symbols), `lambda = min(1/2, drop / h)` where
/// `h = (1/d) sum_x max_y B(x, y) - 1/m`, so that the mean largest emission probability falls by
/// `drop` (by `drop` on the diagonal of a symmetric model); none when `h = 0` (nothing to temper).
fn tempered(hmm: &Hmm, drop: f64) -> Result<Option<Hmm>, HmmError> {
    let Some(b) = hmm.emission() else { return Ok(None) };
    let (d, m) = (b.rows(), b.cols());
    let top: f64 = (0..d).map(|x| b.row(x).iter().fold(0.0f64, |a, &v| a.max(v))).sum::<f64>();
    let h = top / d as f64 - 1.0 / m as f64;
    if h <= 1e-9 {
        return Ok(None);
    }
    let lambda = (drop / h).min(0.5);
    let mut out = b.clone();
    for v in out.as_mut_slice() {
        *v = (1.0 - lambda) * *v + lambda / m as f64;
    }
    rebuild(hmm, hmm.transition().clone(), Some(out)).map(Some)
}

/// `hmm` with another transition and emission matrix.
fn rebuild(hmm: &Hmm, transition: Matrix, emission: Option<Matrix>) -> Result<Hmm, HmmError> {
    Hmm::new(
        hmm.states().to_vec(),
        hmm.initial().to_vec(),
        transition,
        emission.map(|b| (hmm.symbols().to_vec(), b)),
    )
}

/// What the test keeps of one traverse: its mean predictive log-likelihood, its window means
/// and the components (larger = further from the model, in the order of [`FitDirection::ALL`]).
struct Scores {
    mean: f64,
    windows: Vec<f64>,
    components: [f64; FIT_PASSES],
}

/// Scores a traverse of symbols: [`FIT_PASSES`] forward passes.
fn score(hmm: &Hmm, alt: &Alternatives, obs: &[usize], window: usize) -> Result<Scores, HmmError> {
    let ev = Evidence::from_symbols(hmm, obs)?;
    let l = predictive_log_likelihoods(hmm, &ev)?;
    let n = l.len() as f64;
    let ll: f64 = l.iter().sum();
    let mean = ll / n;
    let ratio = |other: f64| (other - ll) / n;
    let more = ratio(forward_log_likelihood(&alt.more, &ev)?);
    let worse = match &alt.worse {
        Some(w) => ratio(forward_log_likelihood(w, &Evidence::from_symbols(w, obs)?)?),
        None => 0.0,
    };
    let clean = |v: f64| if v.is_nan() { f64::NEG_INFINITY } else { v };
    Ok(Scores {
        mean,
        windows: window_means(&l, window),
        components: [-mean, more, worse].map(clean),
    })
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

/// `(x - mean) / sd` of the finite values of `null` (0 when they do not vary).
pub(super) fn z_score(x: f64, null: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = null.filter(|v| v.is_finite()).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (n - 1.0);
    let z = (x - mean) / var.sqrt();
    if z.is_finite() {
        z
    } else {
        0.0
    }
}

/// For every value of a pooled sample, how many of the values (itself included) are at least as
/// large: `r_i = #{j : v_j >= v_i}`. `O(n log n)`.
fn upper_counts(values: &[f64]) -> Vec<usize> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    values.iter().map(|&v| n - sorted.partition_point(|&s| s < v)).collect()
}

/// The min-p combination over a pooled sample whose element 0 is the observed traverse:
/// each component's counts `r_k(i)`, `q(i) = min_k r_k(i)`, and the combined p-value
/// `#{i : q(i) <= q(0)} / (B + 1)` (a count is a p-value times `B + 1`), with the components'
/// own p-values `r_k(0) / (B + 1)`.
fn min_p(pooled: &[[f64; FIT_PASSES]]) -> (f64, [f64; FIT_PASSES]) {
    let n = pooled.len();
    let counts: Vec<Vec<usize>> = (0..FIT_PASSES)
        .map(|k| upper_counts(&pooled.iter().map(|s| s[k]).collect::<Vec<_>>()))
        .collect();
    let q: Vec<usize> = (0..n).map(|i| counts.iter().map(|c| c[i]).min().unwrap_or(n)).collect();
    let combined = q.iter().filter(|&&qi| qi <= q[0]).count();
    let own = std::array::from_fn(|k| counts[k][0] as f64 / n as f64);
    (combined as f64 / n as f64, own)
}

/// The model-fit check of discrete classifications `obs` (symbol indices) against `hmm`, with the
/// null replicates drawn by `draw`: `draw(b)` returns replicate `b`'s symbols (as many as `obs`),
/// for `b` in `0..params.replicates_for(obs.len(), d)`. The [module docs](self) give the tests;
/// they have their exact level whenever the replicates and the observed traverse are
/// exchangeable under the null hypothesis. `draw` is called in parallel; for a result that
/// depends on the seed only, replicate `b` should depend on `b` (and the seed) only.
///
/// # Errors
/// [`EvalError::InvalidParameter`] for invalid `params`; [`EvalError::Shape`] for a replicate of
/// another length; `draw`'s errors; the model's and the evidence's errors (no emission matrix,
/// an unknown symbol, an empty traverse, a traverse the model deems impossible).
pub fn monte_carlo_fit(
    hmm: &Hmm,
    obs: &[usize],
    params: &FitCheckParams,
    method: FitMethod,
    draw: &(dyn Fn(usize) -> Result<Vec<usize>, EvalError> + Sync),
) -> Result<ModelFit, EvalError> {
    params.validate()?;
    let alt = Alternatives::new(hmm)?;
    let observed = score(hmm, &alt, obs, params.window)?;
    let replicates: Vec<Scores> = (0..params.replicates_for(obs.len(), hmm.n_states()))
        .into_par_iter()
        .map(|b| {
            let s = draw(b)?;
            if s.len() != obs.len() {
                return Err(EvalError::Shape {
                    what: "replicate",
                    expected: format!("{} symbols", obs.len()),
                    got: s.len().to_string(),
                });
            }
            Ok(score(hmm, &alt, &s, params.window)?)
        })
        .collect::<Result<_, EvalError>>()?;
    let pooled: Vec<[f64; FIT_PASSES]> =
        std::iter::once(&observed).chain(&replicates).map(|s| s.components).collect();
    let (p_value, own) = min_p(&pooled);
    let components = (0..FIT_PASSES)
        .map(|k| {
            let statistic = observed.components[k];
            let z_score = z_score(statistic, replicates.iter().map(|r| r.components[k]));
            FitComponent { direction: FitDirection::ALL[k], statistic, p_value: own[k], z_score }
        })
        .collect();
    let p_values: Vec<f64> = observed
        .windows
        .iter()
        .enumerate()
        .map(|(k, &w)| lower_p(w, replicates.iter().map(|r| r.windows[k])))
        .collect();
    let outside: Vec<usize> = (0..p_values.len()).filter(|&k| p_values[k] < params.alpha).collect();
    Ok(ModelFit {
        method,
        traverse_test: TraverseTest::MinP,
        window: params.window,
        alpha: params.alpha,
        statistic: observed.mean,
        p_value,
        components,
        any_outside: !outside.is_empty(),
        p_values,
        outside,
    })
}

/// The model-fit check of discrete classifications `obs` (symbol indices) against `hmm`, by the
/// parametric bootstrap of the [module docs](self): [`monte_carlo_fit`] with replicate `b`
/// sampled from the model ([`sample`](crate::hmm::sample())) on ChaCha8 stream `b` of
/// `params.seed`.
///
/// # Errors
/// As [`monte_carlo_fit`].
pub fn bootstrap_fit(
    hmm: &Hmm,
    obs: &[usize],
    params: &FitCheckParams,
) -> Result<ModelFit, EvalError> {
    let draw = |b: usize| -> Result<Vec<usize>, EvalError> {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        rng.set_stream(b as u64);
        Ok(sample(hmm, obs.len(), &mut rng)?.symbols)
    };
    monte_carlo_fit(hmm, obs, params, FitMethod::Bootstrap, &draw)
}

/// Share of uniform evidence mixed into each image of a window outside the envelope by
/// [`flatten_misfit`].
pub const FLATTEN_WEIGHT: f64 = 0.5;

/// Tempers the evidence of the windows of `fit` that lie outside the envelope toward
/// uninformative: every likelihood row `l` of those windows becomes
/// `(1 - FLATTEN_WEIGHT) l / max(l) + FLATTEN_WEIGHT`, so the classifier counts for half of what
/// it did where the model does not describe it (the seed paper observes that the optimum then
/// approaches periodic sampling). Returns the image ranges tempered. Known labels stay known;
/// the log-likelihood of the tempered evidence is no longer that of the classifications.
///
/// ```
/// use downlink_core::eval::{flatten_misfit, FitCheckParams, bootstrap_fit};
/// use downlink_core::hmm::{Evidence, Hmm};
/// let hmm = Hmm::symmetric(2, 0.95, 0.9).unwrap();
/// let obs: Vec<usize> = (0..60).map(|t| if t < 40 { t / 20 % 2 } else { t % 2 }).collect();
/// let p = FitCheckParams { window: 20, replicates: 199, ..FitCheckParams::default() };
/// let fit = bootstrap_fit(&hmm, &obs, &p).unwrap();
/// assert_eq!(fit.outside, vec![2]); // the last window alternates
/// let mut ev = Evidence::from_symbols(&hmm, &obs).unwrap();
/// assert_eq!(flatten_misfit(&mut ev, &fit).unwrap(), vec![40..60]);
/// assert!((ev.at(50, 0) - 1.0).abs() < 1e-12 && (ev.at(50, 1) - (0.5 / 9.0 + 0.5)).abs() < 1e-12);
/// ```
///
/// # Errors
/// [`EvalError::Shape`] when `fit`'s windows do not fit the evidence.
pub fn flatten_misfit(
    evidence: &mut Evidence,
    fit: &ModelFit,
) -> Result<Vec<std::ops::Range<usize>>, EvalError> {
    let n = evidence.len();
    let mut out = Vec::new();
    for &k in &fit.outside {
        let start = k * fit.window;
        if start >= n {
            return Err(EvalError::Shape {
                what: "model fit",
                expected: format!("windows within {n} images"),
                got: format!("window {k} of {}", fit.window),
            });
        }
        let range = start..(start + fit.window).min(n);
        for t in range.clone() {
            evidence.temper_row(t, FLATTEN_WEIGHT)?;
        }
        out.push(range);
    }
    Ok(out)
}

/// The envelope of the training data: the out-of-fold classifications of the training
/// traverses (what the cross-validated classifier said of images it had not seen), as symbol
/// indices, one sequence per traverse. Written into the model file by
/// `fit --from-classifier` (`[envelope]`).
///
/// Its null replicates ([`envelope_fit`]) are traverses of the observed length cut from these
/// sequences: from a uniformly chosen position of the concatenated training traverses, images
/// are taken in order to the end of that traverse, then again from a new uniformly chosen
/// position, until the length is reached. The replicates so carry the real terrain's runs and
/// the real classifier's errors, Markov or not, and the test asks whether today's traverse
/// looks like the training ones did to the model, not whether either is exactly Markov.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Envelope {
    traverses: Vec<Vec<usize>>,
}

impl Envelope {
    /// The envelope of `traverses` (symbol indices below `symbols`).
    ///
    /// # Errors
    /// [`EvalError::Shape`] for no traverse, an empty one, or a symbol index `>= symbols`.
    pub fn new(traverses: Vec<Vec<usize>>, symbols: usize) -> Result<Self, EvalError> {
        let bad =
            |expected: String, got: String| EvalError::Shape { what: "envelope", expected, got };
        if traverses.is_empty() {
            return Err(bad("at least one training traverse".into(), "none".into()));
        }
        for (i, t) in traverses.iter().enumerate() {
            if t.is_empty() {
                return Err(bad("images in every traverse".into(), format!("traverse {i} empty")));
            }
            if let Some(&x) = t.iter().find(|&&x| x >= symbols) {
                return Err(bad(
                    format!("symbol indices below {symbols}"),
                    format!("{x} in traverse {i}"),
                ));
            }
        }
        Ok(Self { traverses })
    }

    /// The training traverses' symbols.
    pub fn traverses(&self) -> &[Vec<usize>] {
        &self.traverses
    }

    /// Replicate `b` of length `len` (see the type's docs), from ChaCha8 stream `b` of `seed`.
    pub fn replicate(&self, len: usize, seed: u64, b: usize) -> Vec<usize> {
        block_bootstrap(&self.traverses, len, seed, b)
    }
}

/// A replicate of length `len` cut from `traverses` (none empty, at least one) as
/// [`Envelope`] describes, from ChaCha8 stream `b` of `seed`. `O(len + n)` for `n` traverses.
pub(crate) fn block_bootstrap<T: Copy, S: AsRef<[T]>>(
    traverses: &[S],
    len: usize,
    seed: u64,
    b: usize,
) -> Vec<T> {
    use rand::Rng;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(b as u64);
    let total: usize = traverses.iter().map(|t| t.as_ref().len()).sum();
    let mut out = Vec::with_capacity(len);
    while out.len() < len {
        let mut at = rng.gen_range(0..total);
        let t = traverses
            .iter()
            .map(AsRef::as_ref)
            .find(|t| {
                let inside = at < t.len();
                if !inside {
                    at -= t.len();
                }
                inside
            })
            .unwrap_or(traverses[0].as_ref());
        let take = (t.len() - at).min(len - out.len());
        out.extend_from_slice(&t[at..at + take]);
    }
    out
}

/// The model-fit check of `obs` against `hmm` with the training envelope as the null
/// ([`monte_carlo_fit`] with replicates from [`Envelope::replicate`]).
///
/// # Errors
/// As [`monte_carlo_fit`]; [`EvalError::Shape`] for an envelope with symbols the model does not
/// have.
pub fn envelope_fit(
    hmm: &Hmm,
    obs: &[usize],
    params: &FitCheckParams,
    envelope: &Envelope,
) -> Result<ModelFit, EvalError> {
    let m = hmm.emission().map_or(0, |e| e.cols());
    Envelope::new(envelope.traverses.clone(), m)?;
    let draw = |b: usize| Ok(envelope.replicate(obs.len(), params.seed, b));
    monte_carlo_fit(hmm, obs, params, FitMethod::Envelope, &draw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Matrix;

    /// Traverses drawn from the model make an envelope whose test keeps its level on fresh
    /// traverses of the model, and rejects a world that switches four times as often.
    #[test]
    fn the_envelope_of_training_traverses_keeps_its_level() {
        let hmm = model(3, 0.95, 0.85);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let training: Vec<Vec<usize>> =
            (0..60).map(|_| sample(&hmm, 80, &mut rng).unwrap().symbols).collect();
        let env = Envelope::new(training, 3).unwrap();
        let params = FitCheckParams { replicates: 199, ..FitCheckParams::default() };
        let mut rate = |world: &Hmm, n: usize| {
            (0..n)
                .filter(|&i| {
                    let s = sample(world, 200, &mut rng).unwrap();
                    let p = FitCheckParams { seed: 77 + i as u64, ..params.clone() };
                    envelope_fit(&hmm, &s.symbols, &p, &env).unwrap().misfit()
                })
                .count() as f64
                / n as f64
        };
        let null = rate(&hmm, 100);
        assert!(null <= 1.5 * 0.05 + 0.04, "false alarms {null}");
        let switching = rate(&model(3, 0.80, 0.85), 30);
        assert!(switching >= 0.9, "switching detected {switching}");
        let r = env.replicate(500, 3, 1);
        assert_eq!(r.len(), 500);
        assert_eq!(r, env.replicate(500, 3, 1));
        assert!(Envelope::new(vec![vec![0, 3]], 3).is_err());
        assert!(Envelope::new(vec![], 3).is_err());
    }

    /// A symmetric model with the given stay probability and accuracy.
    fn model(d: usize, stay: f64, accuracy: f64) -> Hmm {
        Hmm::symmetric(d, stay, accuracy).unwrap()
    }

    /// The rate at which the traverse-level test rejects, over `n` worlds drawn from `world`
    /// and checked against `believed`.
    fn rejection_rate(believed: &Hmm, world: &Hmm, t: usize, n: usize) -> f64 {
        rejection_rate_seeded(believed, world, t, n, 11)
    }

    /// [`rejection_rate`] with the worlds drawn from `seed`.
    fn rejection_rate_seeded(believed: &Hmm, world: &Hmm, t: usize, n: usize, seed: u64) -> f64 {
        let params = FitCheckParams { replicates: 199, ..FitCheckParams::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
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

    /// A world that switches twice as often as believed (stay 0.9 -> 0.8, 0.95 -> 0.9) is found
    /// more often than not: about 0.8 and 0.55 for these two models (80 worlds each; the
    /// binomial standard error of the mean is about 0.04).
    #[test]
    fn twice_the_switching_is_found_more_often_than_not() {
        let mut total = 0.0;
        for stay in [0.9, 0.95] {
            let believed = model(3, stay, 0.85);
            let world = model(3, 1.0 - 2.0 * (1.0 - stay), 0.85);
            total += rejection_rate_seeded(&believed, &world, 200, 80, 101);
        }
        assert!(total / 2.0 >= 0.5, "twice the switching detected {}", total / 2.0);
    }

    /// The alternatives: twice the off-diagonal mass where it fits (capped half-way to never
    /// staying elsewhere), and emissions whose diagonal drops by the set amount.
    #[test]
    fn alternatives_move_the_model_as_documented() {
        let hmm = Hmm::new(
            vec!["a".into(), "b".into()],
            vec![0.5, 0.5],
            Matrix::from_rows(&[[0.9, 0.1], [0.4, 0.6]]).unwrap(),
            Some((vec!["a".into(), "b".into()], Matrix::symmetric_stochastic(2, 0.9))),
        )
        .unwrap();
        let alt = Alternatives::new(&hmm).unwrap();
        let a = alt.more.transition();
        assert!((a.get(0, 1) - 0.2).abs() < 1e-12 && (a.get(0, 0) - 0.8).abs() < 1e-12);
        assert!((a.get(1, 0) - 0.7).abs() < 1e-12 && (a.get(1, 1) - 0.3).abs() < 1e-12);
        let worse = alt.worse.as_ref().unwrap().emission().unwrap();
        assert!((worse.get(0, 0) - (0.9 - ACCURACY_DROP)).abs() < 1e-12);
        assert!((worse.get(1, 0) - (0.1 + ACCURACY_DROP)).abs() < 1e-12);
        // Uninformative emissions: nothing to temper.
        assert!(tempered(&model(3, 0.9, 1.0 / 3.0), ACCURACY_DROP).unwrap().is_none());
    }

    /// The min-p combination: an observed value beyond every replicate in one component has the
    /// smallest count there, and the combined p-value counts the pooled members whose smallest
    /// count is at least as small.
    #[test]
    fn min_p_counts_ranks_in_the_pooled_sample() {
        assert_eq!(upper_counts(&[1.0, 3.0, 2.0, 3.0]), vec![4, 2, 3, 2]);
        let pooled = [[5.0, 0.0, 0.0], [1.0, 4.0, 1.0], [2.0, 1.0, 2.0], [3.0, 2.0, 3.0]];
        let (p, own) = min_p(&pooled);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(own.iter().zip([0.25, 1.0, 1.0]).all(|(&a, b)| close(a, b)), "{own:?}");
        // Smallest counts: 1 (observed), 1 (member 1, second component), 2, 1 (third).
        assert!(close(p, 0.75), "{p}");
    }

    /// The components point at the misfit: a traverse that switches far more often than the
    /// model says is found by the switching component, one from a much worse classifier by the
    /// emission component, and [`monte_carlo_fit`] takes its replicates from any source.
    #[test]
    fn components_name_the_direction_and_replicates_come_from_draw() {
        let believed = model(3, 0.95, 0.9);
        let params = FitCheckParams { replicates: 99, ..FitCheckParams::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let switchy = sample(&model(3, 0.7, 0.9), 300, &mut rng).unwrap().symbols;
        let fit = bootstrap_fit(&believed, &switchy, &params).unwrap();
        assert!(fit.misfit());
        assert_eq!(fit.strongest().unwrap().direction, FitDirection::MoreSwitching, "{fit:?}");
        let noisy = sample(&model(3, 0.95, 0.6), 300, &mut rng).unwrap().symbols;
        let fit = bootstrap_fit(&believed, &noisy, &params).unwrap();
        assert!(fit.misfit());
        assert_eq!(fit.strongest().unwrap().direction, FitDirection::WorseClassifier, "{fit:?}");
        assert_eq!(fit.components.len(), FIT_PASSES);
        assert!((fit.components[0].statistic + fit.statistic).abs() < 1e-15);
        // The same replicates through monte_carlo_fit give the same answer.
        let draw = |b: usize| -> Result<Vec<usize>, EvalError> {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream(b as u64);
            Ok(sample(&believed, noisy.len(), &mut rng)?.symbols)
        };
        let again =
            monte_carlo_fit(&believed, &noisy, &params, FitMethod::Bootstrap, &draw).unwrap();
        assert_eq!(again, fit);
        // Replicates of another length are refused.
        let short = |_: usize| -> Result<Vec<usize>, EvalError> { Ok(vec![0; 10]) };
        let err = monte_carlo_fit(&believed, &noisy, &params, FitMethod::Bootstrap, &short);
        assert_eq!(err.unwrap_err().to_string(), "replicate: expected 300 symbols, got 10");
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
