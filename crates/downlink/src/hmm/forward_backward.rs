use super::{Evidence, Hmm, HmmError};
use crate::Matrix;

/// Output of the scaled forward-backward recursions.
///
/// * `alpha.row(t)` is the filtered distribution `P(X_t | Y_0..Y_t)` (Rabiner's scaled
///   `alpha-hat`), with scale factors `c_t = P(Y_t | Y_0..Y_{t-1})`;
/// * `beta.row(t)` is proportional to `P(Y_{t+1}..Y_{T-1} | X_t)`, normalised to sum to 1
///   (any positive per-step scale gives the same posterior);
/// * `log_likelihood = ln P(Y_0..Y_{T-1}) = sum_t ln c_t` (natural log, as hmmlearn reports).
#[derive(Debug, Clone)]
pub struct ForwardBackward {
    /// Filtered distributions, `T x d`.
    pub alpha: Matrix,
    /// Normalised backward messages, `T x d`.
    pub beta: Matrix,
    /// Forward scale factors `c_t`.
    pub scale: Vec<f64>,
    /// `ln P(Y)` in nats.
    pub log_likelihood: f64,
}

/// Posterior marginals `gamma_t(x) = P(X_t = x | C)` and the log-likelihood.
#[derive(Debug, Clone)]
pub struct Posterior {
    /// `T x d` posterior marginals; each row sums to 1.
    pub marginals: Matrix,
    /// `ln P(Y)` in nats.
    pub log_likelihood: f64,
}

impl ForwardBackward {
    /// Posterior marginals `gamma_t ∝ alpha_t * beta_t`.
    pub fn marginals(&self) -> Matrix {
        let (t_len, d) = (self.alpha.rows(), self.alpha.cols());
        let mut g = Matrix::zeros(t_len, d);
        for t in 0..t_len {
            let (a, b) = (self.alpha.row(t), self.beta.row(t));
            let row = g.row_mut(t);
            let mut z = 0.0;
            for x in 0..d {
                row[x] = a[x] * b[x];
                z += row[x];
            }
            for v in row.iter_mut() {
                *v /= z;
            }
        }
        g
    }
}

/// Scaled forward-backward (Rabiner 1989, section V.A):
///
/// ```text
/// alpha_0(x) ∝ pi(x) e_0(x),      alpha_t(v) ∝ e_t(v) sum_u alpha_{t-1}(u) A(u,v)
/// beta_{T-1}(x) = 1,              beta_t(u) ∝ sum_v A(u,v) e_{t+1}(v) beta_{t+1}(v)
/// ```
///
/// Each message is renormalised at every step, so nothing underflows: `T = 1,000,000` is
/// routine.
///
/// # Errors
/// [`HmmError::ImpossibleEvidence`] when `P(Y_0..Y_t) = 0` for some `t` (for example a known
/// label that contradicts zero-probability evidence), [`HmmError::Shape`] when the evidence has
/// a different number of states from the model.
///
/// # Complexity
/// `O(T d^2)` time, `O(T d)` memory.
pub fn forward_backward(hmm: &Hmm, ev: &Evidence) -> Result<ForwardBackward, HmmError> {
    let d = hmm.n_states();
    let t_len = ev.len();
    if t_len == 0 {
        return Err(HmmError::EmptySequence);
    }
    if ev.n_states() != d {
        return Err(HmmError::Shape {
            what: "evidence",
            expected: format!("{d} states"),
            got: format!("{} states", ev.n_states()),
        });
    }
    let a = hmm.transition();
    let reset = hmm.reset_transition();
    let a_at = |t: usize| if ev.starts_segment(t) { &reset } else { a };
    let mut alpha = Matrix::zeros(t_len, d);
    let mut scale = vec![0.0; t_len];
    let mut e = vec![0.0; d];
    let mut log_likelihood = ev.log_scale();
    for t in 0..t_len {
        ev.row_into(t, &mut e);
        let mut z = 0.0;
        if t == 0 {
            let row = alpha.row_mut(0);
            for x in 0..d {
                row[x] = hmm.initial()[x] * e[x];
                z += row[x];
            }
        } else {
            let (prev, cur) = split_rows(&mut alpha, t);
            let a = a_at(t);
            for v in 0..d {
                let mut s = 0.0;
                for u in 0..d {
                    s += prev[u] * a.get(u, v);
                }
                cur[v] = s * e[v];
                z += cur[v];
            }
        }
        if z <= 0.0 || !z.is_finite() {
            return Err(HmmError::ImpossibleEvidence { t });
        }
        for v in alpha.row_mut(t) {
            *v /= z;
        }
        scale[t] = z;
        log_likelihood += z.ln();
    }
    let mut beta = Matrix::zeros(t_len, d);
    beta.row_mut(t_len - 1).fill(1.0 / d as f64);
    let mut w = vec![0.0; d];
    for t in (0..t_len - 1).rev() {
        ev.row_into(t + 1, &mut e);
        {
            let next = beta.row(t + 1);
            for v in 0..d {
                w[v] = e[v] * next[v];
            }
        }
        let cur = beta.row_mut(t);
        let a = a_at(t + 1);
        let mut z = 0.0;
        for u in 0..d {
            let mut s = 0.0;
            for v in 0..d {
                s += a.get(u, v) * w[v];
            }
            cur[u] = s;
            z += s;
        }
        if z <= 0.0 || !z.is_finite() {
            return Err(HmmError::ImpossibleEvidence { t: t + 1 });
        }
        for v in cur.iter_mut() {
            *v /= z;
        }
    }
    Ok(ForwardBackward { alpha, beta, scale, log_likelihood })
}

/// Posterior marginals `P(X_t | C)` and `ln P(C)`; see [`forward_backward`].
///
/// ```
/// use downlink::hmm::{posterior, Evidence, Hmm};
/// use approx::assert_abs_diff_eq;
/// // One image, uniform prior, classifier right 90%: P(X = y) = 0.9 by Bayes' rule.
/// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
/// let post = posterior(&hmm, &Evidence::from_symbols(&hmm, &[1]).unwrap()).unwrap();
/// assert_abs_diff_eq!(post.marginals.get(0, 1), 0.9, epsilon = 1e-12);
/// // P(Y = 1) = 0.5 * 0.9 + 0.5 * 0.1 = 0.5.
/// assert_abs_diff_eq!(post.log_likelihood, 0.5f64.ln(), epsilon = 1e-12);
/// ```
///
/// # Complexity
/// `O(T d^2)` time, `O(T d)` memory. For `d <= 4` the two passes are fused: the backward
/// message is kept for the current step only and the marginals overwrite the filtered
/// distributions in place, with the model in fixed-size arrays (same recursions and the same
/// results as [`forward_backward`] up to rounding, checked to `1e-12` in the tests).
pub fn posterior(hmm: &Hmm, ev: &Evidence) -> Result<Posterior, HmmError> {
    if !ev.is_empty() && ev.n_states() == hmm.n_states() {
        match hmm.n_states() {
            2 => return posterior_fixed::<2>(hmm, ev),
            3 => return posterior_fixed::<3>(hmm, ev),
            4 => return posterior_fixed::<4>(hmm, ev),
            _ => {}
        }
    }
    let fb = forward_backward(hmm, ev)?;
    Ok(Posterior { marginals: fb.marginals(), log_likelihood: fb.log_likelihood })
}

/// A `D x D` matrix as fixed-size rows.
fn fixed<const D: usize>(m: &Matrix) -> [[f64; D]; D] {
    let mut out = [[0.0; D]; D];
    for (u, row) in out.iter_mut().enumerate() {
        row.copy_from_slice(m.row(u));
    }
    out
}

/// [`posterior`] for `d = D`: forward pass into the output, then the backward pass turning
/// each filtered row into the marginal.
fn posterior_fixed<const D: usize>(hmm: &Hmm, ev: &Evidence) -> Result<Posterior, HmmError> {
    let t_len = ev.len();
    let a = fixed::<D>(hmm.transition());
    let reset = fixed::<D>(&hmm.reset_transition());
    let starts = ev.segment_starts();
    let lik = ev.likelihoods().as_slice();
    let known = ev.known();
    let e_at = |t: usize| -> [f64; D] {
        let mut e = [0.0; D];
        e.copy_from_slice(&lik[t * D..(t + 1) * D]);
        if let Some(k) = known[t] {
            for (x, v) in e.iter_mut().enumerate() {
                if x != k {
                    *v = 0.0;
                }
            }
        }
        e
    };
    let mut marginals = Matrix::zeros(t_len, D);
    let g = marginals.as_mut_slice();
    let mut log_likelihood = ev.log_scale();
    let mut prev = [0.0; D];
    let mut next_start = 0;
    for t in 0..t_len {
        let e = e_at(t);
        let mut cur = [0.0; D];
        if t == 0 {
            for x in 0..D {
                cur[x] = hmm.initial()[x] * e[x];
            }
        } else {
            let m = if starts.get(next_start) == Some(&t) {
                next_start += 1;
                &reset
            } else {
                &a
            };
            for v in 0..D {
                let mut s = 0.0;
                for u in 0..D {
                    s += prev[u] * m[u][v];
                }
                cur[v] = s * e[v];
            }
        }
        let z: f64 = cur.iter().sum();
        if z <= 0.0 || !z.is_finite() {
            return Err(HmmError::ImpossibleEvidence { t });
        }
        for v in cur.iter_mut() {
            *v /= z;
        }
        g[t * D..(t + 1) * D].copy_from_slice(&cur);
        log_likelihood += z.ln();
        prev = cur;
    }
    let mut beta = [1.0 / D as f64; D];
    let to_marginal = |row: &mut [f64], beta: &[f64; D]| {
        let mut z = 0.0;
        for x in 0..D {
            row[x] *= beta[x];
            z += row[x];
        }
        for v in row.iter_mut() {
            *v /= z;
        }
    };
    to_marginal(&mut g[(t_len - 1) * D..], &beta);
    let mut start = starts.len();
    for t in (0..t_len - 1).rev() {
        let e = e_at(t + 1);
        let mut w = [0.0; D];
        for v in 0..D {
            w[v] = e[v] * beta[v];
        }
        while start > 0 && starts[start - 1] > t + 1 {
            start -= 1;
        }
        let m = if start > 0 && starts[start - 1] == t + 1 { &reset } else { &a };
        let mut cur = [0.0; D];
        let mut z = 0.0;
        for u in 0..D {
            let mut s = 0.0;
            for v in 0..D {
                s += m[u][v] * w[v];
            }
            cur[u] = s;
            z += s;
        }
        if z <= 0.0 || !z.is_finite() {
            return Err(HmmError::ImpossibleEvidence { t: t + 1 });
        }
        for v in cur.iter_mut() {
            *v /= z;
        }
        beta = cur;
        to_marginal(&mut g[t * D..(t + 1) * D], &beta);
    }
    Ok(Posterior { marginals, log_likelihood })
}

/// Rows `t-1` (shared) and `t` (mutable) of a matrix.
fn split_rows(m: &mut Matrix, t: usize) -> (&[f64], &mut [f64]) {
    let d = m.cols();
    let (head, tail) = m.as_mut_slice().split_at_mut(t * d);
    (&head[(t - 1) * d..], &mut tail[..d])
}
