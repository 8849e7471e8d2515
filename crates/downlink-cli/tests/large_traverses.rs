//! `select` routes (exact, banded, auto under --max-memory) and `evaluate --subset-file`, run
//! through the real binary.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// A deterministic three-state traverse of `n` images (symbols from a fixed pattern with
/// scattered misreads).
fn traverse(dir: &Path, n: usize) -> PathBuf {
    let mut s = String::from("obs\n");
    for t in 0..n {
        let unit = (t / 13 + t / 29) % 3;
        let obs = if (t * 7919) % 11 == 3 { (unit + 1) % 3 } else { unit };
        s.push_str(&format!("{obs}\n"));
    }
    let p = dir.join("traverse.csv");
    std::fs::write(&p, s).unwrap();
    p
}

const MODEL: [&str; 6] = ["--states", "3", "--stay", "0.95", "--accuracy", "0.8"];

fn select_json(tr: &Path, extra: &[&str]) -> Value {
    let out = downlink()
        .arg("select")
        .args(MODEL)
        .args(["--budget", "40", "--json"])
        .args(extra)
        .arg(tr)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn banded_route_is_certified_against_the_exact_route() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let tr = traverse(dir, 600);
    let exact = select_json(&tr, &["--route", "exact"]);
    let banded = select_json(&tr, &["--route", "banded", "--tolerance", "1e-9"]);
    let auto = select_json(&tr, &["--max-memory", "64KiB"]);
    let opt = exact["expected_residual_entropy_bits"].as_f64().unwrap();
    assert_eq!(exact["exact"], Value::Bool(true));
    assert_eq!(exact["band"], Value::Null);
    assert_eq!(exact["gap_bits"].as_f64(), Some(0.0));
    assert_eq!(exact["lower_bound_bits"].as_f64(), Some(opt));
    for b in [&banded, &auto] {
        assert_eq!(b["exact"], Value::Bool(false));
        assert!(b["band"].as_u64().is_some());
        let er = b["expected_residual_entropy_bits"].as_f64().unwrap();
        let lb = b["lower_bound_bits"].as_f64().unwrap();
        let gap = b["gap_bits"].as_f64().unwrap();
        assert!(lb <= opt + 1e-9 && er >= opt - 1e-9 && er - opt <= gap + 1e-9, "{b}");
    }
    // The reported ER is what `evaluate --subset-file` says of the returned subset.
    let list: Vec<String> = banded["selected"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap().to_string())
        .collect();
    let file = dir.join("subset.txt");
    std::fs::write(&file, list.join("\n") + "\n").unwrap();
    let out = downlink()
        .arg("evaluate")
        .args(MODEL)
        .arg("--subset-file")
        .arg(&file)
        .arg("--json")
        .arg(&tr)
        .output()
        .unwrap();
    assert!(out.status.success());
    let ev: Value = serde_json::from_slice(&out.stdout).unwrap();
    let want = banded["expected_residual_entropy_bits"].as_f64().unwrap();
    assert!((ev["expected_residual_entropy_bits"].as_f64().unwrap() - want).abs() < 1e-9);
}

#[test]
fn forced_exact_route_that_does_not_fit_is_one_line_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let tr = traverse(dir, 600);
    downlink()
        .arg("select")
        .args(MODEL)
        .args(["--budget", "10", "--route", "exact", "--max-memory", "1MiB"])
        .arg(&tr)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--route exact needs about"))
        .stderr(predicate::str::contains("--route banded"))
        .stderr(predicate::function(|s: &str| s.lines().count() == 1));
}

#[test]
fn bad_subset_file_lines_name_the_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let tr = traverse(dir, 50);
    for (text, want) in [
        ("1\n2\nseven\n", ":3: expected one 0-based image index"),
        ("4\n\n50\n", ":3: image index 50 is out of range"),
        ("4\n4\n", ":2: image 4 is listed more than once"),
    ] {
        let file = dir.join("bad.txt");
        std::fs::write(&file, text).unwrap();
        downlink()
            .arg("evaluate")
            .args(MODEL)
            .arg("--subset-file")
            .arg(&file)
            .arg(&tr)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(want))
            .stderr(predicate::function(|s: &str| s.lines().count() == 1));
    }
}

/// A band held back by --max-memory that cannot reach the tolerance still returns its subset,
/// with its true gap in the JSON and one warning line saying so.
#[test]
fn a_gap_above_the_tolerance_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let tr = traverse(dir.path(), 3000);
    let out = downlink()
        .arg("select")
        .args(MODEL)
        .args(["--budget", "30", "--json", "--max-memory", "1MiB", "--tolerance", "0"])
        // The generated traverse is not drawn from the model: its model-fit warning is not
        // what this test is about.
        .args(["--when-misfit", "ignore"])
        .arg(&tr)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let gap = v["gap_bits"].as_f64().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if gap > 0.0 {
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.starts_with("downlink: warning: the banded route's gap"), "{stderr}");
        // The warning names the reason the JSON gives.
        let why = match v["band_stop"].as_str().unwrap() {
            "memory" => "raise --max-memory",
            "stalled" => "price relaxation",
            other => panic!("band_stop {other} with a gap above the tolerance"),
        };
        assert!(stderr.contains(why), "{stderr}");
    } else {
        assert!(stderr.is_empty(), "{stderr}");
    }
    assert_eq!(v["exact"], Value::Bool(false));
}

/// A budget in bytes over 2,000 images needs a cost DP far above the exact route's cell limit:
/// `auto` answers on the certified banded route (the JSON says why the band stopped) instead of
/// refusing, and `periodic` finds its count by bisection.
#[test]
fn byte_budgets_plan_on_the_banded_route() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s = String::from("obs,bytes\n");
    for t in 0..2_000usize {
        let unit = (t / 13 + t / 29) % 3;
        s.push_str(&format!("{unit},{}\n", 50_000 + (t * 7_919) % 150_000));
    }
    let tr = tmp.path().join("bytes.csv");
    std::fs::write(&tr, s).unwrap();
    for method in ["optimal", "periodic", "greedy"] {
        let out = downlink()
            .arg("select")
            .args(MODEL)
            .args(["--cost-budget", "25000000", "--cost-column", "bytes", "--json"])
            .args(["--method", method])
            .arg(&tr)
            .output()
            .unwrap();
        assert!(out.status.success(), "{method}: {}", String::from_utf8_lossy(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["total_cost"].as_u64().unwrap() <= 25_000_000, "{method}: {v}");
        if method == "optimal" {
            assert_eq!(v["exact"], Value::Bool(false));
            assert!(["tolerance", "stalled"].contains(&v["band_stop"].as_str().unwrap()), "{v}");
        } else {
            assert_eq!(v["band_stop"], Value::Null);
        }
    }
}

/// When `auto` leaves the exact route for lack of memory, the text output says so with the
/// estimate, and the JSON carries the estimate (`exact_memory_bytes`) on either route.
#[test]
fn auto_prints_the_exact_estimate_it_did_not_fit() {
    let tmp = tempfile::tempdir().unwrap();
    let tr = traverse(tmp.path(), 600);
    let auto = select_json(&tr, &["--max-memory", "64KiB"]);
    let exact = select_json(&tr, &[]);
    assert_eq!(auto["exact"], Value::Bool(false));
    assert_eq!(exact["exact"], Value::Bool(true));
    let needed = auto["exact_memory_bytes"].as_u64().unwrap();
    assert!(needed > 64 * 1024, "{needed}");
    assert_eq!(exact["exact_memory_bytes"].as_u64(), Some(needed));
    downlink()
        .arg("select")
        .args(MODEL)
        .args(["--budget", "40", "--max-memory", "64KiB"])
        .arg(&tr)
        .assert()
        .success()
        .stdout(predicate::str::contains("route         banded (the exact table would need about"))
        .stdout(predicate::str::contains("above --max-memory 64.0 KiB)"));
    let greedy = select_json(&tr, &["--method", "greedy"]);
    assert_eq!(greedy["exact_memory_bytes"], Value::Null);
}
