use super::SelectError;
use crate::entropy::entropy_bits;
use crate::hmm::PosteriorChain;

/// Expected residual entropy `ER(S)` in bits of any subset (in any order, no duplicates), by
/// summing the segment costs between consecutive returned images.
///
/// # Complexity
/// `O(T d^3)` time, `O(d^2)` extra memory, whatever the size of `S`.
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::expected_residual_entropy;
/// use approx::assert_abs_diff_eq;
/// // Two independent images (stay = 0.5 on two states makes A uniform) read by a classifier
/// // that is right 90%: each posterior is (0.9, 0.1), so returning one leaves the other's
/// // entropy, H(0.9) = 0.4689955935892812 bits (computed by hand: -0.9 log2 0.9 - 0.1 log2 0.1).
/// let hmm = Hmm::symmetric(2, 0.5, 0.9).unwrap();
/// let chain = posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &[0, 1]).unwrap()).unwrap();
/// let h = 0.4689955935892812;
/// assert_abs_diff_eq!(expected_residual_entropy(&chain, &[]).unwrap(), 2.0 * h, epsilon = 1e-12);
/// assert_abs_diff_eq!(expected_residual_entropy(&chain, &[1]).unwrap(), h, epsilon = 1e-12);
/// assert_abs_diff_eq!(expected_residual_entropy(&chain, &[0, 1]).unwrap(), 0.0, epsilon = 1e-12);
/// ```
pub fn expected_residual_entropy(
    chain: &PosteriorChain,
    subset: &[usize],
) -> Result<f64, SelectError> {
    let work = crate::limits::Work::Evaluate;
    crate::limits::check_selection_work(chain.len(), chain.n_states(), work)?;
    let sorted = sorted_subset(subset, chain.len())?;
    let mut prev = None;
    let mut total = 0.0;
    for &s in &sorted {
        total += segment_cost(chain, prev, Some(s));
        prev = Some(s);
    }
    Ok(total + segment_cost(chain, prev, None))
}

/// Sorts a subset and checks it for range and duplicates.
pub(crate) fn sorted_subset(subset: &[usize], len: usize) -> Result<Vec<usize>, SelectError> {
    let mut sorted = subset.to_vec();
    sorted.sort_unstable();
    for w in sorted.windows(2) {
        if w[0] == w[1] {
            return Err(SelectError::Duplicate(w[0]));
        }
    }
    if let Some(&last) = sorted.last() {
        if last >= len {
            return Err(SelectError::IndexOutOfRange { index: last, len });
        }
    }
    Ok(sorted)
}

/// One segment cost `c(a, b) = sum_{a<t<b} H(X_t | X_a, X_b, C)` in bits, computed directly
/// (`None` = virtual start for `a`, virtual end for `b`). Panics if `a >= b`.
///
/// Uses `H(X_t | X_a, X_b, C) = G(a, t) + G(t, b) - G(a, b)` with `G(a, t) = H(X_t | X_a, C)`:
/// `G(a, .)` by forward propagation of `P(X_t | X_a = i, C)`, `G(., b)` by backward
/// propagation of `P(X_b | X_t = i, C) = (K_{t+1} ... K_b)(i, .)`.
///
/// # Complexity
/// `O((b - a) d^3)`.
pub fn segment_cost(chain: &PosteriorChain, a: Option<usize>, b: Option<usize>) -> f64 {
    segment_entropies(chain, a, b).iter().sum::<f64>().max(0.0)
}

/// The terms of [`segment_cost`]: `H(X_t | X_a, X_b, C)` for every `a < t < b`, in order.
///
/// # Complexity
/// `O((b - a) d^3)`.
pub fn segment_entropies(chain: &PosteriorChain, a: Option<usize>, b: Option<usize>) -> Vec<f64> {
    let t_len = chain.len();
    let lo = a.map_or(0, |a| a + 1);
    let hi = b.unwrap_or(t_len);
    assert!(lo <= hi, "segment_cost needs a < b");
    if hi == lo {
        return Vec::new();
    }
    // forward[t - lo] = G(a, t), or H(X_t | C) without a left end, for t = lo..hi; with a right
    // end b, one more step gives g_ab = G(a, b) (or H(X_b | C)).
    let end = b.map_or(hi, |b| b + 1);
    let mut forward: Vec<f64> = match a {
        Some(a) => forward_conditional_entropies(chain, a, end),
        None => (lo..end).map(|t| entropy_bits(chain.marginals().row(t))).collect(),
    };
    let Some(b) = b else {
        return forward.into_iter().map(|v| v.max(0.0)).collect();
    };
    let g_ab = forward.pop().expect("the segment has a right end");
    // backward[t - lo] = G(t, b).
    let backward = backward_conditional_entropies(chain, lo, b);
    forward.iter().zip(&backward).map(|(f, g)| (f + g - g_ab).max(0.0)).collect()
}

/// Expected entropy of every image after the return of `subset`:
/// `E[H(X_t | X_S, C)]`, 0 for the returned images; the values sum to `ER(S)` (up to the
/// clamping of rounding residue at 0).
///
/// # Complexity
/// `O(T d^3)`.
///
/// ```
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// use downlink_core::select::{expected_residual_entropy, residual_entropies};
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let chain = posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &[0, 1, 1, 0, 1]).unwrap()).unwrap();
/// let per = residual_entropies(&chain, &[2]).unwrap();
/// assert_eq!(per[2], 0.0);
/// let er = expected_residual_entropy(&chain, &[2]).unwrap();
/// approx::assert_abs_diff_eq!(per.iter().sum::<f64>(), er, epsilon = 1e-12);
/// ```
pub fn residual_entropies(
    chain: &PosteriorChain,
    subset: &[usize],
) -> Result<Vec<f64>, SelectError> {
    let sorted = sorted_subset(subset, chain.len())?;
    let mut out = Vec::with_capacity(chain.len());
    let mut prev = None;
    for &s in &sorted {
        out.extend(segment_entropies(chain, prev, Some(s)));
        out.push(0.0);
        prev = Some(s);
    }
    out.extend(segment_entropies(chain, prev, None));
    Ok(out)
}

/// `H(X_t | X_a, C)` for `t = a+1..end`.
fn forward_conditional_entropies(chain: &PosteriorChain, a: usize, end: usize) -> Vec<f64> {
    let d = chain.n_states();
    let gamma = chain.marginals().row(a);
    let mut m = identity(d);
    let mut next = vec![0.0; d * d];
    let mut out = Vec::with_capacity(end.saturating_sub(a + 1));
    for t in a + 1..end {
        matmul(&m, chain.kernel(t), &mut next, d);
        std::mem::swap(&mut m, &mut next);
        out.push(weighted_row_entropy(gamma, &m, d));
    }
    out
}

/// `H(X_b | X_t, C)` for `t = lo..b` (ascending `t`).
fn backward_conditional_entropies(chain: &PosteriorChain, lo: usize, b: usize) -> Vec<f64> {
    let d = chain.n_states();
    let mut n = identity(d);
    let mut next = vec![0.0; d * d];
    let mut out = vec![0.0; b - lo];
    for t in (lo..b).rev() {
        // N_t = K_{t+1} N_{t+1}: row i is P(X_b | X_t = i, C).
        matmul(chain.kernel(t + 1), &n, &mut next, d);
        std::mem::swap(&mut n, &mut next);
        out[t - lo] = weighted_row_entropy(chain.marginals().row(t), &n, d);
    }
    out
}

fn identity(d: usize) -> Vec<f64> {
    let mut m = vec![0.0; d * d];
    for i in 0..d {
        m[i * d + i] = 1.0;
    }
    m
}

fn matmul(x: &[f64], y: &[f64], out: &mut [f64], d: usize) {
    out.fill(0.0);
    for i in 0..d {
        for u in 0..d {
            let xiu = x[i * d + u];
            if xiu != 0.0 {
                for v in 0..d {
                    out[i * d + v] += xiu * y[u * d + v];
                }
            }
        }
    }
}

fn weighted_row_entropy(weights: &[f64], m: &[f64], d: usize) -> f64 {
    (0..d)
        .filter(|&i| weights[i] > 0.0)
        .map(|i| weights[i] * entropy_bits(&m[i * d..(i + 1) * d]))
        .sum()
}
