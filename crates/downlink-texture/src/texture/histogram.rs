//! Texton histograms: the image descriptor of the seed paper and of Varma and Zisserman.
//!
//! Every pixel's response vector is assigned to its nearest texton (a *texton map*); the
//! normalised count of each texton is the histogram `h_j = #{pixels with texton j} / #pixels`.
//!
//! # Complexity
//! `O(N k D)` for `N` pixels, `k` textons of dimension `D`.

use super::textons::Textons;

/// The nearest texton of every pixel (`data` holds `dim` values per pixel, pixel-major).
pub fn texton_map(data: &[f64], textons: &Textons) -> Vec<u16> {
    data.chunks_exact(textons.dim()).map(|x| textons.nearest(x).0 as u16).collect()
}

/// Normalised texton histogram (sums to 1; all zeros for an empty image).
///
/// ```
/// use downlink_texture::texture::histogram::histogram;
/// use downlink_texture::texture::textons::Textons;
/// let t = Textons::new(1, vec![0.0, 1.0], 0, 0.0).unwrap();
/// // Three pixels near 0, one near 1.
/// assert_eq!(histogram(&[0.1, -0.2, 0.3, 0.9], &t), vec![0.75, 0.25]);
/// ```
pub fn histogram(data: &[f64], textons: &Textons) -> Vec<f64> {
    let mut h = vec![0.0; textons.k()];
    let mut n = 0usize;
    for x in data.chunks_exact(textons.dim()) {
        h[textons.nearest(x).0] += 1.0;
        n += 1;
    }
    if n > 0 {
        h.iter_mut().for_each(|v| *v /= n as f64);
    }
    h
}
