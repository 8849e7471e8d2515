//! `downlink texture ...` on generated images, as a user would run it.

use assert_cmd::Command;
use rand::{Rng, SeedableRng};
use std::path::Path;

fn downlink() -> Command {
    Command::cargo_bin("downlink").unwrap()
}

/// Class folders of generated 40x32 PNGs: stripes (random orientation), fine noise, coarse
/// checkerboard; `n` each.
fn make_images(dir: &Path, n: usize, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for (c, name) in ["stripes", "noise", "checks"].iter().enumerate() {
        std::fs::create_dir_all(dir.join(name)).unwrap();
        for i in 0..n {
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let period = rng.gen_range(5.0..8.0);
            let sq = rng.gen_range(9..13u32);
            let img = image::GrayImage::from_fn(40, 32, |x, y| {
                let (xf, yf) = (x as f64, y as f64);
                let v = match c {
                    0 => ((xf * angle.cos() + yf * angle.sin()) * std::f64::consts::TAU / period)
                        .sin(),
                    1 => rng.gen_range(-1.0..1.0),
                    _ => {
                        if (x / sq + y / sq) % 2 == 0 {
                            1.0
                        } else {
                            -1.0
                        }
                    }
                };
                image::Luma([
                    (128.0 + 90.0 * (v + rng.gen_range(-0.3..0.3))).clamp(0.0, 255.0) as u8
                ])
            });
            img.save(dir.join(name).join(format!("{i:02}.png"))).unwrap();
        }
    }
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
        .args(["--c-grid", "1,16", "--gamma-grid", "1,8", "--json", "--images"])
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
    assert_eq!(header, "file,predicted,p_checks,p_noise,p_stripes,label");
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
            .args(["texture", "train", "--crop", "full", "--folds", "3", "--images"])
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
