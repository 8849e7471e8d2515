//! The built-in classifier and model: a folder of images plans with no other input.

mod common;

use assert_cmd::Command;
use serde_json::Value;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

use common::image_folder as folder;

#[test]
fn run_plans_a_folder_with_the_built_in_classifier_and_model() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("today");
    folder(&images, 12);
    let out = dir.path().join("out");
    let stdout = downlink()
        .args(["run", "--budget", "3", "--json", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(stdout.status.success(), "{}", String::from_utf8_lossy(&stdout.stderr));
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["selected"].as_array().unwrap().len(), 3);
    assert_eq!(plan["states"], serde_json::json!(["bedrock", "sand", "soil"]));
    let inputs = &plan["inputs"];
    assert!(inputs["classifier"].as_str().unwrap().contains("ai4mars-navcam"), "{inputs}");
    assert!(inputs["training data"].as_str().unwrap().contains("AI4Mars"), "{inputs}");
    assert_eq!(inputs["evidence"], "soft");
    let cv: f64 = inputs["cross-validated accuracy"].as_str().unwrap().parse().unwrap();
    assert!((0.5..=1.0).contains(&cv));
    // In file-name order.
    assert_eq!(plan["images"][0]["file"], "img_000.png");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("ai4mars-navcam"));
    // The seed paper's route is one flag away and is recorded.
    let hard = dir.path().join("hard");
    downlink()
        .args(["run", "--budget", "3", "--evidence", "hard", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&hard)
        .assert()
        .success();
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(hard.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["inputs"]["evidence"], "hard");
}

#[test]
fn texture_classify_needs_neither_classifier_nor_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("imgs");
    folder(&images, 4);
    let pred = dir.path().join("pred.csv");
    let out = downlink()
        .args(["texture", "classify", "--json", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(&pred)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["images"], 4);
    assert!(v["classifier"].as_str().unwrap().contains("built in"));
    let mut rdr = csv::Reader::from_path(&pred).unwrap();
    assert_eq!(
        rdr.headers().unwrap().iter().collect::<Vec<_>>(),
        [
            "file",
            "predicted",
            "p_bedrock",
            "p_sand",
            "p_soil",
            "novelty",
            "novelty_score",
            "novelty_features"
        ]
    );
    let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 4);
    for r in &rows {
        let s: f64 = (2..5).map(|j| r[j].parse::<f64>().unwrap()).sum();
        assert!((s - 1.0).abs() < 1e-5, "{r:?}");
    }
}

/// A file name that is not UTF-8 is an error naming it, never silently skipped.
#[cfg(unix)]
#[test]
fn non_utf8_file_names_are_reported() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("imgs");
    folder(&images, 2);
    let odd = images.join(std::ffi::OsStr::from_bytes(b"bad\xff.png"));
    std::fs::copy(images.join("img_000.png"), &odd).unwrap();
    let out = downlink()
        .args(["run", "--budget", "1", "--images"])
        .arg(&images)
        .arg("--out")
        .arg(dir.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not a UTF-8 file name") && err.lines().count() == 1, "{err}");
    assert!(!dir.path().join("o").exists());
}

/// `--adapt-transitions on` re-estimates the transitions on the traverse and says so.
#[test]
fn adapted_transitions_are_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("today");
    folder(&images, 10);
    let out = dir.path().join("out");
    downlink()
        .args([
            "run",
            "--budget",
            "2",
            "--adapt-transitions",
            "on",
            "--prior-strength",
            "10",
            "--images",
        ])
        .arg(&images)
        .arg("--out")
        .arg(&out)
        .assert()
        .success();
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert!(plan["inputs"]["transitions"].as_str().unwrap().contains("prior strength 10"));
    let bad = downlink()
        .args([
            "run",
            "--budget",
            "2",
            "--adapt-transitions",
            "on",
            "--prior-strength",
            "-1",
            "--images",
        ])
        .arg(&images)
        .arg("--out")
        .arg(dir.path().join("bad"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
