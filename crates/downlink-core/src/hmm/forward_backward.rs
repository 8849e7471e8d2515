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
    let steps = Steps::new(hmm, ev)?;
    // A constant d in the common cases, so that each inlined copy unrolls its inner loops
    // (measured: a closure-taking helper for this dispatch loses the specialisation).
    match steps.d {
        2 => forward_backward_width(&steps, 2),
        3 => forward_backward_width(&steps, 3),
        4 => forward_backward_width(&steps, 4),
        d => forward_backward_width(&steps, d),
    }
}

/// [`forward_backward`] for `d` states (inlined into each call so that a constant `d` unrolls
/// the inner loops).
#[inline(always)]
fn forward_backward_width(steps: &Steps, d: usize) -> Result<ForwardBackward, HmmError> {
    let (alpha, scale, log_likelihood) = steps.forward(d, true)?;
    let t_len = steps.t_len;
    let mut beta = Matrix::zeros(t_len, d);
    beta.row_mut(t_len - 1).fill(1.0 / d as f64);
    let (mut w, mut buf) = (vec![0.0; d], vec![0.0; d]);
    for t in (0..t_len - 1).rev() {
        let (cur, next) = beta.as_mut_slice()[t * d..(t + 2) * d].split_at_mut(d);
        steps.backward_step(d, t + 1, next, cur, &mut w, &mut buf)?;
    }
    Ok(ForwardBackward { alpha, beta, scale, log_likelihood })
}

/// The forward scale factors alone, `c_t = P(Y_t | Y_0..Y_{t-1})` for the stored evidence (as
/// [`ForwardBackward::scale`], without the backward pass).
///
/// # Errors
/// As [`forward_backward`].
///
/// # Complexity
/// `O(T d^2)` time, `O(T d)` memory.
pub fn forward_scales(hmm: &Hmm, ev: &Evidence) -> Result<Vec<f64>, HmmError> {
    let steps = Steps::new(hmm, ev)?;
    Ok(steps.forward(steps.d, true)?.1)
}

/// The log-likelihood `ln P(Y_0..Y_{T-1})` alone, by the forward pass (as
/// [`ForwardBackward::log_likelihood`], without the backward pass or the scale factors).
///
/// ```
/// use downlink_core::hmm::{forward_log_likelihood, posterior, Evidence, Hmm};
/// let hmm = Hmm::symmetric(3, 0.9, 0.8).unwrap();
/// let ev = Evidence::from_symbols(&hmm, &[0, 0, 2, 1, 1]).unwrap();
/// let ll = forward_log_likelihood(&hmm, &ev).unwrap();
/// approx::assert_abs_diff_eq!(ll, posterior(&hmm, &ev).unwrap().log_likelihood, epsilon = 1e-12);
/// ```
///
/// # Errors
/// As [`forward_backward`].
///
/// # Complexity
/// `O(T d^2)` time, `O(T d)` memory.
pub fn forward_log_likelihood(hmm: &Hmm, ev: &Evidence) -> Result<f64, HmmError> {
    let steps = Steps::new(hmm, ev)?;
    let ll = match steps.d {
        2 => steps.forward(2, false),
        3 => steps.forward(3, false),
        4 => steps.forward(4, false),
        d => steps.forward(d, false),
    };
    Ok(ll?.2)
}

/// Posterior marginals `P(X_t | C)` and `ln P(C)`: the recursions of [`forward_backward`],
/// with messages rescaled by powers of two only when they drift far from 1 (see
/// `posterior_width` in the source) instead of normalised at every step, and the marginals
/// formed in place during the backward pass. Agrees with [`forward_backward`]'s marginals and
/// log-likelihood to 1e-12 (tested on random, sparse, tiny-likelihood chains with known labels
/// and segment starts, and at T = 200,000, in `tests/posterior_routes.rs`).
///
/// ```
/// use downlink_core::hmm::{posterior, Evidence, Hmm};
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
/// `O(T d^2)` time; memory `O(T d)` for the marginals only: the forward messages are written
/// into the output and turned into marginals in place as the backward message (one row)
/// runs back, so no `T x d` backward table is kept.
pub fn posterior(hmm: &Hmm, ev: &Evidence) -> Result<Posterior, HmmError> {
    let steps = Steps::new(hmm, ev)?;
    match steps.d {
        2 => posterior_width(&steps, 2),
        3 => posterior_width(&steps, 3),
        4 => posterior_width(&steps, 4),
        d => posterior_width(&steps, d),
    }
}

/// [`posterior`] for `d` states (see [`forward_backward_width`]).
///
/// Unlike [`forward_backward`], the messages are not normalised at every step: each row is
/// scaled by an exact power of two only when its sum leaves `[2^-100, 2^100]` (a step that
/// underflows to zero from an unnormalised row is redone from the row normalised), so the
/// serial chain of the recursion has no division. The posterior rows are normalised as they
/// are formed, and `ln P(Y)` is the log of the last forward row's sum plus the powers of two
/// taken out.
#[inline(always)]
fn posterior_width(steps: &Steps, d: usize) -> Result<Posterior, HmmError> {
    let t_len = steps.t_len;
    let mut g = Matrix::zeros(t_len, d);
    let mut buf = vec![0.0; d];
    let mut shift: i64 = 0;
    let mut next_start = steps.starts.iter().copied().peekable();
    let out = g.as_mut_slice();
    for t in 0..t_len {
        let e = steps.evidence(d, t, &mut buf);
        let (head, tail) = out.split_at_mut(t * d);
        let cur = &mut tail[..d];
        let z = if t == 0 {
            start(steps.initial, e, cur)
        } else {
            let prev = &mut head[(t - 1) * d..];
            let a_t = if next_start.next_if_eq(&t).is_some() { &steps.reset_t } else { &steps.a_t };
            let z = propagate(prev, a_t, e, cur);
            if usable(z) || is_normalised(prev) {
                z
            } else {
                shift += normalise_pow2(prev);
                propagate(prev, a_t, e, cur)
            }
        };
        if !usable(z) {
            return Err(HmmError::ImpossibleEvidence { t });
        }
        if !(LAZY_MIN..=LAZY_MAX).contains(&z) {
            shift += normalise_pow2(cur);
        }
    }
    let last: f64 = g.row(t_len - 1).iter().sum();
    let log_likelihood = last.ln() + shift as f64 * std::f64::consts::LN_2 + steps.log_scale;
    normalise(g.row_mut(t_len - 1));
    let mut beta = vec![1.0; d];
    let mut next = vec![0.0; d];
    let mut w = vec![0.0; d];
    for t in (0..t_len - 1).rev() {
        std::mem::swap(&mut beta, &mut next);
        let e = steps.evidence(d, t + 1, &mut buf);
        let mut z = propagate_back(&next, steps.transition_into(t + 1), e, &mut w, &mut beta);
        if !usable(z) && !is_normalised(&next) {
            normalise_pow2(&mut next);
            z = propagate_back(&next, steps.transition_into(t + 1), e, &mut w, &mut beta);
        }
        if !usable(z) {
            return Err(HmmError::ImpossibleEvidence { t: t + 1 });
        }
        if !(LAZY_MIN..=LAZY_MAX).contains(&z) {
            normalise_pow2(&mut beta);
        }
        let row = g.row_mut(t);
        let mut s = product(row, &beta, &mut w);
        if !(s >= f64::MIN_POSITIVE && s.is_finite()) {
            // Each factor's sum is within 2^±100 of 1, their inner product may not be: redo it
            // from both normalised, as the per-step normalised recursion would compute it.
            normalise_pow2(row);
            normalise_pow2(&mut beta);
            s = product(row, &beta, &mut w);
            if !(s > 0.0 && s.is_finite()) {
                return Err(HmmError::ImpossibleEvidence { t });
            }
        }
        let inv = 1.0 / s;
        for (v, &p) in row.iter_mut().zip(w.iter()) {
            *v = p * inv;
        }
    }
    Ok(Posterior { marginals: g, log_likelihood })
}

/// Bounds of the lazily scaled messages' sums in [`posterior`]: `2^-100` and `2^100`.
const LAZY_MIN: f64 = 7.888609052210118e-31;
const LAZY_MAX: f64 = 1.2676506002282294e30;

/// `cur(x) = pi(x) e(x)`, the unnormalised first forward message; returns its sum.
#[inline(always)]
fn start(initial: &[f64], e: &[f64], cur: &mut [f64]) -> f64 {
    let mut z = 0.0;
    for ((c, &p), &ex) in cur.iter_mut().zip(initial).zip(e) {
        *c = p * ex;
        z += *c;
    }
    z
}

/// `cur(v) = e(v) sum_u prev(u) A(u, v)` with `a_t` the transposed transition matrix; returns
/// the sum of `cur`.
#[inline(always)]
fn propagate(prev: &[f64], a_t: &[f64], e: &[f64], cur: &mut [f64]) -> f64 {
    let d = cur.len();
    let mut z = 0.0;
    for ((c, col), &ex) in cur.iter_mut().zip(a_t.chunks_exact(d)).zip(e) {
        let mut s = 0.0;
        for (&p, &a) in prev.iter().zip(col) {
            s += p * a;
        }
        *c = s * ex;
        z += *c;
    }
    z
}

/// `cur(u) = sum_v A(u, v) e(v) next(v)` (`w` is scratch); returns the sum of `cur`.
#[inline(always)]
fn propagate_back(next: &[f64], a: &[f64], e: &[f64], w: &mut [f64], cur: &mut [f64]) -> f64 {
    let d = cur.len();
    for ((wv, &ev), &n) in w.iter_mut().zip(e).zip(next) {
        *wv = ev * n;
    }
    let mut z = 0.0;
    for (c, row) in cur.iter_mut().zip(a.chunks_exact(d)) {
        let mut s = 0.0;
        for (&a, &wv) in row.iter().zip(w.iter()) {
            s += a * wv;
        }
        *c = s;
        z += s;
    }
    z
}

/// Whether a message sum can be carried on: positive and finite.
#[inline(always)]
fn usable(z: f64) -> bool {
    z > 0.0 && z.is_finite()
}

/// `w = a * b` elementwise; returns the sum of `w`.
#[inline(always)]
fn product(a: &[f64], b: &[f64], w: &mut [f64]) -> f64 {
    let mut s = 0.0;
    for ((wv, &x), &y) in w.iter_mut().zip(a).zip(b) {
        *wv = x * y;
        s += *wv;
    }
    s
}

/// Whether a row's sum is in `[1, 2)` (as [`normalise_pow2`] leaves it).
fn is_normalised(row: &[f64]) -> bool {
    (1.0..2.0).contains(&row.iter().sum::<f64>())
}

/// Scales a row with a positive finite sum by the power of two `2^-k` that brings its sum into
/// `[1, 2)` (exact, except for entries pushed below the normal range); returns `k`. A row with a
/// zero or non-finite sum is left alone (returns 0).
#[inline(never)]
fn normalise_pow2(row: &mut [f64]) -> i64 {
    let z: f64 = row.iter().sum();
    if !usable(z) {
        return 0;
    }
    let mut k = z.log2().floor() as i64;
    // Guard the float log against rounding at exact powers of two.
    while z * pow2(-k) >= 2.0 {
        k += 1;
    }
    while z * pow2(-k) < 1.0 {
        k -= 1;
    }
    // Two steps so that neither factor overflows for |k| up to about 2000.
    let (h1, h2) = (-k / 2, -k - (-k / 2));
    let (f1, f2) = (pow2(h1), pow2(h2));
    for v in row.iter_mut() {
        *v = *v * f1 * f2;
    }
    k
}

/// `2^k` for `|k| <= 1023` (saturating beyond).
fn pow2(k: i64) -> f64 {
    2f64.powi(k.clamp(-1074, 1023) as i32)
}

/// Divides a non-negative row by its sum.
#[inline]
fn normalise(row: &mut [f64]) {
    let inv = 1.0 / row.iter().sum::<f64>();
    for v in row.iter_mut() {
        *v *= inv;
    }
}

/// The recursions' inputs in the form their inner loops want: the transition matrix and its
/// transpose as flat row-major slices (and the same for the reset transition into the first
/// image of a segment), the likelihood rows, known labels and segment starts.
struct Steps<'a> {
    d: usize,
    t_len: usize,
    initial: &'a [f64],
    a: &'a [f64],
    a_t: Vec<f64>,
    reset: Matrix,
    reset_t: Vec<f64>,
    lik: &'a [f64],
    known: &'a [Option<usize>],
    starts: &'a [usize],
    log_scale: f64,
}

impl<'a> Steps<'a> {
    fn new(hmm: &'a Hmm, ev: &'a Evidence) -> Result<Self, HmmError> {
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
        let transpose =
            |m: &Matrix| -> Vec<f64> { (0..d * d).map(|i| m.get(i % d, i / d)).collect() };
        let reset = hmm.reset_transition();
        Ok(Self {
            d,
            t_len,
            initial: hmm.initial(),
            a: hmm.transition().as_slice(),
            a_t: transpose(hmm.transition()),
            reset_t: transpose(&reset),
            reset,
            lik: ev.likelihoods().as_slice(),
            known: ev.known(),
            starts: ev.segment_starts(),
            log_scale: ev.log_scale(),
        })
    }

    /// The effective likelihood row `e_t`: the stored row, or with a known label the row masked
    /// to that state (written into `buf`).
    #[inline(always)]
    fn evidence<'b>(&'b self, d: usize, t: usize, buf: &'b mut [f64]) -> &'b [f64] {
        let row = &self.lik[t * d..(t + 1) * d];
        match self.known[t] {
            None => row,
            Some(k) => {
                for (x, (b, &l)) in buf.iter_mut().zip(row).enumerate() {
                    *b = if x == k { l } else { 0.0 };
                }
                buf
            }
        }
    }

    /// Whether the transition into image `t` is the reset one (a segment starts at `t`).
    #[inline(always)]
    fn starts_at(&self, t: usize) -> bool {
        !self.starts.is_empty() && self.starts.binary_search(&t).is_ok()
    }

    /// The forward pass for `d = self.d` states: the `T x d` filtered distributions, the scale
    /// factors `c_t` (when `keep_scale`) and `ln P(Y)`.
    #[inline(always)]
    fn forward(&self, d: usize, keep_scale: bool) -> Result<(Matrix, Vec<f64>, f64), HmmError> {
        let t_len = self.t_len;
        let mut alpha = Matrix::zeros(t_len, d);
        let mut scale = if keep_scale { vec![0.0; t_len] } else { Vec::new() };
        let mut log_likelihood = LogProduct::new(self.log_scale);
        let mut buf = vec![0.0; d];
        let mut next_start = self.starts.iter().copied().peekable();
        let out = alpha.as_mut_slice();
        for t in 0..t_len {
            let e = self.evidence(d, t, &mut buf);
            let (head, tail) = out.split_at_mut(t * d);
            let cur = &mut tail[..d];
            let z = if t == 0 {
                start(self.initial, e, cur)
            } else {
                let a_t =
                    if next_start.next_if_eq(&t).is_some() { &self.reset_t } else { &self.a_t };
                propagate(&head[(t - 1) * d..], a_t, e, cur)
            };
            if !usable(z) {
                return Err(HmmError::ImpossibleEvidence { t });
            }
            let inv = 1.0 / z;
            for v in cur.iter_mut() {
                *v *= inv;
            }
            if keep_scale {
                scale[t] = z;
            }
            log_likelihood.push(z);
        }
        Ok((alpha, scale, log_likelihood.ln()))
    }

    /// The transition (row-major) into image `t`: the reset one where a segment starts.
    #[inline(always)]
    fn transition_into(&self, t: usize) -> &[f64] {
        if self.starts_at(t) {
            self.reset.as_slice()
        } else {
            self.a
        }
    }

    /// One backward step for `d = self.d` states: `beta_{t-1}(u) ∝ sum_v A(u, v) e_t(v)
    /// beta_t(v)` into `cur` (normalised), from `next = beta_t`; `w` and `buf` are scratch of
    /// length `d`.
    #[inline(always)]
    fn backward_step(
        &self,
        d: usize,
        t: usize,
        next: &[f64],
        cur: &mut [f64],
        w: &mut [f64],
        buf: &mut [f64],
    ) -> Result<(), HmmError> {
        let e = self.evidence(d, t, buf);
        let z = propagate_back(next, self.transition_into(t), e, w, cur);
        if !usable(z) {
            return Err(HmmError::ImpossibleEvidence { t });
        }
        let inv = 1.0 / z;
        for v in cur.iter_mut() {
            *v *= inv;
        }
        Ok(())
    }
}

/// `ln` of a product of positive factors with about one logarithm per 200 orders of magnitude
/// instead of one per factor: factors in `[1e-100, 1e100]` are multiplied into a running
/// product, which is folded into the logarithm whenever it leaves `[1e-200, 1e200]`, so it
/// never leaves the normal range `[1e-300, 1e300]`; other factors go to the logarithm directly.
struct LogProduct {
    log: f64,
    product: f64,
}

impl LogProduct {
    fn new(log: f64) -> Self {
        Self { log, product: 1.0 }
    }

    #[inline(always)]
    fn push(&mut self, factor: f64) {
        if !(1e-100..=1e100).contains(&factor) {
            self.log += factor.ln();
            return;
        }
        self.product *= factor;
        if !(1e-200..=1e200).contains(&self.product) {
            self.log += self.product.ln();
            self.product = 1.0;
        }
    }

    fn ln(&self) -> f64 {
        self.log + self.product.ln()
    }
}

#[cfg(test)]
mod tiny_transitions {
    use super::*;
    use crate::hmm::{posterior_chain, viterbi, Evidence, Hmm};
    use crate::matrix::Matrix;
    use crate::select::{self, Budget, Prepared, Route, RouteOptions};

    /// Valid models whose off-diagonal transitions are as small as `f64` allows (down to the
    /// least subnormal) give finite posteriors, chains, entropies and selections on a traverse
    /// whose classifications switch once (an event the model deems nearly impossible).
    #[test]
    fn tiny_off_diagonals_give_finite_answers() {
        for &eps in &[1e-150, 1e-163, 1e-200, 1e-300, 5e-324] {
            for d in [2usize, 3, 5] {
                let mut a = Matrix::zeros(d, d);
                for u in 0..d {
                    for v in 0..d {
                        a.set(u, v, if u == v { 1.0 - (d - 1) as f64 * eps } else { eps });
                    }
                }
                let names: Vec<String> = (0..d).map(|i| i.to_string()).collect();
                let b = Matrix::symmetric_stochastic(d, 0.9);
                let init = vec![1.0 / d as f64; d];
                let hmm = Hmm::new(names.clone(), init, a, Some((names, b))).unwrap();
                let obs: Vec<usize> = (0..200).map(|t| usize::from(t >= 100)).collect();
                let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
                let at = format!("eps {eps:e}, d {d}");
                let p = posterior(&hmm, &ev).unwrap();
                assert!(p.marginals.as_slice().iter().all(|x| x.is_finite()), "{at}");
                assert!(p.log_likelihood.is_finite(), "{at}");
                let chain = posterior_chain(&hmm, &ev).unwrap();
                assert!(chain.marginal_entropies().iter().all(|h| h.is_finite()), "{at}");
                let costs = select::SegmentCosts::compute(&chain);
                let best = select::optimal(&costs, &Budget::Count(3), &Default::default()).unwrap();
                assert!(best.expected_residual_entropy_bits.is_finite(), "{at}");
                let opts = RouteOptions { route: Route::Banded, ..Default::default() };
                let banded = Prepared::with_options(&chain, opts)
                    .optimal(&Budget::Count(3), &Default::default())
                    .unwrap();
                assert!(banded.gap_bits.is_finite() && banded.gap_bits >= 0.0, "{at}");
                assert!(viterbi(&hmm, &ev).unwrap().log_joint.is_finite(), "{at}");
            }
        }
    }
}
