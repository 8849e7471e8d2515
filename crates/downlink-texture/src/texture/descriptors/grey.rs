//! Grey-level statistics of a foreground: its mean brightness, its contrast and the shape of its
//! grey-level distribution.
//!
//! For the `N` grey levels `g_i` of the foreground (as loaded, in `[0, 1]`), with mean
//! `mu = (1/N) sum_i g_i` and standard deviation `sigma = sqrt((1/N) sum_i (g_i - mu)^2)`,
//! the standardised levels are `z_i = (g_i - mu) / sigma` (`0` when `sigma` is below
//! [`FLAT_SIGMA`] times `1 + |mu|`, a flat image up to rounding). The descriptor
//! is the histogram of the `z_i` in `bins` equal bins over `[-Z, Z)` with `Z` =
//! [`GREY_Z_RANGE`] (levels beyond it counted in the end bins), each the fraction of pixels,
//! followed by `mu` and `sigma` (`0` for a flat image): `bins + 2` numbers (18 with the default 16 bins).
//!
//! The histogram of standardised levels is invariant to brightness and contrast (it carries the
//! skew and the tails: dark shadows between rocks, bright sand ripples); `mu` and `sigma` carry
//! them. First-order statistics of this kind are the oldest texture features (e.g. Haralick,
//! Shanmugam and Dinstein, "Textural features for image classification", IEEE SMC 3(6), 1973,
//! compare them with their co-occurrence statistics).
//!
//! # Complexity
//! `O(N)`: two passes over the pixels.

use super::super::GreyImage;

/// The half-width `Z` of the histogram's range `[-Z, Z)`, in standard deviations.
pub const GREY_Z_RANGE: f64 = 3.0;

/// Below this relative spread an image counts as flat (its `z_i` are all `0`): the rounding of
/// the mean of `N` equal values is of order `N * 1e-16`.
pub const FLAT_SIGMA: f64 = 1e-9;

/// The default number of histogram bins.
pub const DEFAULT_GREY_BINS: usize = 16;

/// The largest number of histogram bins.
pub const MAX_GREY_BINS: usize = 4096;

/// The grey-level statistics of `img`: `bins` histogram fractions, then `mu`, then `sigma` (see
/// the [module docs](self)). `bins` is at least 1 (0 is taken as 1).
///
/// ```
/// use downlink_texture::texture::descriptors::grey::statistics;
/// use downlink_texture::texture::GreyImage;
/// // Half the pixels at 0.25, half at 0.75: mu 0.5, sigma 0.25, z = -1 and +1.
/// let img = GreyImage::new(4, 1, vec![0.25, 0.75, 0.25, 0.75]).unwrap();
/// let s = statistics(&img, 6); // bins of width 1 over [-3, 3)
/// assert_eq!(s, vec![0.0, 0.0, 0.5, 0.0, 0.5, 0.0, 0.5, 0.25]);
/// ```
pub fn statistics(img: &GreyImage, bins: usize) -> Vec<f64> {
    let bins = bins.max(1);
    let g = img.data();
    let n = g.len().max(1) as f64;
    let mu = g.iter().sum::<f64>() / n;
    let sigma = (g.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / n).sqrt();
    let flat = sigma <= FLAT_SIGMA * (1.0 + mu.abs());
    let mut h = vec![0.0; bins + 2];
    let width = 2.0 * GREY_Z_RANGE / bins as f64;
    for &v in g {
        let z = if flat { 0.0 } else { (v - mu) / sigma };
        let b = ((z + GREY_Z_RANGE) / width).floor();
        let b = if b < 0.0 { 0 } else { (b as usize).min(bins - 1) };
        h[b] += 1.0;
    }
    h[..bins].iter_mut().for_each(|v| *v /= n);
    h[bins] = mu;
    h[bins + 1] = if flat { 0.0 } else { sigma };
    h
}

#[cfg(test)]
// The values compared are exact: fractions of small counts, and a flat image's zeros.
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;

    #[test]
    fn flat_image_is_all_in_the_middle_bin() {
        let img = GreyImage::new(3, 3, vec![0.4; 9]).unwrap();
        let s = statistics(&img, 16);
        assert_eq!(s[8], 1.0);
        assert_eq!(s.iter().take(16).sum::<f64>(), 1.0);
        assert!((s[16] - 0.4).abs() < 1e-15);
        assert_eq!(s[17], 0.0);
    }

    #[test]
    fn tails_go_to_the_end_bins_and_the_histogram_ignores_contrast() {
        let mut v = vec![0.5; 99];
        v.push(1.0); // z ~ 9.9: beyond the range, counted in the last bin
        let a = statistics(&GreyImage::new(100, 1, v.clone()).unwrap(), 16);
        assert_eq!(a[15], 0.01);
        let half: Vec<f64> = v.iter().map(|x| 0.2 + 0.5 * x).collect();
        let b = statistics(&GreyImage::new(100, 1, half).unwrap(), 16);
        assert_eq!(a[..16], b[..16]);
        assert!((b[17] - 0.5 * a[17]).abs() < 1e-12);
    }
}
