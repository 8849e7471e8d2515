//! `downlink texture ...` on generated images, as a user would run it.

use assert_cmd::Command;
use std::path::Path;

mod common;
use common::make_images;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

#[test]
fn train_then_classify_generated_textures() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    make_images(&images, 16, 1);
    let manifest = dir.path().join("all.csv");
    downlink()
        .args(["texture", "manifest", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&manifest)
        .assert()
        .success();
    // One row per image, class from its folder.
    let all = std::fs::read_to_string(&manifest).unwrap();
    assert_eq!(all.lines().count(), 1 + 48, "{all}");
    assert_eq!(
        all.lines().filter(|l| l.starts_with("noise/") && l.ends_with(",noise")).count(),
        16
    );
    let (train, test) = (dir.path().join("train.csv"), dir.path().join("test.csv"));
    downlink()
        .args(["texture", "split", "--train-per-class", "10", "--seed", "3", "--manifest"])
        .arg(&manifest)
        .arg("--train-out")
        .arg(&train)
        .arg("--test-out")
        .arg(&test)
        .assert()
        .success();
    // 10 per class for training, the other 6 for testing, no image on both sides.
    let rows = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p).unwrap().lines().skip(1).map(String::from).collect()
    };
    let (tr, te) = (rows(&train), rows(&test));
    assert_eq!((tr.len(), te.len()), (30, 18));
    assert!(tr.iter().all(|r| !te.contains(r)));
    let clf = dir.path().join("clf.json");
    let out = downlink()
        .args([
            "texture",
            "train",
            "--crop",
            "full",
            "--folds",
            "3",
            "--textons",
            "8",
            "--texton-images",
            "20",
        ])
        .args(["--c-grid", "1,16", "--gamma-grid", "1,8", "--min-class-images", "2"])
        .args(["--json", "--images"])
        .arg(&images)
        .arg("--manifest")
        .arg(&train)
        .arg("--out")
        .arg(&clf)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["cv_accuracy"].as_f64().unwrap() > 0.85, "{v}");
    let emission = v["emission"].as_array().unwrap();
    assert_eq!(emission.len(), 3);
    let pred = dir.path().join("pred.csv");
    let out = downlink()
        .args(["texture", "classify", "--json", "--classifier"])
        .arg(&clf)
        .arg("--images")
        .arg(&images)
        .arg("--manifest")
        .arg(&test)
        .arg("--out")
        .arg(&pred)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["accuracy"].as_f64().unwrap() > 0.85, "{v}");
    let csv = std::fs::read_to_string(&pred).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "file,predicted,p_checks,p_noise,p_stripes,novelty,novelty_score,novelty_features,label"
    );
    assert_eq!(csv.lines().count(), 1 + 18);
}

/// Bad input: one line naming the file (and the manifest line), exit 2, no output file.
#[test]
fn bad_texture_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    make_images(&images, 4, 2);
    std::fs::write(images.join("stripes/corrupt.png"), b"\x89PNG\r\n\x1a\ngarbage").unwrap();
    let m = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good_rows: String = (0..4)
        .flat_map(|i| ["stripes", "noise", "checks"].map(|c| format!("{c}/{i:02}.png,{c}\n")))
        .collect();
    let cases = [
        (
            m("missing.csv", &format!("file,label\n{good_rows}stripes/99.png,stripes\n")),
            "missing.csv:14: field 'file'",
        ),
        (
            m("corrupt.csv", &format!("file,label\n{good_rows}stripes/corrupt.png,stripes\n")),
            "corrupt.png",
        ),
        (m("empty.csv", "file,label\n"), "empty.csv"),
        (m("few.csv", &format!("file,label\n{good_rows}noise/00.png,rare\n")), "rare"),
    ];
    for (manifest, needle) in cases {
        let out_file = dir.path().join("never.json");
        let out = downlink()
            .args(["texture", "train", "--crop", "full", "--folds", "3"])
            .args(["--min-class-images", "1", "--images"])
            .arg(&images)
            .arg("--manifest")
            .arg(&manifest)
            .arg("--out")
            .arg(&out_file)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{needle}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err:?} should contain {needle:?}");
        assert!(!out_file.exists(), "no partial output for {needle}");
    }
    // A classifier file that is not one.
    let bogus = m("bogus.json", "{\"format\": \"something else\"}");
    let out = downlink()
        .args(["texture", "classify", "--classifier"])
        .arg(&bogus)
        .arg("--images")
        .arg(&images)
        .arg("--manifest")
        .arg(m("ok.csv", "file\nnoise/00.png\n"))
        .arg("--out")
        .arg(dir.path().join("p.csv"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus.json"));
    assert!(!dir.path().join("p.csv").exists());
}

/// The classifier of `train_args` on 8 generated images per class (seed 5), as JSON.
fn train_generated(extra: &[&str]) -> (serde_json::Value, std::process::Output) {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    make_images(&images, 8, 5);
    let manifest = dir.path().join("all.csv");
    downlink()
        .args(["texture", "manifest", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&manifest)
        .assert()
        .success();
    let clf = dir.path().join("clf.json");
    let out = downlink()
        .args(["texture", "train", "--crop", "full", "--folds", "3", "--texton-images", "12"])
        .args(["--seed", "2", "--min-class-images", "2", "--images"])
        .arg(&images)
        .arg("--manifest")
        .arg(&manifest)
        .arg("--out")
        .arg(&clf)
        .args(extra)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    (serde_json::from_str(&std::fs::read_to_string(&clf).unwrap()).unwrap(), out)
}

/// `--preset seed` trains exactly the classifier of the code before the model search. The golden
/// file `tests/data/seed_preset_classifier.json` was written by commit 86c8749 (before
/// presets, kernels, normalisations and class exclusion existed) with the same command minus
/// `--preset seed`; the new fields are removed before comparing, every other value must be equal
/// (serde_json round-trips `f64` exactly), except the texton centres and the k-means inertia,
/// which must agree to 1e-6 relative: they are means of MR8 vectors, whose last bits changed
/// when the strip FFTs replaced rustfft's (about 1e-16 relative per value) and again when the
/// inverse transforms moved to `f32` (a few 1e-7 of the largest response; the inertia moved by
/// 3e-9 relative), while every histogram, support vector and SVM coefficient stayed the same.
#[test]
fn preset_seed_reproduces_the_seed_classifier() {
    let (mut v, _) = train_generated(&["--preset", "seed"]);
    assert_eq!(v["svm"]["params"]["kernel"], "rbf");
    assert_eq!(v["features"]["normalisation"], "l1");
    assert_eq!(v["search"].as_array().unwrap().len(), 1);
    v["svm"]["params"].as_object_mut().unwrap().remove("kernel");
    v["features"].as_object_mut().unwrap().remove("normalisation");
    let o = v.as_object_mut().unwrap();
    assert_eq!(o.remove("excluded_classes"), Some(serde_json::json!([])));
    o.remove("search");
    // Written after the seed classifier's golden file: the novelty model and the out-of-fold
    // training traverses (checked in their own tests).
    assert!(o.remove("novelty").is_some());
    assert!(o.remove("training_traverses").is_some());
    let golden: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_preset_classifier.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let mut golden = golden;
    let take = |v: &mut serde_json::Value, key: &str| v["textons"][key].take();
    let (centres, want) = (take(&mut v, "centres"), take(&mut golden, "centres"));
    let (inertia, want_inertia) = (take(&mut v, "inertia"), take(&mut golden, "inertia"));
    assert_eq!(v, golden);
    let num = |x: &serde_json::Value| x.as_f64().unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1.0);
    assert!(close(num(&inertia), num(&want_inertia)), "{inertia} vs {want_inertia}");
    let (centres, want) = (centres.as_array().unwrap(), want.as_array().unwrap());
    assert_eq!(centres.len(), want.len());
    for (a, b) in centres.iter().zip(want) {
        assert!(close(num(a), num(b)), "texton centre {a} vs {b}");
    }
}

/// The old classifier file (no kernel, normalisation, excluded classes or search) still loads,
/// as an RBF on L1 histograms, and classifies.
#[test]
fn old_classifier_files_load() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    make_images(&images, 2, 9);
    let manifest = dir.path().join("all.csv");
    downlink()
        .args(["texture", "manifest", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&manifest)
        .assert()
        .success();
    let old = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/seed_preset_classifier.json");
    let out = downlink()
        .args(["texture", "classify", "--json", "--classifier"])
        .arg(&old)
        .arg("--images")
        .arg(&images)
        .arg("--manifest")
        .arg(&manifest)
        .arg("--out")
        .arg(dir.path().join("pred.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A class with fewer than --min-class-images images is left out with one warning line and
/// recorded in the classifier; the default search reports every configuration.
#[test]
fn rare_classes_are_excluded_with_one_warning() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    make_images(&images, 8, 4);
    let manifest = dir.path().join("all.csv");
    downlink()
        .args(["texture", "manifest", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&manifest)
        .assert()
        .success();
    // Keep only 3 of the checks images.
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut checks = 0;
    let kept: String = text
        .lines()
        .filter(|l| {
            !l.starts_with("checks/") || {
                checks += 1;
                checks <= 3
            }
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(&manifest, kept).unwrap();
    let clf = dir.path().join("clf.json");
    let out = downlink()
        .args(["texture", "train", "--crop", "full", "--folds", "3", "--texton-images", "12"])
        .args(["--preset", "textons", "--textons", "4,8", "--c-grid", "1,16"])
        .args(["--gamma-grid", "1,8", "--min-class-images", "5", "--json", "--images"])
        .arg(&images)
        .arg("--manifest")
        .arg(&manifest)
        .arg("--out")
        .arg(&clf)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr,
        "downlink: warning: excluded class checks (3 images < --min-class-images 5)\n"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["classes"], serde_json::json!(["noise", "stripes"]));
    // 2 texton counts x 2 normalisations x 3 kernels, each with its CV accuracy.
    let search = v["search"].as_array().unwrap();
    assert_eq!(search.len(), 12, "{v}");
    let best = search.iter().map(|r| r["cv_accuracy"].as_f64().unwrap()).fold(0.0, f64::max);
    assert_eq!(v["cv_accuracy"].as_f64().unwrap(), best);
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&clf).unwrap()).unwrap();
    assert_eq!(file["svm"]["classes"], serde_json::json!(["noise", "stripes"]));
    assert_eq!(file["excluded_classes"], serde_json::json!([{ "class": "checks", "images": 3 }]));
    assert_eq!(file["search"].as_array().unwrap().len(), 12);
}
