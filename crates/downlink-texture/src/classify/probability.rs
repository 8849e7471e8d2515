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

/// Moves the distribution `p` to the nearest one (Euclidean distance, the sum kept) in which
/// `class` is a most probable class: `class` and the classes above it that the projection
/// reaches share their mean, the others keep their values. A no-op when `class` is already a
/// most probable class.
///
/// # Method
/// Minimise `||q - p||^2` subject to `sum q = sum p` and `q_class >= q_j` for every `j`. By the
/// KKT conditions the classes that end tied with `class` are the largest ones: starting from
/// `A = {class}`, the largest `p_j` outside `A` joins while it exceeds the mean of `A`; every
/// member of `A` then takes that mean. `O(k log k)` for `k` classes.
pub(crate) fn with_mode(p: &mut [f64], class: usize) {
    let mut above: Vec<usize> = (0..p.len()).filter(|&j| j != class && p[j] > p[class]).collect();
    if above.is_empty() {
        return;
    }
    above.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
    let mut members = vec![class];
    let mut sum = p[class];
    for j in above {
        if p[j] > sum / members.len() as f64 {
            members.push(j);
            sum += p[j];
        } else {
            break;
        }
    }
    let mean = sum / members.len() as f64;
    for j in members {
        p[j] = mean;
    }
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

    #[test]
    fn with_mode_is_the_nearest_distribution_with_the_class_on_top() {
        // Already on top (or tied): unchanged.
        let mut p = vec![0.2, 0.5, 0.3];
        with_mode(&mut p, 1);
        assert_eq!(p, [0.2, 0.5, 0.3]);
        // One class above: the two share their mean.
        let mut p = vec![0.49128, 0.491111, 0.017609];
        with_mode(&mut p, 1);
        assert_eq!(p[0].to_bits(), p[1].to_bits()); // exactly tied
        assert!((p[0] - (0.49128 + 0.491111) / 2.0).abs() < 1e-15);
        assert_eq!(p[2].to_bits(), 0.017609f64.to_bits()); // untouched
                                                           // Two above, only the largest reached: (0.5 + 0.2) / 2 = 0.35 > 0.3.
        let mut p = vec![0.5, 0.3, 0.2];
        with_mode(&mut p, 2);
        assert_eq!(p, [0.35, 0.3, 0.35]);
        // Two above, both reached: (0.4 + 0.35 + 0.25) / 3 = 1/3 < 0.35.
        let mut p = vec![0.4, 0.35, 0.25];
        with_mode(&mut p, 2);
        assert!(p.iter().all(|&v| (v - 1.0 / 3.0).abs() < 1e-15));
        // Against brute force over a grid of candidates on random distributions.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for _ in 0..200 {
            let k = rng.gen_range(2..6);
            let raw: Vec<f64> = (0..k).map(|_| rng.gen_range(0.0..1.0)).collect();
            let total: f64 = raw.iter().sum();
            let p: Vec<f64> = raw.iter().map(|v| v / total).collect();
            let class = rng.gen_range(0..k);
            let mut q = p.clone();
            with_mode(&mut q, class);
            assert!(q.iter().all(|&v| v <= q[class]), "{p:?} -> {q:?}");
            assert!((q.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let dist = |a: &[f64]| a.iter().zip(&p).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
            // Every other feasible point on the segment from q towards a random feasible point
            // is no nearer (the feasible set is convex, so this checks optimality locally).
            for _ in 0..20 {
                let r: Vec<f64> = (0..k).map(|_| rng.gen_range(0.0..1.0)).collect();
                let rt: f64 = r.iter().sum();
                let mut r: Vec<f64> = r.iter().map(|v| v / rt).collect();
                let top = (0..k).max_by(|&a, &b| r[a].total_cmp(&r[b])).unwrap();
                r.swap(top, class);
                for t in [1e-3, 1e-2, 0.1] {
                    let m: Vec<f64> = q.iter().zip(&r).map(|(a, b)| a + t * (b - a)).collect();
                    assert!(dist(&m) >= dist(&q) - 1e-12, "{p:?}: {q:?} beaten by {m:?}");
                }
            }
        }
    }
}
