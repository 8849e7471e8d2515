//! Texton histograms: the image descriptor of the seed paper and of Varma and Zisserman.
//!
//! Every pixel's response vector is assigned to its nearest texton (a *texton map*); the
//! normalised count of each texton is the histogram `h_j = #{pixels with texton j} / #pixels`.
//!
//! # Complexity
//! `O(N k D)` for `N` pixels, `k` textons of dimension `D` (four pixels at a time, one per SIMD
//! lane).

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
    let n = data.len() / textons.dim().max(1);
    let mut h: Vec<f64> = counts(data, textons).into_iter().map(|c| c as f64).collect();
    if n > 0 {
        h.iter_mut().for_each(|v| *v /= n as f64);
    }
    h
}

/// Pixels searched together, one per SIMD lane.
const LANES: usize = 4;

/// The number of pixels whose nearest texton is each texton, with AVX2 where the processor has
/// it.
fn counts(data: &[f64], textons: &Textons) -> Vec<usize> {
    #[cfg(target_arch = "x86_64")]
    if let Some(cpu) = super::strip::Avx2Fma::detect() {
        // SAFETY: `cpu` proves the processor has AVX2, the only requirement of `counts_avx2`.
        return unsafe { counts_avx2(cpu, data, textons) };
    }
    counts_body(data, textons)
}

/// [`counts_body`] compiled for AVX2 (four pixels in one 256-bit register).
///
/// # Safety
/// `_cpu` proves that the processor has AVX2, which `#[target_feature]` requires of the caller;
/// nothing else (the body is safe code).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn counts_avx2(_cpu: super::strip::Avx2Fma, data: &[f64], textons: &Textons) -> Vec<usize> {
    counts_body(data, textons)
}

/// The nearest texton of [`LANES`] pixels at a time: each squared distance is summed in the
/// order [`Textons::nearest`] sums it, `(((0 + e_0^2) + e_1^2) + ...)` with `e = c - x`, and a
/// texton replaces the best so far only when strictly nearer, so every pixel gets exactly the
/// texton (ties to the lower index) that [`Textons::nearest`] gives it; the lanes only run four
/// such searches side by side.
#[inline(always)]
fn counts_body(data: &[f64], textons: &Textons) -> Vec<usize> {
    let (k, dim) = (textons.k(), textons.dim().max(1));
    let mut counts = vec![0usize; k];
    let mut x = vec![[0.0; LANES]; dim];
    let mut blocks = data.chunks_exact(dim * LANES);
    for block in &mut blocks {
        for (l, px) in block.chunks_exact(dim).enumerate() {
            for (xd, &v) in x.iter_mut().zip(px) {
                xd[l] = v;
            }
        }
        let mut best = [f64::INFINITY; LANES];
        let mut arg = [0usize; LANES];
        for (j, c) in textons.centres().chunks_exact(dim).enumerate() {
            let mut acc = [0.0; LANES];
            for (xd, &cd) in x.iter().zip(c) {
                for l in 0..LANES {
                    let e = cd - xd[l];
                    acc[l] += e * e;
                }
            }
            for l in 0..LANES {
                if acc[l] < best[l] {
                    best[l] = acc[l];
                    arg[l] = j;
                }
            }
        }
        for &j in &arg {
            counts[j] += 1;
        }
    }
    for px in blocks.remainder().chunks_exact(dim) {
        counts[textons.nearest(px).0] += 1;
    }
    counts
}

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
}
