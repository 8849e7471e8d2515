//! Texton histograms: the image descriptor of the seed paper and of Varma and Zisserman.
//!
//! Every pixel's response vector is assigned to its nearest texton (a *texton map*); the
//! normalised count of each texton is the histogram `h_j = #{pixels with texton j} / #pixels`.
//!
//! # Complexity
//! `O(N k D)` for `N` pixels, `k` textons of dimension `D`: an `f32` screening of all textons,
//! eight pixels at a time (one per SIMD lane), then an exact `f64` comparison of the few
//! textons the screening cannot tell apart (see `counts_body`).

use super::textons::{squared_distance, Textons};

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
    let n = data.len() / textons.dim().max(1);
    let mut h: Vec<f64> = counts(data, textons).into_iter().map(|c| c as f64).collect();
    if n > 0 {
        h.iter_mut().for_each(|v| *v /= n as f64);
    }
    h
}

/// Pixels searched together, one per `f32` SIMD lane.
const LANES: usize = 8;

/// The number of pixels whose nearest texton is each texton, with AVX2 and FMA where the
/// processor has them.
fn counts(data: &[f64], textons: &Textons) -> Vec<usize> {
    #[cfg(target_arch = "x86_64")]
    if let Some(cpu) = super::strip::Avx2Fma::detect() {
        // SAFETY: `cpu` proves the processor has AVX2 and FMA, the only requirement of
        // `counts_avx2`.
        return unsafe { counts_avx2(cpu, data, textons) };
    }
    counts_body(data, textons)
}

/// [`counts_body`] compiled for AVX2 and FMA (eight pixels in one 256-bit register).
///
/// # Safety
/// `_cpu` proves that the processor has AVX2 and FMA, which `#[target_feature]` requires of the
/// caller; nothing else (the body is safe code).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn counts_avx2(_cpu: super::strip::Avx2Fma, data: &[f64], textons: &Textons) -> Vec<usize> {
    counts_body(data, textons)
}

/// The nearest texton of [`LANES`] pixels at a time, exactly the texton (ties to the lower
/// index) that [`Textons::nearest`] gives each pixel, found in two steps:
///
/// 1. **Screening in `f32`.** For every texton `j`, `d_j = ||t_j||^2 - 2 x . t_j` (the squared
///    distance less `||x||^2`, the same for every texton) as `D` fused multiply-adds per pixel
///    on the pixel and the centres rounded to `f32`, eight pixels per register.
/// 2. **Exact choice.** With `u = 2^-24` and `T` the largest centre norm, each `d_j` is within
///    `B = 64 u (||x|| + T)^2` of its exact value (a rigorous bound on the rounding of `x`,
///    of `-2 t_j`, of `||t_j||^2` and of the `D`-term fused sum is `u (9.1 T^2 + 20.2 ||x|| T)`
///    for `D = 8`; the factor covers `D <= 8` with room, and the `f64` rounding of the exact sums), so a
///    texton with `d_j > min d + 2 B` is strictly farther than the nearest in `f64` too. A
///    pixel with a single candidate gets it; otherwise the candidates alone are compared by
///    their `f64` distances, summed as [`Textons::nearest`] sums them, strictly nearer
///    replacing, in index order. Either way the result is [`Textons::nearest`]'s bit for bit,
///    and the dearer second step runs only near ties (a few pixels in a hundred on Navcam
///    images).
///
/// The screening costs `D` multiply-adds per pixel and texton on eight lanes, against `2 D`
/// operations on four lanes for the direct `f64` search: about a quarter of the work.
#[inline(always)]
fn counts_body(data: &[f64], textons: &Textons) -> Vec<usize> {
    let (k, dim) = (textons.k(), textons.dim().max(1));
    let centres = textons.centres();
    let mut counts = vec![0usize; k];
    if dim > SCREENED_DIM {
        // Outside the screening's error analysis: the direct search.
        for px in data.chunks_exact(dim) {
            counts[textons.nearest(px).0] += 1;
        }
        return counts;
    }
    // The centres padded with zeros to `SCREENED_DIM` coordinates (zero terms add exactly 0).
    let mut neg2t = vec![[0.0f32; SCREENED_DIM]; k];
    for (t, c) in neg2t.iter_mut().zip(centres.chunks_exact(dim)) {
        for (t, &c) in t.iter_mut().zip(c) {
            *t = (-2.0 * c) as f32;
        }
    }
    let norms2: Vec<f64> =
        centres.chunks_exact(dim).map(|c| c.iter().map(|v| v * v).sum()).collect();
    let tt: Vec<f32> = norms2.iter().map(|&v| v as f32).collect();
    let t_max = norms2.iter().fold(0.0f64, |m, &v| m.max(v)).sqrt() as f32;
    let bound = 64.0 * f32::EPSILON / 2.0;
    let mut d = vec![[0.0f32; LANES]; k];
    let mut blocks = data.chunks_exact(dim * LANES);
    for block in &mut blocks {
        let mut x = [[0.0f32; LANES]; SCREENED_DIM];
        let mut xx = [0.0f32; LANES];
        for (l, px) in block.chunks_exact(dim).enumerate() {
            for (xd, &v) in x.iter_mut().zip(px) {
                xd[l] = v as f32;
                xx[l] = xd[l].mul_add(xd[l], xx[l]);
            }
        }
        let mut best = [f32::INFINITY; LANES];
        for ((dj, t), &tt) in d.iter_mut().zip(&neg2t).zip(&tt) {
            let mut acc = [tt; LANES];
            for (xd, &t) in x.iter().zip(t) {
                for l in 0..LANES {
                    acc[l] = xd[l].mul_add(t, acc[l]);
                }
            }
            for l in 0..LANES {
                // Not `f32::min` (NaN rules): a NaN only leaves the pixel without candidates.
                best[l] = if acc[l] < best[l] { acc[l] } else { best[l] };
            }
            *dj = acc;
        }
        let mut threshold = [0.0f32; LANES];
        for l in 0..LANES {
            let r = xx[l].sqrt() + t_max;
            threshold[l] = best[l] + 2.0 * bound * r * r;
        }
        // The candidates of each lane: how many, and the last one.
        let mut n = [0u32; LANES];
        let mut last = [0u32; LANES];
        for (j, dj) in d.iter().enumerate() {
            for l in 0..LANES {
                let c = dj[l] <= threshold[l];
                n[l] += u32::from(c);
                last[l] = if c { j as u32 } else { last[l] };
            }
        }
        for (l, px) in block.chunks_exact(dim).enumerate() {
            let j = if n[l] == 1 {
                last[l] as usize
            } else if n[l] == 0 {
                // Only for values the screening cannot order (NaN, overflow): search them all.
                textons.nearest(px).0
            } else {
                let mut arg = (0, f64::INFINITY);
                for (j, dj) in d.iter().enumerate() {
                    if dj[l] <= threshold[l] {
                        let e = squared_distance(&centres[j * dim..(j + 1) * dim], px);
                        if e < arg.1 {
                            arg = (j, e);
                        }
                    }
                }
                arg.0
            };
            counts[j] += 1;
        }
    }
    for px in blocks.remainder().chunks_exact(dim) {
        counts[textons.nearest(px).0] += 1;
    }
    counts
}

/// The most coordinates the `f32` screening handles (the MR8 textons have 8); centres of fewer
/// are padded with zeros, of more searched directly.
const SCREENED_DIM: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The counts of the lane-parallel search equal those of `Textons::nearest` pixel by pixel,
    /// on random pixels (with a remainder of fewer than four) and on pixels equidistant from
    /// several textons (ties to the lower index).
    #[test]
    fn lane_search_is_the_nearest() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for &(k, dim, n) in &[(2, 1, 9), (16, 8, 1001), (64, 8, 4003), (5, 3, 2)] {
            let centres: Vec<f64> = (0..k * dim).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let textons = Textons::new(dim, centres, 0, 0.0).unwrap();
            let data: Vec<f64> = (0..n * dim).map(|_| rng.gen_range(-3.0..3.0)).collect();
            let mut expected = vec![0usize; k];
            for x in data.chunks_exact(dim) {
                expected[textons.nearest(x).0] += 1;
            }
            assert_eq!(counts(&data, &textons), expected);
            assert_eq!(counts_body(&data, &textons), expected);
        }
        // Two equal centres and pixels on both or between them: the lower index.
        let textons = Textons::new(2, vec![1.0, 1.0, 0.0, 0.0, 1.0, 1.0], 0, 0.0).unwrap();
        let data = [1.0, 1.0, 0.5, 0.5, 1.0, 1.0, 0.5, 0.5, 1.0, 1.0];
        assert_eq!(counts(&data, &textons), [5, 0, 0]);
    }

    /// Pixels a hair from the midpoint of two textons (and exactly on it), where the `f32`
    /// screening cannot tell the two apart and the exact comparison decides.
    #[test]
    fn near_ties_are_decided_exactly() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (k, dim) = (64, 8);
        let centres: Vec<f64> = (0..k * dim).map(|_| rng.gen_range(-2.0..2.0)).collect();
        let textons = Textons::new(dim, centres.clone(), 0, 0.0).unwrap();
        let mut data = Vec::new();
        for i in 0..4000 {
            let (a, b) = (rng.gen_range(0..k), rng.gen_range(0..k));
            let eps = [0.0, 1e-12, -1e-9, 3e-7, -1e-5][i % 5];
            for d in 0..dim {
                let mid = 0.5 * (centres[a * dim + d] + centres[b * dim + d]);
                data.push(mid + eps * (centres[a * dim + d] - centres[b * dim + d]));
            }
        }
        let mut expected = vec![0usize; k];
        for x in data.chunks_exact(dim) {
            expected[textons.nearest(x).0] += 1;
        }
        assert_eq!(counts(&data, &textons), expected);
        assert_eq!(counts_body(&data, &textons), expected);
    }
}
