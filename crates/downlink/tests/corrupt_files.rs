//! No file content can panic the program: corrupt classifier files, model files and serialised
//! matrices and models give an `Err` whose message names the field at fault.
//!
//! A tiny classifier is trained once on synthetic textures (two classes: stripes and fine
//! noise), serialised, and then corrupted, by a table of targeted corruptions and by a proptest
//! that mutates the JSON value tree at random.

use downlink::classify::CvParams;
use downlink::hmm::{posterior, Evidence, Hmm};
use downlink::io::parse_model;
use downlink::texture::pipeline::{self, FeatureParams, PipelineError, TextureClassifier};
use downlink::texture::textons::KMeansParams;
use downlink::texture::Mr8;
use downlink::Matrix;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FILE: &str = "classifier.json";

/// A fresh folder under the system temporary folder, removed with its files when dropped.
fn tempdir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("downlink-corrupt-{name}-")).tempdir().unwrap()
}

/// A 32x32 grey PNG: class 0 stripes of random period and phase, class 1 uniform noise.
fn texture(path: &Path, class: usize, rng: &mut ChaCha8Rng) {
    let period = rng.gen_range(4.0..7.0);
    let phase = rng.gen_range(0.0..6.3);
    let img = image::GrayImage::from_fn(32, 32, |x, _| {
        let v = if class == 0 {
            (x as f64 * std::f64::consts::TAU / period + phase).sin()
        } else {
            rng.gen_range(-1.0..1.0)
        };
        image::Luma([(128.0 + 100.0 * v).clamp(0.0, 255.0) as u8])
    });
    img.save(path).unwrap();
}

struct Fixture {
    /// The trained classifier, serialised.
    json: Value,
    /// One fresh image to classify.
    image: PathBuf,
    mr8: Mr8,
}

/// Trains the classifier once for all tests of this binary.
fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let tmp = tempdir("train");
        let dir = tmp.path();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut paths, mut labels) = (Vec::new(), Vec::new());
        for c in 0..2 {
            for i in 0..6 {
                let p = dir.join(format!("c{c}_{i}.png"));
                texture(&p, c, &mut rng);
                paths.push(p);
                labels.push(c);
            }
        }
        let classes = vec!["stripes".to_string(), "noise".to_string()];
        let features = FeatureParams {
            crop: "full".into(),
            kmeans: KMeansParams { k: 4, max_iter: 20 },
            texton_images: 12,
            samples_per_image: 100,
            seed: 1,
            ..FeatureParams::default()
        };
        let mut cv = CvParams {
            folds: 2,
            c_grid: vec![4.0],
            gamma_grid: vec![4.0],
            seed: 1,
            ..CvParams::default()
        };
        cv.svm.probability_folds = 2;
        let mr8 = Mr8::rfs();
        let (clf, _, _) =
            pipeline::train(&mr8, &paths, &labels, &classes, None, &features, &cv, &|_| {})
                .unwrap();
        // The training images go with `tmp` here; the fixture lives in a static, which is never
        // dropped, so its one fresh image stays in the temporary folder after the run.
        let keep = tempdir("fresh").keep();
        let image = keep.join("fresh.png");
        texture(&image, 0, &mut rng);
        Fixture { json: serde_json::to_value(&clf).unwrap(), image, mr8 }
    })
}

fn load(v: &Value) -> Result<TextureClassifier, PipelineError> {
    TextureClassifier::from_json(&serde_json::to_string_pretty(v).unwrap(), FILE)
}

/// Replaces the value at JSON pointer `ptr` (`None` removes it).
fn set(v: &mut Value, ptr: &str, new: Option<Value>) {
    match new {
        Some(n) => *v.pointer_mut(ptr).unwrap_or_else(|| panic!("no {ptr}")) = n,
        None => {
            let (parent, key) = ptr.rsplit_once('/').unwrap();
            let removed = v.pointer_mut(parent).unwrap().as_object_mut().unwrap().remove(key);
            assert!(removed.is_some(), "no {ptr}");
        }
    }
}

/// Classifying must not panic, whatever the classifier (errors are fine).
fn classify_does_not_panic(clf: &TextureClassifier, f: &Fixture) {
    let images = std::slice::from_ref(&f.image);
    let _ = clf.classify_images(&f.mr8, images, &|_| {});
    let _ = clf.predict_images(&f.mr8, images, &|_| {});
    let _ = clf.classify_histogram(&[0.25; 4]);
    let _ = clf.classify_histogram(&[]);
}

#[test]
fn the_trained_classifier_round_trips() {
    let f = fixture();
    let clf = load(&f.json).unwrap();
    assert_eq!(clf.classes(), ["stripes", "noise"]);
    let t = clf.textons().expect("a texton classifier has textons");
    assert_eq!((t.dim(), t.k(), clf.svm().dim()), (8, 4, 4));
    let p = clf.classify_images(&f.mr8, std::slice::from_ref(&f.image), &|_| {}).unwrap();
    approx::assert_abs_diff_eq!(p[0].iter().sum::<f64>(), 1.0, epsilon = 1e-9);
    // Serialising what was read gives the same file (floats round-trip exactly).
    assert_eq!(serde_json::to_value(&clf).unwrap(), f.json);
    // Generic serde deserialisation checks too.
    let mut bad = f.json.clone();
    set(&mut bad, "/textons/dim", Some(json!(0)));
    let e = serde_json::from_value::<TextureClassifier>(bad).unwrap_err();
    assert_eq!(e.to_string(), "textons.dim: expected at least 1, got 0");
}

/// `(what, JSON pointer, new value or None to remove it, text the message must contain)`.
type Corruption = (&'static str, &'static str, Option<Value>, &'static str);

fn corruptions(f: &Fixture) -> Vec<Corruption> {
    let centres = f.json["textons"]["centres"].as_array().unwrap().clone();
    let class0 = f.json["svm"]["classes"][0].clone();
    let sv0 = f.json["svm"]["support_vectors"][0].as_array().unwrap().clone();
    vec![
        ("zero dim", "/textons/dim", Some(json!(0)), "textons.dim: expected at least 1, got 0"),
        ("no centres", "/textons/centres", Some(json!([])), "textons.centres: expected at least one centre"),
        ("wrong dim", "/textons/dim", Some(json!(16)), "textons.dim: expected 8 (the MR8 responses per pixel), got 16"),
        ("ragged centres", "/textons/centres", Some(json!(centres[..centres.len() - 1])), "textons.centres: expected a multiple of dim = 8 entries, got 31"),
        ("NaN as a string", "/textons/centres/0", Some(json!("NaN")), "textons.centres[0]: invalid type: string \"NaN\", expected f64"),
        ("negative inertia", "/textons/inertia", Some(json!(-1.0)), "textons.inertia: expected a finite number >= 0, got -1"),
        ("missing dim", "/textons/dim", None, "textons: missing field `dim`"),
        ("fewer textons than k", "/textons/centres", Some(json!(centres[..24])), "textons.centres: expected 4 centres (features.kmeans.k), got 3"),
        ("negative dim", "/textons/dim", Some(json!(-1)), "textons.dim: invalid value: integer `-1`, expected usize"),
        ("one class", "/svm/classes", Some(json!(["rock"])), "svm.classes: expected at least 2 names, got 1"),
        ("duplicate class", "/svm/classes/1", Some(class0), "svm.classes[1]: expected a name different from entry 0"),
        ("zero gamma", "/svm/params/gamma", Some(json!(0.0)), "svm.params.gamma: must be finite and > 0, got 0"),
        ("negative gamma", "/svm/params/gamma", Some(json!(-1.0)), "svm.params.gamma"),
        ("zero svm dim", "/svm/dim", Some(json!(0)), "svm.dim: expected at least 1, got 0"),
        ("svm dim not the texton count", "/svm/dim", Some(json!(18)), "svm.support_vectors[0]: expected 18 entries (dim), got 4"),
        ("short support vector", "/svm/support_vectors/0", Some(json!(sv0[..2])), "svm.support_vectors[0]: expected 4 entries (dim), got 2"),
        ("no support vectors", "/svm/support_vectors", Some(json!([])), "svm.pairs[0].support[0]: support vector index out of range: expected < 0, got 0"),
        ("no binary machines", "/svm/pairs", Some(json!([])), "svm.pairs: expected 1 binary machines (one per pair of classes), got 0"),
        ("swapped machine", "/svm/pairs/0/positive", Some(json!(1)), "svm.pairs[0]: expected the machine of classes (0, 1), got (1, 1)"),
        ("support index out of range", "/svm/pairs/0/support/0", Some(json!(100_000)), "svm.pairs[0].support[0]: support vector index out of range: expected <"),
        ("coefficient count", "/svm/pairs/0/coef", Some(json!([])), "svm.pairs[0].coef: expected"),
        ("Platt parameter of the wrong type", "/svm/pairs/0/platt_a", Some(json!("NaN")), "svm.pairs[0].platt_a: invalid type"),
        ("missing svm", "/svm", None, "missing field `svm`"),
        ("accuracy above 1", "/cv/accuracy", Some(json!(1.5)), "cv.accuracy: expected a number in [0, 1], got 1.5"),
        ("negative accuracy", "/cv/accuracy", Some(json!(-0.1)), "cv.accuracy: expected a number in [0, 1], got -0.1"),
        ("one fold", "/cv/folds", Some(json!(1)), "cv.folds: expected at least 2, got 1"),
        ("zero C", "/cv/c", Some(json!(0.0)), "cv.c: expected a finite number > 0, got 0"),
        ("grid accuracy", "/cv/grid/0", Some(json!([1.0, 1.0, 2.0])), "cv.grid[0][2]: expected a number in [0, 1], got 2"),
        ("confusion rows", "/cv/confusion/counts", Some(json!([[1, 2]])), "cv.confusion.counts: expected 2 rows (one per class), got 1"),
        ("ragged confusion", "/cv/confusion/counts/0", Some(json!([1])), "cv.confusion.counts[0]: expected 2 entries (one per class), got 1"),
        ("negative count", "/cv/confusion/counts/0/0", Some(json!(-1)), "cv.confusion.counts[0][0]: invalid value: integer `-1`, expected usize"),
        ("overflowing counts", "/cv/confusion/counts/0", Some(json!([u64::MAX, u64::MAX])), "cv.confusion.counts: expected a total that fits in 64 bits"),
        ("confusion classes", "/cv/confusion/classes", Some(json!(["x", "y"])), "cv.confusion.classes: expected the SVM's classes [\"stripes\", \"noise\"], got [\"x\", \"y\"]"),
        ("no emission rows", "/emission", Some(json!([])), "emission: expected 2 rows, got 0"),
        ("ragged emission", "/emission/0", Some(json!([1.0])), "emission[0]: expected 2 entries, got 1"),
        ("negative probability", "/emission/0", Some(json!([-0.5, 1.5])), "emission[0][0]: expected a probability (finite, >= 0), got -0.5"),
        ("huge probability", "/emission/0/0", Some(json!(1e308)), "emission[0]: expected entries summing to 1 (within 1e-6), got a sum of 1e308"),
        ("not stochastic", "/emission/1", Some(json!([0.6, 0.6])), "emission[1]: expected entries summing to 1 (within 1e-6), got a sum of 1.2"),
        ("nearly stochastic", "/emission/1", Some(json!([0.4999995, 0.4999995])), "got a sum of 0.999999 (off by 1.000e-6)"),
        ("emission row of the wrong type", "/emission/1", Some(json!("x")), "emission[1]: invalid type: string \"x\", expected a sequence"),
        ("format", "/format", Some(json!("other/2")), "format: expected \"downlink-texture-classifier/1\", got \"other/2\""),
        ("crop rows upside down", "/features/crop", Some(json!("rows:9:3")), "features.crop: expected full, bottom:FRACTION"),
        ("crop fraction 0", "/features/crop", Some(json!("bottom:0")), "features.crop"),
        ("crop of the wrong type", "/features/crop", Some(json!(3)), "features.crop: invalid type: integer `3`, expected a string"),
        ("one texton", "/features/kmeans/k", Some(json!(1)), "features.kmeans.k: expected 2 to 65535 textons, got 1"),
        ("k not the texton count", "/features/kmeans/k", Some(json!(5)), "textons.centres: expected 5 centres (features.kmeans.k), got 4"),
        ("no texton images", "/features/texton_images", Some(json!(0)), "features.texton_images: expected at least 1, got 0"),
    ]
}

#[test]
fn every_corruption_is_an_error_naming_the_field() {
    let f = fixture();
    for (what, ptr, new, expected) in corruptions(f) {
        let mut v = f.json.clone();
        set(&mut v, ptr, new);
        let e = match load(&v) {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.starts_with("classifier.json: "), "{what}: {e}");
        assert!(e.contains(expected), "{what}: {e:?} does not contain {expected:?}");
        assert!(!e.contains('\n'), "{what}: {e}");
    }
}

#[test]
fn unknown_fields_and_broken_text_are_errors_with_their_place() {
    let f = fixture();
    let mut v = f.json.clone();
    v["textons"].as_object_mut().unwrap().insert("extra".into(), json!(1));
    let e = load(&v).unwrap_err().to_string();
    assert!(e.starts_with("classifier.json: textons.extra: unknown field `extra`"), "{e}");
    let text = serde_json::to_string(&f.json).unwrap();
    let cases = [
        (&text[..text.len() / 2], "EOF while parsing"),
        ("", "EOF while parsing"),
        ("[]", "invalid length 0, expected a texture classifier (a JSON object)"),
        ("null", "invalid type: null"),
    ];
    for (t, expected) in cases {
        let e = TextureClassifier::from_json(t, FILE).unwrap_err().to_string();
        assert!(e.starts_with("classifier.json: ") && e.contains(expected), "{e}");
        assert!(e.contains("line 1 column"), "{e}");
    }
    let e = TextureClassifier::from_json(&format!("{text} x"), FILE).unwrap_err().to_string();
    assert!(e.contains("trailing characters at line 1 column"), "{e}");
}

#[test]
fn loading_names_the_file() {
    let tmp = tempdir("load");
    let dir = tmp.path();
    let path = dir.join("bad.json");
    let mut v = fixture().json.clone();
    set(&mut v, "/textons/dim", Some(json!(0)));
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let e = TextureClassifier::load(&path).unwrap_err();
    assert!(matches!(e, PipelineError::ClassifierInvalid { .. }));
    assert_eq!(
        e.to_string(),
        format!("{}: textons.dim: expected at least 1, got 0", path.display())
    );
    let missing = dir.join("missing.json");
    let e = TextureClassifier::load(&missing).unwrap_err();
    assert!(e.to_string().starts_with(&format!("{}: cannot read: ", missing.display())), "{e}");
}

#[test]
fn legal_extremes_load_and_classify_without_panicking() {
    let f = fixture();
    let extremes: [(&str, Value); 6] = [
        ("/textons/centres/3", json!(1e308)),
        ("/textons/centres/3", json!(-1e308)),
        ("/svm/support_vectors/0/0", json!(1e308)),
        ("/svm/pairs/0/rho", json!(1e308)),
        ("/svm/pairs/0/platt_a", json!(-1e308)),
        ("/svm/params/gamma", json!(1e308)),
    ];
    for (ptr, new) in extremes {
        let mut v = f.json.clone();
        set(&mut v, ptr, Some(new));
        let clf = load(&v).unwrap_or_else(|e| panic!("{ptr}: {e}"));
        classify_does_not_panic(&clf, f);
    }
}

/// Every JSON pointer of the tree under `v`.
fn pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, c)| pointers(c, format!("{at}/{k}"), out)),
        Value::Array(a) => {
            a.iter().enumerate().for_each(|(i, c)| pointers(c, format!("{at}/{i}"), out))
        }
        _ => {}
    }
    out.push(at);
}

/// Mutation `kind` of the value at `ptr`.
fn mutate(v: &mut Value, ptr: &str, kind: u8) {
    let Some(target) = v.pointer_mut(ptr) else { return };
    *target = match (kind, &*target) {
        (0, _) => json!(0),
        (1, _) => json!(-1),
        (2, _) => json!("NaN"),
        (3, _) => json!(1e308),
        (4, Value::Array(a)) => Value::Array(a[..a.len() / 2].to_vec()),
        (5, Value::Array(_)) => json!([]),
        (6, Value::Number(n)) => json!(n.as_f64().unwrap_or(0.0) * 1.0000001),
        (_, Value::Array(a)) => Value::Array(a.iter().chain(a.first()).cloned().collect()),
        (_, other) => other.clone(),
    };
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Random mutations of the value tree never panic; a classifier that still loads classifies
    /// an image without panicking.
    #[test]
    fn mutated_classifiers_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..4)
    ) {
        let f = fixture();
        let mut all = Vec::new();
        pointers(&f.json, String::new(), &mut all);
        let mut v = f.json.clone();
        for (i, kind) in &edits {
            mutate(&mut v, &all[i.index(all.len())], *kind);
        }
        match load(&v) {
            Ok(clf) => classify_does_not_panic(&clf, f),
            Err(e) => {
                let e = e.to_string();
                prop_assert!(e.starts_with("classifier.json: ") && !e.contains('\n'), "{}", e);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Model files and serialised models

const MODEL: &str = "states = [\"rock\", \"sand\"]\nsymbols = [\"R\", \"S\"]\ninitial = [0.5, 0.5]\n\
                     transition = [\n  [0.9, 0.1],\n  [0.2, 0.8],\n]\nemission = [\n  [0.8, 0.2],\n  \
                     [0.3, 0.7],\n]\n";

#[test]
fn corrupt_model_files_are_errors_naming_file_and_field() {
    assert!(parse_model(MODEL, "MODEL.toml").is_ok());
    let cases = [
        ("initial = [0.5, 0.5]", "initial = [0.5]", "field 'initial': expected 2 entries"),
        ("initial = [0.5, 0.5]", "initial = [0.5, \"x\"]", "field 'initial'"),
        ("initial = [0.5, 0.5]", "initial = [0.5, nan]", "field 'initial': entry 2"),
        ("initial = [0.5, 0.5]", "initial = [1.5, -0.5]", "field 'initial': entry 2"),
        ("[0.9, 0.1]", "[0.9]", "field 'transition': row 1 has 1 entries, expected 2"),
        ("[0.9, 0.1]", "[0.9, 0.1, 0.0]", "field 'transition': row 1 has 3 entries"),
        ("[0.9, 0.1]", "[0.9, 0.099998]", "field 'transition': row 1 sums to 0.99999"),
        ("[0.9, 0.1]", "[0.9, 1e308]", "field 'transition': row 1 sums to 1e308"),
        ("[0.9, 0.1]", "[0.9, inf]", "field 'transition': row 1, column 2"),
        (
            "[0.9, 0.1]",
            "[0.9, -1e308]",
            "row 1, column 2: expected a probability (a finite number >= 0), got -1e308",
        ),
        (
            "[0.3, 0.7]",
            "[0.3, 0.6999989]",
            "field 'emission': row 2 sums to 0.9999989 (off by 1.100e-6)",
        ),
        (
            "states = [\"rock\", \"sand\"]",
            "states = []",
            "field 'states': expected at least 2 states, got 0",
        ),
        ("states = [\"rock\", \"sand\"]", "states = [\"rock\", \"rock\"]", "field 'states'"),
        ("symbols = [\"R\", \"S\"]", "symbols = []", "field 'symbols'"),
        ("symbols = [\"R\", \"S\"]", "", "field 'symbols'"),
        ("initial = [0.5, 0.5]", "", "field 'initial': missing key"),
        ("initial = [0.5, 0.5]", "initial = 0.5", "field 'initial'"),
        ("initial = [0.5, 0.5]", "initial = [0.5, 0.5]\nextra = 1", "field 'extra': unknown key"),
        ("[0.3, 0.7],\n]", "[0.3, 0.7],\n", "MODEL.toml:"),
    ];
    for (from, to, expected) in cases {
        assert!(MODEL.contains(from), "{from}");
        let text = MODEL.replacen(from, to, 1);
        let e = parse_model(&text, "MODEL.toml").unwrap_err().to_string();
        assert!(e.starts_with("MODEL.toml:"), "{e}");
        assert!(e.contains(expected), "{to:?}: {e:?} does not contain {expected:?}");
        assert!(!e.contains('\n'), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Random byte edits of a model file never panic; what parses is a valid model.
    #[test]
    fn mutated_model_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let mut bytes = MODEL.as_bytes().to_vec();
        for (i, b) in &edits {
            let n = bytes.len();
            bytes[i.index(n)] = *b;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        let text = String::from_utf8_lossy(&bytes);
        if let Ok(hmm) = parse_model(&text, "MODEL.toml") {
            prop_assert!(hmm.validate().is_ok());
        }
    }
}

#[test]
fn serialised_models_and_matrices_are_checked() {
    let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let good = serde_json::to_value(&hmm).unwrap();
    assert_eq!(serde_json::from_value::<Hmm>(good.clone()).unwrap(), hmm);
    let mut bad = good.clone();
    bad["transition"]["data"][0] = json!(0.95);
    let e = serde_json::from_value::<Hmm>(bad).unwrap_err().to_string();
    // 0.95 + (1 - 0.9) in floating point.
    assert!(e.contains("transition row 0 sums to 1.0499999999999998, expected 1"), "{e}");
    let mut bad = good.clone();
    bad["transition"]["rows"] = json!(3);
    let e = serde_json::from_value::<Hmm>(bad).unwrap_err().to_string();
    assert_eq!(e, "data: expected 6 entries (3 x 2), got 4");
    let mut bad = good;
    bad["emission"] = Value::Null;
    let e = serde_json::from_value::<Hmm>(bad).unwrap_err().to_string();
    assert!(e.contains("emission"), "{e}");
    let e = serde_json::from_value::<Matrix>(json!({"rows": usize::MAX, "cols": 2, "data": []}))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("rows: expected a size"), "{e}");
}

#[test]
fn tiny_likelihoods_are_evidence_not_impossible() {
    // 5e-324 is the smallest positive f64 (2^-1074); a row of them is legal evidence that says
    // nothing, as is an emission column of them.
    let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let rows: Vec<[f64; 2]> =
        (0..50).map(|t| if t % 2 == 0 { [5e-324; 2] } else { [1e-320, 5e-324] }).collect();
    let ev = Evidence::from_likelihoods(&hmm, Matrix::from_rows(&rows).unwrap()).unwrap();
    let post = posterior(&hmm, &ev).unwrap();
    for t in 0..50 {
        approx::assert_abs_diff_eq!(
            post.marginals.row(t).iter().sum::<f64>(),
            1.0,
            epsilon = 1e-12
        );
    }
    // The odd rows favour state 0 by 1e-320 / 5e-324 = 2024 (the subnormals are exact
    // multiples of 2^-1074: 1e-320 is 2024 of them).
    assert!(post.marginals.get(1, 0) > 0.99);
    assert!(post.log_likelihood.is_finite() && post.log_likelihood < -700.0 * 50.0);
    let b = Matrix::from_rows(&[[1.0, 5e-324], [1.0, 5e-324]]).unwrap();
    let names = vec!["a".to_string(), "b".to_string()];
    let tiny = Hmm::new(names.clone(), vec![0.5, 0.5], hmm.transition().clone(), Some((names, b)))
        .unwrap();
    let ev = Evidence::from_symbols(&tiny, &[1, 1, 1]).unwrap();
    let post = posterior(&tiny, &ev).unwrap();
    approx::assert_abs_diff_eq!(post.marginals.get(0, 0), 0.5, epsilon = 1e-12);
    approx::assert_abs_diff_eq!(post.log_likelihood, 3.0 * -1074.0 * 2f64.ln(), epsilon = 1e-9);
    // All-zero rows stay impossible.
    let zero = Matrix::from_rows(&[[0.0, 0.0]]).unwrap();
    assert!(Evidence::from_likelihoods(&hmm, zero).is_err());
}
