//! Parameter estimation: supervised counts, sampling, Baum-Welch, model order.

use approx::assert_abs_diff_eq;
use downlink_core::hmm::estimate::{
    baum_welch, fit_supervised, select_n_states, BaumWelchParams, Criterion, LabelledSequence,
    SupervisedParams,
};
use downlink_core::hmm::{forward_backward, sample, Evidence, Hmm, HmmError};
use downlink_core::Matrix;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn names(prefix: &str, k: usize) -> Vec<String> {
    (0..k).map(|i| format!("{prefix}{i}")).collect()
}

fn model(pi: &[f64], a: &[[f64; 2]], b: &[&[f64]]) -> Hmm {
    let a = Matrix::from_rows(a).unwrap();
    let b = Matrix::from_rows(b).unwrap();
    let m = b.cols();
    Hmm::new(names("s", 2), pi.to_vec(), a, Some((names("y", m), b))).unwrap()
}

/// The maximum absolute difference between two matrices of the same shape.
fn max_diff(x: &Matrix, y: &Matrix) -> f64 {
    x.as_slice().iter().zip(y.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

/// Matrix with rows and columns permuted by `perm` (state `i` of the fit is `perm[i]` of truth).
fn permute_states(m: &Matrix, perm: &[usize], square: bool) -> Matrix {
    let mut out = Matrix::zeros(m.rows(), m.cols());
    for i in 0..m.rows() {
        for j in 0..m.cols() {
            let col = if square { perm[j] } else { j };
            out.set(perm[i], col, m.get(i, j));
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Supervised counts
// ---------------------------------------------------------------------------------------------

#[test]
fn supervised_counts_hand_worked() {
    // Two sequences over states {0, 1} and symbols {0, 1, 2}:
    //   seq A: states 0 0 1 1 1   symbols 0 0 2 1 2
    //   seq B: states 1 0 0       symbols 2 0 1
    // Hand counts (no transition from A's last image to B's first):
    //   first labels: 0 (A), 1 (B)                          -> pi counts (1, 1)
    //   transitions:  A: 0->0, 0->1, 1->1, 1->1; B: 1->0, 0->0
    //                 from 0: (0->0: 2, 0->1: 1); from 1: (1->0: 1, 1->1: 2)
    //   emissions:    state 0 at A0, A1, B1, B2 emits 0, 0, 0, 1 -> (3, 1, 0)
    //                 state 1 at A2, A3, A4, B0 emits 2, 1, 2, 2 -> (0, 1, 3)
    let seqs = [
        LabelledSequence { states: vec![0, 0, 1, 1, 1], symbols: Some(vec![0, 0, 2, 1, 2]) },
        LabelledSequence { states: vec![1, 0, 0], symbols: Some(vec![2, 0, 1]) },
    ];
    // pseudocount 1: rows are (count + 1) / (row total + k).
    let hmm = fit_supervised(
        names("s", 2),
        Some(names("y", 3)),
        &seqs,
        &SupervisedParams { pseudocount: 1.0 },
    )
    .unwrap();
    let eps = 1e-15;
    assert_abs_diff_eq!(hmm.initial()[0], 2.0 / 4.0, epsilon = eps);
    assert_abs_diff_eq!(hmm.transition().get(0, 0), 3.0 / 5.0, epsilon = eps);
    assert_abs_diff_eq!(hmm.transition().get(0, 1), 2.0 / 5.0, epsilon = eps);
    assert_abs_diff_eq!(hmm.transition().get(1, 0), 2.0 / 5.0, epsilon = eps);
    assert_abs_diff_eq!(hmm.transition().get(1, 1), 3.0 / 5.0, epsilon = eps);
    let b = hmm.emission().unwrap();
    for (j, want) in [4.0 / 7.0, 2.0 / 7.0, 1.0 / 7.0].into_iter().enumerate() {
        assert_abs_diff_eq!(b.get(0, j), want, epsilon = eps);
    }
    for (j, want) in [1.0 / 7.0, 2.0 / 7.0, 4.0 / 7.0].into_iter().enumerate() {
        assert_abs_diff_eq!(b.get(1, j), want, epsilon = eps);
    }

    // pseudocount 0: the plain frequencies 2/3, 1/3, 3/4, 1/4, ...
    let ml = fit_supervised(
        names("s", 2),
        Some(names("y", 3)),
        &seqs,
        &SupervisedParams { pseudocount: 0.0 },
    )
    .unwrap();
    assert_abs_diff_eq!(ml.transition().get(0, 0), 2.0 / 3.0, epsilon = eps);
    assert_abs_diff_eq!(ml.transition().get(1, 0), 1.0 / 3.0, epsilon = eps);
    assert_abs_diff_eq!(ml.emission().unwrap().get(0, 0), 3.0 / 4.0, epsilon = eps);
    assert_abs_diff_eq!(ml.emission().unwrap().get(1, 2), 3.0 / 4.0, epsilon = eps);
    assert_abs_diff_eq!(ml.emission().unwrap().get(0, 2), 0.0, epsilon = eps);
}

#[test]
fn supervised_unseen_state_is_uniform_without_pseudocount() {
    // State 2 never occurs: with pseudocount 0 its rows have no data and are uniform (1/3).
    let seqs = [LabelledSequence { states: vec![0, 1, 0, 1], symbols: None }];
    let hmm =
        fit_supervised(names("s", 3), None, &seqs, &SupervisedParams { pseudocount: 0.0 }).unwrap();
    for v in 0..3 {
        assert_abs_diff_eq!(hmm.transition().get(2, v), 1.0 / 3.0, epsilon = 1e-15);
    }
    // Observed rows are the frequencies: 0->1 twice, 1->0 once.
    assert_abs_diff_eq!(hmm.transition().get(0, 1), 1.0, epsilon = 1e-15);
    assert_abs_diff_eq!(hmm.transition().get(1, 0), 1.0, epsilon = 1e-15);
    assert_abs_diff_eq!(hmm.initial()[0], 1.0, epsilon = 1e-15);
    assert!(hmm.emission().is_none());
}

#[test]
fn sample_then_supervised_recovers_the_model() {
    let truth =
        model(&[0.3, 0.7], &[[0.95, 0.05], [0.2, 0.8]], &[&[0.7, 0.2, 0.1], &[0.1, 0.3, 0.6]]);
    let mut rng = ChaCha8Rng::seed_from_u64(20080519);
    let s = sample(&truth, 200_000, &mut rng).unwrap();
    assert_eq!(s.states.len(), 200_000);
    assert_eq!(s.symbols.len(), 200_000);
    let seqs = [LabelledSequence { states: s.states, symbols: Some(s.symbols) }];
    let fit =
        fit_supervised(names("s", 2), Some(names("y", 3)), &seqs, &SupervisedParams::default())
            .unwrap();
    // Standard errors are below 0.002 for every entry at this length.
    assert!(max_diff(fit.transition(), truth.transition()) < 0.01);
    assert!(max_diff(fit.emission().unwrap(), truth.emission().unwrap()) < 0.01);
}

#[test]
fn sample_is_deterministic_and_prefix_consistent() {
    let truth = Hmm::symmetric(3, 0.8, 0.7).unwrap();
    let a = sample(&truth, 100, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    let b = sample(&truth, 100, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    let c = sample(&truth, 40, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.states[..40], c.states[..]);
    assert_eq!(a.symbols[..40], c.symbols[..]);
    assert!(a.states.iter().chain(&a.symbols).all(|&i| i < 3));
}

#[test]
fn sample_never_draws_zero_probability_outcomes() {
    // State 1 is unreachable and symbol 1 is never emitted by state 0.
    let hmm = model(&[1.0, 0.0], &[[1.0, 0.0], [0.5, 0.5]], &[&[1.0, 0.0], &[0.5, 0.5]]);
    let s = sample(&hmm, 10_000, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    assert!(s.states.iter().all(|&x| x == 0));
    assert!(s.symbols.iter().all(|&y| y == 0));
}

// ---------------------------------------------------------------------------------------------
// Baum-Welch
// ---------------------------------------------------------------------------------------------

#[test]
fn baum_welch_recovers_two_state_model_up_to_permutation() {
    let truth =
        model(&[0.5, 0.5], &[[0.95, 0.05], [0.1, 0.9]], &[&[0.85, 0.1, 0.05], &[0.05, 0.25, 0.7]]);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let s = sample(&truth, 20_000, &mut rng).unwrap();
    let obs = vec![s.symbols];
    let fit = baum_welch(names("y", 3), &obs, &BaumWelchParams::default(), &mut rng).unwrap();
    assert!(fit.converged, "stopped after {} iterations", fit.iterations);
    assert_eq!(fit.trace.len(), fit.iterations + 1);
    assert_abs_diff_eq!(fit.log_likelihood, *fit.trace.last().unwrap(), epsilon = 0.0);
    let best = fit.restart_log_likelihoods.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert_abs_diff_eq!(fit.log_likelihood, best, epsilon = 0.0);
    // Label switching: fitted state 0 is whichever true state emits symbol 0 most.
    let b = fit.hmm.emission().unwrap();
    let perm = if b.get(0, 0) > b.get(1, 0) { [0, 1] } else { [1, 0] };
    let a_fit = permute_states(fit.hmm.transition(), &perm, true);
    let b_fit = permute_states(b, &perm, false);
    let (da, db) =
        (max_diff(&a_fit, truth.transition()), max_diff(&b_fit, truth.emission().unwrap()));
    assert!(da < 0.03, "A off by {da}: {a_fit:?}");
    assert!(db < 0.03, "B off by {db}: {b_fit:?}");
    // The reported log-likelihood is that of the returned model.
    let ev = Evidence::from_symbols(&fit.hmm, &obs[0]).unwrap();
    assert_abs_diff_eq!(
        forward_backward(&fit.hmm, &ev).unwrap().log_likelihood,
        fit.log_likelihood,
        epsilon = 1e-6
    );
}

fn sample_symbols(hmm: &Hmm, len: usize, seed: u64) -> Vec<usize> {
    sample(hmm, len, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap().symbols
}

#[test]
fn baum_welch_is_deterministic_for_a_seed() {
    let truth = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let seqs = vec![sample_symbols(&truth, 300, 1), sample_symbols(&truth, 200, 2)];
    let p = BaumWelchParams { max_iter: 50, ..BaumWelchParams::default() };
    let f1 = baum_welch(names("y", 2), &seqs, &p, &mut ChaCha8Rng::seed_from_u64(8)).unwrap();
    let f2 = baum_welch(names("y", 2), &seqs, &p, &mut ChaCha8Rng::seed_from_u64(8)).unwrap();
    assert_eq!(f1, f2);
}

#[test]
fn baum_welch_pseudocount_keeps_every_probability_positive() {
    // Only symbol 0 is seen; with a pseudocount symbol 1 keeps positive probability.
    let p = BaumWelchParams { pseudocount: 0.5, ..BaumWelchParams::default() };
    let fit =
        baum_welch(names("y", 2), &[vec![0; 20]], &p, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    let b = fit.hmm.emission().unwrap();
    assert!(b.as_slice().iter().chain(fit.hmm.transition().as_slice()).all(|&v| v > 0.0));
    assert!(fit.converged);
    assert!(fit.log_likelihood < 0.0);
}

#[test]
fn baum_welch_reaches_max_iter_without_converging() {
    let truth = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let p = BaumWelchParams { max_iter: 3, tolerance: 0.0, restarts: 2, ..Default::default() };
    let seq = sample_symbols(&truth, 500, 4);
    let fit = baum_welch(names("y", 2), &[seq], &p, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert!(!fit.converged);
    assert_eq!(fit.iterations, 3);
    assert_eq!(fit.trace.len(), 4);
    assert_eq!(fit.restart_log_likelihoods.len(), 2);
}

/// A random model with every probability positive (uniforms in (0, 1], normalised).
fn random_hmm(d: usize, m: usize, rng: &mut ChaCha8Rng) -> Hmm {
    let mut row = |k: usize| {
        let v: Vec<f64> = (0..k).map(|_| 1.0 - rng.gen::<f64>()).collect();
        let z: f64 = v.iter().sum();
        v.into_iter().map(|x| x / z).collect::<Vec<f64>>()
    };
    let pi = row(d);
    let a = Matrix::from_rows(&(0..d).map(|_| row(d)).collect::<Vec<_>>()).unwrap();
    let b = Matrix::from_rows(&(0..d).map(|_| row(m)).collect::<Vec<_>>()).unwrap();
    Hmm::new(names("s", d), pi, a, Some((names("y", m), b))).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// EM never lowers the likelihood (Rabiner 1989, eq. 45; Baum's inequality), up to rounding.
    #[test]
    fn baum_welch_trace_is_non_decreasing(
        seed in any::<u64>(),
        d_true in 2usize..=3,
        d_fit in 2usize..=4,
        m in 2usize..=4,
        lens in prop::collection::vec(1usize..=60, 1..=3),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let truth = random_hmm(d_true, m, &mut rng);
        let seqs: Vec<Vec<usize>> =
            lens.iter().map(|&t| sample(&truth, t, &mut rng).unwrap().symbols).collect();
        let p = BaumWelchParams {
            n_states: d_fit, restarts: 1, max_iter: 60, tolerance: 0.0, pseudocount: 0.0,
        };
        let fit = baum_welch(names("y", m), &seqs, &p, &mut rng).unwrap();
        prop_assert!(fit.trace.iter().all(|v| v.is_finite()));
        for w in fit.trace.windows(2) {
            let slack = 1e-9 * w[0].abs().max(1.0);
            prop_assert!(w[1] >= w[0] - slack, "trace fell from {} to {}", w[0], w[1]);
        }
        // Every re-estimated model is a valid one.
        prop_assert!(fit.hmm.validate().is_ok());
    }
}

// ---------------------------------------------------------------------------------------------
// Model order
// ---------------------------------------------------------------------------------------------

#[test]
fn bic_picks_two_states_for_two_state_data() {
    let truth = model(
        &[0.5, 0.5],
        &[[0.97, 0.03], [0.05, 0.95]],
        &[&[0.8, 0.15, 0.05], &[0.05, 0.15, 0.8]],
    );
    let mut rng = ChaCha8Rng::seed_from_u64(2008);
    let seqs = vec![sample(&truth, 2_000, &mut rng).unwrap().symbols, {
        sample(&truth, 1_000, &mut rng).unwrap().symbols
    }];
    let p = BaumWelchParams { restarts: 3, max_iter: 200, ..BaumWelchParams::default() };
    let (fit, scores) =
        select_n_states(names("y", 3), &seqs, 1..=4, Criterion::Bic, &p, &mut rng).unwrap();
    assert_eq!(scores.iter().map(|s| s.n_states).collect::<Vec<_>>(), vec![1, 2, 3, 4]);
    let best = scores.iter().min_by(|a, b| a.bic.total_cmp(&b.bic)).unwrap();
    assert_eq!(best.n_states, 2, "{scores:?}");
    assert_eq!(fit.hmm.n_states(), 2);
    assert_abs_diff_eq!(fit.log_likelihood, best.log_likelihood, epsilon = 0.0);
    // p = (d-1) + d(d-1) + d(m-1) with m = 3: 2, 7, 14, 23; N = 3000 observations.
    let n_ln = 3000f64.ln();
    for (s, p) in scores.iter().zip([2, 7, 14, 23]) {
        assert_eq!(s.n_parameters, p);
        assert_abs_diff_eq!(s.bic, p as f64 * n_ln - 2.0 * s.log_likelihood, epsilon = 1e-9);
        assert_abs_diff_eq!(s.aic, 2.0 * p as f64 - 2.0 * s.log_likelihood, epsilon = 1e-9);
    }
}

#[test]
fn one_state_model_wins_on_iid_data_and_is_embedded() {
    // i.i.d. symbols: no Markov structure, BIC prefers the one-state model.
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let seq: Vec<usize> = (0..2_000).map(|_| usize::from(rng.gen::<f64>() < 0.3)).collect();
    let p = BaumWelchParams { restarts: 2, max_iter: 100, ..BaumWelchParams::default() };
    let (fit, scores) = select_n_states(
        names("y", 2),
        std::slice::from_ref(&seq),
        1..=2,
        Criterion::Bic,
        &p,
        &mut rng,
    )
    .unwrap();
    assert!(scores[0].bic < scores[1].bic, "{scores:?}");
    // Closed form: ln L = n0 ln(n0/N) + n1 ln(n1/N).
    let n1 = seq.iter().filter(|&&y| y == 1).count() as f64;
    let n0 = 2_000.0 - n1;
    let want = n0 * (n0 / 2_000.0).ln() + n1 * (n1 / 2_000.0).ln();
    assert_abs_diff_eq!(scores[0].log_likelihood, want, epsilon = 1e-9);
    assert_eq!(scores[0].n_parameters, 1);
    // The returned two-state embedding has the same likelihood.
    assert_eq!(fit.hmm.n_states(), 2);
    let ev = Evidence::from_symbols(&fit.hmm, &seq).unwrap();
    assert_abs_diff_eq!(
        forward_backward(&fit.hmm, &ev).unwrap().log_likelihood,
        want,
        epsilon = 1e-8
    );
}

// ---------------------------------------------------------------------------------------------
// Bad input: typed errors, never panics
// ---------------------------------------------------------------------------------------------

#[test]
fn bad_parameters_are_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let y = names("y", 2);
    let seqs = vec![vec![0, 1, 1]];
    let invalid = |r: Result<_, HmmError>, want: &str| match r {
        Err(HmmError::InvalidParameter { name, .. }) => assert_eq!(name, want),
        other => panic!("expected InvalidParameter {want}, got {other:?}"),
    };
    let bw = |p: BaumWelchParams, rng: &mut ChaCha8Rng| baum_welch(y.clone(), &seqs, &p, rng);
    let d = BaumWelchParams::default();
    invalid(bw(BaumWelchParams { restarts: 0, ..d }, &mut rng).map(|_| ()), "restarts");
    invalid(bw(BaumWelchParams { max_iter: 0, ..d }, &mut rng).map(|_| ()), "max_iter");
    invalid(bw(BaumWelchParams { tolerance: -1.0, ..d }, &mut rng).map(|_| ()), "tolerance");
    invalid(bw(BaumWelchParams { tolerance: f64::NAN, ..d }, &mut rng).map(|_| ()), "tolerance");
    invalid(bw(BaumWelchParams { pseudocount: -0.1, ..d }, &mut rng).map(|_| ()), "pseudocount");
    invalid(
        bw(BaumWelchParams { pseudocount: f64::INFINITY, ..d }, &mut rng).map(|_| ()),
        "pseudocount",
    );
    assert_eq!(
        bw(BaumWelchParams { n_states: 1, ..d }, &mut rng).unwrap_err(),
        HmmError::TooFewStates(1)
    );
    assert!(BaumWelchParams::default().validate().is_ok());
    assert!(SupervisedParams::default().validate().is_ok());
    invalid(SupervisedParams { pseudocount: f64::NAN }.validate(), "pseudocount");

    // Bad data.
    assert_eq!(baum_welch(y.clone(), &[], &d, &mut rng).unwrap_err(), HmmError::EmptySequence);
    assert_eq!(
        baum_welch(y.clone(), &[vec![0], vec![]], &d, &mut rng).unwrap_err(),
        HmmError::EmptySequence
    );
    assert_eq!(
        baum_welch(y.clone(), &[vec![0, 1], vec![1, 2]], &d, &mut rng).unwrap_err(),
        HmmError::UnknownSymbol { t: 3, symbol: 2, symbols: 2 }
    );
    invalid(baum_welch(vec![], &seqs, &d, &mut rng).map(|_| ()), "symbols");
    assert!(matches!(
        baum_welch(vec!["a".into(), "a".into()], &seqs, &d, &mut rng),
        Err(HmmError::DuplicateName { .. })
    ));

    // Model order ranges.
    let empty = std::ops::RangeInclusive::new(3, 2);
    invalid(
        select_n_states(y.clone(), &seqs, empty, Criterion::Aic, &d, &mut rng).map(|_| ()),
        "states",
    );
    invalid(
        select_n_states(y.clone(), &seqs, 0..=2, Criterion::Aic, &d, &mut rng).map(|_| ()),
        "states",
    );
    invalid(
        select_n_states(
            y.clone(),
            &seqs,
            1..=2,
            Criterion::Aic,
            &BaumWelchParams { restarts: 0, ..d },
            &mut rng,
        )
        .map(|_| ()),
        "restarts",
    );
}

#[test]
fn bad_supervised_input_is_an_error() {
    let sp = SupervisedParams::default();
    let s = names("s", 2);
    let y = Some(names("y", 2));
    let seq =
        |states: Vec<usize>, symbols: Option<Vec<usize>>| LabelledSequence { states, symbols };
    assert_eq!(fit_supervised(s.clone(), None, &[], &sp).unwrap_err(), HmmError::EmptySequence);
    assert_eq!(
        fit_supervised(s.clone(), None, &[seq(vec![], None)], &sp).unwrap_err(),
        HmmError::EmptySequence
    );
    assert_eq!(
        fit_supervised(names("s", 1), None, &[seq(vec![0], None)], &sp).unwrap_err(),
        HmmError::TooFewStates(1)
    );
    // t counts images over the concatenated sequences.
    assert_eq!(
        fit_supervised(s.clone(), None, &[seq(vec![0, 1], None), seq(vec![1, 5], None)], &sp)
            .unwrap_err(),
        HmmError::UnknownState { t: 3, state: 5, states: 2 }
    );
    assert_eq!(
        fit_supervised(s.clone(), y.clone(), &[seq(vec![0, 1], Some(vec![0, 2]))], &sp)
            .unwrap_err(),
        HmmError::UnknownSymbol { t: 1, symbol: 2, symbols: 2 }
    );
    assert!(matches!(
        fit_supervised(s.clone(), y.clone(), &[seq(vec![0, 1], Some(vec![0]))], &sp),
        Err(HmmError::Shape { .. })
    ));
    assert!(matches!(
        fit_supervised(s.clone(), y.clone(), &[seq(vec![0, 1], None)], &sp),
        Err(HmmError::InvalidParameter { name: "sequences", .. })
    ));
    assert!(matches!(
        fit_supervised(s.clone(), None, &[seq(vec![0, 1], Some(vec![0, 1]))], &sp),
        Err(HmmError::InvalidParameter { name: "symbols", .. })
    ));
    assert!(matches!(
        fit_supervised(s.clone(), Some(vec![]), &[seq(vec![0, 1], Some(vec![0, 1]))], &sp),
        Err(HmmError::InvalidParameter { name: "symbols", .. })
    ));
    assert!(matches!(
        fit_supervised(
            s.clone(),
            None,
            &[seq(vec![0], None)],
            &SupervisedParams { pseudocount: -1.0 }
        ),
        Err(HmmError::InvalidParameter { name: "pseudocount", .. })
    ));
    assert!(matches!(
        fit_supervised(vec!["a".into(), "a".into()], None, &[seq(vec![0], None)], &sp),
        Err(HmmError::DuplicateName { .. })
    ));
}

#[test]
fn sample_errors() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    assert_eq!(sample(&hmm, 0, &mut rng).unwrap_err(), HmmError::EmptySequence);
    let no_b = Hmm::new(names("s", 2), vec![0.5, 0.5], hmm.transition().clone(), None).unwrap();
    assert_eq!(sample(&no_b, 10, &mut rng).unwrap_err(), HmmError::NoEmission);
}
