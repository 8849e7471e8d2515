//! Hostile cases against the real binary: decompression bombs, unbounded sizes,
//! huge and malformed values, full disks and closed pipes, killed multi-file writes. Every
//! refusal is exit code 2 with one line on stderr starting `downlink: error:`.

use assert_cmd::Command;
use std::path::Path;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// Runs `args` in `dir`, expects exit code 2 and one error line; returns it.
fn refused(dir: &Path, args: &[&str]) -> String {
    let out = downlink().current_dir(dir).args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{args:?}: not one line: {stderr}");
    assert!(lines[0].starts_with("downlink: error: "), "{args:?}: {stderr}");
    assert!(lines[0].chars().count() < 600, "{args:?}: {} characters", lines[0].len());
    lines[0].to_owned()
}

fn demo_traverse(dir: &Path) {
    downlink().current_dir(dir).args(["demo", "--write-traverse", "t.csv"]).assert().success();
}

const SYM: [&str; 6] = ["--states", "2", "--stay", "0.9", "--accuracy", "0.9"];

/// A baseline JPEG whose frame header (SOF0) claims `w x h` pixels, with the 16x16 image's
/// body: decoding it as claimed would allocate `w * h` bytes first. (JPEG headers carry no
/// checksum, so the size is patched in place.)
fn jpeg_claiming(w: u16, h: u16) -> Vec<u8> {
    let img = image::GrayImage::from_pixel(16, 16, image::Luma([90]));
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageLuma8(img).write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
    let mut b = out.into_inner();
    let sof = b.windows(2).position(|m| m == [0xFF, 0xC0]).expect("a baseline JPEG");
    // Marker, length (2), precision (1), then height and width, big-endian.
    b[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
    b[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
    b
}

#[test]
fn a_decompression_bomb_is_refused_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    std::fs::write(images.join("bomb.jpg"), jpeg_claiming(20_000, 20_000)).unwrap();
    let e = refused(dir.path(), &["run", "--images", "images", "--budget", "1", "--out", "o"]);
    assert!(e.contains("bomb.jpg") && e.contains("20000x20000"), "{e}");
    assert!(!dir.path().join("o").exists());
}

#[test]
fn skip_bad_images_goes_on_and_lists_them() {
    let dir = tempfile::tempdir().unwrap();
    let images = dir.path().join("images");
    std::fs::create_dir(&images).unwrap();
    let grey =
        image::GrayImage::from_fn(128, 128, |x, y| image::Luma([((x * 7) ^ (y * 13)) as u8]));
    for name in ["a.png", "c.png", "d.png"] {
        grey.save(images.join(name)).unwrap();
    }
    std::fs::write(images.join("b.png"), b"not a png").unwrap();
    std::fs::write(images.join("e.jpg"), jpeg_claiming(9000, 9000)).unwrap();
    let args = ["run", "--images", "images", "--budget", "1", "--out", "o"];
    let e = refused(dir.path(), &args);
    assert!(e.contains("b.png"), "{e}");
    let out = downlink()
        .current_dir(dir.path())
        .args(args)
        .arg("--skip-bad-images")
        .arg("--json")
        // Three synthetic images are novel: no model-fit warning here.
        .args(["--when-misfit", "ignore"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("downlink: warning: skipped 2"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["images"], 3);
    assert_eq!(summary["skipped_images"], serde_json::json!(["b.png", "e.jpg"]));
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/plan.json")).unwrap())
            .unwrap();
    let skipped = plan["skipped_images"].as_array().unwrap();
    assert_eq!(skipped.len(), 2);
    assert_eq!(skipped[1]["file"], "e.jpg");
    assert!(skipped[1]["error"].as_str().unwrap().contains("9000x9000"));
    let report = std::fs::read_to_string(dir.path().join("o/report.html")).unwrap();
    assert!(report.contains("skipped images") && report.contains("b.png"));
}

#[test]
fn sizes_beyond_the_documented_bounds_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    demo_traverse(dir.path());
    let select_1024 = ["--states", "1024", "--stay", "0.9", "--accuracy", "0.9"];
    let cases: [&[&str]; 14] = [
        &[&["select", "--budget", "3"][..], &select_1024[..], &["t.csv"][..]].concat(),
        &[&["evaluate", "--subset", "1,2"][..], &select_1024[..], &["t.csv"][..]].concat(),
        &["simulate", "--length", "100000"],
        &["simulate", "--states", "100000"],
        &["simulate", "--states", "18446744073709551615"],
        &["simulate", "--states", "1024"],
        &["demo", "--length", "100000"],
        &["sweep", "--length", "100000", "--switch", "0.1", "--error", "0.1", "--out", "s"],
        &["sweep", "--trials", "18446744073709551615", "--out", "s"],
        &["sweep", "--switch", "0:1:0.0001", "--error", "0:1:0.0001", "--out", "s"],
        &["fit", "--baum-welch", "--states", "1000", "--out", "m.toml", "t.csv"],
        &[
            "fit",
            "--baum-welch",
            "--states",
            "2",
            "--restarts",
            "99999999",
            "--out",
            "m.toml",
            "t.csv",
        ],
        &["fit", "--baum-welch", "--max-states", "64", "--out", "m.toml", "t.csv"],
        &["posterior", "--states", "5000", "--stay", "0.9", "--accuracy", "0.9", "t.csv"],
    ];
    for args in cases {
        refused(dir.path(), args);
    }
    assert!(!dir.path().join("s").exists());
    assert!(!dir.path().join("m.toml").exists());
}

#[test]
fn values_and_quotes_are_reported_on_one_short_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    // A 10 MB bad value is cut to about 80 characters.
    std::fs::write(p.join("big.csv"), format!("obs\n{}\n", "x".repeat(10_000_000))).unwrap();
    let e = refused(p, &[&["posterior"], &SYM[..], &["big.csv"]].concat());
    assert!(e.len() < 300 && e.contains("10000000 characters"), "{e}");
    // An unterminated quote says so.
    std::fs::write(p.join("q.csv"), "obs\n\"0\n1\n").unwrap();
    let e = refused(p, &[&["posterior"], &SYM[..], &["q.csv"]].concat());
    assert!(e.contains("unterminated quote"), "{e}");
    // A negative number is a number, refused by its range.
    let e = refused(p, &["sweep", "--switch", "-0.1", "--out", "s"]);
    assert!(e.contains("-0.1") && e.contains("probability"), "{e}");
    let e = refused(p, &["demo", "--stay", "-0.5"]);
    assert!(e.contains("-0.5"), "{e}");
    // A huge value given to an option is cut too.
    let method = "x".repeat(5000);
    let e = refused(p, &["demo", "--budget", &method]);
    assert!(e.contains("characters)") && e.len() < 400, "{e}");
}

#[test]
fn a_wide_header_is_read_in_linear_time() {
    let dir = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..200_000).map(|i| format!("c{i}")).collect();
    let values = vec!["x"; 200_000].join(",");
    let text = format!("obs,{}\n0,{values}\n1,{values}\n", names.join(","));
    std::fs::write(dir.path().join("wide.csv"), text).unwrap();
    // Not timed: a quadratic check took 40 s here; the linear one finishes with the rest.
    downlink()
        .current_dir(dir.path())
        .args([&["posterior"], &SYM[..], &["wide.csv"]].concat())
        .assert()
        .success();
    let dup = format!("obs,{},c7\n0,{values},x\n", names.join(","));
    std::fs::write(dir.path().join("dup.csv"), dup).unwrap();
    let e = refused(dir.path(), &[&["posterior"], &SYM[..], &["dup.csv"]].concat());
    assert!(e.contains("duplicate column") && e.contains("c7"), "{e}");
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_one_error_line() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let bin = assert_cmd::cargo::cargo_bin("downlink");
    let out = std::process::Command::new(bin).arg("demo").stdout(full).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.starts_with("downlink: error: stdout"), "{stderr}");
}

/// A killed run, at every step of writing its set, leaves the folder with the complete old set
/// or the complete new one; the next run removes what the killed one left.
#[cfg(target_os = "linux")]
#[test]
fn a_killed_sweep_or_simulate_leaves_one_complete_set() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path();
    let sweep = |seed: &str| {
        let mut c = downlink();
        c.current_dir(p).args([
            "sweep",
            "--switch",
            "0.1,0.2",
            "--error",
            "0.1",
            "--trials",
            "3",
            "--seed",
            seed,
            "--methods",
            "optimal,periodic",
            "--out",
            "s",
        ]);
        c
    };
    sweep("1").assert().success();
    let old = std::fs::read(p.join("s/sweep.csv")).unwrap();
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        v.sort();
        v
    };
    let files = names(&p.join("s"));
    let old_png = std::fs::read(p.join("s").join(&files[0])).unwrap();
    let mut new = None;
    for step in 1..=files.len() + 3 {
        let out = sweep("2").env("DOWNLINK_FAULT", format!("{step}:abort")).output().unwrap();
        assert_eq!(names(&p.join("s")), files, "step {step}");
        let csv = std::fs::read(p.join("s/sweep.csv")).unwrap();
        let png = std::fs::read(p.join("s").join(&files[0])).unwrap();
        if out.status.success() {
            new.get_or_insert(csv.clone());
        }
        // Either both from the old run or both from the new one.
        assert_eq!(csv == old, png == old_png, "step {step}: mixed set");
        let left: Vec<String> = names(p).into_iter().filter(|n| n.starts_with('.')).collect();
        assert!(left.len() <= 1, "step {step}: {left:?}");
    }
    let new = new.expect("the last steps ran through");
    assert_ne!(new, old);
    sweep("2").assert().success();
    assert!(names(p).iter().all(|n| !n.starts_with('.')), "{:?}", names(p));
    // simulate: the same for its four files, with a failed write (an error, no kill).
    downlink().current_dir(p).args(["simulate", "--seed", "1", "--out", "sim"]).assert().success();
    let before = std::fs::read(p.join("sim/selection.json")).unwrap();
    for step in 1..=4 {
        let out = downlink()
            .current_dir(p)
            .args(["simulate", "--seed", "2", "--out", "sim"])
            .env("DOWNLINK_FAULT", format!("{step}:error"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "step {step}");
        assert_eq!(String::from_utf8_lossy(&out.stderr).lines().count(), 1);
        assert_eq!(std::fs::read(p.join("sim/selection.json")).unwrap(), before, "step {step}");
    }
}

#[test]
fn the_empty_subset_is_a_subset() {
    let dir = tempfile::tempdir().unwrap();
    demo_traverse(dir.path());
    let out = downlink()
        .current_dir(dir.path())
        .args(["evaluate", "--subset", "", "--json", "t.csv"])
        .args(SYM)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["subset"], serde_json::json!([]));
    assert_eq!(v["expected_residual_entropy_bits"], v["prior_residual_entropy_bits"]);
}

#[test]
fn an_existing_file_is_no_output_folder() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    std::fs::create_dir(dir.path().join("images")).unwrap();
    let e =
        refused(dir.path(), &["run", "--images", "images", "--budget", "1", "--out", "notes.txt"]);
    assert!(e.contains("notes.txt") && e.contains("not a folder"), "{e}");
    assert_eq!(std::fs::read_to_string(dir.path().join("notes.txt")).unwrap(), "mine");
    let left: Vec<_> =
        std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 2, "{left:?}"); // notes.txt and images, no staging folder
    let e = refused(dir.path(), &["simulate", "--seed", "1", "--out", "notes.txt"]);
    assert!(e.contains("not a folder"), "{e}");
}

#[cfg(unix)]
#[test]
fn a_fifo_is_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("ff");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo (coreutils) could not make a FIFO");
    let e = refused(dir.path(), &["simulate", "--seed", "1", "--out", "ff"]);
    assert!(e.contains("ff") && e.contains("not a folder"), "{e}");
    demo_traverse(dir.path());
    let e = refused(
        dir.path(),
        &["fit", "--supervised", "t.csv", "--label-column", "truth", "--out", "ff"],
    );
    assert!(e.contains("ff"), "{e}");
}

#[test]
fn an_output_equal_to_an_input_is_refused_by_fit() {
    let dir = tempfile::tempdir().unwrap();
    demo_traverse(dir.path());
    let before = std::fs::read(dir.path().join("t.csv")).unwrap();
    let e = refused(
        dir.path(),
        &["fit", "--supervised", "t.csv", "--label-column", "truth", "--out", "./t.csv"],
    );
    assert!(e.contains("is an input"), "{e}");
    assert_eq!(std::fs::read(dir.path().join("t.csv")).unwrap(), before);
}

#[test]
fn argument_errors_are_short_and_name_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let e = refused(dir.path(), &[]);
    assert!(e.contains("a command is needed") && e.contains("label-from-map"), "{e}");
    assert!(e.chars().count() < 300, "{} characters", e.chars().count());
    let e = refused(dir.path(), &["texture"]);
    assert!(e.contains("train, classify"), "{e}");
    let e = refused(dir.path(), &["run", "--images", "x"]);
    assert_eq!(
        e,
        "downlink: error: missing required arguments: --out <DIR>, --budget <K> (see --help)"
    );
}

/// Binary data as a text input (`/dev/zero` as a traverse, a model, a classifier, a plan) is
/// refused at its first NUL byte, not read to the memory's end.
#[cfg(unix)]
#[test]
fn dev_zero_as_a_text_input_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    demo_traverse(dir.path());
    for args in [
        vec!["select", "--budget", "2", "/dev/zero"],
        vec!["select", "--model", "/dev/zero", "--budget", "2", "t.csv"],
    ] {
        let mut args = args;
        if args[1] == "--budget" {
            args.splice(1..1, SYM);
        }
        let e = refused(dir.path(), &args);
        assert!(e.contains("/dev/zero") && e.contains("NUL byte at byte 0"), "{e}");
    }
    let e = refused(dir.path(), &["plot", "/dev/zero"]);
    assert!(e.contains("/dev/zero"), "{e}");
}

/// A memory limit above what the machine has does not let the exact route abort halfway:
/// its table (about 3.6 TiB for 10^6 images) is asked of the allocator first and refused.
#[test]
fn an_exact_table_larger_than_the_machine_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..1_000_000).map(|t| if t % 7 < 4 { "0\n" } else { "1\n" }).collect();
    std::fs::write(dir.path().join("t.csv"), format!("obs\n{rows}")).unwrap();
    let mut args = vec!["select", "--budget", "10", "--route", "exact"];
    args.extend(["--max-memory", "100TiB", "t.csv"]);
    args.extend(SYM);
    let e = refused(dir.path(), &args);
    assert!(e.contains("could not be allocated") && e.contains("TiB"), "{e}");
}

/// Work the library refuses names the traverse and the figures (one set of limits for the
/// command line and Python).
#[test]
fn selection_work_above_the_limit_names_its_estimate() {
    let dir = tempfile::tempdir().unwrap();
    let rows: String = (0..5000).map(|t| format!("{}\n", t % 3)).collect();
    std::fs::write(dir.path().join("t.csv"), format!("obs\n{rows}")).unwrap();
    let e = refused(
        dir.path(),
        &[
            "select",
            "--budget",
            "5",
            "--states",
            "100",
            "--stay",
            "0.9",
            "--accuracy",
            "0.9",
            "t.csv",
        ],
    );
    assert!(e.contains("t.csv: selecting from 5000 images on 100 states"), "{e}");
    assert!(e.contains("multiply-adds"), "{e}");
}

/// Sweeps whose figures of merit are undefined in every cell (no boundary at switch 0; no gaps
/// with nothing returned) write the figures that have data instead of failing on the others.
#[test]
fn sweeps_without_boundaries_or_returns_still_draw() {
    let dir = tempfile::tempdir().unwrap();
    for (out, extra) in [("a", ["--switch", "0"]), ("b", ["--budget", "0"])] {
        let mut args = vec!["sweep", "--trials", "3", "--error", "0.1", "--out", out];
        if extra[0] != "--switch" {
            args.extend(["--switch", "0.1"]);
        }
        args.extend(extra);
        let o = downlink().current_dir(dir.path()).args(&args).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(dir.path().join(out).join("sweep.csv").is_file());
        let svgs = std::fs::read_dir(dir.path().join(out))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "svg"))
            .count();
        assert!(svgs > 0, "{args:?}: no figure");
    }
}
