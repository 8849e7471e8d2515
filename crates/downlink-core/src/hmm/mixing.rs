//! A second, independent source of per-image unit probabilities (such as a geologists' map and
//! the rover's localisation) folded into the evidence with a trust weight, and the weight a
//! traverse supports.
//!
//! Given `p_t(x)`, the probability of state `x` at image `t` from that source (each row sums to
//! 1), and a trust `W` in `[0, 1]`, the evidence becomes
//!
//! ```text
//! e_t(x) <- e_t(x) m_t(x),     m_t(x) = W p_t(x) + (1 - W) / d.
//! ```
//!
//! `W = 0` ignores the source; `W = 1` believes it as far as `p_t` allows (so never more than the
//! localisation allows). Every `m_t` sums to 1 over the states whatever `W`, so the marginal
//! likelihood `L(W) = ln sum_X P(X) prod_t e_t(X_t) m_t(X_t)` compares weights on one scale: a
//! source that contradicts the classifications and the chain's persistence lowers it. The
//! weight a traverse supports is its maximiser, found on a grid of `[0, 1]` and refined by
//! golden-section search around the best grid point ([`fit_mixing_weight`]).
//!
//! # Complexity
//! `O(T d)` for the factors; `O(G T d^2)` for the fit with `G` likelihood evaluations (21 grid
//! points plus 20 refinement steps by default).

use super::{posterior, Evidence, Hmm, HmmError};
use crate::Matrix;

/// `m_t(x) = W p_t(x) + (1 - W) / d` for every image and state.
///
/// # Errors
/// [`HmmError::InvalidParameter`] unless `0 <= W <= 1`; [`HmmError::BadLikelihood`] for a
/// row of `p` with a negative or non-finite entry or a sum other than 1 (within 1e-6).
///
/// ```
/// use downlink_core::hmm::mixed_factors;
/// use downlink_core::Matrix;
/// let p = Matrix::from_rows(&[[1.0, 0.0], [0.3, 0.7]]).unwrap();
/// let m = mixed_factors(&p, 0.5).unwrap();
/// assert_eq!(m.row(0), &[0.75, 0.25]);
/// assert_eq!(m.row(1), &[0.4, 0.6]);
/// ```
pub fn mixed_factors(p: &Matrix, w: f64) -> Result<Matrix, HmmError> {
    if !(0.0..=1.0).contains(&w) {
        return Err(HmmError::InvalidParameter {
            name: "map trust",
            reason: format!("expected a weight in [0, 1], got {w}"),
        });
    }
    let d = p.cols();
    let mut m = p.clone();
    for t in 0..p.rows() {
        let row = p.row(t);
        let sum: f64 = row.iter().sum();
        if row.iter().any(|v| !v.is_finite() || *v < 0.0) || (sum - 1.0).abs() > 1e-6 {
            return Err(HmmError::BadLikelihood { t });
        }
        for x in 0..d {
            m.set(t, x, w * row[x] + (1.0 - w) / d as f64);
        }
    }
    Ok(m)
}

/// `L(W) = ln P(Y, source | W)` (nats): the log-likelihood of `evidence` with the factors of
/// [`mixed_factors`] multiplied in; `-inf` when they rule the evidence out.
///
/// # Errors
/// As [`mixed_factors`] and [`Evidence::multiply_rows`] for malformed inputs; a model error of
/// the evidence alone.
pub fn mixed_log_likelihood(
    hmm: &Hmm,
    evidence: &Evidence,
    p: &Matrix,
    w: f64,
) -> Result<f64, HmmError> {
    let mut ev = evidence.clone();
    match ev.multiply_rows(&mixed_factors(p, w)?) {
        Ok(()) => {}
        Err(HmmError::BadLikelihood { .. }) if w > 0.0 => return Ok(f64::NEG_INFINITY),
        Err(e) => return Err(e),
    }
    match posterior(hmm, &ev) {
        Ok(post) => Ok(post.log_likelihood),
        Err(HmmError::ImpossibleEvidence { .. }) if w > 0.0 => Ok(f64::NEG_INFINITY),
        Err(e) => Err(e),
    }
}

/// Parameters of [`fit_mixing_weight`].
#[derive(Debug, Clone, PartialEq)]
pub struct MixingFitParams {
    /// Evenly spaced grid points on `[0, 1]`, ends included (default 21: steps of 0.05).
    pub grid: usize,
    /// Golden-section steps around the best grid point (default 20: the bracket of one grid
    /// step shrinks by 0.618^20, to about 1e-5).
    pub refine_steps: usize,
}

impl Default for MixingFitParams {
    fn default() -> Self {
        Self { grid: 21, refine_steps: 20 }
    }
}

impl MixingFitParams {
    /// Checks `grid >= 2`.
    pub fn validate(&self) -> Result<(), HmmError> {
        if self.grid < 2 {
            return Err(HmmError::InvalidParameter {
                name: "grid",
                reason: format!("expected at least 2 points, got {}", self.grid),
            });
        }
        Ok(())
    }
}

/// The weight a traverse supports and the likelihoods seen on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct MixingFit {
    /// The maximiser of `L(W)` found.
    pub weight: f64,
    /// `L(weight)` (nats).
    pub log_likelihood: f64,
    /// `(W, L(W))` at every grid point, in order.
    pub grid: Vec<(f64, f64)>,
}

/// The trust weight `W` in `[0, 1]` that maximises `L(W)` ([`mixed_log_likelihood`]): the best
/// of an even grid, then golden-section search between its neighbours. Ties go to the smaller
/// weight (the source is trusted no more than the traverse supports).
///
/// # Errors
/// As [`mixed_log_likelihood`]; [`HmmError::InvalidParameter`] for bad parameters.
///
/// ```
/// use downlink_core::hmm::{fit_mixing_weight, Evidence, Hmm, MixingFitParams};
/// use downlink_core::Matrix;
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let obs: Vec<usize> = (0..40).map(|t| usize::from(t >= 20)).collect();
/// let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
/// // A source that agrees with the classifications is trusted; one that contradicts them is not.
/// let agree = Matrix::from_vec(40, 2, obs.iter().flat_map(|&y| if y == 0 { [0.9, 0.1] } else { [0.1, 0.9] }).collect()).unwrap();
/// let contradict = Matrix::from_vec(40, 2, obs.iter().flat_map(|&y| if y == 0 { [0.1, 0.9] } else { [0.9, 0.1] }).collect()).unwrap();
/// let params = MixingFitParams::default();
/// assert!(fit_mixing_weight(&hmm, &ev, &agree, &params).unwrap().weight > 0.9);
/// assert_eq!(fit_mixing_weight(&hmm, &ev, &contradict, &params).unwrap().weight, 0.0);
/// ```
pub fn fit_mixing_weight(
    hmm: &Hmm,
    evidence: &Evidence,
    p: &Matrix,
    params: &MixingFitParams,
) -> Result<MixingFit, HmmError> {
    params.validate()?;
    let step = 1.0 / (params.grid - 1) as f64;
    let mut grid = Vec::with_capacity(params.grid);
    for i in 0..params.grid {
        let w = (i as f64 * step).min(1.0);
        grid.push((w, mixed_log_likelihood(hmm, evidence, p, w)?));
    }
    // The first best grid point (ties: the smaller weight).
    let best = (0..grid.len()).fold(0, |b, i| if grid[i].1 > grid[b].1 { i } else { b });
    let (mut lo, mut hi) = (grid[best.saturating_sub(1)].0, grid[(best + 1).min(grid.len() - 1)].0);
    let (mut w_best, mut l_best) = grid[best];
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let mut a = hi - golden * (hi - lo);
    let mut b = lo + golden * (hi - lo);
    let mut la = mixed_log_likelihood(hmm, evidence, p, a)?;
    let mut lb = mixed_log_likelihood(hmm, evidence, p, b)?;
    for _ in 0..params.refine_steps {
        if la >= lb {
            hi = b;
            (b, lb) = (a, la);
            a = hi - golden * (hi - lo);
            la = mixed_log_likelihood(hmm, evidence, p, a)?;
        } else {
            lo = a;
            (a, la) = (b, lb);
            b = lo + golden * (hi - lo);
            lb = mixed_log_likelihood(hmm, evidence, p, b)?;
        }
    }
    for (w, l) in [(a, la), (b, lb)] {
        if l > l_best {
            (w_best, l_best) = (w, l);
        }
    }
    Ok(MixingFit { weight: w_best, log_likelihood: l_best, grid })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_sum_to_one_and_refuse_bad_rows() {
        let p = Matrix::from_rows(&[[0.2, 0.3, 0.5]]).unwrap();
        for w in [0.0, 0.3, 1.0] {
            let m = mixed_factors(&p, w).unwrap();
            assert!((m.row(0).iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        assert!(mixed_factors(&p, 1.5).is_err());
        assert!(mixed_factors(&p, f64::NAN).is_err());
        let bad = Matrix::from_rows(&[[0.2, 0.3, 0.6]]).unwrap();
        assert!(matches!(mixed_factors(&bad, 0.5), Err(HmmError::BadLikelihood { t: 0 })));
    }

    /// The refined weight is at least as likely as every grid point, and a certain source
    /// that rules out a sure classification has L(1) = -inf.
    #[test]
    fn the_fit_is_no_worse_than_the_grid() {
        let hmm = Hmm::symmetric(2, 0.8, 0.9).unwrap();
        let obs = [0, 0, 1, 0, 1, 1, 1, 0, 0, 1];
        let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
        let rows: Vec<f64> =
            (0..10).flat_map(|t| if t < 5 { [0.7, 0.3] } else { [0.2, 0.8] }).collect();
        let p = Matrix::from_vec(10, 2, rows).unwrap();
        let fit = fit_mixing_weight(&hmm, &ev, &p, &MixingFitParams::default()).unwrap();
        assert!(fit.grid.iter().all(|&(_, l)| l <= fit.log_likelihood + 1e-12));
        assert!((0.0..=1.0).contains(&fit.weight));
        let sure = Hmm::symmetric(2, 0.8, 1.0).unwrap();
        let ev = Evidence::from_symbols(&sure, &[0, 0]).unwrap();
        let p = Matrix::from_rows(&[[0.0, 1.0], [0.5, 0.5]]).unwrap();
        assert!(mixed_log_likelihood(&sure, &ev, &p, 1.0).unwrap().is_infinite());
        assert!(mixed_log_likelihood(&sure, &ev, &p, 0.5).unwrap().is_finite());
    }
}
