//! Binary C-SVC dual solved by sequential minimal optimisation (SMO) with second-order
//! working-set selection, as in libsvm.
//!
//! # The problem
//!
//! With labels `y_i in {+1, -1}`, a kernel matrix `K` and `Q_ij = y_i y_j K_ij`, the dual of the
//! soft-margin SVM (Cortes and Vapnik 1995) is
//!
//! ```text
//! min_alpha  f(alpha) = 1/2 alpha' Q alpha - e' alpha
//! subject to 0 <= alpha_i <= C,   y' alpha = 0,
//! ```
//!
//! and the decision function is `f(x) = sum_i alpha_i y_i K(x_i, x) - rho`.
//!
//! # Working-set selection (Fan, Chen and Lin 2005, WSS 3)
//!
//! With the gradient `G = Q alpha - e` and the index sets
//! `I_up = {t : alpha_t < C, y_t = +1  or  alpha_t > 0, y_t = -1}` and
//! `I_low = {t : alpha_t < C, y_t = -1  or  alpha_t > 0, y_t = +1}`:
//!
//! ```text
//! i = argmax_{t in I_up} -y_t G_t                         m(alpha) = -y_i G_i
//! j = argmin_{t in I_low, -y_t G_t < m(alpha)} -b_it^2 / a_it
//!     b_it = m(alpha) + y_t G_t,   a_it = K_ii + K_tt - 2 K_it   (tau = 1e-12 if a_it <= 0)
//! ```
//!
//! The pair `(i, j)` is then optimised analytically along the line that keeps `y' alpha = 0`,
//! clipped to the box, and `G` is updated with columns `i` and `j` of `Q`. The solver stops when
//! the maximal violation `m(alpha) - M(alpha) < tolerance`, where
//! `M(alpha) = min_{t in I_low} -y_t G_t` (libsvm's stopping rule, `-e 0.001` by default), or
//! after `max_iter` iterations (then [`BinarySolution::converged`] is `false`).
//!
//! # The offset
//!
//! `rho` is the mean of `y_t G_t` over the free variables (`0 < alpha_t < C`); when there are
//! none it is the midpoint of the interval allowed by the KKT conditions of the bounded ones.
//!
//! # Complexity
//! `O(l)` time per iteration (two kernel rows, one pass for `i`, one for `j`, one gradient
//! update) on `l` points, plus the cost of a kernel row (`O(l)` read from a precomputed Gram
//! matrix, `O(l m)` computed for `m` features). `O(l)` memory beyond the kernel. The number of
//! iterations is problem-dependent: typically a small multiple of `l`, more for large `C`.
//!
//! # References
//! * C. Cortes, V. Vapnik, "Support-vector networks", Machine Learning 20, 1995.
//! * J. C. Platt, "Fast training of support vector machines using sequential minimal
//!   optimization", in Advances in Kernel Methods, MIT Press, 1998.
//! * R.-E. Fan, P.-H. Chen, C.-J. Lin, "Working set selection using second order information
//!   for training support vector machines", JMLR 6, 2005.
//! * C.-C. Chang, C.-J. Lin, "LIBSVM: a library for support vector machines", ACM TIST 2(3),
//!   2011.

use super::kernel::{DenseRows, KernelRows};
use super::ClassifyError;
use downlink_core::Matrix;

/// Safeguard for a non-positive curvature `a_ij` (libsvm's `TAU`).
const TAU: f64 = 1e-12;

/// The dual solution of one binary problem.
#[derive(Debug, Clone, PartialEq)]
pub struct BinarySolution {
    /// Dual variables `alpha_i`, in `[0, C]`, with `sum_i alpha_i y_i = 0`.
    pub alpha: Vec<f64>,
    /// Offset: `f(x) = sum_i alpha_i y_i K(x_i, x) - rho`.
    pub rho: f64,
    /// Dual objective `1/2 alpha' Q alpha - e' alpha` at the solution.
    pub objective: f64,
    /// Number of SMO iterations (pair updates).
    pub iterations: usize,
    /// `true` when the stopping rule was met, `false` when `max_iter` was reached first.
    pub converged: bool,
    /// Maximal KKT violation `m(alpha) - M(alpha)` when the solver stopped.
    pub violation: f64,
}

/// Solves the binary C-SVC dual for a given kernel matrix by SMO (see the
/// [module docs](self)).
///
/// `kernel` is the `l x l` kernel matrix `K(x_i, x_j)` (symmetric, positive semi-definite),
/// `y[i]` is `+1.0` or `-1.0`, and both labels must occur.
///
/// # Errors
/// [`ClassifyError::InvalidParameter`] for `c`, `tolerance` not finite and `> 0` or
/// `max_iter == 0`; [`ClassifyError::LengthMismatch`] for a kernel that is not `l x l`;
/// [`ClassifyError::EmptyInput`] for no points; [`ClassifyError::NonFiniteFeature`] for a
/// non-finite kernel entry (reported as sample = row, feature = column);
/// [`ClassifyError::InvalidParameter`] for a label other than `+-1` or a single label.
///
/// # Complexity
/// `O(l)` per iteration, see the [module docs](self).
///
/// ```
/// use downlink_texture::classify::smo::solve_binary;
/// use downlink_core::Matrix;
/// use approx::assert_abs_diff_eq;
/// // Two points at distance 1 with an RBF kernel, gamma = 1: K_12 = k = e^-1. By symmetry
/// // alpha_1 = alpha_2 = a, and the dual a^2 (1 - k) - 2 a is minimised at a = 1 / (1 - k),
/// // with rho = 0 (both points on their margins: f(x_1) = a (1 - k) = 1).
/// let k = (-1.0f64).exp();
/// let kernel = Matrix::from_rows(&[[1.0, k], [k, 1.0]]).unwrap();
/// let sol = solve_binary(&kernel, &[1.0, -1.0], 10.0, 1e-6, 1000).unwrap();
/// assert_abs_diff_eq!(sol.alpha[0], 1.0 / (1.0 - k), epsilon = 1e-12);
/// assert_abs_diff_eq!(sol.alpha[1], 1.0 / (1.0 - k), epsilon = 1e-12);
/// assert_abs_diff_eq!(sol.rho, 0.0, epsilon = 1e-12);
/// assert!(sol.converged);
/// ```
pub fn solve_binary(
    kernel: &Matrix,
    y: &[f64],
    c: f64,
    tolerance: f64,
    max_iter: usize,
) -> Result<BinarySolution, ClassifyError> {
    check_positive("c", c)?;
    check_positive("tolerance", tolerance)?;
    if max_iter == 0 {
        return Err(ClassifyError::InvalidParameter {
            name: "max_iter",
            reason: "must be at least 1".to_string(),
        });
    }
    let l = y.len();
    if l == 0 {
        return Err(ClassifyError::EmptyInput { what: "no points" });
    }
    if kernel.rows() != l {
        return Err(ClassifyError::LengthMismatch {
            what: "kernel rows",
            expected: l,
            got: kernel.rows(),
        });
    }
    if kernel.cols() != l {
        return Err(ClassifyError::LengthMismatch {
            what: "kernel columns",
            expected: l,
            got: kernel.cols(),
        });
    }
    for i in 0..l {
        if let Some(j) = kernel.row(i).iter().position(|v| !v.is_finite()) {
            return Err(ClassifyError::NonFiniteFeature {
                sample: i,
                feature: j,
                value: kernel.get(i, j),
            });
        }
    }
    if let Some(i) = y.iter().position(|&v| !is_unit(v)) {
        return Err(ClassifyError::InvalidParameter {
            name: "y",
            reason: format!("label {i} is {}, expected +1 or -1", y[i]),
        });
    }
    if !(y.contains(&1.0) && y.contains(&-1.0)) {
        return Err(ClassifyError::InvalidParameter {
            name: "y",
            reason: "both labels +1 and -1 must occur".to_string(),
        });
    }
    let mut rows = DenseRows { data: kernel.as_slice(), l };
    Ok(solve(&mut rows, y, c, tolerance, max_iter))
}

/// `v` is exactly `+1.0` or `-1.0` (compared bit for bit: labels are exact, not measured).
fn is_unit(v: f64) -> bool {
    v.abs().to_bits() == 1f64.to_bits()
}

fn check_positive(name: &'static str, v: f64) -> Result<(), ClassifyError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ClassifyError::InvalidParameter {
            name,
            reason: format!("must be finite and > 0, got {v}"),
        })
    }
}

/// The solver proper, on validated input (both labels present, `c`, `eps` > 0).
pub(crate) fn solve<K: KernelRows>(
    k: &mut K,
    y: &[f64],
    c: f64,
    eps: f64,
    max_iter: usize,
) -> BinarySolution {
    let l = y.len();
    let mut alpha = vec![0.0; l];
    let mut g = vec![-1.0; l];
    let qd: Vec<f64> = (0..l).map(|i| k.diag(i)).collect();
    let mut iterations = 0;
    // i = argmax_{t in I_up} -y_t G_t (the last of equal maxima), updated in the same pass as
    // the gradient after every step.
    let (mut gmax, mut i) = (f64::NEG_INFINITY, usize::MAX);
    for t in 0..l {
        select_up(y[t], alpha[t], g[t], c, t, &mut gmax, &mut i);
    }
    let (converged, violation) = loop {
        if i == usize::MAX {
            break (true, f64::NEG_INFINITY);
        }
        let ki = k.row(i);
        // j by the second-order rule; gmax2 = -M(alpha) = max_{t in I_low} y_t G_t.
        let mut gmax2 = f64::NEG_INFINITY;
        let mut j = usize::MAX;
        let mut best = f64::INFINITY;
        for t in 0..l {
            let grad_diff = if y[t] > 0.0 {
                if alpha[t] <= 0.0 {
                    continue;
                }
                gmax2 = gmax2.max(g[t]);
                gmax + g[t]
            } else {
                if alpha[t] >= c {
                    continue;
                }
                gmax2 = gmax2.max(-g[t]);
                gmax - g[t]
            };
            if grad_diff > 0.0 {
                let a = qd[i] + qd[t] - 2.0 * ki[t];
                let obj = -grad_diff * grad_diff / if a > 0.0 { a } else { TAU };
                if obj <= best {
                    best = obj;
                    j = t;
                }
            }
        }
        let violation = gmax + gmax2;
        if violation < eps || j == usize::MAX {
            break (true, violation);
        }
        if iterations >= max_iter {
            break (false, violation);
        }
        iterations += 1;
        let (ki, kj) = k.two_rows(i, j);

        let (ai, aj) = (alpha[i], alpha[j]);
        let a = qd[i] + qd[j] - 2.0 * ki[j];
        let quad = if a > 0.0 { a } else { TAU };
        let (mut ni, mut nj);
        if (y[i] > 0.0) != (y[j] > 0.0) {
            let delta = (-g[i] - g[j]) / quad;
            let diff = ai - aj;
            ni = ai + delta;
            nj = aj + delta;
            if diff > 0.0 {
                if nj < 0.0 {
                    nj = 0.0;
                    ni = diff;
                }
            } else if ni < 0.0 {
                ni = 0.0;
                nj = -diff;
            }
            if diff > 0.0 {
                if ni > c {
                    ni = c;
                    nj = c - diff;
                }
            } else if nj > c {
                nj = c;
                ni = c + diff;
            }
        } else {
            let delta = (g[i] - g[j]) / quad;
            let sum = ai + aj;
            ni = ai - delta;
            nj = aj + delta;
            if sum > c {
                if ni > c {
                    ni = c;
                    nj = sum - c;
                }
            } else if nj < 0.0 {
                nj = 0.0;
                ni = sum;
            }
            if sum > c {
                if nj > c {
                    nj = c;
                    ni = sum - c;
                }
            } else if ni < 0.0 {
                ni = 0.0;
                nj = sum;
            }
        }
        alpha[i] = ni;
        alpha[j] = nj;
        // G_t += Q_ti d_i + Q_tj d_j = y_t (y_i d_i K_it + y_j d_j K_jt).
        let si = y[i] * (ni - ai);
        let sj = y[j] * (nj - aj);
        gmax = f64::NEG_INFINITY;
        i = usize::MAX;
        for t in 0..l {
            g[t] += y[t] * (si * ki[t] + sj * kj[t]);
            select_up(y[t], alpha[t], g[t], c, t, &mut gmax, &mut i);
        }
    };
    let rho = offset(&alpha, &g, y, c);
    let objective = 0.5 * alpha.iter().zip(&g).map(|(a, gt)| a * (gt - 1.0)).sum::<f64>();
    BinarySolution { alpha, rho, objective, iterations, converged, violation }
}

/// One step of `i = argmax_{t in I_up} -y_t G_t`, ties to the later index.
#[inline(always)]
fn select_up(y: f64, alpha: f64, g: f64, c: f64, t: usize, gmax: &mut f64, i: &mut usize) {
    let v = if y > 0.0 {
        if alpha >= c {
            return;
        }
        -g
    } else {
        if alpha <= 0.0 {
            return;
        }
        g
    };
    if v >= *gmax {
        *gmax = v;
        *i = t;
    }
}

/// libsvm's `calculate_rho`.
fn offset(alpha: &[f64], g: &[f64], y: &[f64], c: f64) -> f64 {
    let mut ub = f64::INFINITY;
    let mut lb = f64::NEG_INFINITY;
    let mut n_free = 0usize;
    let mut sum_free = 0.0;
    for t in 0..alpha.len() {
        let yg = y[t] * g[t];
        if alpha[t] >= c {
            if y[t] < 0.0 {
                ub = ub.min(yg);
            } else {
                lb = lb.max(yg);
            }
        } else if alpha[t] <= 0.0 {
            if y[t] > 0.0 {
                ub = ub.min(yg);
            } else {
                lb = lb.max(yg);
            }
        } else {
            n_free += 1;
            sum_free += yg;
        }
    }
    if n_free > 0 {
        sum_free / n_free as f64
    } else if ub.is_finite() && lb.is_finite() {
        (ub + lb) / 2.0
    } else if ub.is_finite() {
        ub
    } else if lb.is_finite() {
        lb
    } else {
        0.0
    }
}
