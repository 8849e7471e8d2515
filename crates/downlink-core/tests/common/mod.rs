//! Shared helpers for the integration tests: random models and brute-force oracles that do not
//! use the code under test beyond what each test states.
#![allow(dead_code)]

use downlink_core::entropy::entropy_bits;
use downlink_core::hmm::{forward_backward, Evidence, Hmm};
use downlink_core::Matrix;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A random probability vector; with `sparse`, some entries are exactly zero (never all).
pub fn random_dist(rng: &mut ChaCha8Rng, d: usize, sparse: bool) -> Vec<f64> {
    loop {
        let mut v: Vec<f64> = (0..d)
            .map(|_| {
                if sparse && rng.gen_bool(0.3) {
                    0.0
                } else {
                    // Skewed draws give near-deterministic rows now and then.
                    rng.gen::<f64>().powi(3) + 1e-3
                }
            })
            .collect();
        let s: f64 = v.iter().sum();
        if s > 0.0 {
            v.iter_mut().for_each(|x| *x /= s);
            return v;
        }
    }
}

/// A random asymmetric model with `d` states and `m` symbols.
pub fn random_hmm(rng: &mut ChaCha8Rng, d: usize, m: usize, sparse: bool) -> Hmm {
    let names = |n: usize, p: &str| (0..n).map(|i| format!("{p}{i}")).collect::<Vec<_>>();
    let rows = |rng: &mut ChaCha8Rng, r: usize, c: usize| {
        Matrix::from_rows(&(0..r).map(|_| random_dist(rng, c, sparse)).collect::<Vec<_>>()).unwrap()
    };
    let initial = random_dist(rng, d, false);
    let a = rows(rng, d, d);
    // Emission rows are dense so that every symbol sequence stays possible.
    let b =
        Matrix::from_rows(&(0..d).map(|_| random_dist(rng, m, false)).collect::<Vec<_>>()).unwrap();
    Hmm::new(names(d, "s"), initial, a, Some((names(m, "y"), b))).unwrap()
}

/// Random evidence: discrete symbols or soft likelihoods (half the time).
pub fn random_evidence(rng: &mut ChaCha8Rng, hmm: &Hmm, t_len: usize) -> Evidence {
    let d = hmm.n_states();
    loop {
        let ev = if rng.gen_bool(0.5) {
            let m = hmm.symbols().len();
            let obs: Vec<usize> = (0..t_len).map(|_| rng.gen_range(0..m)).collect();
            Evidence::from_symbols(hmm, &obs).unwrap()
        } else {
            let mut lik = Matrix::zeros(t_len, d);
            for t in 0..t_len {
                let row = random_dist(rng, d, false);
                lik.row_mut(t).copy_from_slice(&row);
            }
            Evidence::from_likelihoods(hmm, lik).unwrap()
        };
        if forward_backward(hmm, &ev).is_ok() {
            return ev;
        }
    }
}

/// Every hidden sequence with its unnormalised joint probability `P(x, C)`, by direct products
/// of `pi`, `A` and `e` (no forward-backward). Only for tiny `d^T`.
pub fn joint_table(hmm: &Hmm, ev: &Evidence) -> Vec<(Vec<usize>, f64)> {
    let d = hmm.n_states();
    let t_len = ev.len();
    let total = d.pow(t_len as u32);
    let mut out = Vec::with_capacity(total);
    for code in 0..total {
        let mut x = vec![0; t_len];
        let mut c = code;
        for xt in x.iter_mut() {
            *xt = c % d;
            c /= d;
        }
        let mut p = hmm.initial()[x[0]] * ev.at(0, x[0]);
        for t in 1..t_len {
            p *= hmm.transition().get(x[t - 1], x[t]) * ev.at(t, x[t]);
        }
        out.push((x, p));
    }
    out
}

/// ER(S) by exhaustive enumeration of the joint: for every value of x_S, the conditional
/// marginals of the other labels, weighted by P(x_S | C).
pub fn er_by_joint(hmm: &Hmm, ev: &Evidence, subset: &[usize]) -> f64 {
    let d = hmm.n_states();
    let t_len = ev.len();
    let table = joint_table(hmm, ev);
    let z: f64 = table.iter().map(|(_, p)| p).sum();
    let mut groups: std::collections::BTreeMap<Vec<usize>, Vec<f64>> = Default::default();
    for (x, p) in &table {
        let key: Vec<usize> = subset.iter().map(|&s| x[s]).collect();
        let acc = groups.entry(key).or_insert_with(|| vec![0.0; t_len * d + 1]);
        acc[t_len * d] += p;
        for t in 0..t_len {
            acc[t * d + x[t]] += p;
        }
    }
    let mut er = 0.0;
    for acc in groups.values() {
        let pz = acc[t_len * d];
        if pz <= 0.0 {
            continue;
        }
        let mut h = 0.0;
        for t in (0..t_len).filter(|t| !subset.contains(t)) {
            let m: Vec<f64> = (0..d).map(|x| acc[t * d + x] / pz).collect();
            h += entropy_bits(&m);
        }
        er += pz / z * h;
    }
    er
}

/// ER(S) by clamping: for every assignment of x_S, run forward-backward with those labels
/// known, weight the sum of the other marginal entropies by `P(x_S | C)`, obtained from the
/// ratio of the clamped and unclamped likelihoods. Independent of the segment-cost code.
pub fn er_by_clamping(hmm: &Hmm, ev: &Evidence, subset: &[usize]) -> f64 {
    let d = hmm.n_states();
    let base = forward_backward(hmm, ev).unwrap().log_likelihood;
    let n = d.pow(subset.len() as u32);
    let mut er = 0.0;
    for code in 0..n {
        let mut c = code;
        let mut clamped = ev.clone();
        for &s in subset {
            clamped.set_known(s, c % d).unwrap();
            c /= d;
        }
        let Ok(fb) = forward_backward(hmm, &clamped) else {
            continue;
        };
        let w = (fb.log_likelihood - base).exp();
        let g = fb.marginals();
        let h: f64 =
            (0..ev.len()).filter(|t| !subset.contains(t)).map(|t| entropy_bits(g.row(t))).sum();
        er += w * h;
    }
    er
}

/// All subsets of `0..n` of size `k`, in lexicographic order.
pub fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            if n - i < k - cur.len() {
                break;
            }
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    rec(0, n, k, &mut Vec::new(), &mut out);
    out
}
