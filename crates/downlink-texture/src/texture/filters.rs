//! The Root Filter Set (RFS): the 38 filters from which the MR8 responses are taken.
//!
//! Built exactly as the Oxford VGG `makeRFSfilters.m` builds them (support `49`, half-width
//! `h = 24`). On the grid `x = -24..24` (left to right) and `y = 24..-24` (top to bottom, i.e.
//! MATLAB's `meshgrid(-24:24, 24:-1:-24)`), for orientation `theta_k = k pi / 6`, `k = 0..6`, the
//! sampling points are rotated,
//!
//! ```text
//! [u]   [cos theta  -sin theta] [x]
//! [v] = [sin theta   cos theta] [y],
//! ```
//!
//! and an anisotropic Gaussian derivative is evaluated there:
//!
//! ```text
//! f(x, y) = G_0(u; sigma_x) G_n(v; sigma_y),      (sigma_x, sigma_y) = (3, 1), (6, 2), (12, 4),
//! G_0(t; s) = exp(-t^2 / 2s^2) / sqrt(2 pi s^2),
//! G_1(t; s) = -G_0(t; s) t / s^2,                 (edge filters: first derivative across v)
//! G_2(t; s) = G_0(t; s) (t^2 - s^2) / s^4,        (bar filters: second derivative across v)
//! ```
//!
//! plus two isotropic filters, MATLAB's `fspecial('gaussian', 49, 10)` and
//! `fspecial('log', 49, 10)`. Every filter is then normalised: its mean is subtracted and it is
//! divided by the sum of its absolute values, so each has zero mean and unit L1 norm.
//!
//! **Order** (as in the reference file): `0..18` edge filters, scale-major then orientation
//! (`index = 6 * scale + k`), `18..36` bar filters in the same order, `36` the Gaussian, `37` the
//! Laplacian of Gaussian. **Storage**: row-major, row 0 is `y = +24` (the top), column 0 is
//! `x = -24`, so a filter displays upright like an image.
//!
//! # References
//! * M. Varma and A. Zisserman, "A statistical approach to texture classification from single
//!   images", IJCV 62(1-2), 2005, section 2.1 (the RFS and MR8 filter banks).
//! * Oxford VGG, `makeRFSfilters.m` (the construction replicated here), from the texture
//!   classification pages of the Visual Geometry Group.
//! * J.-M. Geusebroek, A. W. M. Smeulders and J. van de Weijer, "Fast anisotropic Gauss
//!   filtering", IEEE Trans. Image Processing 12(8), 2003 (oriented anisotropic Gaussian
//!   derivative filters).

use super::TextureError;

/// Support (side length) of the RFS filters.
pub const RFS_SUPPORT: usize = 49;
/// Number of filters in the RFS bank.
pub const RFS_FILTERS: usize = 38;
/// Number of orientations of the edge and bar filters.
pub const RFS_ORIENTATIONS: usize = 6;
/// The `(sigma_x, sigma_y)` of the three scales of the edge and bar filters.
pub const RFS_SCALES: [(f64, f64); 3] = [(3.0, 1.0), (6.0, 2.0), (12.0, 4.0)];
/// Standard deviation of the isotropic Gaussian and LoG filters (36 and 37).
pub const RFS_ISOTROPIC_SIGMA: f64 = 10.0;

/// What a filter of the RFS bank measures; see [`FilterBank::kind`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterKind {
    /// First derivative of an anisotropic Gaussian (filters 0-17).
    Edge {
        /// Scale index 0..3, i.e. `(sigma_x, sigma_y) = RFS_SCALES[scale]`.
        scale: usize,
        /// Orientation index 0..6, angle `orientation * pi / 6`.
        orientation: usize,
    },
    /// Second derivative of an anisotropic Gaussian (filters 18-35).
    Bar {
        /// Scale index 0..3.
        scale: usize,
        /// Orientation index 0..6.
        orientation: usize,
    },
    /// The isotropic Gaussian (filter 36).
    Gaussian,
    /// The isotropic Laplacian of Gaussian (filter 37).
    LaplacianOfGaussian,
}

/// A bank of 38 square filters of odd support in the RFS order, each stored row-major with row 0
/// at the top (`y = +h`) and column 0 at the left (`x = -h`), `h = (support - 1) / 2`.
///
/// Built by [`FilterBank::rfs`] or read from the reference file with [`FilterBank::from_f64le`].
///
/// ```
/// use downlink_texture::texture::FilterBank;
/// let bank = FilterBank::rfs();
/// assert_eq!((bank.len(), bank.support()), (38, 49));
/// // Every filter has zero mean and unit L1 norm, so the absolute values of the bank sum to 38
/// // (the figure quoted with the reference file).
/// let l1: f64 = (0..38).map(|i| bank.filter(i).iter().map(|v| v.abs()).sum::<f64>()).sum();
/// approx::assert_abs_diff_eq!(l1, 38.0, epsilon = 1e-12);
/// // The Gaussian's centre: fspecial('gaussian', 49, 10) is exp(-r^2 / 200) / S with S its sum;
/// // subtracting the mean and dividing by the L1 norm gives 0.000996... (computed by hand below).
/// let g: Vec<f64> = (-24..=24i32)
///     .flat_map(|y| (-24..=24i32).map(move |x| (-f64::from(x * x + y * y) / 200.0).exp()))
///     .collect();
/// let mean = g.iter().sum::<f64>() / g.len() as f64;
/// let l1: f64 = g.iter().map(|v| (v - mean).abs()).sum();
/// approx::assert_abs_diff_eq!(bank.get(36, 24, 24), (1.0 - mean) / l1, epsilon = 1e-15);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FilterBank {
    support: usize,
    /// `RFS_FILTERS * support * support` coefficients, filter-major.
    coefficients: Vec<f64>,
}

impl FilterBank {
    /// The RFS bank of `makeRFSfilters.m` (support 49); see the [module docs](self) for the math.
    ///
    /// # Complexity
    /// `O(38 * 49^2)`; about a millisecond.
    ///
    /// # References
    /// Varma and Zisserman, IJCV 2005; Oxford VGG `makeRFSfilters.m`.
    pub fn rfs() -> FilterBank {
        let sup = RFS_SUPPORT;
        let h = (sup - 1) / 2;
        let n = sup * sup;
        let mut coefficients = vec![0.0; RFS_FILTERS * n];
        let n_oriented = RFS_SCALES.len() * RFS_ORIENTATIONS;
        // Grid of meshgrid(-h:h, h:-1:-h), row-major: row r has y = h - r, column c has x = c - h.
        let grid: Vec<(f64, f64)> = (0..sup)
            .flat_map(|r| (0..sup).map(move |c| (c as f64 - h as f64, h as f64 - r as f64)))
            .collect();
        for (scale, &(sx, sy)) in RFS_SCALES.iter().enumerate() {
            for k in 0..RFS_ORIENTATIONS {
                let angle = std::f64::consts::PI * k as f64 / RFS_ORIENTATIONS as f64;
                let (s, c) = angle.sin_cos();
                let index = scale * RFS_ORIENTATIONS + k;
                for (order, slot) in [(1, index), (2, index + n_oriented)] {
                    let f = &mut coefficients[slot * n..(slot + 1) * n];
                    for (v, &(x, y)) in f.iter_mut().zip(&grid) {
                        let (ru, rv) = (c * x - s * y, s * x + c * y);
                        *v = gauss1d(sx, ru, 0) * gauss1d(sy, rv, order);
                    }
                    normalise(f);
                }
            }
        }
        let (gauss, log) = isotropic(sup, RFS_ISOTROPIC_SIGMA);
        let g = 2 * n_oriented;
        coefficients[g * n..(g + 1) * n].copy_from_slice(&gauss);
        coefficients[(g + 1) * n..(g + 2) * n].copy_from_slice(&log);
        normalise(&mut coefficients[g * n..(g + 1) * n]);
        normalise(&mut coefficients[(g + 1) * n..(g + 2) * n]);
        FilterBank { support: sup, coefficients }
    }

    /// A bank read from raw little-endian `float64` values: 38 filters of `s x s` coefficients,
    /// filter-major then row then column (C order), `s` odd and inferred from the length
    /// (`bytes.len() = 38 * s * s * 8`). This is the layout of the reference file
    /// `mr8/rfs_49x49x38.f64le` (`s = 49`, 729,904 bytes). The values are taken as they are (not
    /// renormalised).
    ///
    /// # Errors
    /// [`TextureError::FilterBankLength`] when the length is not of that form,
    /// [`TextureError::NonFiniteCoefficient`] for a NaN or infinite value.
    ///
    /// # Complexity
    /// `O(bytes.len())`.
    ///
    /// ```
    /// use downlink_texture::texture::FilterBank;
    /// let bank = FilterBank::rfs();
    /// let bytes: Vec<u8> = (0..38).flat_map(|i| bank.filter(i).to_vec())
    ///     .flat_map(f64::to_le_bytes).collect();
    /// assert_eq!(bytes.len(), 729_904);
    /// assert_eq!(FilterBank::from_f64le(&bytes).unwrap(), bank);
    /// assert!(FilterBank::from_f64le(&bytes[..800]).is_err());
    /// ```
    pub fn from_f64le(bytes: &[u8]) -> Result<FilterBank, TextureError> {
        let per = RFS_FILTERS * 8;
        let bad = || TextureError::FilterBankLength {
            filters: RFS_FILTERS,
            expected: format!("38 * s * s * 8 bytes for odd s, e.g. {} for s = 49", per * 49 * 49),
            got: bytes.len(),
        };
        if bytes.is_empty() || bytes.len() % per != 0 {
            return Err(bad());
        }
        let n = bytes.len() / per;
        let support = (n as f64).sqrt().round() as usize;
        if support * support != n || support % 2 == 0 {
            return Err(bad());
        }
        let coefficients: Vec<f64> = bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
            .collect();
        if let Some(i) = coefficients.iter().position(|v| !v.is_finite()) {
            return Err(TextureError::NonFiniteCoefficient {
                filter: i / n,
                index: i % n,
                value: coefficients[i],
            });
        }
        Ok(FilterBank { support, coefficients })
    }

    /// Number of filters (always [`RFS_FILTERS`], 38).
    pub fn len(&self) -> usize {
        self.coefficients.len() / (self.support * self.support)
    }

    /// Always `false`: a bank holds 38 filters.
    pub fn is_empty(&self) -> bool {
        self.coefficients.is_empty()
    }

    /// Side length of every filter (odd).
    pub fn support(&self) -> usize {
        self.support
    }

    /// Filter `index` (`0..38`), `support^2` coefficients row-major, row 0 at `y = +h`.
    ///
    /// # Panics
    /// When `index >= 38`.
    pub fn filter(&self, index: usize) -> &[f64] {
        assert!(index < self.len(), "filter index {index} out of range 0..{}", self.len());
        let n = self.support * self.support;
        &self.coefficients[index * n..(index + 1) * n]
    }

    /// Coefficient of filter `index` at storage `row` (0 = `y = +h`) and `col` (0 = `x = -h`).
    ///
    /// # Panics
    /// When an index is out of range.
    pub fn get(&self, index: usize, row: usize, col: usize) -> f64 {
        assert!(row < self.support && col < self.support, "({row}, {col}) outside the filter");
        self.filter(index)[row * self.support + col]
    }

    /// All coefficients, filter-major then row-major (the `.f64le` layout).
    pub fn coefficients(&self) -> &[f64] {
        &self.coefficients
    }

    /// What filter `index` is, from its position in the RFS order.
    ///
    /// ```
    /// use downlink_texture::texture::{FilterBank, FilterKind};
    /// assert_eq!(FilterBank::kind(8), Some(FilterKind::Edge { scale: 1, orientation: 2 }));
    /// assert_eq!(FilterBank::kind(37), Some(FilterKind::LaplacianOfGaussian));
    /// assert_eq!(FilterBank::kind(38), None);
    /// ```
    pub fn kind(index: usize) -> Option<FilterKind> {
        let n = RFS_SCALES.len() * RFS_ORIENTATIONS;
        let (scale, orientation) = ((index % n) / RFS_ORIENTATIONS, index % RFS_ORIENTATIONS);
        match index {
            i if i < n => Some(FilterKind::Edge { scale, orientation }),
            i if i < 2 * n => Some(FilterKind::Bar { scale, orientation }),
            36 => Some(FilterKind::Gaussian),
            37 => Some(FilterKind::LaplacianOfGaussian),
            _ => None,
        }
    }
}

/// `gauss1d.m`: the Gaussian `N(0, sigma^2)` density at `x` or its derivative of order 1 or 2.
fn gauss1d(sigma: f64, x: f64, order: u32) -> f64 {
    let num = x * x;
    let variance = sigma * sigma;
    let denom = 2.0 * variance;
    let g = (-num / denom).exp() / (std::f64::consts::PI * denom).sqrt();
    match order {
        1 => -g * (x / variance),
        2 => g * ((num - variance) / (variance * variance)),
        _ => g,
    }
}

/// `normalise.m`: subtract the mean, then divide by the sum of absolute values.
fn normalise(f: &mut [f64]) {
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    f.iter_mut().for_each(|v| *v -= mean);
    let l1: f64 = f.iter().map(|v| v.abs()).sum();
    f.iter_mut().for_each(|v| *v /= l1);
}

/// MATLAB `fspecial('gaussian', sup, sigma)` and `fspecial('log', sup, sigma)`, row-major.
///
/// Both are symmetric, so MATLAB's `meshgrid` orientation does not matter. The values below
/// `eps * max` that `fspecial` zeroes do not occur for `sup = 49, sigma = 10` (the corner is
/// `exp(-5.76)` of the centre), but the rule is kept.
fn isotropic(sup: usize, sigma: f64) -> (Vec<f64>, Vec<f64>) {
    let h = (sup - 1) as f64 / 2.0;
    let std2 = sigma * sigma;
    let r2: Vec<f64> = (0..sup)
        .flat_map(|r| {
            (0..sup).map(move |c| {
                let (x, y) = (c as f64 - h, r as f64 - h);
                x * x + y * y
            })
        })
        .collect();
    let mut g: Vec<f64> = r2.iter().map(|&r2| (-r2 / (2.0 * std2)).exp()).collect();
    let max = g.iter().fold(0.0f64, |m, &v| m.max(v));
    g.iter_mut().filter(|v| **v < f64::EPSILON * max).for_each(|v| *v = 0.0);
    let sum: f64 = g.iter().sum();
    g.iter_mut().for_each(|v| *v /= sum);
    // fspecial('log'): the Laplacian of the normalised Gaussian, shifted to sum to zero.
    let h1: Vec<f64> =
        g.iter().zip(&r2).map(|(&g, &r2)| g * (r2 - 2.0 * std2) / (std2 * std2)).collect();
    let mean = h1.iter().sum::<f64>() / h1.len() as f64;
    let log = h1.iter().map(|v| v - mean).collect();
    (g, log)
}
