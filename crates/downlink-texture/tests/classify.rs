//! Multi-class RBF SVM, cross-validation and the confusion matrix.

use approx::assert_abs_diff_eq;
use downlink_core::Matrix;
use downlink_texture::classify::smo::{solve_binary, BinarySolution};
use downlink_texture::classify::{
    cross_validate, train, ClassifyError, ConfusionMatrix, CvParams, CvReport, Svm, SvmParams,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::OnceLock;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

fn names(k: usize) -> Vec<String> {
    (0..k).map(|c| format!("unit{c}")).collect()
}

/// Standard normal by Box-Muller.
fn normal(r: &mut ChaCha8Rng) -> f64 {
    let u: f64 = r.gen_range(f64::EPSILON..1.0);
    let v: f64 = r.gen();
    (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
}

/// `per` points around each centre with standard deviation `sd`.
fn blobs(centres: &[[f64; 2]], per: usize, sd: f64, seed: u64) -> (Vec<Vec<f64>>, Vec<usize>) {
    let mut r = rng(seed);
    let mut x = Vec::new();
    let mut y = Vec::new();
    for (c, m) in centres.iter().enumerate() {
        for _ in 0..per {
            x.push(vec![m[0] + sd * normal(&mut r), m[1] + sd * normal(&mut r)]);
            y.push(c);
        }
    }
    (x, y)
}

fn rbf_matrix(x: &[Vec<f64>], gamma: f64) -> Matrix {
    let rows: Vec<Vec<f64>> = x
        .iter()
        .map(|a| {
            x.iter()
                .map(|b| {
                    let d: f64 = a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum();
                    (-gamma * d).exp()
                })
                .collect()
        })
        .collect();
    Matrix::from_rows(&rows).unwrap()
}

fn training_accuracy(svm: &Svm, x: &[Vec<f64>], y: &[usize]) -> f64 {
    let right = x.iter().zip(y).filter(|(v, &t)| svm.predict(v).unwrap() == t).count();
    right as f64 / x.len() as f64
}

// ---------------------------------------------------------------------------------------------
// Accuracy on easy and non-linear problems
// ---------------------------------------------------------------------------------------------

#[test]
fn separable_blobs_are_classified_perfectly() {
    let (x, y) = blobs(&[[0.0, 0.0], [4.0, 0.0], [2.0, 4.0]], 30, 0.5, 1);
    let cv = CvParams {
        folds: 5,
        c_grid: vec![0.5, 8.0],
        gamma_grid: vec![0.125, 0.5],
        ..CvParams::default()
    };
    let report = cross_validate(&x, &y, &names(3), None, &cv).unwrap();
    // Centres 4 apart, sd 0.5: the classes do not overlap within 4 sd.
    assert_abs_diff_eq!(report.accuracy, 1.0, epsilon = 1e-12);
    assert_eq!(report.confusion.total(), 90);
    assert_eq!(report.grid.len(), 4);
    let svm = train(&x, &y, &names(3), &report.best).unwrap();
    assert!(svm.converged());
    assert_abs_diff_eq!(training_accuracy(&svm, &x, &y), 1.0, epsilon = 1e-12);
    // The centres themselves, with confident probabilities.
    for (c, m) in [[0.0, 0.0], [4.0, 0.0], [2.0, 4.0]].iter().enumerate() {
        assert_eq!(svm.predict(m).unwrap(), c);
        assert!(svm.predict_proba(m).unwrap()[c] > 0.8);
    }
}

#[test]
fn xor_needs_the_rbf_nonlinearity() {
    // Label = quadrant parity: (+,+) and (-,-) are class 0, (+,-) and (-,+) class 1.
    let (x, q) = blobs(&[[1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0]], 25, 0.3, 2);
    let y: Vec<usize> = q.iter().map(|&c| c / 2).collect();
    let rbf = SvmParams { c: 10.0, gamma: 1.0, ..SvmParams::default() };
    let svm = train(&x, &y, &names(2), &rbf).unwrap();
    assert!(training_accuracy(&svm, &x, &y) > 0.97);
    for (p, c) in [([1.0, 1.0], 0), ([-1.0, -1.0], 0), ([1.0, -1.0], 1), ([-1.0, 1.0], 1)] {
        assert_eq!(svm.predict(&p).unwrap(), c);
    }
    // With a tiny gamma the kernel is almost linear (exp(-g d) ~ 1 - g d), and no linear rule
    // does better than about chance on XOR.
    let flat = SvmParams { c: 1.0, gamma: 1e-4, ..SvmParams::default() };
    let svm = train(&x, &y, &names(2), &flat).unwrap();
    assert!(training_accuracy(&svm, &x, &y) < 0.8);
}

// ---------------------------------------------------------------------------------------------
// The SMO dual solution
// ---------------------------------------------------------------------------------------------

/// Decision values at the training points, `f_i = sum_j alpha_j y_j K_ij - rho`.
fn train_decisions(k: &Matrix, y: &[f64], sol: &BinarySolution) -> Vec<f64> {
    (0..y.len())
        .map(|i| (0..y.len()).map(|j| sol.alpha[j] * y[j] * k.get(i, j)).sum::<f64>() - sol.rho)
        .collect()
}

#[test]
fn smo_solution_satisfies_the_kkt_conditions() {
    // Two overlapping blobs, so that there are bounded, free and zero multipliers.
    let (x, q) = blobs(&[[0.0, 0.0], [1.0, 0.5]], 30, 0.6, 3);
    let y: Vec<f64> = q.iter().map(|&c| if c == 0 { 1.0 } else { -1.0 }).collect();
    let k = rbf_matrix(&x, 0.5);
    let c = 2.0;
    let tol = 1e-6;
    let sol = solve_binary(&k, &y, c, tol, 1_000_000).unwrap();
    assert!(sol.converged);
    assert!(sol.violation < tol);
    let f = train_decisions(&k, &y, &sol);
    let (mut free, mut at_c, mut zero) = (0, 0, 0);
    for i in 0..y.len() {
        let a = sol.alpha[i];
        assert!((0.0..=c).contains(&a), "alpha {i} = {a}");
        let margin = y[i] * f[i];
        // The stopping rule bounds the violation of every pair by tol, so each margin condition
        // holds within tol (in units of y f).
        if a <= 0.0 {
            zero += 1;
            assert!(margin >= 1.0 - tol, "alpha = 0 but y f = {margin}");
        } else if a >= c {
            at_c += 1;
            assert!(margin <= 1.0 + tol, "alpha = C but y f = {margin}");
        } else {
            free += 1;
            assert_abs_diff_eq!(margin, 1.0, epsilon = tol);
        }
    }
    assert!(free > 0 && at_c > 0 && zero > 0, "free {free}, at C {at_c}, zero {zero}");
    let sum: f64 = sol.alpha.iter().zip(&y).map(|(a, y)| a * y).sum();
    assert_abs_diff_eq!(sum, 0.0, epsilon = 1e-10);
    // The reported objective is 1/2 a'Qa - e'a.
    let quad: f64 = (0..y.len())
        .flat_map(|i| (0..y.len()).map(move |j| (i, j)))
        .map(|(i, j)| sol.alpha[i] * sol.alpha[j] * y[i] * y[j] * k.get(i, j))
        .sum();
    assert_abs_diff_eq!(sol.objective, 0.5 * quad - sol.alpha.iter().sum::<f64>(), epsilon = 1e-9);
}

/// Euclidean projection onto `{0 <= a <= C, y'a = 0}`: `a = clip(v - lambda y, 0, C)` with
/// `lambda` found by bisection (`y' a(lambda)` is non-increasing in `lambda`).
fn project(v: &[f64], y: &[f64], c: f64) -> Vec<f64> {
    let at = |lam: f64| -> Vec<f64> {
        v.iter().zip(y).map(|(vi, yi)| (vi - lam * yi).clamp(0.0, c)).collect()
    };
    let g = |lam: f64| -> f64 { at(lam).iter().zip(y).map(|(a, y)| a * y).sum() };
    let (mut lo, mut hi) = (-1e6, 1e6);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(0.5 * (lo + hi))
}

#[test]
fn smo_agrees_with_projected_gradient_on_eight_points() {
    let (x, q) = blobs(&[[0.0, 0.0], [0.8, 0.8]], 4, 0.5, 4);
    let y: Vec<f64> = q.iter().map(|&c| if c == 0 { 1.0 } else { -1.0 }).collect();
    let k = rbf_matrix(&x, 1.0);
    let c = 1.5;
    let sol = solve_binary(&k, &y, c, 1e-10, 1_000_000).unwrap();
    // Projected gradient on the same dual, step 1 / (largest eigenvalue bound = trace).
    let l = y.len();
    let step = 1.0 / l as f64;
    let mut a = vec![0.0; l];
    for _ in 0..100_000 {
        let grad: Vec<f64> = (0..l)
            .map(|i| (0..l).map(|j| y[i] * y[j] * k.get(i, j) * a[j]).sum::<f64>() - 1.0)
            .collect();
        let v: Vec<f64> = a.iter().zip(&grad).map(|(ai, gi)| ai - step * gi).collect();
        a = project(&v, &y, c);
    }
    // The RBF Gram matrix of distinct points is positive definite, so the dual optimum is unique.
    for (smo, pg) in sol.alpha.iter().zip(&a) {
        assert_abs_diff_eq!(smo, pg, epsilon = 1e-6);
    }
    // The offset from the free multipliers of the PG solution: y_i f(x_i) = 1 there, so
    // rho = sum_j a_j y_j K_ij - y_i.
    let free: Vec<usize> = (0..l).filter(|&i| a[i] > 1e-3 && a[i] < c - 1e-3).collect();
    assert!(!free.is_empty());
    let rho_pg = free
        .iter()
        .map(|&i| (0..l).map(|j| a[j] * y[j] * k.get(i, j)).sum::<f64>() - y[i])
        .sum::<f64>()
        / free.len() as f64;
    assert_abs_diff_eq!(sol.rho, rho_pg, epsilon = 1e-6);
    // Decision functions at a few new points.
    for p in [[0.3, 0.1], [0.5, 0.9], [-0.4, 0.2]] {
        let w = |alpha: &[f64]| -> f64 {
            (0..l)
                .map(|j| {
                    let d = (x[j][0] - p[0]).powi(2) + (x[j][1] - p[1]).powi(2);
                    alpha[j] * y[j] * (-d).exp()
                })
                .sum()
        };
        assert_abs_diff_eq!(w(&sol.alpha) - sol.rho, w(&a) - rho_pg, epsilon = 1e-6);
    }
}

// ---------------------------------------------------------------------------------------------
// Probabilities and the stored model
// ---------------------------------------------------------------------------------------------

fn three_class_model() -> &'static (Svm, Vec<Vec<f64>>, Vec<usize>) {
    static MODEL: OnceLock<(Svm, Vec<Vec<f64>>, Vec<usize>)> = OnceLock::new();
    MODEL.get_or_init(|| {
        let (x, y) = blobs(&[[0.0, 0.0], [2.0, 0.0], [1.0, 1.7]], 40, 0.7, 5);
        let params = SvmParams { c: 2.0, gamma: 0.5, ..SvmParams::default() };
        (train(&x, &y, &names(3), &params).unwrap(), x, y)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn probabilities_are_a_distribution(px in -4.0f64..6.0, py in -4.0f64..6.0) {
        let (svm, _, _) = three_class_model();
        let p = svm.predict_proba(&[px, py]).unwrap();
        prop_assert_eq!(p.len(), 3);
        for &v in &p {
            prop_assert!((0.0..=1.0).contains(&v));
        }
        prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn probabilities_agree_with_the_vote_on_clear_cases() {
    let (svm, x, y) = three_class_model();
    let mut agree = 0;
    for v in x {
        let p = svm.predict_proba(v).unwrap();
        let arg = (0..3).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
        agree += usize::from(arg == svm.predict(v).unwrap());
    }
    // Vote and argmax differ only near the boundaries.
    assert!(agree as f64 / x.len() as f64 > 0.95);
    assert!(training_accuracy(svm, x, y) > 0.8);
    // Confident at the centre of class 0; far from all data the RBF decision values decay to
    // their offsets and the probabilities flatten, but class 0 still leads on its side.
    assert!(svm.predict_proba(&[0.0, 0.0]).unwrap()[0] > 0.9);
    let far = svm.predict_proba(&[-1.5, -1.0]).unwrap();
    assert!(far[0] > 0.5 && far[0] < 0.9, "{far:?}");
}

#[test]
fn model_round_trips_through_serde_and_checks_itself() {
    let (svm, x, _) = three_class_model();
    let text = toml::to_string(svm).unwrap();
    let back: Svm = toml::from_str(&text).unwrap();
    assert_eq!(&back, svm);
    for v in x.iter().take(10) {
        assert_eq!(back.predict_proba(v).unwrap(), svm.predict_proba(v).unwrap());
    }
    assert_eq!(back.classes(), names(3).as_slice());
    // A support index out of range is refused on load.
    let mut value: toml::Value = toml::from_str(&text).unwrap();
    let n_sv = svm.n_support_vectors() as i64;
    value["pairs"][0]["support"][0] = toml::Value::Integer(n_sv);
    let err = toml::from_str::<Svm>(&toml::to_string(&value).unwrap()).unwrap_err();
    assert!(err.to_string().contains("out of range"), "{err}");
}

#[test]
fn prediction_rejects_bad_vectors() {
    let (svm, _, _) = three_class_model();
    assert!(matches!(
        svm.predict(&[1.0]),
        Err(ClassifyError::RaggedFeatures { expected: 2, got: 1, .. })
    ));
    assert!(matches!(
        svm.predict_proba(&[1.0, f64::NAN]),
        Err(ClassifyError::NonFiniteFeature { feature: 1, .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Folds and determinism
// ---------------------------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn grouped_folds_never_split_a_group(
        groups in prop::collection::vec(0usize..7, 12..40),
        folds in 2usize..6,
        seed in 0u64..1000,
    ) {
        let n = groups.len();
        let mut r = rng(seed);
        // Labels alternate, so every class has at least 6 samples.
        let y: Vec<usize> = (0..n).map(|i| i % 2).collect();
        let x: Vec<Vec<f64>> =
            y.iter().map(|&c| vec![c as f64 + 0.3 * normal(&mut r), normal(&mut r)]).collect();
        let g: Vec<String> = groups.iter().map(|v| format!("g{v}")).collect();
        let params = CvParams {
            folds,
            c_grid: vec![1.0],
            gamma_grid: vec![1.0],
            seed,
            ..CvParams::default()
        };
        let mut distinct = groups.clone();
        distinct.sort_unstable();
        distinct.dedup();
        match cross_validate(&x, &y, &names(2), Some(&g), &params) {
            Ok(report) => {
                for i in 0..n {
                    for j in 0..n {
                        if groups[i] == groups[j] {
                            prop_assert_eq!(report.folds[i], report.folds[j]);
                        }
                    }
                }
                // min(folds, groups) folds, every one used.
                let used = report.folds.iter().max().unwrap() + 1;
                prop_assert_eq!(used, folds.min(distinct.len()));
                for f in 0..used {
                    prop_assert!(report.folds.contains(&f));
                }
                prop_assert_eq!(report.confusion.total(), n);
            }
            Err(ClassifyError::TooFewGroups { groups }) => prop_assert!(groups < 2),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

#[test]
fn grouped_folds_are_balanced_greedily() {
    // Group sizes 5, 4, 3, 3, 1 into 2 folds: 5 -> A, 4 -> B, 3 -> B (7), 3 -> A (8), 1 -> B (8).
    let sizes = [5, 4, 3, 3, 1];
    let g: Vec<String> =
        sizes.iter().enumerate().flat_map(|(k, &s)| vec![format!("t{k}"); s]).collect();
    let n = g.len();
    let y: Vec<usize> = (0..n).map(|i| i % 2).collect();
    let x: Vec<Vec<f64>> = y.iter().map(|&c| vec![c as f64]).collect();
    let params =
        CvParams { folds: 2, c_grid: vec![1.0], gamma_grid: vec![1.0], ..CvParams::default() };
    let report = cross_validate(&x, &y, &names(2), Some(&g), &params).unwrap();
    let in_fold0 = report.folds.iter().filter(|&&f| f == 0).count();
    assert_eq!(in_fold0.max(n - in_fold0), 8);
}

#[test]
fn stratified_folds_spread_every_class() {
    let (x, y) = blobs(&[[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]], 20, 0.5, 6);
    let params =
        CvParams { folds: 5, c_grid: vec![1.0], gamma_grid: vec![1.0], ..CvParams::default() };
    let report = cross_validate(&x, &y, &names(3), None, &params).unwrap();
    for f in 0..5 {
        for c in 0..3 {
            let m = (0..60).filter(|&i| report.folds[i] == f && y[i] == c).count();
            assert_eq!(m, 4, "fold {f} class {c}");
        }
    }
    // Another seed gives another split of the same sizes.
    let other = cross_validate(&x, &y, &names(3), None, &CvParams { seed: 9, ..params }).unwrap();
    assert_ne!(other.folds, report.folds);
}

fn overlapping_data() -> (Vec<Vec<f64>>, Vec<usize>, Vec<String>) {
    let (x, y) = blobs(&[[0.0, 0.0], [1.2, 0.0], [0.6, 1.0]], 30, 0.5, 7);
    let groups = (0..x.len()).map(|i| format!("traverse{}", i % 9)).collect();
    (x, y, groups)
}

fn run_in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn reports_do_not_depend_on_the_thread_count() {
    let (x, y, g) = overlapping_data();
    let params = CvParams {
        folds: 4,
        c_grid: vec![0.5, 8.0],
        gamma_grid: vec![0.5, 4.0],
        seed: 3,
        ..CvParams::default()
    };
    let run = |threads: usize| -> (CvReport, CvReport, Svm) {
        run_in_pool(threads, || {
            let grouped = cross_validate(&x, &y, &names(3), Some(&g), &params).unwrap();
            let plain = cross_validate(&x, &y, &names(3), None, &params).unwrap();
            let svm = train(&x, &y, &names(3), &grouped.best).unwrap();
            (grouped, plain, svm)
        })
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two);
    // Overlapping classes: neither trivial nor hopeless.
    assert!(one.0.accuracy > 0.5 && one.0.accuracy < 1.0, "{}", one.0.accuracy);
    // And the same seed in the same pool gives the same report again.
    assert_eq!(run(2).0, one.0);
}

#[test]
fn every_kernel_path_gives_the_same_model() {
    // 3000 samples: the Gram matrix is 72 MB and each binary problem (all samples) 72 MB too.
    // cache_mb = 1: rows on demand behind the LRU cache; 100 on 2 threads: the shared Gram
    // matrix, rows gathered from it (50 MB per problem is too little for a copy); 256: the
    // shared Gram matrix and a dense copy per problem. The kernel values are bit-identical, and
    // so are the models.
    let (x, y) = blobs(&[[0.0, 0.0], [1.0, 0.0]], 1500, 0.6, 8);
    let base = SvmParams { c: 1.0, gamma: 1.0, probability_folds: 0, ..SvmParams::default() };
    let fit = |cache_mb: usize| {
        let p = SvmParams { cache_mb, ..base.clone() };
        run_in_pool(2, || train(&x, &y, &names(2), &p).unwrap())
    };
    let dense = fit(256);
    for other in [fit(1), fit(100)] {
        assert_eq!(other.n_support_vectors(), dense.n_support_vectors());
        for v in x.iter().step_by(7) {
            assert!(other.decision_values(v).unwrap() == dense.decision_values(v).unwrap());
            assert!(other.predict_proba(v).unwrap() == dense.predict_proba(v).unwrap());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The confusion matrix
// ---------------------------------------------------------------------------------------------

#[test]
fn confusion_rows_are_emission_probabilities() {
    let cm =
        ConfusionMatrix::new(names(3), vec![vec![7, 3, 0], vec![0, 10, 0], vec![0, 0, 0]]).unwrap();
    assert_abs_diff_eq!(cm.accuracy(), 17.0 / 20.0, epsilon = 1e-15);
    let b = cm.row_normalised(0.5).unwrap();
    for row in &b {
        assert_abs_diff_eq!(row.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
        assert!(row.iter().all(|&v| v > 0.0));
    }
    // (7 + 0.5) / (10 + 1.5); an empty row is uniform.
    assert_abs_diff_eq!(b[0][0], 7.5 / 11.5, epsilon = 1e-15);
    assert_abs_diff_eq!(b[2][1], 1.0 / 3.0, epsilon = 1e-15);
    let b0 = cm.row_normalised(0.0).unwrap();
    assert_abs_diff_eq!(b0[0][2], 0.0, epsilon = 0.0);
    assert_abs_diff_eq!(b0[2][2], 1.0 / 3.0, epsilon = 1e-15);
    assert!(cm.row_normalised(-1.0).is_err());
    assert!(cm.row_normalised(f64::NAN).is_err());
    // A ragged table is not a confusion matrix.
    let ragged = ConfusionMatrix::new(names(2), vec![vec![1, 2]]).unwrap_err();
    assert_eq!(ragged.to_string(), "counts: expected 2 rows (one per class), got 1");
    let table = cm.to_string();
    assert_eq!(table.lines().count(), 4);
    assert!(table.lines().nth(1).unwrap().ends_with("10"));
}

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

#[test]
fn bad_input_is_reported_with_its_numbers() {
    let p = SvmParams::default();
    let x = vec![vec![0.0, 0.0], vec![0.1, 0.0], vec![1.0, 1.0], vec![1.1, 1.0]];
    let y = [0, 0, 1, 1];
    let n2 = names(2);
    assert!(matches!(train(&[], &[], &n2, &p), Err(ClassifyError::EmptyInput { .. })));
    assert!(matches!(
        train(&x, &y[..3], &n2, &p),
        Err(ClassifyError::LengthMismatch { expected: 4, got: 3, .. })
    ));
    let mut ragged = x.clone();
    ragged[2] = vec![1.0];
    assert!(matches!(
        train(&ragged, &y, &n2, &p),
        Err(ClassifyError::RaggedFeatures { sample: 2, expected: 2, got: 1 })
    ));
    let mut nan = x.clone();
    nan[3][1] = f64::NAN;
    assert!(matches!(
        train(&nan, &y, &n2, &p),
        Err(ClassifyError::NonFiniteFeature { sample: 3, feature: 1, .. })
    ));
    assert!(matches!(
        train(&x, &[0, 0, 1, 2], &n2, &p),
        Err(ClassifyError::LabelOutOfRange { sample: 3, label: 2, classes: 2 })
    ));
    assert!(matches!(
        train(&x, &[0, 0, 0, 1], &n2, &p),
        Err(ClassifyError::ClassTooSmall { count: 1, needed: 2, .. })
    ));
    assert!(matches!(
        train(&x, &y, &names(1), &p),
        Err(ClassifyError::TooFewClasses { classes: 1 })
    ));
    let dup = vec!["rock".to_string(), "rock".to_string()];
    assert!(matches!(train(&x, &y, &dup, &p), Err(ClassifyError::DuplicateClassName { .. })));
    for bad in [
        SvmParams { c: 0.0, ..p.clone() },
        SvmParams { gamma: f64::NAN, ..p.clone() },
        SvmParams { tolerance: -1.0, ..p.clone() },
        SvmParams { max_iter: 0, ..p.clone() },
        SvmParams { probability_folds: 1, ..p.clone() },
    ] {
        assert!(matches!(train(&x, &y, &n2, &bad), Err(ClassifyError::InvalidParameter { .. })));
    }

    // Stratified CV names the class that is too small for the folds.
    let cv = CvParams { folds: 3, ..CvParams::default() };
    let err = cross_validate(&x, &y, &n2, None, &cv).unwrap_err();
    assert_eq!(
        err,
        ClassifyError::ClassTooSmall {
            class: "unit0".to_string(),
            count: 2,
            needed: 3,
            reason: "stratified cross-validation puts every class in every fold",
        }
    );
    assert!(err.to_string().contains("\"unit0\" has 2 samples, at least 3"), "{err}");
    let one_group = vec!["t".to_string(); 4];
    assert_eq!(
        cross_validate(&x, &y, &n2, Some(&one_group), &cv).unwrap_err(),
        ClassifyError::TooFewGroups { groups: 1 }
    );
    assert!(matches!(
        cross_validate(&x, &y, &n2, Some(&one_group[..2]), &cv),
        Err(ClassifyError::LengthMismatch { expected: 4, got: 2, .. })
    ));
    for bad in [
        CvParams { folds: 1, ..CvParams::default() },
        CvParams { c_grid: vec![], ..CvParams::default() },
        CvParams { gamma_grid: vec![1.0, -2.0], ..CvParams::default() },
    ] {
        assert!(matches!(
            cross_validate(&x, &y, &n2, None, &bad),
            Err(ClassifyError::InvalidParameter { .. })
        ));
    }

    // The binary solver checks its own input.
    let k = Matrix::from_rows(&[[1.0, 0.5], [0.5, 1.0]]).unwrap();
    assert!(solve_binary(&k, &[1.0, 1.0], 1.0, 1e-3, 100).is_err());
    assert!(solve_binary(&k, &[1.0, 0.5], 1.0, 1e-3, 100).is_err());
    assert!(solve_binary(&k, &[1.0, -1.0, 1.0], 1.0, 1e-3, 100).is_err());
    assert!(solve_binary(&k, &[1.0, -1.0], 0.0, 1e-3, 100).is_err());
}
