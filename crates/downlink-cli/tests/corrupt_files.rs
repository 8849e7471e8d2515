//! Corrupt classifier.json and MODEL.toml files, given to the real binary: exit code 2, one line
//! on stderr that starts `downlink: error:` and names the file, and no output file.

use assert_cmd::Command;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// A small, hand-made classifier that passes every check: 2 classes, 2 textons of the 8 MR8
/// values, one binary machine with one support vector per class.
fn classifier() -> Value {
    let centres = vec![0.0; 16];
    json!({
        "format": "downlink-texture-classifier/1",
        "features": {
            "crop": "full",
            "kmeans": { "k": 2, "max_iter": 10 },
            "texton_images": 2,
            "samples_per_image": 10,
            "seed": 0
        },
        "textons": { "dim": 8, "centres": centres, "iterations": 1, "inertia": 0.0 },
        "svm": {
            "classes": ["soil", "rock"],
            "params": { "c": 1.0, "gamma": 1.0, "tolerance": 0.001, "max_iter": 100,
                        "cache_mb": 1, "probability_folds": 0, "seed": 0 },
            "dim": 2,
            "support_vectors": [[1.0, 0.0], [0.0, 1.0]],
            "pairs": [{ "positive": 0, "negative": 1, "support": [0, 1], "coef": [1.0, -1.0],
                        "rho": 0.0, "platt_a": -1.0, "platt_b": 0.0, "iterations": 1,
                        "converged": true }]
        },
        "cv": {
            "folds": 2, "grouped_by": null, "accuracy": 0.75, "c": 1.0, "gamma": 1.0,
            "grid": [[1.0, 1.0, 0.75]],
            "confusion": { "classes": ["soil", "rock"], "counts": [[3, 1], [1, 3]] }
        },
        "emission": [[0.75, 0.25], [0.25, 0.75]]
    })
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `args` in `dir` and checks the failure: exit 2, one stderr line starting
/// `downlink: error: FILE:` and containing `expected`, and no `out` file.
fn fails(dir: &Path, args: &[&str], file: &str, expected: &str, out: &str) {
    let o = downlink().current_dir(dir).args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
    assert!(stderr.starts_with(&format!("downlink: error: {file}:")), "{args:?}: {stderr}");
    assert!(stderr.contains(expected), "{args:?}: {stderr:?} lacks {expected:?}");
    assert!(!dir.join(out).exists(), "{args:?}: {out} was written");
}

/// Writes `classifier()` with `edit` applied to `dir/name`.
fn corrupt(dir: &Path, name: &str, edit: impl FnOnce(&mut Value)) {
    let mut v = classifier();
    edit(&mut v);
    write(dir, name, &serde_json::to_string_pretty(&v).unwrap());
}

#[test]
fn texture_classify_rejects_corrupt_classifiers() {
    let d = tempdir();
    let dir = d.path();
    std::fs::create_dir(dir.join("images")).unwrap();
    image::GrayImage::from_fn(16, 16, |x, y| image::Luma([((x * 13 + y * 7) % 256) as u8]))
        .save(dir.join("images/a.png"))
        .unwrap();
    write(dir, "manifest.csv", "file\na.png\n");
    let args = |file: &str| {
        let tail = ["--images", "images", "--manifest", "manifest.csv", "--out", "pred.csv"];
        let mut a =
            vec!["texture".to_owned(), "classify".into(), "--classifier".into(), file.into()];
        a.extend(tail.map(String::from));
        a
    };
    let run = |file: &str, expected: &str| {
        let a = args(file);
        fails(dir, &a.iter().map(String::as_str).collect::<Vec<_>>(), file, expected, "pred.csv");
    };
    // The hand-made classifier itself is fine.
    corrupt(dir, "good.json", |_| {});
    downlink().current_dir(dir).args(args("good.json")).assert().success();
    std::fs::remove_file(dir.join("pred.csv")).unwrap();

    corrupt(dir, "zero-dim.json", |v| v["textons"]["dim"] = json!(0));
    run("zero-dim.json", "textons.dim: expected at least 1, got 0");
    corrupt(dir, "no-centres.json", |v| v["textons"]["centres"] = json!([]));
    run("no-centres.json", "textons.centres: expected at least one centre");
    corrupt(dir, "svm-dim.json", |v| v["features"]["kmeans"]["k"] = json!(1));
    run("svm-dim.json", "features.kmeans.k: expected 2 to 65535 textons, got 1");
    corrupt(dir, "sv.json", |v| v["svm"]["support_vectors"][1] = json!([0.0, 1.0, 2.0]));
    run("sv.json", "svm.support_vectors[1]: expected 2 entries (dim), got 3");
    corrupt(dir, "gamma.json", |v| v["svm"]["params"]["gamma"] = json!(-1.0));
    run("gamma.json", "svm.params.gamma");
    corrupt(dir, "type.json", |v| v["cv"]["accuracy"] = json!("high"));
    run("type.json", "cv.accuracy: invalid type: string \"high\", expected f64 at line");
    write(dir, "truncated.json", r#"{"format": "downlink-texture-classifier/1", "#);
    run("truncated.json", "EOF while parsing");
    run("missing.json", "cannot read");
}

#[test]
fn fit_from_classifier_rejects_corrupt_emission() {
    let d = tempdir();
    let dir = d.path();
    let run = |file: &str, expected: &str| {
        let args = ["fit", "--from-classifier", file, "--stay", "0.9", "--out", "m.toml"];
        fails(dir, &args, file, expected, "m.toml");
    };
    corrupt(dir, "ragged.json", |v| v["emission"][1] = json!([1.0]));
    run("ragged.json", "emission[1]: expected 2 entries, got 1");
    corrupt(dir, "sum.json", |v| v["emission"][0] = json!([0.4999995, 0.4999995]));
    run(
        "sum.json",
        "emission[0]: expected entries summing to 1 (within 1e-6), got a sum of 0.999999 (off by \
         1.000e-6)",
    );
    corrupt(dir, "negative.json", |v| v["emission"][0] = json!([-0.25, 1.25]));
    run("negative.json", "emission[0][0]: expected a probability (finite, >= 0), got -0.25");
    corrupt(dir, "rows.json", |v| v["emission"] = json!([[1.0, 0.0]]));
    run("rows.json", "emission: expected 2 rows, got 1");
    // The good classifier fits.
    corrupt(dir, "good.json", |_| {});
    let args = ["fit", "--from-classifier", "good.json", "--stay", "0.9", "--out", "m.toml"];
    downlink().current_dir(dir).args(args).assert().success();
    assert!(dir.join("m.toml").exists());
}

#[test]
fn select_rejects_corrupt_models() {
    let d = tempdir();
    let dir = d.path();
    write(dir, "traverse.csv", "id,obs\na,soil\nb,rock\nc,soil\nd,rock\n");
    let model = "states = [\"soil\", \"rock\"]\nsymbols = [\"soil\", \"rock\"]\n\
                 initial = [0.5, 0.5]\ntransition = [[0.9, 0.1], [0.2, 0.8]]\n\
                 emission = [[0.85, 0.15], [0.25, 0.75]]\n";
    write(dir, "good.toml", model);
    downlink()
        .current_dir(dir)
        .args(["select", "--model", "good.toml", "--budget", "2", "traverse.csv"])
        .assert()
        .success();
    let cases = [
        ("[0.9, 0.1]", "[0.9, 0.0999989]", "field 'transition': row 1 sums to 0.9999989 (off by"),
        ("[0.9, 0.1]", "[0.9]", "field 'transition': row 1 has 1 entries, expected 2"),
        ("initial = [0.5, 0.5]", "initial = [0.5, nan]", "field 'initial'"),
        ("states = [\"soil\", \"rock\"]", "states = []", "field 'states'"),
        (
            "emission = [[0.85, 0.15], [0.25, 0.75]]",
            "emission = [[0.85, 0.15]]",
            "field 'emission'",
        ),
        ("initial = [0.5, 0.5]", "initial = [0.5, 0.5", "bad.toml:"),
    ];
    for (from, to, expected) in cases {
        assert!(model.contains(from), "{from}");
        write(dir, "bad.toml", &model.replacen(from, to, 1));
        // `select` writes to stdout only; its output file is `--out` when given.
        let args = ["select", "--model", "bad.toml", "--budget", "2", "traverse.csv"];
        fails(dir, &args, "bad.toml", expected, "selection.json");
        let o = downlink().current_dir(dir).args(args).output().unwrap();
        assert!(o.stdout.is_empty(), "{to}: stdout {:?}", String::from_utf8_lossy(&o.stdout));
    }
}
