//! Helpers shared by the texture crate's integration tests.

// Each test binary includes this module and uses some of its helpers.
#![allow(dead_code)]

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// Writes `n` grey 48x40 PNG images of class `class` (0: stripes at a random orientation, 1:
/// fine noise, 2: a coarse checkerboard), with random phase, scale and added noise, named
/// `{prefix}c{class}_{i}.png`.
pub fn synth(
    dir: &Path,
    prefix: &str,
    class: usize,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let period = rng.gen_range(5.0..8.0);
            let phase = rng.gen_range(0.0..6.3);
            let angle: f64 = rng.gen_range(0.0..std::f64::consts::PI);
            let square = rng.gen_range(10..14);
            let img = image::GrayImage::from_fn(48, 40, |x, y| {
                let (xf, yf) = (x as f64, y as f64);
                let v = match class {
                    0 => ((xf * angle.cos() + yf * angle.sin()) * std::f64::consts::TAU / period
                        + phase)
                        .sin(),
                    1 => rng.gen_range(-1.0..1.0),
                    _ => {
                        if ((x + square / 2) / square + y / square) % 2 == 0 {
                            1.0
                        } else {
                            -1.0
                        }
                    }
                };
                let noisy = v + rng.gen_range(-0.3..0.3);
                image::Luma([(128.0 + 90.0 * noisy).clamp(0.0, 255.0) as u8])
            });
            let p = dir.join(format!("{prefix}c{class}_{i}.png"));
            img.save(&p).unwrap();
            p
        })
        .collect()
}
