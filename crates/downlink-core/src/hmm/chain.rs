use super::{forward_backward, Evidence, ForwardBackward, Hmm, HmmError};
use crate::entropy::entropy_bits;
use crate::Matrix;

/// The posterior `P(X | C)` of an HMM given all its evidence, as an inhomogeneous Markov chain:
/// start distribution `P(X_0 | C)` and kernels
///
/// ```text
/// K_t(u, v) = P(X_t = v | X_{t-1} = u, C)
///           = A(u, v) e_t(v) beta_t(v) / sum_w A(u, w) e_t(w) beta_t(w),   t = 1..T-1.
/// ```
///
/// This is all that [`crate::select`] needs: conditioned on `C`, revealing `X_a` and `X_b` makes
/// the labels strictly between them independent of everything outside `[a, b]`.
///
/// A row `u` whose denominator is zero belongs to a state of probability zero given the future
/// evidence; it is set to the uniform distribution so that no NaN can arise, and it always
/// carries zero weight.
#[derive(Debug, Clone)]
pub struct PosteriorChain {
    d: usize,
    marginals: Matrix,
    kernels: Vec<f64>,
    known: Vec<bool>,
    log_likelihood: f64,
}

/// Builds the [`PosteriorChain`] of `hmm` given `ev` (one forward-backward pass).
///
/// # Complexity
/// `O(T d^2)` time and memory.
///
/// # Errors
/// [`HmmError`] for evidence that does not fit the model or is impossible under it, and
/// [`HmmError::Limit`] for a chain above [`crate::limits::MAX_CHAIN_BYTES`], refused before
/// anything is allocated.
pub fn posterior_chain(hmm: &Hmm, ev: &Evidence) -> Result<PosteriorChain, HmmError> {
    crate::limits::check_chain_memory(ev.len(), hmm.n_states())?;
    let fb = forward_backward(hmm, ev)?;
    Ok(PosteriorChain::from_forward_backward(hmm, ev, &fb))
}

impl PosteriorChain {
    /// Builds the chain from an existing forward-backward pass.
    pub fn from_forward_backward(hmm: &Hmm, ev: &Evidence, fb: &ForwardBackward) -> Self {
        let d = hmm.n_states();
        let t_len = ev.len();
        let reset = hmm.reset_transition();
        let mut kernels = vec![0.0; t_len.saturating_sub(1) * d * d];
        let mut w = vec![0.0; d];
        for t in 1..t_len {
            let beta = fb.beta.row(t);
            for v in 0..d {
                w[v] = ev.at(t, v) * beta[v];
            }
            let a = if ev.starts_segment(t) { &reset } else { hmm.transition() };
            let k = &mut kernels[(t - 1) * d * d..t * d * d];
            for u in 0..d {
                let row = &mut k[u * d..(u + 1) * d];
                let mut z = 0.0;
                for v in 0..d {
                    row[v] = a.get(u, v) * w[v];
                    z += row[v];
                }
                if z > 0.0 {
                    row.iter_mut().for_each(|x| *x /= z);
                } else {
                    row.fill(1.0 / d as f64);
                }
            }
        }
        Self {
            d,
            marginals: fb.marginals(),
            kernels,
            known: ev.known().iter().map(Option::is_some).collect(),
            log_likelihood: fb.log_likelihood,
        }
    }

    /// Number of images `T`.
    pub fn len(&self) -> usize {
        self.marginals.rows()
    }

    /// Always false: a chain has at least one image.
    pub fn is_empty(&self) -> bool {
        self.marginals.rows() == 0
    }

    /// Number of states `d`.
    pub fn n_states(&self) -> usize {
        self.d
    }

    /// Posterior marginals `P(X_t | C)`, `T x d`.
    pub fn marginals(&self) -> &Matrix {
        &self.marginals
    }

    /// Kernel `K_t` (row-major `d x d`) for `t = 1..T-1`.
    #[inline]
    pub fn kernel(&self, t: usize) -> &[f64] {
        let dd = self.d * self.d;
        &self.kernels[(t - 1) * dd..t * dd]
    }

    /// Which images have a known (already revealed) label.
    pub fn known(&self) -> &[bool] {
        &self.known
    }

    /// `ln P(C)` in nats.
    pub fn log_likelihood(&self) -> f64 {
        self.log_likelihood
    }

    /// Marginal entropies `H(X_t | C)` in bits.
    pub fn marginal_entropies(&self) -> Vec<f64> {
        (0..self.len()).map(|t| entropy_bits(self.marginals.row(t))).collect()
    }

    /// Pairwise posterior `P(X_{t-1} = u, X_t = v | C) = gamma_{t-1}(u) K_t(u, v)` as a
    /// row-major `d x d` table, `t = 1..T-1`.
    pub fn pairwise(&self, t: usize) -> Vec<f64> {
        let d = self.d;
        let k = self.kernel(t);
        let g = self.marginals.row(t - 1);
        let mut out = vec![0.0; d * d];
        for u in 0..d {
            for v in 0..d {
                out[u * d + v] = g[u] * k[u * d + v];
            }
        }
        out
    }
}
