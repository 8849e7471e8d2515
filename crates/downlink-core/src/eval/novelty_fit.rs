//! The novelty half of the model-fit check: do today's images look as familiar to the
//! classifier as its training images did out of fold?
//!
//! A class the classifier was never trained on need not make the classifications less
//! predictable (sand read as soil, run after run, fits the model well); it does make the images
//! unlike the training images in the classifier's feature space. Each image has a novelty
//! percentile `u_t` in `[0, 100]` ([`NoveltyBasis::percentile`](crate::novelty::NoveltyBasis::percentile):
//! its residual against the training features' low-rank basis, ranked among the out-of-fold
//! residuals of the training images). The statistic of a run of images is
//!
//! ```text
//! N = (1/n) sum_t -ln(1 - min(u_t / 100, 0.999)),
//! ```
//!
//! the mean of the exponential scores of the percentiles (Fisher's combination of the
//! upper-tail p-values `1 - u_t/100`, capped so one image cannot decide alone): about 1 for
//! familiar images, larger the more of them are far out. Its null distribution is the envelope
//! of the training traverses' own out-of-fold percentiles, cut into replicates of the observed
//! length exactly as the likelihood envelope's are
//! ([`Envelope`](super::Envelope)), so that runs of similar images (the percentiles of
//! neighbouring frames are not independent) are in the null too. The p-value is the upper Monte
//! Carlo one, `(1 + #{b : N_b >= N}) / (1 + B)`, for the traverse and for each window.
//!
//! [`ModelFit::with_novelty`] joins it to the likelihood test: the traverse's (and each
//! window's) p-value becomes `min(1, 2 min(p_likelihood, p_novelty))`, a Bonferroni bound, so
//! the level stays at most `alpha` whatever the dependence between the two.
//!
//! # Complexity
//! `O(B T)` for `B` replicates of `T` images, `O(T + B T / w)` memory.

use super::model_fit::TraverseTest;
use super::model_fit::{
    block_bootstrap, z_score, FitCheckParams, FitComponent, FitDirection, ModelFit,
};
use super::EvalError;
use serde::{Deserialize, Serialize};

/// Percentiles above this share of 100 count as this (one image cannot decide the test alone).
const CAP: f64 = 0.999;

/// The result of [`novelty_fit`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoveltyFit {
    /// `N` of the whole traverse (about 1 for familiar images).
    pub statistic: f64,
    /// Its upper Monte Carlo p-value against the training envelope.
    pub p_value: f64,
    /// The p-value of each window (`[k w, (k + 1) w)`, the last one shorter), in order.
    pub p_values: Vec<f64>,
    /// `(N - mean) / sd` of the replicates' `N`.
    pub z_score: f64,
}

/// The mean exponential score `N` of `percentiles` (see the [module docs](self)); 0 for none.
///
/// ```
/// use downlink_core::eval::novelty_statistic;
/// // -ln(1 - 0.5) = 0.693..., -ln(1 - 0.999) = 6.907... (99.99 is capped at 99.9).
/// let n = novelty_statistic(&[50.0, 99.99]);
/// assert!((n - (0.5f64.ln().abs() + 0.001f64.ln().abs()) / 2.0).abs() < 1e-12);
/// ```
pub fn novelty_statistic(percentiles: &[f64]) -> f64 {
    if percentiles.is_empty() {
        return 0.0;
    }
    percentiles.iter().map(|&u| score(u)).sum::<f64>() / percentiles.len() as f64
}

fn score(u: f64) -> f64 {
    -(1.0 - (u / 100.0).clamp(0.0, CAP)).ln()
}

/// The novelty test of the images' `percentiles` (in traverse order) against `training`, the
/// out-of-fold percentiles of the classifier's training traverses, with the window, level,
/// replicates and seed of `params` (replicate `b` from ChaCha8 stream `b` of `params.seed`
/// plus one, apart from the likelihood envelope's streams).
///
/// # Errors
/// [`EvalError::InvalidParameter`] for invalid `params`; [`EvalError::Shape`] for no images, no
/// training traverse, an empty one, or a percentile outside `[0, 100]` (or NaN).
pub fn novelty_fit<S: AsRef<[f64]>>(
    percentiles: &[f64],
    training: &[S],
    params: &FitCheckParams,
) -> Result<NoveltyFit, EvalError> {
    params.validate()?;
    let shape = |what: &'static str, expected: &str, got: String| EvalError::Shape {
        what,
        expected: expected.into(),
        got,
    };
    if percentiles.is_empty() {
        return Err(shape("novelty percentiles", "at least one image", "none".into()));
    }
    if training.is_empty() || training.iter().any(|t| t.as_ref().is_empty()) {
        return Err(shape(
            "novelty envelope",
            "non-empty training traverses",
            "an empty one".into(),
        ));
    }
    let bad = |v: &f64| !(0.0..=100.0).contains(v);
    let all = training.iter().flat_map(|t| t.as_ref());
    if let Some(v) = percentiles.iter().chain(all).find(|v| bad(v)) {
        return Err(shape("novelty percentile", "a percentile in [0, 100]", v.to_string()));
    }
    let w = params.window;
    let stats = |u: &[f64]| -> (f64, Vec<f64>) {
        (novelty_statistic(u), u.chunks(w).map(novelty_statistic).collect())
    };
    let (observed, windows) = stats(percentiles);
    let seed = params.seed.wrapping_add(1);
    let replicates: Vec<(f64, Vec<f64>)> = (0..params.replicates)
        .map(|b| stats(&block_bootstrap(training, percentiles.len(), seed, b)))
        .collect();
    let upper = |x: f64, null: &mut dyn Iterator<Item = f64>| {
        let (mut above, mut n) = (0usize, 0usize);
        for v in null {
            n += 1;
            above += usize::from(v >= x);
        }
        (1 + above) as f64 / (1 + n) as f64
    };
    let p_value = upper(observed, &mut replicates.iter().map(|r| r.0));
    let p_values = (0..windows.len())
        .map(|k| upper(windows[k], &mut replicates.iter().map(|r| r.1[k])))
        .collect();
    let z_score = z_score(observed, replicates.iter().map(|r| r.0));
    Ok(NoveltyFit { statistic: observed, p_value, p_values, z_score })
}

impl ModelFit {
    /// The likelihood test joined with the novelty test `novelty` (of the same traverse and
    /// windows; see the [module docs](self)): the novelty component added, every p-value
    /// `min(1, 2 min(p_likelihood, p_novelty))`, the windows outside recomputed.
    ///
    /// # Errors
    /// [`EvalError::Shape`] for a novelty test of another number of windows.
    pub fn with_novelty(mut self, novelty: &NoveltyFit) -> Result<ModelFit, EvalError> {
        if novelty.p_values.len() != self.p_values.len() {
            return Err(EvalError::Shape {
                what: "novelty windows",
                expected: format!("{} windows", self.p_values.len()),
                got: novelty.p_values.len().to_string(),
            });
        }
        let join = |a: f64, b: f64| (2.0 * a.min(b)).min(1.0);
        self.p_value = join(self.p_value, novelty.p_value);
        for (p, q) in self.p_values.iter_mut().zip(&novelty.p_values) {
            *p = join(*p, *q);
        }
        self.outside =
            (0..self.p_values.len()).filter(|&k| self.p_values[k] < self.alpha).collect();
        self.any_outside = !self.outside.is_empty();
        self.traverse_test = TraverseTest::MinPAndNovelty;
        self.components.push(FitComponent {
            direction: FitDirection::Novelty,
            statistic: novelty.statistic,
            p_value: novelty.p_value,
            z_score: novelty.z_score,
        });
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bootstrap_fit;
    use crate::hmm::{sample, Hmm};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Training traverses of uniform percentiles in runs of 5 equal values (neighbouring frames
    /// look alike).
    fn runs(n: usize, len: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| {
                let mut v = Vec::new();
                while v.len() < len {
                    let u: f64 = rng.gen_range(0.0..100.0);
                    v.extend(std::iter::repeat_n(u, 5));
                }
                v.truncate(len);
                v
            })
            .collect()
    }

    /// Traverses like the training ones keep the level (the runs are in the null); traverses
    /// where a fifth of the images are far out are found; the join with the likelihood test is
    /// the Bonferroni bound.
    #[test]
    fn keeps_its_level_and_finds_unfamiliar_images() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let training = runs(40, 60, &mut rng);
        let params = FitCheckParams { replicates: 199, window: 20, ..FitCheckParams::default() };
        let mut rate = |shift: bool, n: usize| {
            (0..n)
                .filter(|&i| {
                    let mut obs = runs(1, 100, &mut rng).remove(0);
                    if shift {
                        for (t, u) in obs.iter_mut().enumerate() {
                            if t % 5 == 0 {
                                *u = 99.5;
                            }
                        }
                    }
                    let p = FitCheckParams { seed: i as u64, ..params.clone() };
                    novelty_fit(&obs, &training, &p).unwrap().p_value < 0.05
                })
                .count() as f64
                / n as f64
        };
        let null = rate(false, 200);
        assert!(null <= 0.05 * 1.5 + 0.03, "false alarms {null}");
        let found = rate(true, 50);
        assert!(found >= 0.9, "found {found}");
        // The join.
        let hmm = Hmm::symmetric(2, 0.9, 0.85).unwrap();
        let obs = sample(&hmm, 100, &mut rng).unwrap().symbols;
        let fit = bootstrap_fit(&hmm, &obs, &params).unwrap();
        let mut far = runs(1, 100, &mut rng).remove(0);
        far.iter_mut().for_each(|u| *u = 99.0);
        let nf = novelty_fit(&far, &training, &params).unwrap();
        assert_eq!(nf.p_values.len(), 5);
        let joined = fit.clone().with_novelty(&nf).unwrap();
        let bound = (2.0 * fit.p_value.min(nf.p_value)).min(1.0);
        assert!((joined.p_value - bound).abs() < 1e-15);
        assert!(joined.misfit() && joined.outside == vec![0, 1, 2, 3, 4]);
        assert_eq!(joined.strongest().unwrap().direction, FitDirection::Novelty);
        assert_eq!(joined.traverse_test, TraverseTest::MinPAndNovelty);
        // Bad input.
        assert!(novelty_fit(&[101.0], &training, &params).is_err());
        assert!(novelty_fit(&[f64::NAN], &training, &params).is_err());
        assert!(novelty_fit(&[], &training, &params).is_err());
        assert!(novelty_fit(&[5.0], &[vec![]], &params).is_err());
        let short = novelty_fit(&far[..30], &training, &params).unwrap();
        assert!(fit.with_novelty(&short).is_err());
    }
}
