//! Transitions adapted to today's traverse (`hmm::adapt_transitions`, `choose_prior_strength`).

use approx::assert_abs_diff_eq;
use downlink_core::hmm::{
    adapt_transitions, choose_prior_strength, expected_transition_counts, posterior, sample,
    AdaptParams, Evidence, Hmm, HmmError, DEFAULT_STRENGTH_GRID,
};
use downlink_core::Matrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Training model: stays 95% of the time; classifier right 80%.
fn training() -> Hmm {
    Hmm::symmetric(2, 0.95, 0.8).unwrap()
}

/// Today's terrain: switches 5x as often (25%), same classifier.
fn switchy() -> Hmm {
    Hmm::symmetric(2, 0.75, 0.8).unwrap()
}

fn max_diff(x: &Matrix, y: &Matrix) -> f64 {
    x.as_slice().iter().zip(y.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

/// Fraction of images whose posterior argmax under `hmm` is the truth.
fn accuracy(hmm: &Hmm, ev: &Evidence, truth: &[usize]) -> f64 {
    let post = posterior(hmm, ev).unwrap();
    let hits = truth
        .iter()
        .enumerate()
        .filter(|&(t, &x)| {
            let row = post.marginals.row(t);
            let best = if row[1] > row[0] { 1 } else { 0 };
            best == x
        })
        .count();
    hits as f64 / truth.len() as f64
}

/// A 3-state model without emissions (for soft evidence).
fn three_states(pi: [f64; 3], a: [[f64; 3]; 3]) -> Hmm {
    let names = vec!["a".into(), "b".into(), "c".into()];
    Hmm::new(names, pi.to_vec(), Matrix::from_rows(&a).unwrap(), None).unwrap()
}

#[test]
fn adapted_transitions_approach_the_true_ones_as_the_traverse_grows() {
    let (train, truth) = (training(), switchy());
    let params = AdaptParams::with_strength(10.0);
    let mut errors = Vec::new();
    for (seed, len) in [(1u64, 200usize), (2, 1000), (3, 5000)] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let s = sample(&truth, len, &mut rng).unwrap();
        let ev = Evidence::from_symbols(&train, &s.symbols).unwrap();
        let fit = adapt_transitions(&train, &ev, &params).unwrap();
        assert!(fit.converged, "T = {len}: {} iterations", fit.iterations);
        errors.push(max_diff(fit.hmm.transition(), truth.transition()));
    }
    // The training model is 0.2 away from the truth on every entry.
    assert_abs_diff_eq!(max_diff(train.transition(), truth.transition()), 0.2, epsilon = 1e-12);
    assert!(errors.iter().all(|&e| e < 0.2), "{errors:?}");
    assert!(errors[2] < errors[0], "{errors:?}");
    assert!(errors[2] < 0.03, "T = 5000: max error {}", errors[2]);
}

#[test]
fn adapting_does_not_hurt_state_estimation_on_average() {
    let train = training();
    let params = AdaptParams::with_strength(10.0);
    for (truth, name) in [(switchy(), "switchy"), (training(), "training")] {
        let (mut fixed, mut adapted) = (0.0, 0.0);
        let runs = 20;
        for seed in 0..runs {
            let mut rng = ChaCha8Rng::seed_from_u64(100 + seed);
            let s = sample(&truth, 300, &mut rng).unwrap();
            let ev = Evidence::from_symbols(&train, &s.symbols).unwrap();
            let fit = adapt_transitions(&train, &ev, &params).unwrap();
            fixed += accuracy(&train, &ev, &s.states) / runs as f64;
            adapted += accuracy(&fit.hmm, &ev, &s.states) / runs as f64;
        }
        // On the training model's own chains adaptation may lose a little (it estimates what is
        // already known); a point of accuracy is the allowance.
        let allowance = if name == "training" { 0.01 } else { 0.0 };
        assert!(adapted >= fixed - allowance, "{name}: fixed {fixed:.4}, adapted {adapted:.4}");
        if name == "switchy" {
            assert!(adapted > fixed + 0.02, "switchy: fixed {fixed:.4}, adapted {adapted:.4}");
        }
    }
}

#[test]
fn the_log_posterior_never_decreases() {
    let train = training();
    let three =
        three_states([0.5, 0.3, 0.2], [[0.9, 0.05, 0.05], [0.1, 0.8, 0.1], [0.2, 0.2, 0.6]]);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let s = sample(&switchy(), 400, &mut rng).unwrap();
    let hard = Evidence::from_symbols(&train, &s.symbols).unwrap();
    // Soft 3-state evidence: deterministic, uneven likelihoods.
    let lik: Vec<f64> = (0..300 * 3).map(|i| 0.05 + ((i * 7919) % 101) as f64 / 100.0).collect();
    let soft = Evidence::from_likelihoods(&three, Matrix::from_vec(300, 3, lik).unwrap()).unwrap();
    for kappa in [0.0, 1.0, 10.0, 100.0] {
        for (hmm, ev) in [(&train, &hard), (&three, &soft)] {
            let fit = adapt_transitions(hmm, ev, &AdaptParams::with_strength(kappa)).unwrap();
            assert_eq!(fit.log_posterior.len(), fit.iterations + 1);
            assert_eq!(fit.log_likelihood.len(), fit.iterations + 1);
            assert!(fit.iterations >= 1);
            for w in fit.log_posterior.windows(2) {
                assert!(w[1] >= w[0] - 1e-9, "kappa {kappa}: {} then {}", w[0], w[1]);
                assert!(w[1].is_finite());
            }
            // kappa = 0 is plain EM: the objective is the log-likelihood.
            if kappa == 0.0 {
                assert_eq!(fit.log_posterior, fit.log_likelihood);
            }
        }
    }
}

#[test]
fn infinite_strength_returns_the_training_model_exactly() {
    let train = training();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let s = sample(&switchy(), 500, &mut rng).unwrap();
    let ev = Evidence::from_symbols(&train, &s.symbols).unwrap();
    let fit = adapt_transitions(&train, &ev, &AdaptParams::with_strength(f64::INFINITY)).unwrap();
    assert_eq!(fit.hmm, train);
    assert_eq!(fit.iterations, 0);
    assert!(fit.converged);
    // One value, from the normalised forward pass; `posterior` takes the lazily scaled route,
    // so the two agree to rounding.
    assert_eq!(fit.log_likelihood.len(), 1);
    let ll = posterior(&train, &ev).unwrap().log_likelihood;
    assert!(
        (fit.log_likelihood[0] - ll).abs() <= 1e-12 * ll.abs(),
        "{:?} vs {ll}",
        fit.log_likelihood
    );
    // A huge finite strength is (numerically) the training model too.
    let fit = adapt_transitions(&train, &ev, &AdaptParams::with_strength(1e12)).unwrap();
    assert!(max_diff(fit.hmm.transition(), train.transition()) < 1e-8);
}

#[test]
fn known_labels_and_segment_starts_are_respected() {
    let train = training();
    // Every label known: the counts are the empirical ones. Two traverses 0 0 0 | 1 1 1 (start
    // at 3): the 0 -> 1 across the start is never counted, and both starts count toward pi.
    let labels = [0, 0, 0, 1, 1, 1];
    let mut ev = Evidence::from_symbols(&train, &[1, 0, 1, 1, 0, 0]).unwrap();
    for (t, &x) in labels.iter().enumerate() {
        ev.set_known(t, x).unwrap();
    }
    ev.set_segment_starts(&[3]).unwrap();
    let c = expected_transition_counts(&train, &ev).unwrap();
    let expected = [2.0, 0.0, 0.0, 2.0];
    for (got, want) in c.transition.as_slice().iter().zip(expected) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-12);
    }
    assert_abs_diff_eq!(c.initial[0], 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(c.initial[1], 1.0, epsilon = 1e-12);
    // Plain EM on fully known labels: the empirical frequencies (a row that was never left
    // keeps... here both rows are left twice, to themselves).
    let fit = adapt_transitions(&train, &ev, &AdaptParams::with_strength(0.0)).unwrap();
    assert_abs_diff_eq!(fit.hmm.transition().get(0, 0), 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(fit.hmm.transition().get(1, 1), 1.0, epsilon = 1e-12);
    assert_abs_diff_eq!(fit.hmm.initial()[0], 0.5, epsilon = 1e-12);
    // kappa = 4: (n + 4 A_0) / (N + 4) = (2 + 4 * 0.95) / 6 on the diagonal.
    let fit = adapt_transitions(&train, &ev, &AdaptParams::with_strength(4.0)).unwrap();
    assert_abs_diff_eq!(fit.hmm.transition().get(0, 0), 5.8 / 6.0, epsilon = 1e-12);

    // Unlabelled pieces: the counts of the sequence with a segment start are the sums of the
    // counts of its pieces.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let s = sample(&switchy(), 300, &mut rng).unwrap();
    let mut whole = Evidence::from_symbols(&train, &s.symbols).unwrap();
    whole.set_known(40, s.states[40]).unwrap();
    whole.set_segment_starts(&[120, 200]).unwrap();
    let pieces = [0..120, 120..200, 200..300].map(|r| whole.window(r).unwrap());
    let all = expected_transition_counts(&train, &whole).unwrap();
    let mut sum_a = [0.0; 4];
    let mut sum_pi = [0.0; 2];
    let mut sum_ll = 0.0;
    for p in &pieces {
        let c = expected_transition_counts(&train, p).unwrap();
        sum_a.iter_mut().zip(c.transition.as_slice()).for_each(|(s, v)| *s += v);
        sum_pi.iter_mut().zip(&c.initial).for_each(|(s, v)| *s += v);
        sum_ll += c.log_likelihood;
    }
    for (got, want) in all.transition.as_slice().iter().zip(sum_a) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-9);
    }
    for (got, want) in all.initial.iter().zip(sum_pi) {
        assert_abs_diff_eq!(*got, want, epsilon = 1e-9);
    }
    assert_abs_diff_eq!(all.log_likelihood, sum_ll, epsilon = 1e-9);
    assert_abs_diff_eq!(all.transition.as_slice().iter().sum::<f64>(), 297.0, epsilon = 1e-9);
    // The known label: P(X_40 = x*) = 1, so the counts into image 40 sum to 1 on column x*.
    let c = expected_transition_counts(&train, &whole.window(39..41).unwrap()).unwrap();
    let x = s.states[40];
    assert_abs_diff_eq!(c.transition.get(0, x) + c.transition.get(1, x), 1.0, epsilon = 1e-12);
}

#[test]
fn a_state_never_left_keeps_its_training_row_under_plain_em() {
    let three = three_states([0.4, 0.4, 0.2], [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.3, 0.3, 0.4]]);
    // State c is impossible at every image.
    let lik: Vec<f64> = (0..50).flat_map(|t| [1.0 + (t % 3) as f64, 2.0, 0.0]).collect();
    let ev = Evidence::from_likelihoods(&three, Matrix::from_vec(50, 3, lik).unwrap()).unwrap();
    let fit = adapt_transitions(&three, &ev, &AdaptParams::with_strength(0.0)).unwrap();
    assert_eq!(fit.hmm.transition().row(2), three.transition().row(2));
    assert!(fit.hmm.transition().as_slice().iter().all(|p| p.is_finite()));
    assert_eq!(fit.hmm.initial()[2], 0.0);
}

#[test]
fn bad_parameters_are_errors() {
    let train = training();
    let ev = Evidence::from_symbols(&train, &[0, 1, 1]).unwrap();
    let bad = [
        (AdaptParams::with_strength(f64::NAN), "prior_strength"),
        (AdaptParams::with_strength(-1.0), "prior_strength"),
        (AdaptParams::with_strength(f64::NEG_INFINITY), "prior_strength"),
        (AdaptParams { max_iter: 0, ..AdaptParams::default() }, "max_iter"),
        (AdaptParams { tolerance: f64::NAN, ..AdaptParams::default() }, "tolerance"),
        (AdaptParams { tolerance: -1e-3, ..AdaptParams::default() }, "tolerance"),
        (AdaptParams { tolerance: f64::INFINITY, ..AdaptParams::default() }, "tolerance"),
    ];
    for (params, field) in bad {
        match adapt_transitions(&train, &ev, &params) {
            Err(HmmError::InvalidParameter { name, .. }) => assert_eq!(name, field),
            other => panic!("{params:?}: {other:?}"),
        }
    }
    // Evidence over 3 states for a 2-state model.
    let three = Hmm::symmetric(3, 0.9, 0.8).unwrap();
    let ev3 = Evidence::from_symbols(&three, &[0, 2]).unwrap();
    assert!(matches!(
        adapt_transitions(&train, &ev3, &AdaptParams::default()),
        Err(HmmError::Shape { .. })
    ));
    // choose_prior_strength: empty or invalid grid, no segments, mismatched truth.
    let seg = vec![(ev.clone(), vec![0, 1, 1])];
    assert!(matches!(
        choose_prior_strength(&train, &seg, &[]),
        Err(HmmError::InvalidParameter { name: "grid", .. })
    ));
    assert!(matches!(
        choose_prior_strength(&train, &seg, &[1.0, f64::NAN]),
        Err(HmmError::InvalidParameter { name: "prior_strength", .. })
    ));
    assert!(matches!(
        choose_prior_strength(&train, &[], &DEFAULT_STRENGTH_GRID),
        Err(HmmError::EmptySequence)
    ));
    assert!(matches!(
        choose_prior_strength(&train, &[(ev.clone(), vec![0, 1])], &DEFAULT_STRENGTH_GRID),
        Err(HmmError::Shape { what: "truth", .. })
    ));
    assert!(matches!(
        choose_prior_strength(&train, &[(ev, vec![0, 2, 1])], &DEFAULT_STRENGTH_GRID),
        Err(HmmError::UnknownState { t: 1, state: 2, states: 2 })
    ));
}

/// Labelled segments drawn from `truth`, with the evidence read through `train`.
fn segments(train: &Hmm, truth: &Hmm, seed: u64) -> Vec<(Evidence, Vec<usize>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..8)
        .map(|_| {
            let s = sample(truth, 250, &mut rng).unwrap();
            (Evidence::from_symbols(train, &s.symbols).unwrap(), s.states)
        })
        .collect()
}

#[test]
fn the_strength_choice_is_off_on_training_data_and_finite_on_switchy_data() {
    let train = training();
    let same = choose_prior_strength(&train, &segments(&train, &train, 21), &DEFAULT_STRENGTH_GRID)
        .unwrap();
    assert_eq!(same.scores.len(), DEFAULT_STRENGTH_GRID.len());
    assert_eq!(same.prior_strength(), f64::INFINITY, "{:#?}", same.scores);
    let fast =
        choose_prior_strength(&train, &segments(&train, &switchy(), 22), &DEFAULT_STRENGTH_GRID)
            .unwrap();
    assert!(fast.prior_strength().is_finite(), "{:#?}", fast.scores);
    let off = fast.scores.last().unwrap();
    let chosen = fast.scores[fast.best];
    assert!(chosen.accuracy > off.accuracy, "{:#?}", fast.scores);
    assert!(chosen.mean_log_prob > off.mean_log_prob);
}
