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
//! localisation allows).
//!
//! The weight a traverse supports is the maximum-likelihood `W` of the model in which the
//! source's `m_t` is the distribution of `X_t` and the classification `Y_t` is drawn given
//! `X_t`, image by image:
//!
//! ```text
//! L(W) = sum_t ln sum_x e_t(x) m_t(x)          (nats; e_t includes known labels)
//! ```
//!
//! `L` is concave in `W` (a sum of logarithms of functions linear in `W`), so the search on
//! `[0, max_weight]` (a grid, then golden-section refinement around its best point) finds its
//! maximum. The chain is left out on purpose: with it, the marginal likelihood
//! `ln sum_X P(X) prod_t e_t(X_t) m_t(X_t)` rewards any source for the persistence it adds to
//! the chain's own, and trusts a map whose boundaries are displaced as fully as a right one.
//! Image by image, a source earns its weight only where the classifications agree with it.
//!
//! # Complexity
//! `O(T d)` for the factors and for each evaluation of `L`; `O(G T d)` for the fit with `G`
//! evaluations (21 grid points plus 20 refinement steps by default).

use super::{Evidence, HmmError};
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

/// `L(W) = sum_t ln sum_x e_t(x) m_t(x)` (nats; see the [module docs](self)), with the
/// effective evidence `e_t` (known labels included) and the factors of [`mixed_factors`];
/// `-inf` when an image's evidence and factors rule each other out.
///
/// # Errors
/// As [`mixed_factors`]; [`HmmError::Shape`] unless `p` is `T x d` for the evidence.
///
/// ```
/// use downlink_core::hmm::{mixed_log_likelihood, Evidence, Hmm};
/// use downlink_core::Matrix;
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0]).unwrap(); // e = (0.8, 0.2)
/// let p = Matrix::from_rows(&[[1.0, 0.0]]).unwrap();
/// // m = (0.75, 0.25) at W = 0.5: L = ln(0.8 * 0.75 + 0.2 * 0.25) = ln 0.65.
/// let l = mixed_log_likelihood(&ev, &p, 0.5).unwrap();
/// assert!((l - 0.65f64.ln()).abs() < 1e-12);
/// ```
pub fn mixed_log_likelihood(evidence: &Evidence, p: &Matrix, w: f64) -> Result<f64, HmmError> {
    let (n, d) = (evidence.len(), evidence.n_states());
    if p.rows() != n || p.cols() != d {
        return Err(HmmError::Shape {
            what: "state probabilities",
            expected: format!("{n} x {d} (one row per image, one column per state)"),
            got: format!("{} x {}", p.rows(), p.cols()),
        });
    }
    let m = mixed_factors(p, w)?;
    let mut total = 0.0;
    for t in 0..n {
        let row = m.row(t);
        let lik: f64 = (0..d).map(|x| evidence.at(t, x) * row[x]).sum();
        if lik <= 0.0 {
            return Ok(f64::NEG_INFINITY);
        }
        total += lik.ln();
    }
    Ok(total + evidence.log_scale())
}

/// Parameters of [`fit_mixing_weight`].
#[derive(Debug, Clone, PartialEq)]
pub struct MixingFitParams {
    /// Evenly spaced grid points on `[0, max_weight]`, ends included (default 21).
    pub grid: usize,
    /// Golden-section steps around the best grid point (default 20: the bracket of one grid
    /// step shrinks by 0.618^20, to about 1e-5).
    pub refine_steps: usize,
    /// The largest weight considered (default 0.95): the grid spans `[0, max_weight]`. A weight
    /// of 1 makes the source certain wherever its own probabilities are, which rules out
    /// what it cannot show (for a map, inclusions too small to be drawn): a later return of
    /// such an image would then be impossible evidence.
    pub max_weight: f64,
}

impl Default for MixingFitParams {
    fn default() -> Self {
        Self { grid: 21, refine_steps: 20, max_weight: 0.95 }
    }
}

impl MixingFitParams {
    /// Checks `grid >= 2` and `0 <= max_weight <= 1`.
    pub fn validate(&self) -> Result<(), HmmError> {
        if !(0.0..=1.0).contains(&self.max_weight) {
            return Err(HmmError::InvalidParameter {
                name: "max_weight",
                reason: format!("expected a weight in [0, 1], got {}", self.max_weight),
            });
        }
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

/// The trust weight `W` in `[0, max_weight]` that maximises `L(W)` ([`mixed_log_likelihood`]):
/// the best of an even grid, then golden-section search between its neighbours. Ties go to the smaller
/// weight (the source is trusted no more than the traverse supports).
///
/// # Errors
/// As [`mixed_log_likelihood`]; [`HmmError::InvalidParameter`] for bad parameters.
///
/// With known labels only (no classifier noise) the answer is closed-form: for two states
/// and a source right for a fraction `rho` of the images with certainty, `W = 2 rho - 1`
/// (tested).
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
/// assert!(fit_mixing_weight(&ev, &agree, &params).unwrap().weight > 0.9); // up to 0.95
/// assert_eq!(fit_mixing_weight(&ev, &contradict, &params).unwrap().weight, 0.0);
/// ```
pub fn fit_mixing_weight(
    evidence: &Evidence,
    p: &Matrix,
    params: &MixingFitParams,
) -> Result<MixingFit, HmmError> {
    params.validate()?;
    let step = params.max_weight / (params.grid - 1) as f64;
    let mut grid = Vec::with_capacity(params.grid);
    for i in 0..params.grid {
        let w = (i as f64 * step).min(params.max_weight);
        grid.push((w, mixed_log_likelihood(evidence, p, w)?));
    }
    // The first best grid point (ties: the smaller weight).
    let best = (0..grid.len()).fold(0, |b, i| if grid[i].1 > grid[b].1 { i } else { b });
    let (mut lo, mut hi) = (grid[best.saturating_sub(1)].0, grid[(best + 1).min(grid.len() - 1)].0);
    let (mut w_best, mut l_best) = grid[best];
    let golden = (5f64.sqrt() - 1.0) / 2.0;
    let mut a = hi - golden * (hi - lo);
    let mut b = lo + golden * (hi - lo);
    let mut la = mixed_log_likelihood(evidence, p, a)?;
    let mut lb = mixed_log_likelihood(evidence, p, b)?;
    for _ in 0..params.refine_steps {
        if la >= lb {
            hi = b;
            (b, lb) = (a, la);
            a = hi - golden * (hi - lo);
            la = mixed_log_likelihood(evidence, p, a)?;
        } else {
            lo = a;
            (a, la) = (b, lb);
            b = lo + golden * (hi - lo);
            lb = mixed_log_likelihood(evidence, p, b)?;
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

    /// The refined weight is at least as likely as every grid point; a certain source that
    /// rules out a certain known label has L = -inf; with known labels and a certain source
    /// right for a fraction rho of the images, the maximiser is 2 rho - 1 (two states: the
    /// derivative of rho ln((1 + W)/2) + (1 - rho) ln((1 - W)/2) vanishes there).
    #[test]
    fn the_fit_is_no_worse_than_the_grid_and_matches_the_closed_form() {
        use crate::hmm::Hmm;
        let hmm = Hmm::symmetric(2, 0.8, 0.9).unwrap();
        let obs = [0, 0, 1, 0, 1, 1, 1, 0, 0, 1];
        let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
        let rows: Vec<f64> =
            (0..10).flat_map(|t| if t < 5 { [0.7, 0.3] } else { [0.2, 0.8] }).collect();
        let p = Matrix::from_vec(10, 2, rows).unwrap();
        let fit = fit_mixing_weight(&ev, &p, &MixingFitParams::default()).unwrap();
        assert!(fit.grid.iter().all(|&(_, l)| l <= fit.log_likelihood + 1e-12));
        assert!((0.0..=0.95).contains(&fit.weight));
        // Known labels: 8 of 10 agree with a certain source; W = 2 * 0.8 - 1 = 0.6.
        let mut known = Evidence::from_symbols(&hmm, &[0; 10]).unwrap();
        for t in 0..10 {
            known.set_known(t, usize::from(t >= 8)).unwrap();
        }
        let sure = Matrix::from_vec(10, 2, [1.0, 0.0].repeat(10)).unwrap();
        let fit = fit_mixing_weight(&known, &sure, &MixingFitParams::default()).unwrap();
        assert!((fit.weight - 0.6).abs() < 1e-4, "{}", fit.weight);
        assert!(mixed_log_likelihood(&known, &sure, 1.0).unwrap().is_infinite());
        assert!(mixed_log_likelihood(&known, &sure, 0.5).unwrap().is_finite());
    }
}
