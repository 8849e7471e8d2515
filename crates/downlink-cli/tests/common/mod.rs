//! Helpers shared by the CLI's integration tests.

// Each test binary includes this module and uses some of its helpers.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use std::path::Path;

/// Writes `n` small grey images `img_000.png, ...` into `dir` (created): the first half
/// smooth, the second speckled, so that a texture classifier tells the halves apart.
pub fn image_folder(dir: &Path, n: usize) {
    std::fs::create_dir_all(dir).unwrap();
    for i in 0..n {
        let img = image::GrayImage::from_fn(64, 64, |x, y| {
            let v = if i < n / 2 {
                90 + (x + y) % 4
            } else {
                ((x * 7919 + y * 104729 + i as u32 * 31) % 200) + 20
            };
            image::Luma([v as u8])
        });
        img.save(dir.join(format!("img_{i:03}.png"))).unwrap();
    }
}

/// Class folders of generated 40x32 PNGs, `n` each: `stripes` (random orientation and period),
/// `noise` (fine uniform noise) and `checks` (a coarse checkerboard), all with added noise:
/// three classes that every descriptor family tells apart.
pub fn make_images(dir: &Path, n: usize, seed: u64) {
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
