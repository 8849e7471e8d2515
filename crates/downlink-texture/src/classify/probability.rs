//! Probability outputs: Platt's sigmoid for each binary decision value and pairwise coupling of
//! the binary probabilities into one multi-class distribution. The math is in the
//! [`classify`](super) module docs.

/// Pairwise probabilities are clipped to `[MIN_PROB, 1 - MIN_PROB]` before coupling (libsvm).
pub(crate) const MIN_PROB: f64 = 1e-7;

/// `P(y = +1 | f) = 1 / (1 + exp(A f + B))`, evaluated without overflow.
#[inline]
pub(crate) fn sigmoid(f: f64, a: f64, b: f64) -> f64 {
    let z = f * a + b;
    if z >= 0.0 {
        let e = (-z).exp();
        e / (1.0 + e)
    } else {
        1.0 / (1.0 + z.exp())
    }
}

/// Fits `(A, B)` of Platt's sigmoid to decision values `dec` with labels `positive` by the
/// Newton method with backtracking of Lin, Lin and Weng (2007), on Platt's regularised
/// targets `t_+ = (N_+ + 1) / (N_+ + 2)`, `t_- = 1 / (N_- + 2)`.
pub(crate) fn fit_sigmoid(dec: &[f64], positive: &[bool]) -> (f64, f64) {
    const MAX_ITER: usize = 100;
    const MIN_STEP: f64 = 1e-10;
    const SIGMA: f64 = 1e-12;
    const EPS: f64 = 1e-5;
    let prior1 = positive.iter().filter(|&&p| p).count() as f64;
    let prior0 = positive.len() as f64 - prior1;
    let hi = (prior1 + 1.0) / (prior1 + 2.0);
    let lo = 1.0 / (prior0 + 2.0);
    let t: Vec<f64> = positive.iter().map(|&p| if p { hi } else { lo }).collect();
    // Negative log-likelihood of the targets, written so that no exp overflows.
    let nll = |a: f64, b: f64| -> f64 {
        dec.iter()
            .zip(&t)
            .map(|(&f, &ti)| {
                let z = f * a + b;
                if z >= 0.0 {
                    ti * z + (-z).exp().ln_1p()
                } else {
                    (ti - 1.0) * z + z.exp().ln_1p()
                }
            })
            .sum()
    };
    let mut a = 0.0;
    let mut b = ((prior0 + 1.0) / (prior1 + 1.0)).ln();
    let mut fval = nll(a, b);
    for _ in 0..MAX_ITER {
        let (mut h11, mut h22, mut h21, mut g1, mut g2) = (SIGMA, SIGMA, 0.0, 0.0, 0.0);
        for (&f, &ti) in dec.iter().zip(&t) {
            let z = f * a + b;
            let (p, q) = if z >= 0.0 {
                let e = (-z).exp();
                (e / (1.0 + e), 1.0 / (1.0 + e))
            } else {
                let e = z.exp();
                (1.0 / (1.0 + e), e / (1.0 + e))
            };
            let d2 = p * q;
            h11 += f * f * d2;
            h22 += d2;
            h21 += f * d2;
            let d1 = ti - p;
            g1 += f * d1;
            g2 += d1;
        }
        if g1.abs() < EPS && g2.abs() < EPS {
            break;
        }
        let det = h11 * h22 - h21 * h21;
        let da = -(h22 * g1 - h21 * g2) / det;
        let db = -(-h21 * g1 + h11 * g2) / det;
        let gd = g1 * da + g2 * db;
        let mut step = 1.0;
        while step >= MIN_STEP {
            let (na, nb) = (a + step * da, b + step * db);
            let nf = nll(na, nb);
            if nf < fval + 1e-4 * step * gd {
                a = na;
                b = nb;
                fval = nf;
                break;
            }
            step /= 2.0;
        }
        if step < MIN_STEP {
            break;
        }
    }
    (a, b)
}

/// Couples pairwise probabilities `r[i][j] ~ P(class i | class i or j, x)` (`r[i][j] + r[j][i]
/// = 1`) into `p` by method 2 of Wu, Lin and Weng (2004): minimise
/// `sum_i sum_{j != i} (r_ji p_i - r_ij p_j)^2` subject to `sum p = 1`, by their fixed-point
/// iteration on `Q p = (p' Q p) e`. For two classes it returns `(r_01, r_10)`.
pub(crate) fn couple(r: &[Vec<f64>]) -> Vec<f64> {
    let k = r.len();
    if k == 2 {
        return vec![r[0][1], r[1][0]];
    }
    let mut q = vec![vec![0.0; k]; k];
    for t in 0..k {
        for j in 0..k {
            if j != t {
                q[t][t] += r[j][t] * r[j][t];
                q[t][j] = -r[j][t] * r[t][j];
            }
        }
    }
    let mut p = vec![1.0 / k as f64; k];
    let mut qp = vec![0.0; k];
    let max_iter = 100.max(k);
    let eps = 0.005 / k as f64;
    for _ in 0..max_iter {
        let mut pqp = 0.0;
        for t in 0..k {
            qp[t] = (0..k).map(|j| q[t][j] * p[j]).sum();
            pqp += p[t] * qp[t];
        }
        let max_error = qp.iter().map(|&v| (v - pqp).abs()).fold(0.0, f64::max);
        if max_error < eps {
            break;
        }
        for t in 0..k {
            let diff = (-qp[t] + pqp) / q[t][t];
            p[t] += diff;
            pqp = (pqp + diff * (diff * q[t][t] + 2.0 * qp[t])) / ((1.0 + diff) * (1.0 + diff));
            for j in 0..k {
                qp[j] = (qp[j] + diff * q[t][j]) / (1.0 + diff);
                p[j] /= 1.0 + diff;
            }
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn sigmoid_is_stable_and_monotone() {
        assert_abs_diff_eq!(sigmoid(0.0, -2.0, 0.0), 0.5, epsilon = 1e-15);
        assert!(sigmoid(1e6, -1.0, 0.0) > 1.0 - 1e-12);
        assert!(sigmoid(-1e6, -1.0, 0.0) < 1e-12);
        assert!(sigmoid(1.0, -1.0, 0.0) > sigmoid(0.5, -1.0, 0.0));
    }

    #[test]
    fn fitted_sigmoid_recovers_a_logistic_model() {
        // Decision values on a grid with the fraction of positives following
        // P(+ | f) = 1 / (1 + exp(-2 f)): the maximum-likelihood fit is close to A = -2, B = 0.
        let mut dec = Vec::new();
        let mut pos = Vec::new();
        for s in -20..=20 {
            let f = s as f64 / 10.0;
            let p = 1.0 / (1.0 + (-2.0 * f).exp());
            let n_pos = (p * 200.0).round() as usize;
            for k in 0..200 {
                dec.push(f);
                pos.push(k < n_pos);
            }
        }
        let (a, b) = fit_sigmoid(&dec, &pos);
        assert_abs_diff_eq!(a, -2.0, epsilon = 0.05);
        assert_abs_diff_eq!(b, 0.0, epsilon = 0.05);
    }

    #[test]
    fn coupling_of_consistent_pairs_recovers_p() {
        // r_ij = p_i / (p_i + p_j) are consistent, so method 2 has p as its exact solution.
        let p = [0.5, 0.3, 0.2];
        let r: Vec<Vec<f64>> =
            (0..3).map(|i| (0..3).map(|j| p[i] / (p[i] + p[j])).collect()).collect();
        let got = couple(&r);
        for i in 0..3 {
            assert_abs_diff_eq!(got[i], p[i], epsilon = 1e-3);
        }
        assert_abs_diff_eq!(got.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
    }
}
