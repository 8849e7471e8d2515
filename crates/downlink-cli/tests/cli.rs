//! The real `downlink` binary, run as a user would.

use assert_cmd::Command;
use predicates::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const MODEL: &str = r#"# a two-unit model
states = ["soil", "rock"]
symbols = ["soil", "rock"]
initial = [0.5, 0.5]
transition = [[0.9, 0.1],
              [0.2, 0.8]]
emission = [[0.85, 0.15],
            [0.25, 0.75]]
"#;

fn traverse(n: usize) -> String {
    let mut s = String::from("id,obs,cost,note\n");
    for t in 0..n {
        let obs = if (t / 7) % 2 == 0 { "soil" } else { "rock" };
        let obs = if t % 5 == 3 {
            if obs == "soil" {
                "rock"
            } else {
                "soil"
            }
        } else {
            obs
        };
        s.push_str(&format!("im{t},{obs},{},x\n", 1 + t % 3));
    }
    s
}

fn json(out: &[u8]) -> Value {
    serde_json::from_slice(out).expect("valid JSON on stdout")
}

#[test]
fn demo_runs() {
    downlink()
        .arg("demo")
        .assert()
        .success()
        .stdout(predicate::str::contains("optimal").and(predicate::str::contains("periodic")));
}

#[test]
fn every_subcommand_has_help() {
    for sub in ["demo", "select", "evaluate", "posterior", "fit", "run", "label-from-map"] {
        downlink()
            .args([sub, "--help"])
            .assert()
            .success()
            .stdout(predicate::str::contains("Usage"));
    }
}

#[test]
fn select_json_is_consistent_with_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(dir.path(), "model.toml", MODEL);
    let tr = write(dir.path(), "traverse.csv", &traverse(40));
    let mut best = f64::INFINITY;
    for method in ["optimal", "periodic", "random", "uncertainty", "greedy"] {
        let out = downlink()
            .args(["select", "--model"])
            .arg(&model)
            .args(["--budget", "5", "--method", method, "--seed", "3", "--json"])
            .arg(&tr)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v = json(&out.stdout);
        assert_eq!(v["method"], method);
        assert_eq!(v["budget"], 5);
        let sel: Vec<u64> =
            v["selected"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect();
        assert_eq!(sel.len(), 5);
        assert!(sel.windows(2).all(|w| w[0] < w[1]), "ascending");
        let er = v["expected_residual_entropy_bits"].as_f64().unwrap();
        assert!(er <= v["prior_residual_entropy_bits"].as_f64().unwrap());
        if method == "optimal" {
            best = er;
        } else {
            assert!(er >= best - 1e-9, "{method} beat optimal");
        }
        let subset = sel.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(",");
        let out = downlink()
            .args(["evaluate", "--model"])
            .arg(&model)
            .args(["--subset", &subset, "--json"])
            .arg(&tr)
            .output()
            .unwrap();
        let e = json(&out.stdout)["expected_residual_entropy_bits"].as_f64().unwrap();
        approx::assert_abs_diff_eq!(e, er, epsilon = 1e-9);
    }
}

#[test]
fn cost_budget_uses_the_cost_column() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(dir.path(), "model.toml", MODEL);
    let tr = write(dir.path(), "traverse.csv", &traverse(30));
    let out = downlink()
        .args(["select", "--model"])
        .arg(&model)
        .args(["--cost-budget", "7", "--json"])
        .arg(&tr)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out.stdout);
    let costs: u64 =
        v["selected"].as_array().unwrap().iter().map(|t| 1 + t.as_u64().unwrap() % 3).sum();
    assert!(costs <= 7);
    assert_eq!(v["total_cost"].as_u64().unwrap(), costs);
}

#[test]
fn symmetric_shorthand_and_posterior() {
    let dir = tempfile::tempdir().unwrap();
    let tr = write(dir.path(), "t.csv", "obs\n0\n0\n1\n1\n");
    let out = downlink()
        .args(["posterior", "--states", "2", "--stay", "0.9", "--accuracy", "0.8", "--json"])
        .arg(&tr)
        .output()
        .unwrap();
    assert!(out.status.success());
    let v = json(&out.stdout);
    assert_eq!(v["marginals"].as_array().unwrap().len(), 4);
    assert_eq!(v["viterbi"].as_array().unwrap().len(), 4);
    assert!(v["log_likelihood"].as_f64().unwrap() < 0.0);
    downlink()
        .args(["posterior", "--states", "2", "--stay", "0.9", "--accuracy", "0.8"])
        .arg(&tr)
        .assert()
        .success()
        .stdout(predicate::str::contains("viterbi"));
}

/// Bad input: one line on stderr naming the file (and line and field where there is one),
/// exit code 2, nothing on stdout.
#[test]
fn bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let model = write(dir.path(), "model.toml", MODEL);
    let bad_model = write(dir.path(), "bad.toml", &MODEL.replace("[0.9, 0.1]", "[0.9, 0.2]"));
    let good = write(dir.path(), "good.csv", &traverse(10));
    let cases: Vec<(PathBuf, PathBuf, Vec<&str>, &str)> = vec![
        (bad_model.clone(), good.clone(), vec!["--budget", "2"], "bad.toml:5"),
        (
            model.clone(),
            write(dir.path(), "unknown.csv", "obs\nsoil\ngravel\n"),
            vec!["--budget", "1"],
            "unknown.csv:3",
        ),
        (
            model.clone(),
            write(dir.path(), "ragged.csv", "id,obs\na,soil\nb\n"),
            vec!["--budget", "1"],
            "ragged.csv:3",
        ),
        (
            model.clone(),
            write(dir.path(), "empty.csv", "id,obs\n"),
            vec!["--budget", "1"],
            "empty.csv",
        ),
        (
            model.clone(),
            write(dir.path(), "cost.csv", "obs,cost\nsoil,1\nrock,2.5\n"),
            vec!["--cost-budget", "3"],
            "cost.csv:3",
        ),
        (model.clone(), good.clone(), vec!["--budget", "11"], "budget 11"),
        (
            model.clone(),
            write(dir.path(), "nocost.csv", "obs\nsoil\n"),
            vec!["--cost-budget", "3"],
            "cost",
        ),
    ];
    for (m, t, extra, needle) in cases {
        let out =
            downlink().args(["select", "--model"]).arg(&m).args(&extra).arg(&t).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{needle}");
        assert!(out.stdout.is_empty());
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.contains(needle), "{err:?} should contain {needle:?}");
    }
}

#[test]
fn impossible_known_label_is_reported_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let model = MODEL.replace("[0.85, 0.15]", "[1.0, 0.0]");
    let model = write(dir.path(), "strict.toml", &model);
    let tr = write(dir.path(), "t.csv", "obs,known\nsoil,\nrock,soil\nrock,\n");
    let out = downlink().args(["posterior", "--model"]).arg(&model).arg(&tr).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("t.csv:3") && err.contains("impossible"), "{err}");
}

#[test]
fn fit_supervised_and_baum_welch_write_usable_models() {
    let dir = tempfile::tempdir().unwrap();
    // Two segments; labels follow the observations except at two images.
    let mut csv = String::from("site,obs,label\n");
    for t in 0..60 {
        let label = if (t / 10) % 2 == 0 { "soil" } else { "rock" };
        let obs = if t % 13 == 5 {
            if label == "soil" {
                "rock"
            } else {
                "soil"
            }
        } else {
            label
        };
        csv.push_str(&format!("{},{obs},{label}\n", t / 30));
    }
    let data = write(dir.path(), "train.csv", &csv);
    let model = dir.path().join("sup.toml");
    let out = downlink()
        .args(["fit", "--supervised", "--segment-column", "site", "--json", "--out"])
        .arg(&model)
        .arg(&data)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out.stdout);
    assert_eq!(v["sequences"], 2);
    // The written model is read back by select.
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("states = [\"rock\", \"soil\"]"), "{text}");
    // Hand count with pseudocount 1: soil->soil transitions. Each segment of 30 has runs
    // soil(10) rock(10) soil(10) [segment 0] and rock soil rock [segment 1]; soil->soil pairs:
    // 9 + 9 (segment 0) + 9 (segment 1) = 27, soil->rock: 1 (segment 0) + 1 (segment 1) = 2,
    // so A(soil, soil) = (27 + 1) / (29 + 2).
    let hmm = downlink::io::read_model(&model).unwrap();
    let s = hmm.state_index("soil").unwrap();
    approx::assert_abs_diff_eq!(hmm.transition().get(s, s), 28.0 / 31.0, epsilon = 1e-12);
    downlink()
        .args(["select", "--budget", "4", "--model"])
        .arg(&model)
        .arg(&data)
        .assert()
        .success();
    let bw = dir.path().join("bw.toml");
    let out = downlink()
        .args(["fit", "--baum-welch", "--max-states", "3", "--seed", "1", "--json", "--out"])
        .arg(&bw)
        .arg(&data)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out.stdout);
    assert_eq!(v["scores"].as_array().unwrap().len(), 3);
    assert!(downlink::io::read_model(&bw).is_ok());
    // Missing label column: one line, exit 2, no model written.
    let nolabel = write(dir.path(), "nolabel.csv", "obs\nsoil\nrock\n");
    let never = dir.path().join("never.toml");
    let out = downlink()
        .args(["fit", "--supervised", "--out"])
        .arg(&never)
        .arg(&nolabel)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nolabel.csv:1: field 'label'"));
    assert!(!never.exists());
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn simulate_writes_traverse_selection_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = downlink()
        .args([
            "simulate", "--switch", "0.1", "--error", "0.1", "--budget", "6", "--seed", "4",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let sel: Value = json(&std::fs::read(dir.path().join("selection.json")).unwrap());
    assert_eq!(sel["selected"].as_array().unwrap().len(), 6);
    assert_eq!(sel["truth"].as_array().unwrap().len(), 30);
    // The traverse file is a core TRAVERSE.csv: select on it reproduces the selection.
    let tr = dir.path().join("traverse.csv");
    let again = downlink()
        .args([
            "select",
            "--states",
            "2",
            "--stay",
            "0.9",
            "--accuracy",
            "0.9",
            "--budget",
            "6",
            "--json",
        ])
        .arg(&tr)
        .output()
        .unwrap();
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let again = json(&again.stdout);
    assert_eq!(again["selected"], sel["selected"]);
    approx::assert_abs_diff_eq!(
        again["expected_residual_entropy_bits"].as_f64().unwrap(),
        sel["expected_residual_entropy_bits"].as_f64().unwrap(),
        epsilon = 1e-12
    );
    let svg = std::fs::read_to_string(dir.path().join("figure.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("Simulated traverse"));
    let (w, h) = png_size(&dir.path().join("figure.png"));
    assert!(w >= 600 && h >= 300);
    // Redrawn from the JSON alone.
    let redraw = tempfile::tempdir().unwrap();
    downlink()
        .arg("plot")
        .arg(dir.path().join("selection.json"))
        .arg("--out")
        .arg(redraw.path())
        .assert()
        .success();
    assert_eq!(std::fs::read_to_string(redraw.path().join("figure.svg")).unwrap(), svg);
    // Same seed, same output.
    let a = downlink().args(["simulate", "--seed", "4", "--json"]).output().unwrap();
    let b = downlink().args(["simulate", "--seed", "4", "--json"]).output().unwrap();
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn sweep_writes_csv_and_figures_independent_of_threads() {
    let one = tempfile::tempdir().unwrap();
    let two = tempfile::tempdir().unwrap();
    for (dir, threads) in [(&one, "1"), (&two, "2")] {
        let out = downlink()
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "sweep",
                "--switch",
                "0.1,0.3",
                "--error",
                "0.05:0.25:0.1",
                "--trials",
                "12",
                "--seed",
                "5",
                "--out",
            ])
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let a = std::fs::read_to_string(one.path().join("sweep.csv")).unwrap();
    let b = std::fs::read_to_string(two.path().join("sweep.csv")).unwrap();
    assert_eq!(a, b);
    let header = a.lines().next().unwrap();
    for col in [
        "switch",
        "error",
        "method",
        "trials",
        "seed",
        "gap_variance_mean",
        "gap_variance_sd",
        "expected_residual_entropy_bits_mean",
        "realised_residual_entropy_bits_mean",
        "label_error_mean",
        "boundary_distance_mean",
    ] {
        assert!(header.split(',').any(|h| h == col), "missing column {col}");
    }
    // 2 x 3 cells x 4 methods.
    assert_eq!(a.lines().count(), 1 + 24);
    for stem in ["gap_variance_optimal", "label_error_ratio_optimal_periodic"] {
        assert!(one.path().join(format!("{stem}.svg")).exists(), "{stem}");
        png_size(&one.path().join(format!("{stem}.png")));
    }
    // Figures redrawn from the CSV alone.
    let redraw = tempfile::tempdir().unwrap();
    downlink()
        .arg("plot")
        .arg(one.path().join("sweep.csv"))
        .arg("--out")
        .arg(redraw.path())
        .assert()
        .success();
    let (w, h) = png_size(&redraw.path().join("realised_residual_entropy_periodic.png"));
    assert!(w > 0 && h > 0);
    // Bad grids are one-line errors.
    let out = downlink()
        .args(["sweep", "--switch", "0.5:0.1:0.1", "--out"])
        .arg(redraw.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = downlink()
        .args(["sweep", "--error", "0.2,1.5", "--out"])
        .arg(redraw.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Every command that prints a result prints one JSON document with `--json`, and the shared
/// flags mean the same everywhere.
#[test]
fn every_result_command_takes_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let model = write(d, "model.toml", MODEL);
    let tr = write(d, "t.csv", &traverse(30));
    let kth = d.join("kth");
    for class in ["a", "b"] {
        std::fs::create_dir_all(kth.join(class)).unwrap();
        image::GrayImage::from_pixel(8, 8, image::Luma([9]))
            .save(kth.join(class).join("x.png"))
            .unwrap();
    }
    let m = model.to_str().unwrap();
    let t = tr.to_str().unwrap();
    let sim = d.join("sim");
    let cases: Vec<Vec<String>> = vec![
        vec!["demo".into(), "--stay".into(), "0.9".into(), "--accuracy".into(), "0.9".into()],
        vec![
            "select".into(),
            "--model".into(),
            m.into(),
            "--cost-budget".into(),
            "10".into(),
            "--cost-column".into(),
            "cost".into(),
            t.into(),
        ],
        vec![
            "evaluate".into(),
            "--model".into(),
            m.into(),
            "--subset".into(),
            "1,2".into(),
            t.into(),
        ],
        vec!["posterior".into(), "--model".into(), m.into(), t.into()],
        vec![
            "simulate".into(),
            "--stay".into(),
            "0.9".into(),
            "--seed".into(),
            "3".into(),
            "--out".into(),
            sim.to_str().unwrap().into(),
        ],
        vec![
            "sweep".into(),
            "--switch".into(),
            "0.1,0.2".into(),
            "--error".into(),
            "0.1".into(),
            "--trials".into(),
            "3".into(),
            "--methods".into(),
            "optimal,periodic".into(),
            "--no-figures".into(),
            "--out".into(),
            d.join("sw").to_str().unwrap().into(),
        ],
        vec![
            "plot".into(),
            sim.join("selection.json").to_str().unwrap().into(),
            "--out".into(),
            d.join("p").to_str().unwrap().into(),
        ],
        vec![
            "fit".into(),
            "--baum-welch".into(),
            "--states".into(),
            "2".into(),
            "--restarts".into(),
            "1".into(),
            "--out".into(),
            d.join("bw.toml").to_str().unwrap().into(),
            t.into(),
        ],
        vec![
            "texture".into(),
            "manifest".into(),
            "--images".into(),
            kth.to_str().unwrap().into(),
            "--out".into(),
            d.join("kth.csv").to_str().unwrap().into(),
        ],
    ];
    for args in cases {
        let out = downlink().args(&args).arg("--json").output().unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
            panic!("{args:?}: not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout))
        });
        assert!(v.is_object() || v.is_array(), "{args:?}");
    }
}

/// Argument errors are one line with exit code 2, like every other error; negative numbers
/// are read as numbers (and then refused as probabilities).
#[test]
fn argument_errors_are_one_line() {
    let cases: [&[&str]; 5] = [
        &["select", "--method", "best", "--budget", "1", "t.csv"],
        &[
            "select",
            "--states",
            "2",
            "--stay",
            "-0.1",
            "--accuracy",
            "0.9",
            "--budget",
            "1",
            "t.csv",
        ],
        &["simulate", "--nonsense"],
        &["sweep", "--methods", "optimal,bogus", "--out", "x"],
        &["demo", "--stay", "1.5"],
    ];
    for args in cases {
        let out = downlink().args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("downlink: error: "), "{err}");
    }
    let err = downlink().args(["demo", "--stay", "-0.2"]).output().unwrap();
    assert!(String::from_utf8_lossy(&err.stderr).contains("-0.2"), "negative value misread");
    // --help and --version still print normally and succeed.
    downlink()
        .args(["run", "--help"])
        .assert()
        .success()
        .stdout(predicate::str::contains("--segment-column"));
    downlink().arg("--version").assert().success();
}

/// `posterior` checks the classifications against the model (a parametric bootstrap): a
/// traverse drawn like the model's is inside the envelope; one whose labels alternate at every
/// image, under a model that expects long runs, is outside, with one warning line naming the
/// p-value and the direction of the misfit; an invalid level is one error line, exit 2.
#[test]
fn posterior_reports_the_model_fit() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, obs: &dyn Fn(usize) -> usize| {
        let body: String = (0..100).map(|t| format!("{}\n", obs(t))).collect();
        let tr = write(dir.path(), name, &format!("obs\n{body}"));
        downlink()
            .args(["posterior", "--states", "2", "--stay", "0.95", "--accuracy", "0.9", "--json"])
            .arg(&tr)
            .output()
            .unwrap()
    };
    // Runs of 25 (about what stay 0.95 gives), no error.
    let out = run("runs.csv", &|t| (t / 25) % 2);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let fit = &json(&out.stdout)["model_fit"];
    assert_eq!(fit["method"], "bootstrap");
    assert_eq!(fit["traverse_test"], "min_p");
    let components = fit["components"].as_array().unwrap();
    let directions: Vec<&str> =
        components.iter().map(|c| c["direction"].as_str().unwrap()).collect();
    assert_eq!(directions, ["predictive", "more_switching", "worse_classifier"]);
    assert_eq!(components[0]["statistic"].as_f64(), fit["statistic"].as_f64().map(|l| -l));
    assert_eq!(fit["window"], 20);
    assert_eq!(fit["p_values"].as_array().unwrap().len(), 5);
    assert!(fit["p_value"].as_f64().unwrap() > 0.05, "{fit}");
    assert!(out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    // Alternating at every image: far outside.
    let out = run("alternating.csv", &|t| t % 2);
    assert!(out.status.success());
    let fit = &json(&out.stdout)["model_fit"];
    assert!(fit["p_value"].as_f64().unwrap() < 0.01, "{fit}");
    assert_eq!(fit["any_outside"], true);
    assert_eq!(fit["outside"].as_array().unwrap().len(), 5);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("downlink: warning: the classifications lie outside"), "{err}");
    assert!(err.contains("bootstrap p = ") && err.contains("; most clearly "), "{err}");
    // The same seed gives the same answer.
    let again = run("alternating.csv", &|t| t % 2);
    assert_eq!(json(&again.stdout)["model_fit"], *fit);
    let tr = dir.path().join("runs.csv");
    let out = downlink()
        .args(["posterior", "--states", "2", "--stay", "0.95", "--accuracy", "0.9"])
        .args(["--fit-alpha", "NaN"])
        .arg(&tr)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end(), "downlink: error: --fit-alpha: expected a level in (0, 1), got NaN");
    assert!(out.stdout.is_empty());
}

/// A model file with an `[envelope]` (the training traverses' classifications): `--fit-check
/// auto` uses it, `--fit-check bootstrap` does not, and `--fit-check envelope` on a file without
/// one is one error line naming the command that writes one.
#[test]
fn posterior_uses_the_training_envelope_of_the_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let model = "states = [\"a\", \"b\"]\nsymbols = [\"a\", \"b\"]\ninitial = [0.5, 0.5]\n\
                 transition = [[0.95, 0.05], [0.05, 0.95]]\nemission = [[0.9, 0.1], [0.1, 0.9]]\n";
    let training: Vec<String> = (0..8)
        .map(|k| {
            let t: Vec<String> = (0..60).map(|t| (((t + 7 * k) / 20) % 2).to_string()).collect();
            format!("  [{}],", t.join(", "))
        })
        .collect();
    let with = write(
        dir.path(),
        "with.toml",
        &format!("{model}[envelope]\ntraverses = [\n{}\n]\n", training.join("\n")),
    );
    let without = write(dir.path(), "without.toml", model);
    let body: String = (0..100).map(|t| format!("{}\n", ["a", "b"][(t / 20) % 2])).collect();
    let tr = write(dir.path(), "tr.csv", &format!("obs\n{body}"));
    let fit = |m: &Path, check: &str| {
        let out = downlink()
            .args(["posterior", "--json", "--fit-check", check, "--model"])
            .arg(m)
            .arg(&tr)
            .output()
            .unwrap();
        (
            out.status.code(),
            json_or_null(&out.stdout),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, v, _) = fit(&with, "auto");
    assert_eq!(code, Some(0));
    assert_eq!(v["model_fit"]["method"], "envelope");
    assert!(v["model_fit"]["p_value"].as_f64().unwrap() > 0.05, "{v}");
    let (_, v, _) = fit(&with, "bootstrap");
    assert_eq!(v["model_fit"]["method"], "bootstrap");
    let (_, v, _) = fit(&without, "auto");
    assert_eq!(v["model_fit"]["method"], "bootstrap");
    let (code, v, err) = fit(&without, "envelope");
    assert_eq!(code, Some(2));
    assert!(v.is_null());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("fit --from-classifier"), "{err}");
}

fn json_or_null(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).unwrap_or(serde_json::Value::Null)
}

/// `obs` = `NA` (or `--missing-token`) is a missing observation: uniform evidence, shown as
/// missing, no model-fit check; an empty cell stays an error.
#[test]
fn missing_observations_say_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let tr = write(dir.path(), "na.csv", "obs\n0\nNA\n1\n");
    let model = ["--states", "2", "--stay", "0.5", "--accuracy", "0.9", "--json"];
    let out = downlink().arg("posterior").args(model).arg(&tr).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v = json(&out.stdout);
    // Independent images (stay 0.5): the missing one stays at the prior.
    assert_eq!(v["marginals"][1], serde_json::json!([0.5, 0.5]));
    assert_eq!(v["observations"][1], "(missing)");
    assert!(v["model_fit"].is_null());
    let q = write(dir.path(), "q.csv", "obs\n0\n?\n1\n");
    let out = downlink()
        .arg("posterior")
        .args(model)
        .args(["--missing-token", "?"])
        .arg(&q)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(json(&out.stdout)["marginals"][1], serde_json::json!([0.5, 0.5]));
    let empty = write(dir.path(), "e.csv", "obs,id\n0,a\n,b\n");
    let out = downlink().arg("posterior").args(model).arg(&empty).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("e.csv:3: field 'obs'"), "{err}");
}
