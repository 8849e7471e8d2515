//! `downlink texture train --descriptors/--preset` and `texture classify` with descriptor
//! families besides the texton histogram (LBP, grey-level and co-occurrence statistics), on
//! small generated image sets, as a user would run them.

use assert_cmd::Command;
use serde_json::Value;
use std::path::{Path, PathBuf};

mod common;
use common::make_images;

const FORMAT_TEXTONS: &str = "downlink-texture-classifier/1";
const FORMAT_DESCRIPTORS: &str = "downlink-texture-classifier/2";

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// A temporary folder with `images/` (`n` generated images per class, `seed`) and `all.csv`
/// (written by `texture manifest`: one row per image, its class from its folder).
struct Set {
    dir: tempfile::TempDir,
}

impl Set {
    fn new(n: usize, seed: u64) -> Set {
        let dir = tempfile::tempdir().unwrap();
        make_images(&dir.path().join("images"), n, seed);
        downlink()
            .args(["texture", "manifest", "--images"])
            .arg(dir.path().join("images"))
            .arg("--out")
            .arg(dir.path().join("all.csv"))
            .assert()
            .success();
        Set { dir }
    }

    fn images(&self) -> PathBuf {
        self.dir.path().join("images")
    }

    fn manifest(&self) -> PathBuf {
        self.dir.path().join("all.csv")
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }
}

/// Runs `texture train` on `set` with the small test settings (full crop, 3 folds, 12 texton
/// images, seed 2) plus `extra`, writing `out`; returns the `--json` summary. Panics (with the
/// stderr) if training fails.
fn train(set: &Set, out: &Path, extra: &[&str], threads: Option<&str>) -> Value {
    let mut cmd = downlink();
    if let Some(t) = threads {
        cmd.env("RAYON_NUM_THREADS", t);
    }
    let o = cmd
        .args(["texture", "train", "--crop", "full", "--folds", "3", "--texton-images", "12"])
        .args(["--seed", "2", "--min-class-images", "2", "--json", "--images"])
        .arg(set.images())
        .arg("--manifest")
        .arg(set.manifest())
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "train {extra:?}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Runs `texture classify --json` with `clf` on the images of `set`; returns the output.
fn classify(set: &Set, clf: &Path, out: &Path) -> std::process::Output {
    downlink()
        .args(["texture", "classify", "--json", "--classifier"])
        .arg(clf)
        .arg("--images")
        .arg(set.images())
        .arg("--manifest")
        .arg(set.manifest())
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// [`classify`] that must succeed; returns the `--json` summary.
fn classify_ok(set: &Set, clf: &Path, out: &Path) -> Value {
    let o = classify(set, clf, out);
    assert!(o.status.success(), "classify: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The `(predicted, label)` pair of every row of a predictions.csv (`file, predicted, p_...,
/// label`).
fn predicted_and_true(csv: &Path) -> Vec<(String, String)> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (p, l) = (
        header.iter().position(|h| *h == "predicted").unwrap(),
        header.iter().position(|h| *h == "label").unwrap(),
    );
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            (f[p].to_owned(), f[l].to_owned())
        })
        .collect()
}

/// `--descriptors lbp+grey` trains a classifier without textons in the descriptor format
/// (".../2", a `descriptors` field with the set, its parameters and a standardiser of the LBP
/// block of 54 numbers and the grey-level block of 18), and the `--json` summary names the set;
/// `texture classify` with it then gives every fresh image of the three classes its true class
/// and names the descriptors in its own summary.
#[test]
fn lbp_grey_classifier_has_no_textons_and_reproduces_the_labels() {
    let train_set = Set::new(8, 11);
    let clf = train_set.path("clf.json");
    let v = train(&train_set, &clf, &["--descriptors", "lbp+grey", "--c-grid", "1,16"], None);
    assert_eq!(v["descriptors"], "lbp+grey", "{v}");
    assert_eq!(v["textons"], 0, "{v}");
    assert_eq!(v["kernel"], "rbf", "{v}");
    let search = v["search"].as_array().unwrap();
    assert_eq!(search.len(), 1, "{v}");
    assert_eq!(search[0]["descriptors"], "lbp+grey");
    assert!(v["cv_accuracy"].as_f64().unwrap() > 0.9, "{v}");

    let file = read_json(&clf);
    assert_eq!(file["format"], FORMAT_DESCRIPTORS);
    assert!(file.get("textons").is_none(), "no textons in a lbp+grey classifier: {file}");
    let d = &file["descriptors"];
    assert_eq!(d["set"], "lbp+grey");
    assert_eq!(d["standardiser"]["blocks"], serde_json::json!([54, 18]));
    assert_eq!(d["standardiser"]["sd"].as_array().unwrap().len(), 72);
    assert_eq!(file["svm"]["classes"], serde_json::json!(["checks", "noise", "stripes"]));

    // Fresh images of the same three classes.
    let test_set = Set::new(6, 12);
    let pred = test_set.path("pred.csv");
    let c = classify_ok(&test_set, &clf, &pred);
    assert_eq!(c["descriptors"], "lbp+grey", "{c}");
    assert_eq!(c["images"], 18);
    assert_eq!(c["accuracy"].as_f64(), Some(1.0), "{c}");
    assert_eq!(c["class_accuracy"], serde_json::json!([1.0, 1.0, 1.0]), "{c}");
    let rows = predicted_and_true(&pred);
    assert_eq!(rows.len(), 18);
    for (p, l) in &rows {
        assert_eq!(p, l);
    }
}

/// All four families together (`textons+lbp+grey+glcm`, with 8 textons): the file holds the
/// textons and a standardiser with the blocks of the four families in order (8, 54, 18, 15),
/// `texture classify` reads it back and classifies fresh images; and a search over several
/// sets (and two normalisations for the sets with textons) lists every configuration tried
/// in the order given, in the `--json` summary and in the file alike, the winner being the best
/// of them.
#[test]
fn all_four_families_round_trip_and_the_search_names_every_set() {
    let train_set = Set::new(8, 21);
    let test_set = Set::new(5, 22);
    let clf = train_set.path("all.json");
    let v = train(
        &train_set,
        &clf,
        &["--descriptors", "textons+lbp+grey+glcm", "--textons", "8", "--c-grid", "1,16"],
        None,
    );
    assert_eq!(v["descriptors"], "textons+lbp+grey+glcm", "{v}");
    assert_eq!(v["textons"], 8, "{v}");
    assert_eq!(v["normalisation"], "hellinger", "{v}");
    let file = read_json(&clf);
    assert_eq!(file["format"], FORMAT_DESCRIPTORS);
    assert_eq!(file["descriptors"]["set"], "textons+lbp+grey+glcm");
    assert_eq!(file["descriptors"]["standardiser"]["blocks"], serde_json::json!([8, 54, 18, 15]));
    assert_eq!(file["textons"]["centres"].as_array().unwrap().len(), 8 * 8);
    let c = classify_ok(&test_set, &clf, &test_set.path("pred.csv"));
    assert_eq!(c["descriptors"], "textons+lbp+grey+glcm (8 textons, hellinger)", "{c}");
    assert!(c["accuracy"].as_f64().unwrap() >= 0.9, "{c}");
    assert_eq!(predicted_and_true(&test_set.path("pred.csv")).len(), 15);

    // A search over three sets: grey alone (no textons: one configuration), all four and the
    // texton histogram alone (each with l1 and hellinger).
    let searched = train_set.path("searched.json");
    let v = train(
        &train_set,
        &searched,
        &[
            "--descriptors",
            "grey,glcm+textons+grey+lbp,textons",
            "--textons",
            "8",
            "--normalisation",
            "l1,hellinger",
            "--c-grid",
            "1,16",
        ],
        None,
    );
    let search = v["search"].as_array().unwrap();
    let tried: Vec<(String, String)> = search
        .iter()
        .map(|r| {
            // A configuration of the texton histogram alone has no `descriptors` key (the
            // search entries of ".../1" files stay as they were before descriptor sets).
            let d = r.get("descriptors").map_or("textons", |d| d.as_str().unwrap()).to_owned();
            (d, r["normalisation"].as_str().unwrap_or("").to_owned())
        })
        .collect();
    let sets: Vec<&str> = tried.iter().map(|t| t.0.as_str()).collect();
    assert_eq!(
        sets,
        ["grey", "textons+lbp+grey+glcm", "textons+lbp+grey+glcm", "textons", "textons"],
        "{v}"
    );
    for (r, (d, norm)) in search.iter().zip(&tried) {
        let with_textons = d.starts_with("textons");
        assert_eq!(r["textons"], if with_textons { 8 } else { 0 }, "{r}");
        if with_textons {
            assert!(norm == "l1" || norm == "hellinger", "{r}");
        }
        let acc = r["cv_accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{r}");
    }
    assert_ne!(tried[1].1, tried[2].1, "both normalisations of the four families: {v}");
    let best = search.iter().map(|r| r["cv_accuracy"].as_f64().unwrap()).fold(0.0, f64::max);
    assert_eq!(v["cv_accuracy"].as_f64().unwrap(), best, "{v}");
    let file = read_json(&searched);
    assert_eq!(&file["search"], &v["search"]);
    assert_eq!(file.get("descriptors").map(|d| &d["set"]), {
        let chosen = &v["descriptors"];
        if chosen == "textons" {
            None
        } else {
            Some(chosen)
        }
    });
    // Whichever set won, its file classifies.
    let c = classify_ok(&test_set, &searched, &test_set.path("pred2.csv"));
    assert!(c["accuracy"].as_f64().unwrap() >= 0.9, "{c}");
}

/// `--preset search` is an alias of `--preset textons`: the two write byte-identical classifier
/// files (texton-only: format ".../1", no `descriptors` field), and their summaries name the
/// preset `textons`. `--preset seed` writes a ".../1" file with 16 textons, the RBF kernel on
/// L1 histograms, and a search of one configuration.
#[test]
fn preset_textons_search_and_seed() {
    let set = Set::new(6, 31);
    let (a, b) = (set.path("textons.json"), set.path("search.json"));
    // Fewer texton counts than the preset's 16, 32, 64 keep the test short; the kernels,
    // normalisations and grids are the preset's.
    let va = train(&set, &a, &["--preset", "textons", "--textons", "4,8"], None);
    let vb = train(&set, &b, &["--preset", "search", "--textons", "4,8"], None);
    let (fa, fb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(fa == fb, "--preset textons and --preset search wrote different files");
    assert_eq!(va["preset"], "textons");
    assert_eq!(vb["preset"], "textons");
    // 2 texton counts x 2 normalisations x 3 kernels.
    assert_eq!(va["search"].as_array().unwrap().len(), 12, "{va}");
    let file: Value = serde_json::from_slice(&fa).unwrap();
    assert_eq!(file["format"], FORMAT_TEXTONS);
    assert!(file.get("descriptors").is_none(), "{file}");
    assert_eq!(va["descriptors"], "textons");

    let seed = set.path("seed.json");
    let v = train(&set, &seed, &["--preset", "seed"], None);
    let file = read_json(&seed);
    assert_eq!(file["format"], FORMAT_TEXTONS);
    assert!(file.get("descriptors").is_none(), "{file}");
    assert_eq!(file["features"]["kmeans"]["k"], 16);
    assert_eq!(file["textons"]["centres"].as_array().unwrap().len(), 16 * 8);
    assert_eq!(file["svm"]["params"]["kernel"], "rbf");
    assert_eq!(file["features"]["normalisation"], "l1");
    assert_eq!(
        (&v["textons"], &v["preset"], &v["descriptors"]),
        (&16.into(), &"seed".into(), &"textons".into())
    );
    assert_eq!(file["search"].as_array().unwrap().len(), 1);
}

/// Training is deterministic whatever the thread count: `--descriptors lbp+glcm` with the same
/// seed writes byte-identical classifier files under `RAYON_NUM_THREADS=1` and `=2`, and that
/// file is a ".../2" classifier of the two families.
#[test]
fn same_seed_same_classifier_on_one_or_two_threads() {
    let set = Set::new(6, 41);
    let args = ["--descriptors", "lbp+glcm", "--c-grid", "1,16", "--gamma-grid", "0.05,0.5"];
    let (one, two) = (set.path("one.json"), set.path("two.json"));
    train(&set, &one, &args, Some("1"));
    train(&set, &two, &args, Some("2"));
    let (a, b) = (std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    assert!(a == b, "1 and 2 threads wrote different classifier files");
    let file: Value = serde_json::from_slice(&a).unwrap();
    assert_eq!(file["format"], FORMAT_DESCRIPTORS);
    assert_eq!(file["descriptors"]["set"], "lbp+glcm");
    assert_eq!(file["cv"]["grid"].as_array().unwrap().len(), 4);
}

/// `--descriptors` with an unknown family exits 2 with one line naming the flag and the value,
/// writing nothing.
#[test]
fn unknown_descriptor_family_is_one_line() {
    let set = Set::new(1, 51);
    let out = set.path("never.json");
    let o = downlink()
        .args(["texture", "train", "--descriptors", "lbp+foo", "--images"])
        .arg(set.images())
        .arg("--manifest")
        .arg(set.manifest())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--descriptors") && err.contains("lbp+foo"), "{err}");
    assert!(!out.exists());
}

/// Hand-edited ".../2" classifier files are refused by `texture classify` with exit 2, one line
/// naming the file and the field at fault, and no predictions file: a standardiser `sd` entry
/// of 0, the textons removed from a set that needs them, the textons left in a set without
/// them, the format tag of a texton-only file, and a standardiser whose blocks are not those
/// of the set.
#[test]
fn hand_edited_descriptor_classifiers_are_refused() {
    let set = Set::new(6, 61);
    let clf = set.path("clf.json");
    train(
        &set,
        &clf,
        &["--descriptors", "textons+lbp+grey", "--textons", "4", "--c-grid", "4"],
        None,
    );
    let good = read_json(&clf);
    assert_eq!(good["format"], FORMAT_DESCRIPTORS);
    // The unedited file classifies.
    classify_ok(&set, &clf, &set.path("ok.csv"));

    let edit = |f: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        f(&mut v);
        v
    };
    let cases: Vec<(&str, Value, &str)> = vec![
        (
            "sd0",
            edit(&|v| v["descriptors"]["standardiser"]["sd"][3] = 0.0.into()),
            "descriptors.standardiser.sd[3]",
        ),
        (
            "no_textons",
            edit(&|v| {
                v.as_object_mut().unwrap().remove("textons");
            }),
            "textons",
        ),
        ("format1", edit(&|v| v["format"] = FORMAT_TEXTONS.into()), "format"),
        (
            "unwanted_textons",
            edit(&|v| {
                // lbp+grey has the same standardiser blocks minus the textons': the textons
                // are now unwanted.
                v["descriptors"]["set"] = "lbp+grey".into();
            }),
            "textons",
        ),
        (
            "blocks",
            edit(&|v| {
                v["descriptors"]["set"] = "textons+lbp+glcm".into();
            }),
            "descriptors.standardiser.blocks",
        ),
    ];
    let mut unnamed = Vec::new();
    for (name, bad, field) in cases {
        let path = set.path(&format!("{name}.json"));
        std::fs::write(&path, serde_json::to_string(&bad).unwrap()).unwrap();
        let pred = set.path(&format!("{name}.csv"));
        let o = classify(&set, &path, &pred);
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(err.contains(&format!("{name}.json")), "{name}: {err}");
        assert!(!pred.exists(), "{name}: no predictions");
        // The field path, joined by dots as in every other classifier-file message (e.g.
        // `textons.dim`); collected so that every case is checked before failing.
        if !err.contains(&format!("{field}:")) {
            unnamed.push(format!("{name}: {err:?} should name {field}"));
        }
    }
    assert!(unnamed.is_empty(), "{unnamed:#?}");
}
