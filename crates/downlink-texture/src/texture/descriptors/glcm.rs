//! Grey-level co-occurrence statistics (Haralick, Shanmugam and Dinstein, "Textural features for
//! image classification", IEEE SMC 3(6), 1973), exactly scikit-image's `graycomatrix` and
//! `graycoprops`.
//!
//! # Quantisation
//! The grey levels `g` (in `[0, 1]`; values outside are clamped) are reduced to `L` levels,
//! `q = min(floor(g L), L - 1)`: `L` equal bins of width `1 / L`, the last one closed so that
//! `g = 1` falls in it. The product `g L` is formed first and then floored, as
//! `np.minimum(np.floor(g * levels), levels - 1)` does.
//!
//! # The co-occurrence matrix
//! For a distance `d` and an angle `theta`, the offset is
//! `(dr, dc) = (round(d sin theta), round(d cos theta))` in (row, column), rounded half away from
//! zero, as scikit-image rounds it; rows count downwards, so `theta = pi/2` pairs a pixel with
//! the one `d` rows below it. Every pixel `(r, c)` whose partner `(r + dr, c + dc)` lies inside
//! the image is counted once, `C[q(r, c)][q(r + dr, c + dc)] += 1`; the symmetric matrix is
//! `S = C + C^T` (`symmetric=True`), so it holds twice the number of pairs and its diagonal
//! counts every pair of equal levels twice. The angles are fixed, [`GLCM_ANGLES`]
//! `= 0, pi/4, pi/2, 3 pi/4`. The diagonal offsets are rounded, not scaled:
//!
//! ```text
//! d          1        2        4
//! 0          (0, 1)   (0, 2)   (0, 4)
//! pi/4       (1, 1)   (1, 1)   (3, 3)
//! pi/2       (1, 0)   (2, 0)   (4, 0)
//! 3 pi/4     (1, -1)  (1, -1)  (3, -3)
//! ```
//!
//! so at `d = 2` the diagonal matrices are those of `d = 1` (`round(2 / sqrt 2) = 1`). The
//! default distances are therefore `1, 3, 5`, whose diagonal offsets `(1, 1), (2, 2), (4, 4)`
//! all differ.
//!
//! # The properties
//! With `P = S / sum(S)` (all zeros when there is no pair, as when `d` is not smaller than the
//! image's side), `i` the row and `j` the column of `P`:
//!
//! ```text
//! contrast      = sum_ij P_ij (i - j)^2
//! dissimilarity = sum_ij P_ij |i - j|
//! homogeneity   = sum_ij P_ij / (1 + (i - j)^2)
//! energy        = sqrt(sum_ij P_ij^2)
//! correlation   = sum_ij P_ij (i - mu_i)(j - mu_j) / (sigma_i sigma_j)
//! ```
//!
//! where `mu_i = sum_ij i P_ij`, `sigma_i^2 = sum_ij P_ij (i - mu_i)^2` and likewise for `j`.
//! When `sigma_i` or `sigma_j` is below [`CORRELATION_MIN_SD`] (a single grey level, e.g. a flat
//! image, or no pair at all) the correlation is `1`, as scikit-image defines it; so no
//! property is ever NaN. A flat image has contrast `0`, dissimilarity `0`, homogeneity `1`,
//! energy `1` and correlation `1`; a matrix with no pair has `0, 0, 0, 0, 1`.
//!
//! The descriptor of an image, [`properties`], is for each distance of [`GlcmParams`] the five
//! properties, each the mean over the four angles (the usual rotation-invariant summary):
//! `5 x distances` numbers, distance by distance, in the order of [`GLCM_PROPERTIES`].
//! `bench/descriptors_skimage.py` checks the counts (exactly) and the properties (to `1e-12`,
//! relative) against scikit-image on real images.
//!
//! # Complexity
//! `O(N)` for `N` pixels per distance and angle (one pass over the pixel pairs), plus `O(L^2)`
//! per matrix for the properties: `O(4 D (N + L^2))` for `D` distances.

use super::super::GreyImage;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The four angles of the co-occurrence matrices, in radians: `0, pi/4, pi/2, 3 pi/4`
/// (computed as `np.pi / 4` and `3 * np.pi / 4` are).
pub const GLCM_ANGLES: [f64; 4] = [0.0, PI / 4.0, PI / 2.0, 3.0 * PI / 4.0];

/// The names of the five properties, in the order [`properties`] and [`matrix_properties`]
/// return them (scikit-image's names for them).
pub const GLCM_PROPERTIES: [&str; 5] =
    ["contrast", "dissimilarity", "homogeneity", "energy", "correlation"];

/// The fewest grey levels of [`GlcmParams`].
pub const MIN_GLCM_LEVELS: usize = 2;

/// The most grey levels of [`GlcmParams`]: quantised levels are bytes.
pub const MAX_GLCM_LEVELS: usize = 256;

/// The most distances of [`GlcmParams`].
pub const MAX_GLCM_DISTANCES: usize = 8;

/// The largest distance of [`GlcmParams`], in pixels.
pub const MAX_GLCM_DISTANCE: usize = 64;

/// Below this standard deviation of the row or column level, the correlation is `1`
/// (scikit-image's threshold).
pub const CORRELATION_MIN_SD: f64 = 1e-15;

/// The parameters of the co-occurrence descriptor: the number of grey levels and the pixel
/// distances (the angles are [`GLCM_ANGLES`]).
///
/// ```
/// use downlink_texture::texture::descriptors::glcm::GlcmParams;
/// let p = GlcmParams::default();
/// assert_eq!((p.levels, p.distances.as_slice()), (32, &[1, 3, 5][..]));
/// assert_eq!(p.len(), 15);
/// assert!(p.validate().is_ok());
/// assert!(GlcmParams { levels: 1, distances: vec![1] }.validate().is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlcmParams {
    /// Number of grey levels `L` ([`MIN_GLCM_LEVELS`] to [`MAX_GLCM_LEVELS`]).
    pub levels: usize,
    /// Pixel distances (1 to [`MAX_GLCM_DISTANCES`] distinct values, each 1 to
    /// [`MAX_GLCM_DISTANCE`]).
    pub distances: Vec<usize>,
}

impl Default for GlcmParams {
    /// 32 grey levels at distances 1, 3 and 5 (distinct offsets on the diagonals too).
    fn default() -> Self {
        GlcmParams { levels: 32, distances: vec![1, 3, 5] }
    }
}

/// Why a [`GlcmParams`] is refused by [`GlcmParams::validate`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GlcmParamsError {
    /// A number of grey levels outside `2 ..= 256`.
    #[error("GLCM levels must be 2 to 256, got {levels}")]
    Levels {
        /// The number given.
        levels: usize,
    },
    /// No distance, or more than 8.
    #[error("GLCM distances must number 1 to 8, got {count}")]
    DistanceCount {
        /// The number of distances given.
        count: usize,
    },
    /// A distance outside `1 ..= 64`.
    #[error("GLCM distance must be 1 to 64 pixels, got {distance}")]
    Distance {
        /// The distance given.
        distance: usize,
    },
    /// The same distance twice.
    #[error("GLCM distance {distance} is given twice")]
    RepeatedDistance {
        /// The repeated distance.
        distance: usize,
    },
}

impl GlcmParams {
    /// Checks the ranges: 2 to 256 levels, 1 to 8 distinct distances, each 1 to 64 pixels.
    ///
    /// # Errors
    /// The first [`GlcmParamsError`] found, levels first, then the distances in order.
    ///
    /// ```
    /// use downlink_texture::texture::descriptors::glcm::{GlcmParams, GlcmParamsError};
    /// let p = GlcmParams { levels: 16, distances: vec![1, 3, 1] };
    /// assert_eq!(p.validate(), Err(GlcmParamsError::RepeatedDistance { distance: 1 }));
    /// ```
    pub fn validate(&self) -> Result<(), GlcmParamsError> {
        if !(MIN_GLCM_LEVELS..=MAX_GLCM_LEVELS).contains(&self.levels) {
            return Err(GlcmParamsError::Levels { levels: self.levels });
        }
        let count = self.distances.len();
        if !(1..=MAX_GLCM_DISTANCES).contains(&count) {
            return Err(GlcmParamsError::DistanceCount { count });
        }
        for (k, &distance) in self.distances.iter().enumerate() {
            if !(1..=MAX_GLCM_DISTANCE).contains(&distance) {
                return Err(GlcmParamsError::Distance { distance });
            }
            if self.distances[..k].contains(&distance) {
                return Err(GlcmParamsError::RepeatedDistance { distance });
            }
        }
        Ok(())
    }

    /// The number of values [`properties`] returns: 5 per distance.
    pub fn len(&self) -> usize {
        GLCM_PROPERTIES.len() * self.distances.len()
    }

    /// `true` when there is no distance (so no value; such parameters do not
    /// [`validate`](Self::validate)).
    pub fn is_empty(&self) -> bool {
        self.distances.is_empty()
    }
}

/// The quantised grey levels of `img`, row-major: `min(floor(g L), L - 1)` for each grey level
/// `g` clamped to `[0, 1]` (see the [module docs](self)). `levels` is taken in `1 ..= 256`
/// (0 as 1, more than 256 as 256).
///
/// ```
/// use downlink_texture::texture::descriptors::glcm::quantise;
/// use downlink_texture::texture::GreyImage;
/// let img = GreyImage::new(5, 1, vec![0.0, 0.249, 0.25, 0.999, 1.0]).unwrap();
/// assert_eq!(quantise(&img, 4), vec![0, 0, 1, 3, 3]);
/// ```
///
/// # Complexity
/// `O(N)`.
pub fn quantise(img: &GreyImage, levels: usize) -> Vec<u8> {
    let levels = levels.clamp(1, MAX_GLCM_LEVELS);
    let l = levels as f64;
    let top = (levels - 1) as f64;
    // The product is in [0, 256], its floor capped at 255: the cast is exact.
    img.data().iter().map(|&g| (g.clamp(0.0, 1.0) * l).floor().min(top) as u8).collect()
}

/// The offset `(rows, columns)` of distance `distance` at angle `GLCM_ANGLES[angle_index]`,
/// rounded half away from zero.
fn offset(distance: usize, angle_index: usize) -> (f64, f64) {
    let angle = GLCM_ANGLES[angle_index];
    let d = distance as f64;
    ((angle.sin() * d).round(), (angle.cos() * d).round())
}

/// The symmetric co-occurrence counts of the quantised image `q` (`height` rows of `width`
/// levels) at `distance` and angle `GLCM_ANGLES[angle_index]`: a `levels x levels` matrix,
/// row-major (`m[i * levels + j]`), equal to scikit-image's
/// `graycomatrix(q, [distance], [angle], levels=levels, symmetric=True)[:, :, 0, 0]`.
///
/// A pair whose levels are not both below `levels` is skipped. The counts add modulo `2^32`,
/// as scikit-image's `uint32` matrices do (which matters only beyond `2^31` pixels).
///
/// ```
/// use downlink_texture::texture::descriptors::glcm::cooccurrence;
/// // 0 0 1
/// // 1 2 2    right neighbours (angle 0): (0,0), (0,1), (1,2), (2,2)
/// let q = [0, 0, 1, 1, 2, 2];
/// let m = cooccurrence(&q, 3, 2, 3, 1, 0);
/// assert_eq!(m, vec![2, 1, 0, 1, 0, 1, 0, 1, 2]);
/// assert_eq!(m.iter().sum::<u32>(), 8); // twice the four pairs
/// ```
///
/// # Panics
/// When `q.len() != width * height`, `angle_index > 3` or `levels > 256` (a bug in the caller;
/// [`properties`] never makes such a call).
///
/// # Complexity
/// `O(width * height + levels^2)`.
pub fn cooccurrence(
    q: &[u8],
    width: usize,
    height: usize,
    levels: usize,
    distance: usize,
    angle_index: usize,
) -> Vec<u32> {
    assert_eq!(width.checked_mul(height), Some(q.len()), "quantised image is not {width}x{height}");
    assert!(angle_index < GLCM_ANGLES.len(), "angle index {angle_index} is not 0 to 3");
    assert!(levels <= MAX_GLCM_LEVELS, "{levels} levels: at most {MAX_GLCM_LEVELS}");
    let mut m = vec![0u32; levels * levels];
    let (dr, dc) = offset(distance, angle_index);
    // No pair when the offset spans the image (this also keeps the casts below in range).
    if dr.abs() >= height as f64 || dc.abs() >= width as f64 {
        return m;
    }
    let (dr, dc) = (dr as isize, dc as isize);
    // The angles are in [0, pi), so dr >= 0; dc may be negative.
    let dr = dr as usize;
    let cols = if dc >= 0 { 0..width - dc as usize } else { dc.unsigned_abs()..width };
    // The one-way counts of `(i, j)` first, in two tables for alternate columns so that a run
    // of equal pairs does not wait on its own increment; the symmetric matrix is then
    // `c + c^T`: the same sums modulo 2^32 as incrementing `(i, j)` and `(j, i)` pair by pair.
    let n = levels * levels;
    let mut one_way = vec![0u32; 2 * n];
    let (even, odd) = one_way.split_at_mut(n);
    let index = |a: u8, b: u8| {
        let (i, j) = (usize::from(a), usize::from(b));
        (i < levels && j < levels).then_some(i * levels + j)
    };
    for r in 0..height - dr {
        let here = &q[r * width..(r + 1) * width][cols.clone()];
        let start = cols.start.wrapping_add_signed(dc);
        let there = &q[(r + dr) * width..(r + dr + 1) * width][start..start + here.len()];
        let (h2, t2) = (here.chunks_exact(2), there.chunks_exact(2));
        let tail = h2.remainder().iter().zip(t2.remainder());
        for (h, t) in h2.zip(t2) {
            if let Some(k) = index(h[0], t[0]) {
                even[k] = even[k].wrapping_add(1);
            }
            if let Some(k) = index(h[1], t[1]) {
                odd[k] = odd[k].wrapping_add(1);
            }
        }
        for (&h, &t) in tail {
            if let Some(k) = index(h, t) {
                even[k] = even[k].wrapping_add(1);
            }
        }
    }
    for i in 0..levels {
        for j in 0..levels {
            let (ij, ji) = (i * levels + j, j * levels + i);
            m[ij] = even[ij].wrapping_add(odd[ij]).wrapping_add(even[ji]).wrapping_add(odd[ji]);
        }
    }
    m
}

/// The five properties of one `levels x levels` count matrix, in the order of
/// [`GLCM_PROPERTIES`], as scikit-image's `graycoprops` computes them (the matrix normalised to
/// sum 1, or all zeros when it is empty; see the [module docs](self)). Never NaN.
///
/// ```
/// use downlink_texture::texture::descriptors::glcm::matrix_properties;
/// // Half the pairs (0, 1), half (1, 0): contrast 1, homogeneity 1/2, energy sqrt(1/2), and
/// // the levels are perfectly anti-correlated.
/// let p = matrix_properties(&[0, 3, 3, 0], 2);
/// assert_eq!(p[..3], [1.0, 1.0, 0.5]);
/// assert!((p[3] - 0.5f64.sqrt()).abs() < 1e-15 && (p[4] + 1.0).abs() < 1e-15);
/// // No pair at all: zeros, and correlation 1.
/// assert_eq!(matrix_properties(&[0; 4], 2), [0.0, 0.0, 0.0, 0.0, 1.0]);
/// ```
///
/// # Panics
/// When `counts.len() != levels * levels`.
///
/// # Complexity
/// `O(levels^2)`: two passes over the matrix.
pub fn matrix_properties(counts: &[u32], levels: usize) -> [f64; 5] {
    assert_eq!(levels.checked_mul(levels), Some(counts.len()), "matrix is not {levels}x{levels}");
    let total: u64 = counts.iter().map(|&c| u64::from(c)).sum();
    // scikit-image divides an empty matrix by 1.
    let total = total.max(1) as f64;
    let p: Vec<f64> = counts.iter().map(|&c| f64::from(c) / total).collect();
    let (mut contrast, mut dissimilarity, mut homogeneity, mut asm) = (0.0, 0.0, 0.0, 0.0);
    let (mut mu_i, mut mu_j) = (0.0, 0.0);
    for i in 0..levels {
        for j in 0..levels {
            let v = p[i * levels + j];
            let d = i.abs_diff(j) as f64;
            contrast += v * (d * d);
            dissimilarity += v * d;
            homogeneity += v * (1.0 / (1.0 + d * d));
            asm += v * v;
            mu_i += i as f64 * v;
            mu_j += j as f64 * v;
        }
    }
    let (mut var_i, mut var_j, mut cov) = (0.0, 0.0, 0.0);
    for i in 0..levels {
        let di = i as f64 - mu_i;
        for j in 0..levels {
            let v = p[i * levels + j];
            let dj = j as f64 - mu_j;
            var_i += v * (di * di);
            var_j += v * (dj * dj);
            cov += v * (di * dj);
        }
    }
    let (sd_i, sd_j) = (var_i.sqrt(), var_j.sqrt());
    let correlation = if sd_i < CORRELATION_MIN_SD || sd_j < CORRELATION_MIN_SD {
        1.0
    } else {
        cov / (sd_i * sd_j)
    };
    [contrast, dissimilarity, homogeneity, asm.sqrt(), correlation]
}

/// The co-occurrence descriptor of `img`: for each distance of `params`, the five
/// [`GLCM_PROPERTIES`] of the symmetric normalised matrices, each the mean over the four
/// [`GLCM_ANGLES`] ([`GlcmParams::len`] values, distance by distance; see the
/// [module docs](self)).
///
/// Never panics and never returns NaN, for any image and any parameters: levels outside
/// `1 ..= 256` are taken as in [`quantise`], and a distance that spans the image gives empty
/// matrices (properties `0, 0, 0, 0, 1`).
///
/// ```
/// use downlink_texture::texture::descriptors::glcm::{properties, GlcmParams};
/// use downlink_texture::texture::GreyImage;
/// let flat = GreyImage::new(8, 8, vec![0.3; 64]).unwrap();
/// let p = properties(&flat, &GlcmParams::default());
/// assert_eq!(p.len(), 15);
/// assert_eq!(p[..5], [0.0, 0.0, 1.0, 1.0, 1.0]); // distance 1: one level, all pairs equal
/// // Vertical stripes one pixel wide, levels 0 3 0 3 ... (4 levels), distance 1: every pair
/// // along a row or a diagonal is (0, 3) or (3, 0), contrast 9; vertical pairs are equal.
/// let img = GreyImage::new(8, 8, [0.0, 0.9].repeat(32)).unwrap();
/// let p = properties(&img, &GlcmParams { levels: 4, distances: vec![1] });
/// assert_eq!(p[0], (9.0 + 9.0 + 0.0 + 9.0) / 4.0);
/// assert_eq!(p[2], (0.1 + 0.1 + 1.0 + 0.1) / 4.0); // homogeneity: 1 / (1 + 9) off the diagonal
/// ```
///
/// # Complexity
/// `O(4 D (N + L^2))` for `N` pixels, `D` distances and `L` levels.
pub fn properties(img: &GreyImage, params: &GlcmParams) -> Vec<f64> {
    let levels = params.levels.clamp(1, MAX_GLCM_LEVELS);
    let q = quantise(img, levels);
    let (w, h) = (img.width(), img.height());
    let mut out = Vec::with_capacity(params.len());
    for &d in &params.distances {
        let mut sum = [0.0; 5];
        for a in 0..GLCM_ANGLES.len() {
            let props = matrix_properties(&cooccurrence(&q, w, h, levels, d, a), levels);
            sum.iter_mut().zip(props).for_each(|(s, v)| *s += v);
        }
        out.extend(sum.iter().map(|s| s / GLCM_ANGLES.len() as f64));
    }
    out
}

#[cfg(test)]
// Exact comparisons: counts, fractions of small counts and the constants of degenerate cases
// are exactly representable and computed without rounding.
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn matrix(q: &[u8], w: usize, h: usize, levels: usize, d: usize, a: usize) -> Vec<Vec<u32>> {
        cooccurrence(q, w, h, levels, d, a).chunks(levels).map(<[u32]>::to_vec).collect()
    }

    #[test]
    fn offsets_are_rounded_not_scaled() {
        let all = |d| (0..4).map(|a| offset(d, a)).collect::<Vec<_>>();
        assert_eq!(all(1), [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (1.0, -1.0)]);
        assert_eq!(all(2), [(0.0, 2.0), (1.0, 1.0), (2.0, 0.0), (1.0, -1.0)]);
        assert_eq!(all(4), [(0.0, 4.0), (3.0, 3.0), (4.0, 0.0), (3.0, -3.0)]);
        assert_eq!(all(64)[3], (45.0, -45.0));
    }

    /// The four matrices of a 3x2 image, counted by hand:
    ///
    /// ```text
    /// 0 0 1
    /// 1 2 2
    /// ```
    #[test]
    fn hand_counted_matrices() {
        let q = [0, 0, 1, 1, 2, 2];
        // Right: (0,0) (0,1) (1,2) (2,2).
        assert_eq!(matrix(&q, 3, 2, 3, 1, 0), [[2, 1, 0], [1, 0, 1], [0, 1, 2]]);
        // Down-right (1, 1): (0,2) (0,2).
        assert_eq!(matrix(&q, 3, 2, 3, 1, 1), [[0, 0, 2], [0, 0, 0], [2, 0, 0]]);
        // Down: (0,1) (0,2) (1,2).
        assert_eq!(matrix(&q, 3, 2, 3, 1, 2), [[0, 1, 1], [1, 0, 1], [1, 1, 0]]);
        // Down-left (1, -1): (0,1) (1,2).
        assert_eq!(matrix(&q, 3, 2, 3, 1, 3), [[0, 1, 0], [1, 0, 1], [0, 1, 0]]);
        // Distance 2 along the rows of 3: (0,1) and (1,2); there is no row 2 below.
        assert_eq!(matrix(&q, 3, 2, 3, 2, 0), [[0, 1, 0], [1, 0, 1], [0, 1, 0]]);
        assert!(cooccurrence(&q, 3, 2, 3, 2, 2).iter().all(|&c| c == 0));
        // The diagonal offsets of distance 2 are those of distance 1, (1, +-1).
        for a in [1, 3] {
            assert_eq!(cooccurrence(&q, 3, 2, 3, 2, a), cooccurrence(&q, 3, 2, 3, 1, a));
        }
        // Levels at or above `levels` are skipped: with 2 levels only pairs of 0s and 1s count.
        assert_eq!(matrix(&q, 3, 2, 2, 1, 0), [[2, 1], [1, 0]]);
    }

    /// On a random image: every matrix is symmetric, holds twice the number of in-image pairs,
    /// and its row `i` sums the level-`i` pixels among the first and among the second of the
    /// pairs.
    #[test]
    fn symmetry_and_row_sums() {
        let (w, h, levels) = (13, 9, 5);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let q: Vec<u8> = (0..w * h).map(|_| rng.gen_range(0..levels as u8)).collect();
        for d in [1, 2, 4, 8] {
            for a in 0..4 {
                let m = cooccurrence(&q, w, h, levels, d, a);
                let (dr, dc) = offset(d, a);
                let (dr, dc) = (dr as isize, dc as isize);
                let mut rows = vec![0u32; levels];
                let mut pairs = 0;
                for r in 0..h as isize - dr {
                    for c in 0..w as isize {
                        let c2 = c + dc;
                        if (0..w as isize).contains(&c2) {
                            pairs += 1;
                            rows[q[r as usize * w + c as usize] as usize] += 1;
                            rows[q[(r + dr) as usize * w + c2 as usize] as usize] += 1;
                        }
                    }
                }
                assert_eq!(m.iter().sum::<u32>(), 2 * pairs, "d {d} angle {a}");
                for i in 0..levels {
                    let row: u32 = m[i * levels..(i + 1) * levels].iter().sum();
                    assert_eq!(row, rows[i], "d {d} angle {a} row {i}");
                    for j in 0..levels {
                        assert_eq!(m[i * levels + j], m[j * levels + i]);
                    }
                }
            }
        }
    }

    #[test]
    fn quantise_bins_and_clamps() {
        let img = GreyImage::new(6, 1, vec![-0.5, 0.0, 0.5, 31.0 / 32.0, 1.0, 7.0]).unwrap();
        assert_eq!(quantise(&img, 32), [0, 0, 16, 31, 31, 31]);
        assert_eq!(quantise(&img, 256), [0, 0, 128, 248, 255, 255]);
        assert_eq!(quantise(&img, 1000), quantise(&img, 256));
        assert_eq!(quantise(&img, 0), [0; 6]);
        // Just below a bin edge stays in the lower bin.
        let below = GreyImage::new(1, 1, vec![0.25 - 1e-12]).unwrap();
        assert_eq!(quantise(&below, 4), [0]);
    }

    #[test]
    fn flat_image_properties() {
        let flat = GreyImage::new(7, 6, vec![0.61; 42]).unwrap();
        let p = properties(&flat, &GlcmParams::default());
        assert_eq!(p, [0.0, 0.0, 1.0, 1.0, 1.0].repeat(3));
        // A distance wider than the image on every angle (offsets 8, (6, 6)): every matrix empty.
        let p = properties(&flat, &GlcmParams { levels: 8, distances: vec![8] });
        assert_eq!(p, [0.0, 0.0, 0.0, 0.0, 1.0]);
        let one = GreyImage::new(1, 1, vec![1.0]).unwrap();
        let p = properties(&one, &GlcmParams::default());
        assert_eq!(p, [0.0, 0.0, 0.0, 0.0, 1.0].repeat(3));
    }

    /// Two levels along one row (`0 1 0 1`, 3 pairs: (0,1), (1,0), (0,1)), only angle 0 has
    /// pairs: `P = [[0, 1/2], [1/2, 0]]`; the other three matrices are empty.
    #[test]
    fn hand_computed_properties() {
        let img = GreyImage::new(4, 1, vec![0.1, 0.8, 0.1, 0.8]).unwrap();
        let p = properties(&img, &GlcmParams { levels: 2, distances: vec![1, 2] });
        let s = 0.5f64.sqrt() / 4.0;
        assert_eq!(p[..3], [0.25, 0.25, 0.125]);
        assert!((p[3] - s).abs() < 1e-16);
        // Correlation -1 at angle 0, 1 (no pair) at the others.
        assert!((p[4] - 0.5).abs() < 1e-15);
        // Distance 2: pairs (0,0), (1,1): one level per pair, perfect correlation.
        assert_eq!(p[5..8], [0.0, 0.0, 0.25]);
        assert!((p[8] - s).abs() < 1e-16);
        assert!((p[9] - 1.0).abs() < 1e-15);
        // Contrast and homogeneity of a 3-level matrix: pairs (0,2) weigh 4 and 1/5.
        let m = matrix_properties(&[1, 0, 1, 0, 2, 0, 1, 0, 1], 3);
        assert!((m[0] - 8.0 / 6.0).abs() < 1e-15);
        assert!((m[1] - 4.0 / 6.0).abs() < 1e-15);
        assert!((m[2] - (4.0 + 2.0 / 5.0) / 6.0).abs() < 1e-15);
        assert!((m[3] - (8.0f64).sqrt() / 6.0).abs() < 1e-15);
    }

    /// Small random images of every shape down to one pixel: finite properties, in range.
    #[test]
    fn never_nan() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let params = GlcmParams { levels: 8, distances: vec![1, 2, 4, 64] };
        for (w, h) in [(1, 1), (1, 9), (9, 1), (2, 2), (5, 3), (17, 4)] {
            for kind in 0..3 {
                let data = (0..w * h)
                    .map(|_| match kind {
                        0 => rng.gen::<f64>(),
                        1 => f64::from(rng.gen_range(0u8..2)),
                        _ => 0.4,
                    })
                    .collect();
                let p = properties(&GreyImage::new(w, h, data).unwrap(), &params);
                assert_eq!(p.len(), params.len());
                for v in p.chunks(5) {
                    assert!(v.iter().all(|x| x.is_finite()), "{w}x{h} kind {kind}: {v:?}");
                    assert!(v[0] >= 0.0 && v[1] >= 0.0 && (0.0..=1.0).contains(&v[2]));
                    assert!(
                        (0.0..=1.0).contains(&v[3]) && (-1.0 - 1e-12..=1.0 + 1e-12).contains(&v[4])
                    );
                }
            }
        }
    }

    #[test]
    fn params_validate_and_serde() {
        assert_eq!(GlcmParams::default().validate(), Ok(()));
        let p = |levels, distances: &[usize]| GlcmParams { levels, distances: distances.to_vec() };
        assert_eq!(p(257, &[1]).validate(), Err(GlcmParamsError::Levels { levels: 257 }));
        assert_eq!(p(2, &[]).validate(), Err(GlcmParamsError::DistanceCount { count: 0 }));
        let nine: Vec<usize> = (1..=9).collect();
        assert_eq!(p(2, &nine).validate(), Err(GlcmParamsError::DistanceCount { count: 9 }));
        assert_eq!(p(2, &[1, 0]).validate(), Err(GlcmParamsError::Distance { distance: 0 }));
        assert_eq!(p(2, &[65]).validate(), Err(GlcmParamsError::Distance { distance: 65 }));
        assert_eq!(p(256, &[64, 1]).validate(), Ok(()));
        assert!(p(2, &[]).is_empty());
        let json = serde_json::to_string(&GlcmParams::default()).unwrap();
        assert_eq!(json, r#"{"levels":32,"distances":[1,3,5]}"#);
        assert_eq!(serde_json::from_str::<GlcmParams>(&json).unwrap(), GlcmParams::default());
        let extra = r#"{"levels":32,"distances":[1],"angles":[0]}"#;
        assert!(serde_json::from_str::<GlcmParams>(extra).is_err());
    }
}
