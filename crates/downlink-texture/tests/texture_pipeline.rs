//! The texture pipeline end to end on synthetic textures, k-means, and (when the shared data
//! folder is present) on real Curiosity Navcam images split by site.

use approx::assert_abs_diff_eq;
use downlink_texture::classify::CvParams;
use downlink_texture::texture::pipeline::{self, FeatureParams, PipelineError};
use downlink_texture::texture::textons::{kmeans, KMeansParams};
use downlink_texture::texture::Mr8;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

mod common;

/// The synthetic textures of [`common::synth`], named `c{class}_{i}.png`.
fn synth(dir: &Path, class: usize, n: usize, rng: &mut ChaCha8Rng) -> Vec<PathBuf> {
    common::synth(dir, "", class, n, rng)
}

/// A fresh folder under the system temporary folder, removed with its files when dropped.
fn tempdir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("downlink-{name}-")).tempdir().unwrap()
}

#[test]
fn synthetic_textures_are_told_apart() {
    let tmp = tempdir("synth");
    let dir = tmp.path();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (mut paths, mut labels) = (Vec::new(), Vec::new());
    for c in 0..3 {
        let p = synth(dir, c, 24, &mut rng);
        labels.extend(std::iter::repeat_n(c, p.len()));
        paths.extend(p);
    }
    let classes: Vec<String> = ["stripes", "noise", "checkerboard"].map(String::from).to_vec();
    let features = FeatureParams {
        crop: "full".into(),
        kmeans: KMeansParams { k: 8, max_iter: 50 },
        texton_images: 30,
        samples_per_image: 300,
        seed: 2,
        ..FeatureParams::default()
    };
    let cv = CvParams {
        folds: 4,
        c_grid: vec![1.0, 16.0],
        gamma_grid: vec![1.0, 8.0],
        seed: 2,
        ..CvParams::default()
    };
    let mr8 = Mr8::rfs();
    let (clf, report, x) =
        pipeline::train(&mr8, &paths, &labels, &classes, None, &features, &cv, &|_| {}).unwrap();
    assert!(report.accuracy >= 0.9, "CV accuracy {}", report.accuracy);
    for h in &x {
        assert_abs_diff_eq!(h.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
    }
    // The emission matrix: rows sum to 1, no zero entry, diagonal dominant.
    for (i, row) in clf.emission().iter().enumerate() {
        assert_abs_diff_eq!(row.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
        assert!(row.iter().all(|&p| p > 0.0));
        assert!(row[i] > 0.5);
    }
    // Fresh images of each class.
    let mut test = Vec::new();
    let mut truth = Vec::new();
    let test_dir = tempdir("synth-test");
    for c in 0..3 {
        let p: Vec<PathBuf> = synth(test_dir.path(), c, 8, &mut rng);
        truth.extend(std::iter::repeat_n(c, p.len()));
        test.extend(p);
    }
    let probs = clf.classify_images(&mr8, &test, &|_| {}).unwrap();
    let right = probs.iter().zip(&truth).filter(|(p, &t)| (0..3).all(|j| p[t] >= p[j])).count();
    assert!(right as f64 / truth.len() as f64 >= 0.9, "{right} of {}", truth.len());
    for p in &probs {
        assert_abs_diff_eq!(p.iter().sum::<f64>(), 1.0, epsilon = 1e-9);
    }
}

#[test]
fn bad_images_are_errors_naming_the_file() {
    let tmp = tempdir("bad");
    let dir = tmp.path();
    let corrupt = dir.join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let missing = dir.join("missing.png");
    let mr8 = Mr8::rfs();
    let t = downlink_texture::texture::textons::Textons::new(8, vec![0.0; 16], 0, 0.0).unwrap();
    for p in [corrupt, missing] {
        let e = pipeline::histograms(
            &mr8,
            &t,
            downlink_texture::texture::Crop::Full,
            std::slice::from_ref(&p),
            &|_| {},
        )
        .unwrap_err();
        assert!(matches!(e, PipelineError::Texture(_)));
        assert!(e.to_string().contains(&p.display().to_string()), "{e}");
    }
    assert!(pipeline::crop_from_spec("bottom:1.5").is_err());
}

#[test]
fn kmeans_is_seeded_and_thread_independent() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    // Three clusters in 8 dimensions, 20,000 points (several parallel chunks).
    let centres = [[0.0; 8], [5.0; 8], [-5.0; 8]];
    let mut pts = Vec::new();
    for i in 0..20_000 {
        for v in centres[i % 3] {
            pts.push(v + rng.gen_range(-0.5..0.5));
        }
    }
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            kmeans(
                &pts,
                8,
                &KMeansParams { k: 3, max_iter: 100 },
                &mut ChaCha8Rng::seed_from_u64(9),
            )
            .unwrap()
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a, b);
    let mut firsts: Vec<f64> = (0..3).map(|j| a.centre(j)[0]).collect();
    firsts.sort_by(f64::total_cmp);
    for (got, want) in firsts.iter().zip([-5.0, 0.0, 5.0]) {
        assert_abs_diff_eq!(*got, want, epsilon = 0.02);
    }
    assert!(kmeans(&[1.0, 2.0], 1, &KMeansParams { k: 3, max_iter: 10 }, &mut rng).is_err());
    assert!(kmeans(&[1.0, f64::NAN], 1, &KMeansParams { k: 1, max_iter: 10 }, &mut rng).is_err());
}

/// `$DOWNLINK_DATA`, checked to hold the AI4Mars manifest; panics with what is missing (the
/// `data_*` tests are ignored unless asked for, so this only runs on request).
fn shared_data() -> PathBuf {
    let Some(dir) = std::env::var_os("DOWNLINK_DATA") else {
        panic!("needs DOWNLINK_DATA (the shared data folder, see docs/data.md): it is not set");
    };
    let dir = PathBuf::from(dir);
    let manifest = dir.join("ai4mars/manifest.csv");
    assert!(manifest.is_file(), "needs {} (DOWNLINK_DATA/ai4mars): not found", manifest.display());
    dir
}

/// Real Curiosity Navcam images: train on some sites, test on sites never seen. A reduced run
/// (two images in three per site, every third site held out) to keep CI short; the README's
/// figures come from `bench/texture_eval.sh` on the full set.
#[test]
#[ignore = "needs DOWNLINK_DATA (the shared data folder)"]
fn data_ai4mars_held_out_sites() {
    let data = shared_data();
    let table = downlink_core::io::read_table(&data.join("ai4mars/manifest.csv")).unwrap();
    let (f, l, s) = (
        table.require("file").unwrap(),
        table.require("label").unwrap(),
        table.require("site").unwrap(),
    );
    let classes: Vec<String> = ["bedrock", "sand", "soil"].map(String::from).to_vec();
    let mut sites: Vec<String> = table.records.iter().map(|r| r[s].clone()).collect();
    sites.dedup();
    let mut train = (Vec::new(), Vec::new(), Vec::new());
    let mut test = (Vec::new(), Vec::new());
    for (i, r) in table.records.iter().enumerate() {
        let Some(c) = classes.iter().position(|c| *c == r[l]) else { continue };
        let path = data.join("ai4mars/images").join(&r[f]);
        let site_no = sites.iter().position(|x| *x == r[s]).unwrap();
        if site_no % 3 == 2 {
            if i % 2 == 0 {
                test.0.push(path);
                test.1.push(c);
            }
        } else if i % 3 != 0 {
            train.0.push(path);
            train.1.push(c);
            train.2.push(r[s].clone());
        }
    }
    let features = FeatureParams { texton_images: 60, seed: 1, ..FeatureParams::default() };
    let cv = CvParams {
        folds: 5,
        c_grid: vec![8.0, 128.0],
        gamma_grid: vec![0.5, 2.0],
        seed: 1,
        ..CvParams::default()
    };
    let mr8 = Mr8::rfs();
    let (clf, report, _) = pipeline::train(
        &mr8,
        &train.0,
        &train.1,
        &classes,
        Some(("site", &train.2)),
        &features,
        &cv,
        &|_| {},
    )
    .unwrap();
    let probs = clf.classify_images(&mr8, &test.0, &|_| {}).unwrap();
    let right = probs.iter().zip(&test.1).filter(|(p, &t)| (0..3).all(|j| p[t] >= p[j])).count();
    let acc = right as f64 / test.1.len() as f64;
    eprintln!(
        "ai4mars reduced: {} train, {} test images; CV {:.3}, held-out sites {:.3}",
        train.0.len(),
        test.0.len(),
        report.accuracy,
        acc
    );
    // The seed paper's Atacama classifier reached 82-88.5% on test traverses; the full run of
    // bench/texture_eval.sh gives about 92% here. A reduced run must still clear 80%.
    assert!(report.accuracy > 0.8 && acc > 0.8, "CV {} test {acc}", report.accuracy);
}
