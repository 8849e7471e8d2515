//! Helpers shared by the CLI's integration tests.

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
