//! Novelty from the command line: a classifier trained without one class of generated
//! textures, a held-out traverse with images of that class inserted, and `run` /
//! `evaluate-traverses` with `--novelty-budget` and `--methods demud`, plus the bad input of the
//! novelty and model-fit flags (one line, exit 2, nothing written).

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::make_images;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// A classifier trained on `stripes` and `checks` only (LBP and grey statistics, 3 folds), its
/// model, and a labelled traverse: 16 stripes then 16 checks, with a `noise` image (a class the
/// classifier never saw) at rows 5 and 21.
struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let images = dir.path().join("images");
        make_images(&images, 20, 4);
        let name = |c: &str, i: usize| format!("{c}/{i:02}.png");
        let mut train = String::from("file,label,site\n");
        for (s, c) in ["stripes", "checks"].iter().enumerate() {
            for i in 0..12 {
                train += &format!("{},{c},{}\n", name(c, i), s * 3 + i / 4);
            }
        }
        std::fs::write(dir.path().join("train.csv"), train).unwrap();
        let mut tr = String::from("file,label,site,sclk\n");
        let mut rows: Vec<(String, &str)> = Vec::new();
        for c in ["stripes", "checks"] {
            rows.extend((12..20).chain(12..20).map(|i| (name(c, i), c)));
        }
        rows.insert(5, (name("noise", 0), "noise"));
        rows.insert(21, (name("noise", 1), "noise"));
        for (t, (f, l)) in rows.iter().enumerate() {
            tr += &format!("{f},{l},a,{t}\n");
        }
        std::fs::write(dir.path().join("traverse.csv"), tr).unwrap();
        let f = Fixture { dir };
        let o = downlink()
            .args(["texture", "train", "--crop", "full", "--folds", "3", "--seed", "2"])
            .args(["--min-class-images", "2"])
            .args(["--descriptors", "lbp+grey", "--segment-column", "site", "--images"])
            .arg(f.path("images"))
            .arg("--manifest")
            .arg(f.path("train.csv"))
            .arg("--out")
            .arg(f.path("classifier.json"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let o = downlink()
            .args(["fit", "--from-classifier"])
            .arg(f.path("classifier.json"))
            .args(["--stay", "0.95", "--out"])
            .arg(f.path("model.toml"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        f
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `command` with the classifier, model, images and traverse manifest, then `extra`.
    fn cmd(&self, command: &str, classifier: &Path, extra: &[&str]) -> std::process::Output {
        downlink()
            .arg(command)
            .arg("--classifier")
            .arg(classifier)
            .arg("--model")
            .arg(self.path("model.toml"))
            .arg("--images")
            .arg(self.path("images"))
            .arg("--manifest")
            .arg(self.path("traverse.csv"))
            .args(extra)
            .output()
            .unwrap()
    }
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// One error line, exit 2, and `out` not created.
fn refused(o: &std::process::Output, out: &Path, wants: &str) {
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("downlink: error: ") && err.contains(wants), "{err}");
    assert!(!out.exists(), "{} was written", out.display());
}

#[test]
fn novelty_budgets_return_the_unseen_class() {
    let f = Fixture::new();
    let clf = f.path("classifier.json");
    let file = read_json(&clf);
    assert!(!file["novelty"]["components"].as_array().unwrap().is_empty());
    assert_eq!(file["training_traverses"].as_array().unwrap().len(), 6);
    for t in file["training_traverses"].as_array().unwrap() {
        let n = t["novelty"].as_array().unwrap();
        assert_eq!(n.len(), t["predicted"].as_array().unwrap().len());
        assert!(n.iter().all(|u| (0.0..=100.0).contains(&u.as_f64().unwrap())));
    }

    // run: the two novel picks are the two noise images, marked in plan.json and plan.csv.
    let out = f.path("plan");
    let out_s = out.to_str().unwrap();
    let args = ["--label-column", "none", "--budget", "4", "--novelty-budget", "2", "--out", out_s];
    let o = f.cmd("run", &clf, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plan = read_json(&out.join("plan.json"));
    let novel: Vec<u64> = plan["images"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|im| im["novel"] == true)
        .map(|im| im["index"].as_u64().unwrap())
        .collect();
    assert_eq!(novel, [5, 21], "the noise images are the novel picks");
    assert_eq!(plan["selected"].as_array().unwrap().len(), 4);
    assert_eq!(plan["novelty_budget"], 2.0);
    let reason = plan["images"][5]["reason"].as_str().unwrap();
    assert!(reason.starts_with("novel: percentile "), "{reason}");
    let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with("novelty,novel,novelty_features"));
    // The model-fit check has its novelty half; the report its novelty track.
    let fit = &plan["model_fit"];
    assert_eq!(fit["traverse_test"], "min_p_and_novelty", "{fit}");
    let directions: Vec<&str> = fit["components"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["direction"].as_str().unwrap())
        .collect();
    assert_eq!(directions, ["predictive", "more_switching", "worse_classifier", "novelty"]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains(">novelty<") && html.contains("novelty: percentile "));
    // --fit-check bootstrap asks for the model alone.
    let boot = f.path("plan-bootstrap");
    let mut args = args.to_vec();
    args.pop();
    args.extend([boot.to_str().unwrap(), "--fit-check", "bootstrap"]);
    let o = f.cmd("run", &clf, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plan = read_json(&boot.join("plan.json"));
    assert_eq!(plan["model_fit"]["traverse_test"], "min_p");

    // evaluate-traverses: a true label the model does not have is allowed; DEMUD returns both
    // noise images, and so does optimal with a novelty budget of 2.
    let eval = f.path("eval");
    let args = ["--window", "34", "--budget", "4", "--novelty-budget", "2", "--methods"];
    let mut args: Vec<&str> = args.to_vec();
    args.extend(["optimal,demud,random", "--json", "--out", eval.to_str().unwrap()]);
    let o = f.cmd("evaluate-traverses", &clf, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let windows = std::fs::read_to_string(eval.join("windows.csv")).unwrap();
    for method in ["optimal", "demud"] {
        let row = windows.lines().find(|l| l.contains(&format!(",{method},"))).unwrap();
        let selected: Vec<&str> = row.split(',').nth(4).unwrap().split(' ').collect();
        assert!(selected.contains(&"5") && selected.contains(&"21"), "{method}: {row}");
    }
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["model_fit"]["p_values"].as_array().unwrap().len(), 1);
}

#[test]
fn bad_novelty_and_fit_flags_are_one_line_and_write_nothing() {
    let f = Fixture::new();
    let clf = f.path("classifier.json");
    let eval = f.path("eval");
    let with = |extra: &[&str]| {
        let mut args = vec!["--window", "34", "--budget", "4"];
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", eval.to_str().unwrap()]);
        f.cmd("evaluate-traverses", &clf, &args)
    };
    refused(&with(&["--novelty-budget", "5"]), &eval, "--novelty-budget");
    refused(&with(&["--fit-alpha", "NaN"]), &eval, "--fit-alpha");
    refused(&with(&["--novel-evidence-above", "101"]), &eval, "--novel-evidence-above");
    let long = vec!["--window", "500", "--budget", "4", "--out", eval.to_str().unwrap()];
    refused(&f.cmd("evaluate-traverses", &clf, &long), &eval, "--window");
    // A classifier without a novelty model: the message names the command that adds one.
    let mut file = read_json(&clf);
    file.as_object_mut().unwrap().remove("novelty");
    let bare = f.path("bare.json");
    std::fs::write(&bare, serde_json::to_string(&file).unwrap()).unwrap();
    let args = ["--window", "34", "--budget", "4", "--methods", "demud", "--out"];
    let mut args: Vec<&str> = args.to_vec();
    args.push(eval.to_str().unwrap());
    refused(&f.cmd("evaluate-traverses", &bare, &args), &eval, "texture train");
    let plan = f.path("plan");
    let args = ["--label-column", "none", "--budget", "4", "--novelty-budget", "1", "--out"];
    let mut args: Vec<&str> = args.to_vec();
    args.push(plan.to_str().unwrap());
    refused(&f.cmd("run", &bare, &args), &plan, "texture train");
    // select reads a traverse file, which has no feature vectors for DEMUD.
    let traverse = f.path("t.csv");
    std::fs::write(&traverse, "obs\nstripes\nchecks\nstripes\n").unwrap();
    let o = downlink()
        .arg("select")
        .arg("--model")
        .arg(f.path("model.toml"))
        .arg(&traverse)
        .args(["--budget", "1", "--method", "demud"])
        .output()
        .unwrap();
    refused(&o, &f.path("nothing"), "downlink run");
}
