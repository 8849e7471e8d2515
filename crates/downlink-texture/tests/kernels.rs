//! The SVM kernels: hand-computed values, symmetry, positive semi-definiteness on random
//! histograms, and a trained model's decision values against a brute-force kernel sum.

use approx::assert_abs_diff_eq;
use downlink_texture::classify::{
    cross_validate, train, ClassifyError, CvParams, Kernel, SvmParams,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `n` random L1 histograms of `dim` bins, some bins exactly zero.
fn histograms(n: usize, dim: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| {
            let mut h: Vec<f64> =
                (0..dim).map(|_| if rng.gen_bool(0.2) { 0.0 } else { rng.gen::<f64>() }).collect();
            let s: f64 = h.iter().sum::<f64>().max(1e-300);
            h.iter_mut().for_each(|v| *v /= s);
            h
        })
        .collect()
}

#[test]
fn hand_computed_values() {
    // x = (0.1, 0.3, 0.6, 0), z = (0.3, 0.3, 0.2, 0.2):
    // chi2 distance = 0.04/0.4 + 0 + 0.16/0.8 + 0.04/0.2 = 0.1 + 0.2 + 0.2 = 0.5 (last term: 0.2^2 / 0.2)
    // squared distance = 0.04 + 0 + 0.16 + 0.04 = 0.24; intersection = 0.1 + 0.3 + 0.2 + 0 = 0.6.
    let x = [0.1, 0.3, 0.6, 0.0];
    let z = [0.3, 0.3, 0.2, 0.2];
    assert_abs_diff_eq!(Kernel::Chi2.eval(&x, &z, 2.0), (-1.0f64).exp(), epsilon = 1e-15);
    assert_abs_diff_eq!(Kernel::Rbf.eval(&x, &z, 0.5), (-0.12f64).exp(), epsilon = 1e-15);
    assert_abs_diff_eq!(Kernel::Intersection.eval(&x, &z, 7.0), 0.6, epsilon = 1e-15);
    // Terms with x_i + z_i = 0 are 0: K(x, x) = 1 for chi2 even with empty bins.
    assert_eq!(Kernel::Chi2.eval(&x, &x, 3.0), 1.0);
    assert_eq!(Kernel::Chi2.eval(&[0.0, 0.0], &[0.0, 0.0], 3.0), 1.0);
    assert_abs_diff_eq!(Kernel::Intersection.eval(&x, &x, 1.0), 1.0, epsilon = 1e-15);
    // Names round-trip through serde and FromStr.
    for k in Kernel::ALL {
        assert_eq!(k.name().parse::<Kernel>().unwrap(), k);
        assert_eq!(serde_json::to_string(&k).unwrap(), format!("\"{}\"", k.name()));
    }
    assert!("linear".parse::<Kernel>().is_err());
}

/// Cholesky of `a + jitter I`; `false` when a pivot is not positive.
fn cholesky_ok(a: &[Vec<f64>], jitter: f64) -> bool {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j] + if i == j { jitter } else { 0.0 };
            s -= l[i][..j].iter().zip(&l[j][..j]).map(|(a, b)| a * b).sum::<f64>();
            if i == j {
                if s <= 0.0 {
                    return false;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    true
}

#[test]
fn gram_matrices_are_symmetric_and_positive_semi_definite() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..5 {
        let x = histograms(40, 16, &mut rng);
        for kernel in Kernel::ALL {
            for gamma in [0.5, 4.0, 50.0] {
                let g: Vec<Vec<f64>> = x
                    .iter()
                    .map(|a| x.iter().map(|b| kernel.eval(a, b, gamma)).collect())
                    .collect();
                for (i, row) in g.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        assert_eq!(v.to_bits(), g[j][i].to_bits(), "{kernel} not symmetric");
                    }
                }
                // Smallest eigenvalue >= -1e-9 (Cholesky of G + 1e-9 I succeeds).
                assert!(cholesky_ok(&g, 1e-9), "{kernel} gamma {gamma} trial {trial} not PSD");
            }
        }
    }
    // A matrix with a clearly negative eigenvalue fails the check (the check has teeth).
    assert!(!cholesky_ok(&[vec![1.0, 2.0], vec![2.0, 1.0]], 1e-9));
}

/// Three classes of histograms told apart by their small bins.
fn problem(rng: &mut ChaCha8Rng, per_class: usize) -> (Vec<Vec<f64>>, Vec<usize>, Vec<String>) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for c in 0..3 {
        for _ in 0..per_class {
            let mut h: Vec<f64> =
                (0..8).map(|b| rng.gen::<f64>() + if b % 3 == c { 0.8 } else { 0.0 }).collect();
            let s: f64 = h.iter().sum();
            h.iter_mut().for_each(|v| *v /= s);
            x.push(h);
            y.push(c);
        }
    }
    (x, y, ["a", "b", "c"].map(String::from).to_vec())
}

#[test]
fn decision_values_are_the_brute_force_kernel_sums() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (x, y, names) = problem(&mut rng, 15);
    for kernel in Kernel::ALL {
        let params =
            SvmParams { kernel, c: 8.0, gamma: 2.0, probability_folds: 2, ..SvmParams::default() };
        let svm = train(&x, &y, &names, &params).unwrap();
        let v: serde_json::Value = serde_json::to_value(&svm).unwrap();
        assert_eq!(v["params"]["kernel"], kernel.name());
        let sv: Vec<Vec<f64>> = serde_json::from_value(v["support_vectors"].clone()).unwrap();
        let q = &x[7];
        let dec = svm.decision_values(q).unwrap();
        for (p, pair) in v["pairs"].as_array().unwrap().iter().enumerate() {
            let support: Vec<usize> = serde_json::from_value(pair["support"].clone()).unwrap();
            let coef: Vec<f64> = serde_json::from_value(pair["coef"].clone()).unwrap();
            let rho = pair["rho"].as_f64().unwrap();
            let f: f64 = support
                .iter()
                .zip(&coef)
                .map(|(&s, &c)| c * kernel.eval(&sv[s], q, 2.0))
                .sum::<f64>()
                - rho;
            assert_abs_diff_eq!(dec[p], f, epsilon = 1e-12);
        }
        // The model round-trips through JSON.
        let back: downlink_texture::classify::Svm = serde_json::from_value(v).unwrap();
        assert_eq!(back, svm);
    }
}

#[test]
fn on_demand_rows_give_the_same_model_as_the_gram_matrix() {
    // 3 x 140 samples: the 420 x 420 Gram matrix (1.35 MiB) does not fit in 1 MiB.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (x, y, names) = problem(&mut rng, 140);
    for kernel in [Kernel::Chi2, Kernel::Intersection] {
        let p =
            SvmParams { kernel, c: 4.0, gamma: 3.0, probability_folds: 0, ..SvmParams::default() };
        let full = train(&x, &y, &names, &p).unwrap();
        let small = train(&x, &y, &names, &SvmParams { cache_mb: 1, ..p }).unwrap();
        // Equal but for the memory budget they record.
        let mut a = serde_json::to_value(&full).unwrap();
        let mut b = serde_json::to_value(&small).unwrap();
        a["params"]["cache_mb"] = 0.into();
        b["params"]["cache_mb"] = 0.into();
        assert_eq!(a, b, "{kernel}");
    }
}

#[test]
fn histogram_kernels_reject_negative_features_and_old_params_are_rbf() {
    let x = vec![vec![0.5, 0.5], vec![0.2, -0.1], vec![0.9, 0.1], vec![0.1, 0.9]];
    let y = [0, 0, 1, 1];
    let names = ["a", "b"].map(String::from);
    let p = SvmParams { kernel: Kernel::Chi2, probability_folds: 0, ..SvmParams::default() };
    let e = train(&x, &y, &names, &p).unwrap_err();
    assert!(matches!(e, ClassifyError::NegativeFeature { sample: 1, feature: 1, .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "sample 1: feature 1 is -0.1; the chi2 kernel needs non-negative features"
    );
    let cv = CvParams { folds: 2, svm: p.clone(), ..CvParams::default() };
    assert!(cross_validate(&x, &y, &names, None, &cv).is_err());
    // Parameters without a kernel field (files written before kernels were selectable): RBF.
    let old: SvmParams = serde_json::from_str(r#"{"c": 2.0, "gamma": 4.0}"#).unwrap();
    assert_eq!(old.kernel, Kernel::Rbf);
    assert!(serde_json::from_str::<SvmParams>(r#"{"kernel": "linear"}"#).is_err());
}

#[test]
fn the_search_picks_the_best_cross_validated_configuration() {
    use downlink_texture::texture::pipeline::Normalisation;
    use downlink_texture::texture::search::{search_features, SearchSpace};
    // Two classes whose histograms differ only in small bins (0.05 against 0.01), under two
    // large bins of the same random mass: the Euclidean distance sees mostly the large bins'
    // noise, chi-squared weighs each bin by its mass and sees the small ones.
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let (mut x, mut y, mut groups) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..80 {
        let c = i % 2;
        let mut h = vec![rng.gen_range(0.0..1.0), rng.gen_range(0.0..1.0)];
        for b in 0..10 {
            let on = (b < 5) == (c == 0);
            h.push(if on { 0.05 } else { 0.01 } * rng.gen_range(0.5..1.5));
        }
        let s: f64 = h.iter().sum();
        h.iter_mut().for_each(|v| *v /= s);
        x.push(h);
        y.push(c);
        groups.push(format!("site {}", i / 4));
    }
    let names = ["a", "b"].map(String::from).to_vec();
    let space = SearchSpace {
        textons: vec![12],
        normalisations: vec![Normalisation::L1],
        kernels: Kernel::ALL.to_vec(),
        // One point each, the same for both widths: C = 1, gamma = 1.
        c_grid: vec![1.0],
        rbf_gamma_grid: vec![1.0],
        chi2_gamma_grid: vec![1.0],
        ..SearchSpace::textons()
    };
    let cv = CvParams { folds: 5, ..CvParams::default() };
    let found = search_features(&[(12, &x)], &y, &names, Some(&groups), &space, &cv).unwrap();
    let acc: Vec<f64> = found.results.iter().map(|r| r.cv_accuracy).collect();
    assert_eq!(found.results.len(), 3);
    assert_eq!(found.report.best.kernel, Kernel::Chi2, "{acc:?}");
    assert!(acc[1] >= acc[0] + 0.1, "chi2 should clearly beat the RBF: {acc:?}");
    assert_eq!(found.report.accuracy, acc.iter().copied().fold(0.0, f64::max));
}
