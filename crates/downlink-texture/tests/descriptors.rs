//! A texture classifier whose feature vector combines descriptor families (textons, LBP,
//! grey-level and co-occurrence statistics), at the library level, on synthetic textures:
//! its file round trip, an independent recomputation of its feature vector, and the agreement
//! of its entry points.

use downlink_texture::classify::CvParams;
use downlink_texture::texture::array::predict_grey_images;
use downlink_texture::texture::descriptors::{glcm, grey, lbp, DescriptorSet};
use downlink_texture::texture::pipeline::{
    self, FeatureParams, Normalisation, PipelineError, TextureClassifier, FORMAT_DESCRIPTORS,
};
use downlink_texture::texture::search::{train_search, SearchSpace};
use downlink_texture::texture::textons::KMeansParams;
use downlink_texture::texture::{Crop, GreyImage, Mr8};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

mod common;
use common::synth;

/// A trained combined classifier, the folder of its images, and fresh test images with their
/// classes.
struct Trained {
    _dir: tempfile::TempDir,
    clf: TextureClassifier,
    test: Vec<PathBuf>,
    truth: Vec<usize>,
}

/// Trains a classifier of the single descriptor set `set` (8 Hellinger textons when the set
/// has them; full crop; 3 folds; RBF with `C` in {1, 16} and `gamma` in {1/16, 1/4}) on 8
/// images per class, and makes 4 fresh images per class.
fn trained(set: &str) -> Trained {
    let dir = tempfile::Builder::new().prefix("downlink-descriptors-").tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut paths, mut labels) = (Vec::new(), Vec::new());
    let (mut test, mut truth) = (Vec::new(), Vec::new());
    for c in 0..3 {
        let p = synth(dir.path(), "train_", c, 8, &mut rng);
        labels.extend(std::iter::repeat_n(c, p.len()));
        paths.extend(p);
        let t = synth(dir.path(), "test_", c, 4, &mut rng);
        truth.extend(std::iter::repeat_n(c, t.len()));
        test.extend(t);
    }
    let classes: Vec<String> = ["stripes", "noise", "checkerboard"].map(String::from).to_vec();
    let features = FeatureParams {
        crop: "full".into(),
        kmeans: KMeansParams { k: 8, max_iter: 50 },
        texton_images: 12,
        samples_per_image: 300,
        seed: 3,
        ..FeatureParams::default()
    };
    let space = SearchSpace {
        textons: vec![8],
        normalisations: vec![Normalisation::Hellinger],
        descriptor_sets: vec![set.parse::<DescriptorSet>().unwrap()],
        standardised_c_grid: vec![1.0, 16.0],
        standardised_gamma_grid: vec![1.0 / 16.0, 0.25],
        ..SearchSpace::default()
    };
    let cv = CvParams { folds: 3, seed: 3, ..CvParams::default() };
    let found =
        train_search(&Mr8::rfs(), &paths, &labels, &classes, None, &features, &space, &cv, &|_| {})
            .unwrap();
    Trained { _dir: dir, clf: found.classifier, test, truth }
}

/// A combined classifier (all four families) survives its JSON file: serialised, read back by
/// `from_json` (every check passing), it has the same format, descriptors and classes,
/// serialises to the same text, and gives exactly the same predictions and probabilities on
/// fresh images, which are mostly right.
#[test]
fn combined_classifier_json_round_trip() {
    let t = trained("textons+lbp+grey+glcm");
    let clf = &t.clf;
    assert_eq!(clf.format(), FORMAT_DESCRIPTORS);
    assert_eq!(clf.set().to_string(), "textons+lbp+grey+glcm");
    assert_eq!(clf.descriptors_summary(), "textons+lbp+grey+glcm (8 textons, hellinger)");
    assert!(clf.textons().is_some_and(|x| x.k() == 8));
    let text = serde_json::to_string(clf).unwrap();
    let back = TextureClassifier::from_json(&text, "clf.json").unwrap();
    assert_eq!(back.format(), FORMAT_DESCRIPTORS);
    assert_eq!(back.set(), clf.set());
    assert_eq!(back.descriptors(), clf.descriptors());
    assert_eq!(back.classes(), clf.classes());
    assert_eq!(serde_json::to_string(&back).unwrap(), text);
    let mr8 = Mr8::rfs();
    let a = clf.predict_images(&mr8, &t.test, &|_| {}).unwrap();
    let b = back.predict_images(&mr8, &t.test, &|_| {}).unwrap();
    assert_eq!(a, b);
    let right = a.iter().zip(&t.truth).filter(|((p, _), &y)| *p == y).count();
    assert!(right * 10 >= t.truth.len() * 9, "{right} of {} right", t.truth.len());
    // The provenance every plan shows names the descriptors.
    let prov = back.provenance();
    assert_eq!(prov[0], ("descriptors".into(), back.descriptors_summary()));
}

/// `feature_vector` of a combined classifier is the standardised concatenation of the blocks
/// computed independently: the texton histogram (`pipeline::histograms` with the classifier's
/// textons, square-rooted for Hellinger), `lbp::multiscale_histogram`, `grey::statistics` and
/// `glcm::properties` at the stored parameters, each number `j` of block `f` mapped to
/// `(x_j - mean_j) / (sd_j sqrt(d_f))` with the mean and sd read from the classifier's JSON.
#[test]
fn feature_vector_is_the_standardised_concatenation() {
    let t = trained("textons+lbp+grey+glcm");
    let clf = &t.clf;
    let params = &clf.descriptors().unwrap().params;
    let json = serde_json::to_value(clf).unwrap();
    let st = &json["descriptors"]["standardiser"];
    let floats = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let (mean, sd) = (floats(&st["mean"]), floats(&st["sd"]));
    let blocks: Vec<usize> =
        st["blocks"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap() as usize).collect();
    assert_eq!(blocks, [8, 54, 18, 15]);
    assert_eq!(clf.svm().dim(), 95);
    let mr8 = Mr8::rfs();
    let textons = clf.textons().unwrap();
    for p in &t.test[..6] {
        let fg = GreyImage::load(p).unwrap().crop(Crop::Full).unwrap();
        let mut h =
            pipeline::histograms(&mr8, textons, Crop::Full, std::slice::from_ref(p), &|_| {})
                .unwrap()
                .remove(0);
        assert_eq!(clf.features().normalisation, Normalisation::Hellinger);
        h.iter_mut().for_each(|v| *v = v.sqrt());
        let raw: Vec<Vec<f64>> = vec![
            h,
            lbp::multiscale_histogram(&fg, &params.lbp_scales),
            grey::statistics(&fg, params.grey_bins),
            glcm::properties(&fg, &params.glcm),
        ];
        let lens: Vec<usize> = raw.iter().map(Vec::len).collect();
        assert_eq!(lens, blocks);
        let mut want = Vec::new();
        let mut j = 0;
        for block in &raw {
            let w = (block.len() as f64).sqrt();
            for &x in block {
                want.push((x - mean[j]) / (sd[j] * w));
                j += 1;
            }
        }
        let got = clf.feature_vector(&mr8, &fg).unwrap();
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                "{}: number {i}: {g} vs {w}",
                p.display()
            );
        }
        // And the vector is what the SVM classifies.
        assert_eq!(
            clf.svm().predict_with_proba(&got).unwrap(),
            clf.predict_images(&mr8, std::slice::from_ref(p), &|_| {}).unwrap()[0]
        );
    }
}

/// `classify_histogram` takes a texton histogram, which is not the feature vector of a
/// combined classifier: it is an `InvalidParameter` error naming the descriptors, even for a
/// histogram of the right length; on a texton-only classifier of the same textons it works, and
/// gives the probabilities `predict_images` gives for an image of that histogram.
#[test]
fn classify_histogram_on_a_combined_classifier_is_an_error() {
    let t = trained("textons+lbp");
    let h = vec![1.0 / 8.0; 8];
    let e = t.clf.classify_histogram(&h).unwrap_err();
    assert!(matches!(e, PipelineError::InvalidParameter { .. }), "{e:?}");
    assert!(e.to_string().contains("textons+lbp"), "{e}");
    let alone = trained("textons");
    assert!(alone.clf.descriptors().is_none());
    assert_eq!(alone.clf.format(), pipeline::FORMAT);
    let mr8 = Mr8::rfs();
    let p = &alone.test[..1];
    let h = pipeline::histograms(&mr8, alone.clf.textons().unwrap(), Crop::Full, p, &|_| {})
        .unwrap()
        .remove(0);
    let probs = alone.clf.classify_histogram(&h).unwrap();
    assert_eq!(probs, alone.clf.predict_images(&mr8, p, &|_| {}).unwrap()[0].1);
}

/// For combined classifiers with and without textons, `predict_grey_images` on images decoded
/// into memory gives exactly what `predict_images` gives on their files.
#[test]
fn in_memory_and_file_predictions_agree() {
    let mr8 = Mr8::rfs();
    for set in ["textons+grey+glcm", "lbp+grey"] {
        let t = trained(set);
        assert_eq!(t.clf.set().to_string(), set);
        assert_eq!(t.clf.textons().is_some(), set.starts_with("textons"));
        let from_files = t.clf.predict_images(&mr8, &t.test, &|_| {}).unwrap();
        let images: Vec<GreyImage> = t.test.iter().map(|p| GreyImage::load(p).unwrap()).collect();
        let in_memory = predict_grey_images(&t.clf, &mr8, &images).unwrap();
        assert_eq!(from_files, in_memory, "{set}");
        assert_eq!(in_memory.len(), 12);
    }
}
