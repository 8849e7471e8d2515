//! Writes the inputs and outputs of the LBP and GLCM descriptors as raw files, for comparison with
//! another implementation (`bench/descriptors_skimage.py` compares them with scikit-image).
//!
//! ```text
//! cargo run --release -p downlink-texture --example descriptor_dump -- --out DIR IMAGE...
//! cargo run --release -p downlink-texture --example descriptor_dump -- --out DIR --synthetic N [--seed S]
//! ```
//!
//! For each image (the bottom half of each file, `Crop::default()`, or `N` random images drawn
//! from `ChaCha8Rng` seeded with `S`, 1 by default), with `NAME` the file stem or
//! `synthetic_KKK`, all numbers little-endian and row-major:
//!
//! * `NAME.json`: `width`, `height`, the source, the LBP scales and their files, the GLCM levels
//!   and distances;
//! * `NAME.grey.f64le`: the grey levels the descriptors see;
//! * `NAME.lbp.P_R.u8`: `lbp::codes` at `(P, R)` = (8, 1), (16, 2), (24, 3), (4, 1), (12, 1.5);
//! * `NAME.quant.u8`: `glcm::quantise` at the default levels;
//! * `NAME.glcm.u32le`: `glcm::cooccurrence` for each default distance, then each angle,
//!   `levels x levels` each;
//! * `NAME.props.f64le`: `glcm::properties` with the default parameters.
//!
//! The synthetic images cycle through five kinds, at random sizes from 1x1 to 64x48: uniform
//! noise, 2 to 4 grey levels (ties everywhere), multiples of 1/255 over a narrow range (as
//! decoded 8-bit images), flat, and blocks with exact 0 and 1.
use downlink_texture::texture::descriptors::glcm::{self, GlcmParams, GLCM_ANGLES};
use downlink_texture::texture::descriptors::lbp::{self, LbpScale};
use downlink_texture::texture::{Crop, GreyImage};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const SCALES: [(usize, f64); 5] = [(8, 1.0), (16, 2.0), (24, 3.0), (4, 1.0), (12, 1.5)];

const USAGE: &str = "usage: descriptor_dump --out DIR (IMAGE... | --synthetic N [--seed S])";

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("descriptor_dump: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let (mut out, mut synthetic, mut seed, mut paths) = (None, None, 1u64, Vec::new());
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or(format!("{name} needs a value; {USAGE}"));
        match a.as_str() {
            "--out" => out = Some(PathBuf::from(value("--out")?)),
            "--synthetic" => {
                synthetic = Some(value("--synthetic")?.parse::<usize>().map_err(|e| e.to_string())?)
            }
            "--seed" => seed = value("--seed")?.parse().map_err(|e| format!("--seed: {e}"))?,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            _ if a.starts_with("--") => return Err(format!("unknown option {a}; {USAGE}")),
            _ => paths.push(PathBuf::from(a)),
        }
    }
    let out = out.ok_or(format!("--out is required; {USAGE}"))?;
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    if let Some(n) = synthetic {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for k in 0..n {
            let img = synthetic_image(&mut rng, k);
            dump(&out, &format!("synthetic_{k:03}"), &format!("synthetic {k} seed {seed}"), &img)?;
        }
    }
    for path in &paths {
        let img = GreyImage::load(path)
            .and_then(|img| img.crop(Crop::default()))
            .map_err(|e| e.to_string())?;
        let name = path.file_stem().map_or("image".into(), |s| s.to_string_lossy().into_owned());
        dump(&out, &name, &path.display().to_string(), &img)?;
    }
    Ok(())
}

/// One random image of kind `k % 5` (see the module docs).
fn synthetic_image(rng: &mut impl Rng, k: usize) -> GreyImage {
    let (w, h) = if k < 5 {
        ([1, 1, 9, 2, 1][k], [1, 7, 1, 2, 3][k])
    } else {
        (rng.gen_range(1..=64), rng.gen_range(1..=48))
    };
    let n = w * h;
    let data: Vec<f64> = match k % 5 {
        0 => (0..n).map(|_| rng.gen::<f64>()).collect(),
        1 => {
            let levels = rng.gen_range(2..=4u32);
            (0..n).map(|_| f64::from(rng.gen_range(0..levels)) / f64::from(levels - 1)).collect()
        }
        2 => {
            let base = rng.gen_range(0..240u32);
            (0..n).map(|_| f64::from(base + rng.gen_range(0..16u32)) / 255.0).collect()
        }
        3 => vec![f64::from(rng.gen_range(0..=255u32)) / 255.0; n],
        _ => {
            let block = rng.gen_range(1..=4);
            let values: Vec<f64> = (0..n).map(|_| [0.0, 0.5, 1.0][rng.gen_range(0..3)]).collect();
            (0..n).map(|i| values[(i / w / block) * w + (i % w) / block * block]).collect()
        }
    };
    GreyImage::new(w, h, data).expect("synthetic images are non-empty and finite")
}

fn write(dir: &Path, file: &str, bytes: &[u8]) -> Result<(), String> {
    let path = dir.join(file);
    std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

fn dump(dir: &Path, name: &str, source: &str, img: &GreyImage) -> Result<(), String> {
    let (w, h) = (img.width(), img.height());
    let grey: Vec<u8> = img.data().iter().flat_map(|v| v.to_le_bytes()).collect();
    write(dir, &format!("{name}.grey.f64le"), &grey)?;
    let mut lbp_files = Vec::new();
    for (points, radius) in SCALES {
        let file = format!("{name}.lbp.{points}_{radius}.u8");
        write(dir, &file, &lbp::codes(img, LbpScale { points, radius }))?;
        lbp_files.push(serde_json::json!({ "points": points, "radius": radius, "file": file }));
    }
    let params = GlcmParams::default();
    let q = glcm::quantise(img, params.levels);
    write(dir, &format!("{name}.quant.u8"), &q)?;
    let mut counts = Vec::new();
    for &d in &params.distances {
        for a in 0..GLCM_ANGLES.len() {
            counts.extend(glcm::cooccurrence(&q, w, h, params.levels, d, a));
        }
    }
    let counts: Vec<u8> = counts.iter().flat_map(|v| v.to_le_bytes()).collect();
    write(dir, &format!("{name}.glcm.u32le"), &counts)?;
    let props: Vec<u8> =
        glcm::properties(img, &params).iter().flat_map(|v| v.to_le_bytes()).collect();
    write(dir, &format!("{name}.props.f64le"), &props)?;
    let meta = serde_json::json!({
        "width": w,
        "height": h,
        "source": source,
        "lbp": lbp_files,
        "glcm": params,
    });
    write(dir, &format!("{name}.json"), meta.to_string().as_bytes())
}
