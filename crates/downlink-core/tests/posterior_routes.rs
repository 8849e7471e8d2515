//! `posterior` (lazily scaled messages, fused marginals) against `forward_backward` (messages
//! normalised at every step, Rabiner's scaled recursion) and, on tiny chains, against exhaustive
//! enumeration: the two routes must agree to 1e-12 in every marginal and in ln P(Y), on random,
//! sparse, near-deterministic and tiny-likelihood inputs, with known labels and segment starts,
//! and report impossible evidence at the same image.

mod common;

use common::*;
use downlink_core::hmm::{forward_backward, posterior, Evidence, Hmm, HmmError};
use downlink_core::Matrix;
use proptest::prelude::*;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Largest absolute difference between the two routes' marginals, and the relative difference
/// of their log-likelihoods.
fn route_gap(hmm: &Hmm, ev: &Evidence) -> (f64, f64) {
    let fb = forward_backward(hmm, ev).unwrap();
    let g = fb.marginals();
    let post = posterior(hmm, ev).unwrap();
    let dm = g
        .as_slice()
        .iter()
        .zip(post.marginals.as_slice())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let dl = (fb.log_likelihood - post.log_likelihood).abs() / fb.log_likelihood.abs().max(1.0);
    (dm, dl)
}

/// Evidence with likelihood rows spread over `10^-spread .. 1` (tiny rows included), some known
/// labels and some segment starts.
fn rough_evidence(r: &mut ChaCha8Rng, hmm: &Hmm, t_len: usize, spread: i32) -> Evidence {
    let d = hmm.n_states();
    let mut lik = Matrix::zeros(t_len, d);
    for t in 0..t_len {
        let scale = 10f64.powi(-r.gen_range(0..=spread));
        for x in 0..d {
            lik.set(t, x, scale * (r.gen::<f64>() + 1e-6));
        }
    }
    let mut ev = Evidence::from_likelihoods(hmm, lik).unwrap();
    for t in 0..t_len {
        if r.gen_bool(0.05) {
            ev.set_known(t, r.gen_range(0..d)).unwrap();
        }
    }
    let starts: Vec<usize> = (1..t_len).filter(|_| r.gen_bool(0.02)).collect();
    ev.set_segment_starts(&starts).unwrap();
    ev
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn routes_agree_on_random_chains(seed in any::<u64>(), d in 2usize..=6, t_len in 1usize..=400,
                                     sparse in any::<bool>(), spread in 0i32..=300) {
        let mut r = rng(seed);
        let hmm = random_hmm(&mut r, d, 3, sparse);
        let ev = rough_evidence(&mut r, &hmm, t_len, spread);
        match (forward_backward(&hmm, &ev), posterior(&hmm, &ev)) {
            (Ok(_), Ok(_)) => {
                let (dm, dl) = route_gap(&hmm, &ev);
                prop_assert!(dm <= 1e-12, "marginals differ by {dm}");
                prop_assert!(dl <= 1e-12, "ln P(Y) differs by {dl} (relative)");
            }
            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
            (a, b) => prop_assert!(false, "routes disagree: {:?} vs {:?}", a.err(), b.err()),
        }
    }

    #[test]
    fn lazy_route_matches_enumeration(seed in any::<u64>(), d in 2usize..=3, t_len in 1usize..=6,
                                      sparse in any::<bool>()) {
        let mut r = rng(seed);
        let hmm = random_hmm(&mut r, d, 3, sparse);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let table = joint_table(&hmm, &ev);
        let z: f64 = table.iter().map(|(_, p)| p).sum();
        let post = posterior(&hmm, &ev).unwrap();
        prop_assert!((post.log_likelihood - z.ln()).abs() < 1e-10);
        for t in 0..t_len {
            for x in 0..d {
                let want: f64 =
                    table.iter().filter(|(xs, _)| xs[t] == x).map(|(_, p)| p).sum::<f64>() / z;
                prop_assert!((post.marginals.get(t, x) - want).abs() < 1e-10);
            }
        }
    }
}

/// A long chain (the seed paper's symmetric model, T = 200,000): no drift between the routes.
#[test]
fn routes_agree_on_a_long_chain() {
    let hmm = Hmm::symmetric(3, 0.95, 0.8).unwrap();
    let mut r = rng(7);
    let s = downlink_core::hmm::sample(&hmm, 200_000, &mut r).unwrap();
    let ev = Evidence::from_symbols(&hmm, &s.symbols).unwrap();
    let (dm, dl) = route_gap(&hmm, &ev);
    assert!(dm <= 1e-12 && dl <= 1e-12, "marginals {dm}, ln P(Y) {dl}");
}

/// Transitions of 1e-300 and likelihoods of 1e-300: a step from an unnormalised message would
/// underflow; the lazy route redoes it from the normalised message and agrees.
#[test]
fn near_underflow_steps_are_redone() {
    let a = Matrix::from_rows(&[[1.0 - 1e-300, 1e-300], [1e-300, 1.0 - 1e-300]]).unwrap();
    let hmm = Hmm::new(vec!["a".into(), "b".into()], vec![0.5, 0.5], a, None).unwrap();
    let t_len = 40;
    let mut lik = Matrix::zeros(t_len, 2);
    for t in 0..t_len {
        // State a everywhere but at t = 20, where only state b is possible (a switch through a
        // 1e-300 transition, twice), with small likelihoods throughout.
        let (pa, pb) = if t == 20 { (0.0, 1e-300) } else { (1e-30, 1e-31) };
        lik.set(t, 0, pa);
        lik.set(t, 1, pb);
    }
    let ev = Evidence::from_likelihoods(&hmm, lik).unwrap();
    let (dm, dl) = route_gap(&hmm, &ev);
    assert!(dm <= 1e-12 && dl <= 1e-12, "marginals {dm}, ln P(Y) {dl}");
    let post = posterior(&hmm, &ev).unwrap();
    assert!((post.marginals.get(20, 1) - 1.0).abs() < 1e-12);
}

/// A known label that contradicts the only possible state is reported at the same image.
#[test]
fn impossible_evidence_is_located_alike() {
    let a = Matrix::from_rows(&[[1.0, 0.0], [0.0, 1.0]]).unwrap();
    let hmm = Hmm::new(vec!["a".into(), "b".into()], vec![1.0, 0.0], a, None).unwrap();
    let lik = Matrix::from_rows(&[[1.0, 1.0]; 6]).unwrap();
    let ev = Evidence::from_likelihoods(&hmm, lik).unwrap().with_known(4, 1).unwrap();
    let want = forward_backward(&hmm, &ev).unwrap_err();
    let got = posterior(&hmm, &ev).unwrap_err();
    assert!(matches!(got, HmmError::ImpossibleEvidence { t: 4 }), "{got:?}");
    assert_eq!(want.to_string(), got.to_string());
}
