//! From a folder of images in traverse order to a plan and a report, with the real binary.

use assert_cmd::Command;
use rand::{Rng, SeedableRng};
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

const UNITS: [&str; 3] = ["checks", "noise", "stripes"];

/// A generated traverse: `n` images in runs of one unit (stripes at a random orientation, fine
/// noise, a coarse checkerboard), in `sites` consecutive segments. Returns the manifest text
/// (`file,label,site`).
fn traverse(dir: &Path, prefix: &str, n: usize, sites: usize, seed: u64) -> String {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut csv = String::from("file,label,site\n");
    let mut unit = 0usize;
    for i in 0..n {
        if rng.gen_bool(0.12) {
            unit = (unit + rng.gen_range(1..3)) % 3;
        }
        let angle: f64 = rng.gen_range(0.0..std::f64::consts::PI);
        let period = rng.gen_range(5.0..8.0);
        let sq = rng.gen_range(9..13u32);
        let img = image::GrayImage::from_fn(40, 48, |x, y| {
            let (xf, yf) = (x as f64, y as f64);
            let v = match unit {
                2 => ((xf * angle.cos() + yf * angle.sin()) * std::f64::consts::TAU / period).sin(),
                1 => rng.gen_range(-1.0..1.0),
                _ => {
                    if (x / sq + y / sq) % 2 == 0 {
                        1.0
                    } else {
                        -1.0
                    }
                }
            };
            image::Luma([(128.0 + 80.0 * (v + rng.gen_range(-0.6..0.6))).clamp(0.0, 255.0) as u8])
        });
        let name = format!("{prefix}{i:03}.png");
        img.save(dir.join(&name)).unwrap();
        let _ = writeln!(csv, "{name},{},{}", UNITS[unit], i * sites / n);
    }
    csv
}

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
    images: PathBuf,
    clf: PathBuf,
    model: PathBuf,
    test: PathBuf,
}

fn setup() -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let images = root.join("images");
    std::fs::create_dir_all(&images).unwrap();
    let train = root.join("train.csv");
    std::fs::write(&train, traverse(&images, "a", 90, 6, 1)).unwrap();
    let test = root.join("test.csv");
    std::fs::write(&test, traverse(&images, "b", 80, 2, 2)).unwrap();
    let clf = root.join("clf.json");
    let out = downlink()
        .args(["texture", "train", "--crop", "full", "--folds", "3", "--textons", "8"])
        .args(["--texton-images", "30", "--c-grid", "1,16", "--gamma-grid", "1,8"])
        .args(["--group-column", "site", "--images"])
        .arg(&images)
        .arg("--manifest")
        .arg(&train)
        .arg("--out")
        .arg(&clf)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let model = root.join("model.toml");
    let out = downlink()
        .args(["fit", "--from-classifier"])
        .arg(&clf)
        .arg("--labels")
        .arg(&train)
        .args(["--segment-column", "site", "--out"])
        .arg(&model)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    Setup { _dir: dir, root, images, clf, model, test }
}

#[test]
fn run_and_evaluate_traverses() {
    let s = setup();
    let hmm = downlink::io::read_model(&s.model).unwrap();
    assert_eq!(hmm.states(), UNITS.map(String::from).as_slice());
    // Units persist, so the counted transition matrix is diagonal-heavy.
    for i in 0..3 {
        assert!(hmm.transition().get(i, i) > 0.6, "{:?}", hmm.transition());
    }
    let out_dir = s.root.join("run");
    let out = downlink()
        .args(["run", "--budget", "8", "--classifier"])
        .arg(&s.clf)
        .arg("--model")
        .arg(&s.model)
        .arg("--images")
        .arg(&s.images)
        .arg("--manifest")
        .arg(&s.test)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["selected"].as_array().unwrap().len(), 8);
    let er = plan["expected_residual_entropy_bits"].as_f64().unwrap();
    for c in plan["comparison"].as_array().unwrap() {
        assert!(c["expected_residual_entropy_bits"].as_f64().unwrap() >= er - 1e-9);
    }
    let csv = std::fs::read_to_string(out_dir.join("plan.csv")).unwrap();
    assert_eq!(csv.lines().count(), 81);
    assert!(
        csv.starts_with("index,file,classification,p_checks,p_noise,p_stripes,posterior_checks,")
    );
    assert_eq!(csv.lines().filter(|l| l.contains(",yes,")).count(), 8);
    // The summary lists the returned images in the send order, each with its reason, as the
    // plan does.
    let text = String::from_utf8(out.stdout).unwrap();
    let sent: Vec<&str> = text.lines().skip_while(|l| !l.starts_with("send order")).collect();
    for (p, got) in sent.iter().enumerate().skip(1).take(8) {
        let im = plan["images"].as_array().unwrap().iter().find(|im| im["priority"] == p).unwrap();
        let line = format!(
            "  {p:>3}. image {} ({}): {}",
            im["index"],
            im["file"].as_str().unwrap(),
            im["reason"].as_str().unwrap()
        );
        assert_eq!(*got, line, "{text}");
    }
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(html.contains("data:image/") && !html.contains("src=\"http"));
    // Viterbi beats raw classification on these noisy but persistent units (as in the paper).
    let ca = plan["classification_accuracy"].as_f64().unwrap();
    let va = plan["viterbi_accuracy"].as_f64().unwrap();
    assert!(va >= ca, "Viterbi {va} vs classification {ca}");

    let ev_dir = s.root.join("eval");
    let out = downlink()
        .args(["evaluate-traverses", "--window", "20", "--budget", "4", "--json", "--classifier"])
        .arg(&s.clf)
        .arg("--model")
        .arg(&s.model)
        .arg("--images")
        .arg(&s.images)
        .arg("--manifest")
        .arg(&s.test)
        .arg("--out")
        .arg(&ev_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["windows"], 4); // two sites of 40 images, two windows of 20 each
    for key in ["classification_accuracy", "viterbi_accuracy"] {
        assert!(v[key].as_f64().unwrap() > 0.5, "{key}");
    }
    let methods = v["methods"].as_object().unwrap();
    for m in ["optimal", "periodic", "random", "greedy", "uncertainty"] {
        for f in ["realised_residual_entropy_bits", "label_error", "boundary_distance"] {
            assert!(methods[m].get(f).is_some(), "{m} {f}");
        }
    }
    let opt = methods["optimal"]["expected_residual_entropy_bits"].as_f64().unwrap();
    for m in ["periodic", "random"] {
        assert!(methods[m]["expected_residual_entropy_bits"].as_f64().unwrap() >= opt - 1e-9);
    }
    // The files written: summary.json is what --json printed; windows.csv has one row per
    // window and method, each returning the budget.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ev_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary, v);
    let windows = std::fs::read_to_string(ev_dir.join("windows.csv")).unwrap();
    let mut lines = windows.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4 * 5, "{windows}");
    let col =
        |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("{name}"));
    let (m, sel) = (col("method"), col("selected"));
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
        assert_eq!(r[sel].split(' ').count(), 4, "{r:?}");
    }
    for name in ["optimal", "periodic", "random", "greedy", "uncertainty"] {
        assert_eq!(rows.iter().filter(|r| r[m] == name).count(), 4, "{name}");
    }
}

/// Missing images, unknown classes and a model that does not match the classifier: one line,
/// exit 2, and no plan, JSON or report left behind.
#[test]
fn bad_end_to_end_inputs() {
    let s = setup();
    let write = |name: &str, text: &str| {
        let p = s.root.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let other_model = write(
        "other.toml",
        "states = [\"a\", \"b\"]\nsymbols = [\"a\", \"b\"]\ninitial = [0.5, 0.5]\n\
         transition = [[0.9, 0.1], [0.1, 0.9]]\nemission = [[0.8, 0.2], [0.2, 0.8]]\n",
    );
    let test_text = std::fs::read_to_string(&s.test).unwrap();
    let missing = write("missing.csv", &format!("{test_text}nope.png,noise,1\n"));
    let unknown = write("unknown.csv", &test_text.replacen(",noise,", ",gravel,", 1));
    let cases: Vec<(PathBuf, PathBuf, &str)> = vec![
        (other_model, s.test.clone(), "do not match"),
        (s.model.clone(), missing, "missing.csv:82: field 'file'"),
        (s.model.clone(), unknown, "gravel"),
    ];
    for (model, manifest, needle) in cases {
        let out_dir = s.root.join(format!("bad-{}", needle.len()));
        let out = downlink()
            .args(["run", "--budget", "5", "--classifier"])
            .arg(&s.clf)
            .arg("--model")
            .arg(&model)
            .arg("--images")
            .arg(&s.images)
            .arg("--manifest")
            .arg(&manifest)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{needle}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err:?} should contain {needle:?}");
        for f in ["plan.csv", "plan.json", "report.html"] {
            assert!(!out_dir.join(f).exists(), "{f} left behind for {needle}");
        }
    }
}

/// Runs the binary, asserting success, and returns stdout.
fn ok(cmd: &mut Command) -> Vec<u8> {
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    out.stdout
}

/// One line on stderr and exit code 2; returns the line.
fn fails(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stdout));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    err
}

fn run_cmd(s: &Setup, manifest: &Path, out: &Path) -> Command {
    let mut c = downlink();
    c.args(["run", "--budget", "6", "--json", "--classifier"]).arg(&s.clf);
    c.arg("--model").arg(&s.model).arg("--images").arg(&s.images);
    c.arg("--manifest").arg(manifest).arg("--out").arg(out);
    c
}

/// `plot plan.json` redraws the report byte for byte from the plan alone (thumbnails
/// included), and the traverse figure beside it; a corrupt plan is one error line, and nothing
/// is created.
#[test]
fn report_redraws_from_plan_json() {
    let s = setup();
    let a = s.root.join("A");
    let v: serde_json::Value = serde_json::from_slice(&ok(&mut run_cmd(&s, &s.test, &a))).unwrap();
    assert_eq!(v["selected"].as_array().unwrap().len(), 6);
    let b = s.root.join("B");
    ok(downlink().arg("plot").arg(a.join("plan.json")).arg("--out").arg(&b));
    let (ra, rb) = (
        std::fs::read(a.join("report.html")).unwrap(),
        std::fs::read(b.join("report.html")).unwrap(),
    );
    assert!(ra.len() > 10_000 && ra == rb, "report.html differs after the redraw");
    for f in ["traverse.svg", "traverse.png"] {
        assert!(std::fs::metadata(b.join(f)).unwrap().len() > 1000, "{f}");
    }
    // The plan reads back to the same value in the library too.
    let text = std::fs::read_to_string(a.join("plan.json")).unwrap();
    let plan = downlink::plan::Plan::from_json(&text, "plan.json").unwrap();
    assert_eq!(plan.images.len(), 80);
    assert!(plan.images.iter().all(|im| im.thumbnail.is_some()));
    let corrupt = [
        ("\"posterior\": [", "\"posterior\": [-0.5, "),
        ("\"viterbi\": 0", "\"viterbi\": 99"),
        ("\"states\": [", "\"states\": [], \"x\": ["),
        ("\"images\": [", "\"images\": [], \"y\": ["),
        ("\"expected_residual_entropy_bits\": ", "\"expected_residual_entropy_bits\": -"),
        ("\"base64\": \"", "\"base64\": \"!"),
    ];
    for (i, (from, to)) in corrupt.iter().enumerate() {
        assert!(text.contains(from), "{from}");
        let bad = s.root.join(format!("bad{i}.json"));
        std::fs::write(&bad, text.replacen(from, to, 1)).unwrap();
        let dir = s.root.join(format!("redraw{i}"));
        let err = fails(downlink().arg("plot").arg(&bad).arg("--out").arg(&dir));
        assert!(err.starts_with("downlink: error: ") && err.contains("bad"), "{err}");
        assert!(!dir.exists(), "{to}: output folder created for a corrupt plan");
    }
}

/// A multi-site manifest whose site names hold commas, quotes and non-ASCII letters: windows
/// never cross sites, and windows.csv reads back to the same names.
#[test]
fn windows_csv_keeps_awkward_segment_names() {
    let s = setup();
    let names = ["Gale \"crater\", rim", "Aeolis Mons — ü,ß"];
    let mut rdr = csv::Reader::from_path(&s.test).unwrap();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(rdr.headers().unwrap()).unwrap();
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let site: usize = rec[2].parse().unwrap();
        w.write_record([&rec[0], &rec[1], names[site]]).unwrap();
    }
    let manifest = s.root.join("awkward.csv");
    std::fs::write(&manifest, w.into_inner().unwrap()).unwrap();
    let out = s.root.join("eval");
    let mut cmd = downlink();
    cmd.args(["evaluate-traverses", "--window", "20", "--budget", "3", "--json"]);
    cmd.args(["--methods", "optimal,periodic", "--seed", "5", "--classifier"]).arg(&s.clf);
    cmd.arg("--model").arg(&s.model).arg("--images").arg(&s.images);
    cmd.arg("--manifest").arg(&manifest).arg("--out").arg(&out);
    let v: serde_json::Value = serde_json::from_slice(&ok(&mut cmd)).unwrap();
    assert_eq!(v["windows"], 4);
    let mut rdr = csv::Reader::from_path(out.join("windows.csv")).unwrap();
    let rows: Vec<csv::StringRecord> = rdr.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 8); // 4 windows x 2 methods
    for r in &rows {
        let window: usize = r[0].parse().unwrap();
        let first: usize = r[2].parse().unwrap();
        assert_eq!(&r[1], names[window / 2], "window {window}");
        assert_eq!(first, window * 20);
        let selected: Vec<usize> = r[4].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(selected.len(), 3);
        assert!(selected.iter().all(|&t| (first..first + 20).contains(&t)));
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["seed"], 5);
    assert_eq!(summary["methods"].as_object().unwrap().len(), 2);
}
