//! Inference against exhaustive enumeration of the joint distribution.

mod common;

use approx::assert_abs_diff_eq;
use common::*;
use downlink_core::hmm::{
    forward_backward, posterior, posterior_chain, viterbi, Evidence, Hmm, HmmError,
};
use downlink_core::Matrix;
use proptest::prelude::*;
use rand::Rng;

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// ln P(Y), every marginal and every pairwise posterior equal the sums over all d^T
    /// sequences; the posterior chain's kernels reproduce the marginals.
    #[test]
    fn forward_backward_matches_enumeration(seed in any::<u64>(), d in 2usize..=4, t_len in 1usize..=6,
                                           sparse in any::<bool>()) {
        let mut r = rng(seed);
        let hmm = random_hmm(&mut r, d, 3, sparse);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let table = joint_table(&hmm, &ev);
        let z: f64 = table.iter().map(|(_, p)| p).sum();
        let fb = forward_backward(&hmm, &ev).unwrap();
        prop_assert!((fb.log_likelihood - z.ln()).abs() < 1e-10);
        let g = fb.marginals();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        for t in 0..t_len {
            let s: f64 = g.row(t).iter().sum();
            prop_assert!((s - 1.0).abs() < 1e-12);
            for x in 0..d {
                let want: f64 = table.iter().filter(|(xs, _)| xs[t] == x).map(|(_, p)| p).sum::<f64>() / z;
                prop_assert!((g.get(t, x) - want).abs() < 1e-10);
            }
            if t > 0 {
                let pair = chain.pairwise(t);
                for u in 0..d {
                    for v in 0..d {
                        let want: f64 = table.iter().filter(|(xs, _)| xs[t - 1] == u && xs[t] == v)
                            .map(|(_, p)| p).sum::<f64>() / z;
                        prop_assert!((pair[u * d + v] - want).abs() < 1e-10);
                    }
                }
                // Kernels propagate the marginals: gamma_t = gamma_{t-1} K_t.
                for v in 0..d {
                    let prop: f64 = (0..d).map(|u| g.get(t - 1, u) * chain.kernel(t)[u * d + v]).sum();
                    prop_assert!((prop - g.get(t, v)).abs() < 1e-10);
                }
            }
        }
    }

    /// Viterbi finds a sequence of maximal joint probability.
    #[test]
    fn viterbi_matches_enumeration(seed in any::<u64>(), d in 2usize..=3, t_len in 1usize..=7,
                                   sparse in any::<bool>()) {
        let mut r = rng(seed);
        let hmm = random_hmm(&mut r, d, 3, sparse);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let table = joint_table(&hmm, &ev);
        let best = table.iter().map(|(_, p)| *p).fold(0.0, f64::max);
        let path = viterbi(&hmm, &ev).unwrap();
        let p_path = table.iter().find(|(xs, _)| *xs == path.states).unwrap().1;
        prop_assert!((p_path - best).abs() <= 1e-12 * best.max(1e-300));
        prop_assert!((path.log_joint - best.ln()).abs() < 1e-9);
    }
}

/// Hand-worked two-image case. pi = (0.5, 0.5), A = [[0.9, 0.1], [0.1, 0.9]],
/// B = [[0.8, 0.2], [0.2, 0.8]], Y = (0, 0). By hand: P(Y) = sum_{x0,x1} 0.5 B(x0,0) A(x0,x1)
/// B(x1,0) = 0.5 (0.8 (0.9*0.8 + 0.1*0.2) + 0.2 (0.1*0.8 + 0.9*0.2)) = 0.5 (0.592 + 0.052)
/// = 0.322; P(X1 = 0 | Y) = 0.5 (0.8*0.9*0.8 + 0.2*0.1*0.8) / 0.322 = 0.5 (0.576 + 0.016) / 0.322 = 0.296 / 0.322.
#[test]
fn hand_worked_two_images() {
    let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let ev = Evidence::from_symbols(&hmm, &[0, 0]).unwrap();
    let post = posterior(&hmm, &ev).unwrap();
    assert_abs_diff_eq!(post.log_likelihood, 0.322f64.ln(), epsilon = 1e-12);
    assert_abs_diff_eq!(post.marginals.get(1, 0), 0.296 / 0.322, epsilon = 1e-12);
}

/// A million images: no underflow, no NaN, marginals normalised, in well under a second in
/// release builds (timing is in the benchmark harness, `crates/downlink/examples/bench.rs`, not here).
#[test]
fn a_million_images_are_stable() {
    let hmm = Hmm::symmetric(3, 0.95, 0.7).unwrap();
    let mut r = rng(3);
    let obs: Vec<usize> = (0..1_000_000).map(|_| r.gen_range(0..3)).collect();
    let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
    let post = posterior(&hmm, &ev).unwrap();
    assert!(post.log_likelihood.is_finite());
    // Every factor c_t = P(Y_t | Y_<t) = sum_x P(X_t = x | Y_<t) B(x, Y_t) lies between the
    // smallest and largest emission probabilities, 0.15 and 0.7.
    let t_len = 1_000_000.0;
    assert!(
        post.log_likelihood > t_len * 0.15f64.ln() && post.log_likelihood < t_len * 0.7f64.ln()
    );
    for t in (0..1_000_000).step_by(997) {
        let s: f64 = post.marginals.row(t).iter().sum();
        assert_abs_diff_eq!(s, 1.0, epsilon = 1e-12);
        assert!(post.marginals.row(t).iter().all(|p| p.is_finite()));
    }
    let path = viterbi(&hmm, &ev).unwrap();
    assert!(path.log_joint.is_finite() && path.log_joint < post.log_likelihood);
}

#[test]
fn impossible_evidence_is_an_error() {
    // The classifier never confuses the two states: a known label contradicting the reading
    // has probability zero.
    let b = Matrix::from_rows(&[[1.0, 0.0], [0.0, 1.0]]).unwrap();
    let a = Matrix::from_rows(&[[0.9, 0.1], [0.1, 0.9]]).unwrap();
    let names = vec!["a".to_string(), "b".to_string()];
    let hmm = Hmm::new(names.clone(), vec![0.5, 0.5], a, Some((names, b))).unwrap();
    let ev = Evidence::from_symbols(&hmm, &[0, 0, 1]).unwrap().with_known(1, 1).unwrap();
    assert_eq!(forward_backward(&hmm, &ev).unwrap_err(), HmmError::ImpossibleEvidence { t: 1 });
    assert_eq!(viterbi(&hmm, &ev).unwrap_err(), HmmError::ImpossibleEvidence { t: 1 });
    assert!(posterior_chain(&hmm, &ev).is_err());
}

#[test]
fn invalid_models_are_errors() {
    let names = vec!["a".to_string(), "b".to_string()];
    let good = Matrix::from_rows(&[[0.9, 0.1], [0.1, 0.9]]).unwrap();
    let bad_sum = Matrix::from_rows(&[[0.9, 0.2], [0.1, 0.9]]).unwrap();
    let negative = Matrix::from_rows(&[[1.1, -0.1], [0.1, 0.9]]).unwrap();
    let nan = Matrix::from_rows(&[[f64::NAN, 0.1], [0.1, 0.9]]).unwrap();
    assert!(matches!(
        Hmm::new(names.clone(), vec![0.5, 0.5], bad_sum, None),
        Err(HmmError::RowNotStochastic { matrix: "transition", row: 0, .. })
    ));
    assert!(matches!(
        Hmm::new(names.clone(), vec![0.5, 0.5], negative, None),
        Err(HmmError::BadProbability { row: 0, col: 1, .. })
    ));
    assert!(matches!(
        Hmm::new(names.clone(), vec![0.5, 0.5], nan, None),
        Err(HmmError::BadProbability { row: 0, col: 0, .. })
    ));
    assert!(matches!(
        Hmm::new(names.clone(), vec![0.6, 0.5], good.clone(), None),
        Err(HmmError::RowNotStochastic { matrix: "initial", .. })
    ));
    assert!(Hmm::new(vec!["a".into(), "a".into()], vec![0.5, 0.5], good.clone(), None).is_err());
    assert!(
        Hmm::new(vec!["a".into()], vec![1.0], Matrix::from_rows(&[[1.0]]).unwrap(), None).is_err()
    );
    let hmm = Hmm::new(names, vec![0.5, 0.5], good, None).unwrap();
    assert_eq!(Evidence::from_symbols(&hmm, &[0]).unwrap_err(), HmmError::NoEmission);
    let sym = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    assert!(Evidence::from_symbols(&sym, &[]).is_err());
    assert!(Evidence::from_symbols(&sym, &[2]).is_err());
    let lik = Matrix::from_rows(&[[0.0, 0.0]]).unwrap();
    assert!(Evidence::from_likelihoods(&sym, lik).is_err());
}

/// Multiplying the rows by independent evidence is the same as giving the products directly:
/// same marginals and log-likelihood, including rows driven below the rescaling threshold.
#[test]
fn multiplied_rows_equal_the_products_given_directly() {
    let hmm = Hmm::symmetric(3, 0.8, 0.7).unwrap();
    let lik = Matrix::from_rows(&[[0.7, 0.2, 0.1], [0.1, 0.8, 0.1], [0.3, 0.3, 0.4]]).unwrap();
    let f =
        Matrix::from_rows(&[[0.5, 0.25, 0.25], [1e-200, 1e-200, 3e-200], [1.0, 0.0, 2.0]]).unwrap();
    let mut ev = Evidence::from_likelihoods(&hmm, lik.clone()).unwrap();
    ev.multiply_rows(&f).unwrap();
    let mut prod = lik.clone();
    for t in 0..3 {
        for x in 0..3 {
            prod.set(t, x, lik.get(t, x) * f.get(t, x));
        }
    }
    let direct = posterior(&hmm, &Evidence::from_likelihoods(&hmm, prod).unwrap()).unwrap();
    let multiplied = posterior(&hmm, &ev).unwrap();
    for t in 0..3 {
        for x in 0..3 {
            assert_abs_diff_eq!(
                multiplied.marginals.get(t, x),
                direct.marginals.get(t, x),
                epsilon = 1e-12
            );
        }
    }
    assert_abs_diff_eq!(multiplied.log_likelihood, direct.log_likelihood, epsilon = 1e-9);
    // Twice more by 1e-200: the row goes below 2^-500 and is rescaled again, exactly.
    let tiny = Matrix::from_rows(&[[1.0; 3], [1e-200; 3], [1.0; 3]]).unwrap();
    ev.multiply_rows(&tiny).unwrap();
    ev.multiply_rows(&tiny).unwrap();
    let again = posterior(&hmm, &ev).unwrap();
    assert_abs_diff_eq!(
        again.log_likelihood,
        direct.log_likelihood - 400.0 * 10f64.ln(),
        epsilon = 1e-6
    );
}

/// Factors that rule out every state a known label or the evidence allows are an error, and
/// leave the evidence as it was; so are factors of the wrong shape or sign.
#[test]
fn multiplied_rows_refuse_impossible_or_malformed_factors() {
    let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let mut ev = Evidence::from_symbols(&hmm, &[0, 1, 0]).unwrap().with_known(1, 1).unwrap();
    let before = ev.clone();
    let kills_known = Matrix::from_rows(&[[1.0, 1.0], [1.0, 0.0], [1.0, 1.0]]).unwrap();
    assert!(matches!(ev.multiply_rows(&kills_known), Err(HmmError::BadLikelihood { t: 1 })));
    let negative = Matrix::from_rows(&[[1.0, 1.0], [1.0, 1.0], [-1.0, 1.0]]).unwrap();
    assert!(matches!(ev.multiply_rows(&negative), Err(HmmError::BadLikelihood { t: 2 })));
    let nan = Matrix::from_rows(&[[f64::NAN, 1.0], [1.0, 1.0], [1.0, 1.0]]).unwrap();
    assert!(matches!(ev.multiply_rows(&nan), Err(HmmError::BadLikelihood { t: 0 })));
    let short = Matrix::from_rows(&[[1.0, 1.0]]).unwrap();
    assert!(matches!(ev.multiply_rows(&short), Err(HmmError::Shape { .. })));
    assert_eq!(ev, before);
}

/// An emission matrix over no symbols is named for what it is, not as a shape mismatch whose
/// two sides read the same ("expected 2 x 0, got 2 x 0").
#[test]
fn an_emission_matrix_without_symbols_says_so() {
    use downlink_core::hmm::Hmm;
    use downlink_core::Matrix;
    let names = vec!["a".to_string(), "b".to_string()];
    let a = Matrix::symmetric_stochastic(2, 0.9);
    let e = Hmm::new(names, vec![0.5, 0.5], a, Some((Vec::new(), Matrix::zeros(2, 0))))
        .unwrap_err()
        .to_string();
    assert!(e.contains("at least one symbol"), "{e}");
    assert!(!e.contains("2 x 0"), "{e}");
}
