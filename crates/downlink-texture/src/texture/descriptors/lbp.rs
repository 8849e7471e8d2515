//! Rotation-invariant uniform local binary patterns, `LBP^{riu2}_{P,R}` (Ojala, Pietikainen and
//! Maenpaa, "Multiresolution gray-scale and rotation invariant texture classification with local
//! binary patterns", IEEE PAMI 24(7), 2002, eq. 12).
//!
//! # The operator
//! Around each pixel `g_c` (row `r`, column `c`), `P` neighbours `g_p` are sampled on a circle of
//! radius `R`, at row `r - R sin(2 pi p / P)` and column `c + R cos(2 pi p / P)`
//! (`p = 0 .. P-1`, offsets rounded to 5 decimals), by bilinear interpolation, with `0` outside
//! the image. With `s_p = 1` if `g_p - g_c >= 0` and `0` otherwise, and `U` the number of changes
//! `s_p != s_{p+1}` for `p = 0 .. P-2`,
//!
//! ```text
//! LBP^{riu2}_{P,R} = sum_p s_p   if U <= 2 (a "uniform" pattern),
//!                    P + 1       otherwise,
//! ```
//!
//! a code in `0 ..= P + 1`. (The paper's `U` also counts the change from `s_{P-1}` to `s_0`;
//! it is even, and the one here is that count or one less, so `U <= 2` selects the same
//! patterns.) The sampling, the rounding of the offsets, the border and the order of every
//! floating-point operation are those of scikit-image's
//! `skimage.feature.local_binary_pattern(image, P, R, method="uniform")`, so that the codes agree
//! exactly: `bench/descriptors_skimage.py` checks it on real images.
//!
//! The descriptor of an image is the histogram of the codes, `P + 2` bins each the fraction of
//! pixels with that code, at every scale of [`LbpScale`], concatenated.
//!
//! # Complexity
//! `O(N P)` for `N` pixels per scale; the scales share nothing but the pass over the image (the
//! sample points of different radii differ), so the three default scales cost `O(48 N)`.

use super::super::GreyImage;
use serde::{Deserialize, Serialize};

/// One scale of the operator: `points` neighbours on a circle of `radius` pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LbpScale {
    /// Number of neighbours `P` (1 to [`MAX_LBP_POINTS`]).
    pub points: usize,
    /// Radius `R` in pixels (finite, `> 0`, at most [`MAX_LBP_RADIUS`]).
    pub radius: f64,
}

/// The largest number of neighbours of one scale: codes must fit in a byte.
pub const MAX_LBP_POINTS: usize = 64;

/// The largest radius of one scale, in pixels.
pub const MAX_LBP_RADIUS: f64 = 64.0;

/// The three scales of Ojala et al. (2002): `(P, R) = (8, 1), (16, 2), (24, 3)`.
pub const DEFAULT_LBP_SCALES: [LbpScale; 3] = [
    LbpScale { points: 8, radius: 1.0 },
    LbpScale { points: 16, radius: 2.0 },
    LbpScale { points: 24, radius: 3.0 },
];

impl LbpScale {
    /// Number of histogram bins, `P + 2`.
    pub fn bins(&self) -> usize {
        self.points + 2
    }

    /// `true` for `1 <= P <= 64` and a finite radius in `(0, 64]`.
    pub fn is_valid(&self) -> bool {
        (1..=MAX_LBP_POINTS).contains(&self.points)
            && self.radius.is_finite()
            && self.radius > 0.0
            && self.radius <= MAX_LBP_RADIUS
    }

    /// The neighbour offsets `(row, column)`, rounded to 5 decimals as scikit-image rounds them
    /// (`numpy.round`: scale by `10^5`, round half to even, divide).
    fn offsets(&self) -> Vec<(f64, f64)> {
        let p = self.points as f64;
        (0..self.points)
            .map(|i| {
                let angle = 2.0 * std::f64::consts::PI * i as f64 / p;
                (round5(-self.radius * angle.sin()), round5(self.radius * angle.cos()))
            })
            .collect()
    }
}

fn round5(x: f64) -> f64 {
    (x * 1e5).round_ties_even() / 1e5
}

/// Where neighbour `i` samples along one axis, for every position `x` of that axis:
/// `v = x + offset_i` as a float, `floor(v) = x + lo_i`, `ceil(v) = x + hi_i` and the fraction
/// `v - floor(v)`, exactly as a per-pixel computation gives it (the fraction depends on `x` in
/// its last bits). `floor(x + o) = x + floor(o)` holds because `o` has 5 decimals and `x` is
/// far below `2^30`: the rounding of the sum (under `2^-22`) cannot cross an integer.
struct Axis {
    /// `floor(offset_i)` and `ceil(offset_i)` per neighbour.
    lo: Vec<i64>,
    hi: Vec<i64>,
    /// `frac[i * n + x]`.
    frac: Vec<f64>,
}

impl Axis {
    fn new(n: usize, offsets: &[f64]) -> Axis {
        let lo = offsets.iter().map(|o| o.floor() as i64).collect();
        let hi = offsets.iter().map(|o| o.ceil() as i64).collect();
        let mut frac = Vec::with_capacity(n * offsets.len());
        for &o in offsets {
            for x in 0..n {
                let v = x as f64 + o;
                debug_assert_eq!(v.floor() as i64, x as i64 + o.floor() as i64);
                frac.push(v - v.floor());
            }
        }
        Axis { lo, hi, frac }
    }
}

/// The `LBP^{riu2}_{P,R}` code of every pixel, row-major (see the [module docs](self)).
///
/// A pixel on a flat patch has every neighbour equal to it, so all `s_p = 1` and its code is
/// `P`; at the border the missing neighbours count as `0`:
///
/// ```
/// use downlink_texture::texture::descriptors::lbp::{codes, LbpScale};
/// use downlink_texture::texture::GreyImage;
/// let flat = GreyImage::new(5, 5, vec![0.5; 25]).unwrap();
/// let c = codes(&flat, LbpScale { points: 8, radius: 1.0 });
/// assert_eq!(c[2 * 5 + 2], 8); // the centre: uniform, all eight bits set
/// assert_eq!(c[0], 3); // a corner sees three neighbours, five zeros: uniform, 3 bits
/// ```
///
/// # Panics
/// Never for a scale that [`LbpScale::is_valid`]; an invalid one gives codes that mean nothing
/// (it is checked where scales enter, in the descriptor parameters).
pub fn codes(img: &GreyImage, scale: LbpScale) -> Vec<u8> {
    #[cfg(target_arch = "x86_64")]
    if let Some(cpu) = crate::texture::strip::Avx2Fma::detect() {
        if std::arch::is_x86_feature_detected!("popcnt") {
            // SAFETY: `cpu` proves the processor has AVX2 and the check above POPCNT, the only
            // requirements of `codes_avx2`.
            return unsafe { codes_avx2(cpu, img, scale) };
        }
    }
    codes_body(img, scale)
}

/// [`codes_body`] compiled for AVX2 and POPCNT: four columns per 256-bit register in the loop
/// over a tile, the bit counts of the codes as one instruction.
///
/// # Safety
/// `_cpu` proves that the processor has AVX2, and the caller has checked POPCNT, which
/// `#[target_feature]` requires of the caller; nothing else (the body is safe code, and no
/// multiply-add is fused: Rust never contracts `a * b + c`, so the codes are those of the plain
/// build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
unsafe fn codes_avx2(
    _cpu: crate::texture::strip::Avx2Fma,
    img: &GreyImage,
    scale: LbpScale,
) -> Vec<u8> {
    codes_body(img, scale)
}

#[inline(always)]
fn codes_body(img: &GreyImage, scale: LbpScale) -> Vec<u8> {
    let offsets = scale.offsets();
    let p = scale.points.min(MAX_LBP_POINTS);
    let (w, h) = (img.width(), img.height());
    // A zero border wider than the radius: every sample reads inside the buffer, and the
    // border reads the 0 of scikit-image's constant mode.
    let pad = scale.radius.clamp(0.0, MAX_LBP_RADIUS).ceil() as usize + 1;
    let pw = w + 2 * pad;
    let mut padded = vec![0.0; pw * (h + 2 * pad)];
    for (r, row) in img.data().chunks_exact(w.max(1)).enumerate() {
        padded[(r + pad) * pw + pad..][..w].copy_from_slice(row);
    }
    let row_offsets: Vec<f64> = offsets.iter().map(|o| o.0).collect();
    let col_offsets: Vec<f64> = offsets.iter().map(|o| o.1).collect();
    let rows = Axis::new(h, &row_offsets);
    let cols = Axis::new(w, &col_offsets);
    let at = |x: usize, d: i64| (x as i64 + d + pad as i64) as usize;
    let transitions = if p > 1 { (1u64 << (p - 1)) - 1 } else { 0 };
    let mut out = Vec::with_capacity(w * h);
    // Per neighbour, for the current row: where its four corners start in `padded` (column 0)
    // and its row fraction.
    let mut taps = vec![([0usize; 4], 0.0f64); p];
    let code = |b: u64| {
        let changes = ((b ^ (b >> 1)) & transitions).count_ones();
        if changes <= 2 {
            b.count_ones() as u8
        } else {
            (p + 1) as u8
        }
    };
    for r in 0..h {
        for (i, tap) in taps.iter_mut().enumerate() {
            let (top_row, bottom_row) = (at(r, rows.lo[i]) * pw, at(r, rows.hi[i]) * pw);
            let (left, right) = (at(0, cols.lo[i]), at(0, cols.hi[i]));
            *tap = (
                [top_row + left, top_row + right, bottom_row + left, bottom_row + right],
                rows.frac[i * h + r],
            );
        }
        let centre = &img.data()[r * w..][..w];
        // A tile of columns at a time, all neighbours of the tile before the next, so that the
        // tile's bits stay in registers; the corners of each neighbour's samples are
        // contiguous runs of the padded image, and the loop over the tile's lanes vectorises.
        // The columns after the last whole tile go one by one.
        let tiles = w / TILE * TILE;
        for c0 in (0..tiles).step_by(TILE) {
            let bits = tile_bits::<TILE>(&padded, &taps, &cols.frac, w, centre, c0);
            out.extend(bits.iter().map(|&b| code(b)));
        }
        for c0 in tiles..w {
            let [bits] = tile_bits::<1>(&padded, &taps, &cols.frac, w, centre, c0);
            out.push(code(bits));
        }
    }
    out
}

/// The neighbour bits `s_p` (bit `p`) of the `N` pixels of a row at columns `c0..c0 + N`:
/// `taps[p]` holds where neighbour `p`'s four corners start in `padded` for this row, and its
/// row fraction; `frac[p w + c]` its column fraction at column `c`.
#[inline(always)]
fn tile_bits<const N: usize>(
    padded: &[f64],
    taps: &[([usize; 4], f64)],
    frac: &[f64],
    w: usize,
    centre: &[f64],
    c0: usize,
) -> [u64; N] {
    let run = |v: &[f64], start: usize| -> [f64; N] {
        let mut out = [0.0; N];
        out.copy_from_slice(&v[start..start + N]);
        out
    };
    let x = run(centre, c0);
    let mut bits = [0u64; N];
    for (i, &(corner, dr)) in taps.iter().enumerate() {
        let (tl, tr) = (run(padded, corner[0] + c0), run(padded, corner[1] + c0));
        let (bl, br) = (run(padded, corner[2] + c0), run(padded, corner[3] + c0));
        let fc = run(frac, i * w + c0);
        for l in 0..N {
            let dc = fc[l];
            let top = (1.0 - dc) * tl[l] + dc * tr[l];
            let bottom = (1.0 - dc) * bl[l] + dc * br[l];
            let v = (1.0 - dr) * top + dr * bottom;
            bits[l] |= u64::from(v - x[l] >= 0.0) << i;
        }
    }
    bits
}

/// Columns whose codes are computed together (two 256-bit registers of `f64` per value;
/// measured faster than one, though some of the tile's values then live on the stack).
const TILE: usize = 8;

/// The code histogram of one scale: `P + 2` fractions of the pixels (all zeros for an empty
/// image).
pub fn histogram(img: &GreyImage, scale: LbpScale) -> Vec<f64> {
    let mut counts = vec![0usize; scale.bins()];
    let c = codes(img, scale);
    for &v in &c {
        counts[usize::from(v)] += 1;
    }
    // Counts below 2^53 are exact in f64: the same fractions as summing 1.0 per pixel.
    let n = c.len().max(1) as f64;
    counts.iter().map(|&k| k as f64 / n).collect()
}

/// The histograms of every scale, concatenated (`sum (P + 2)` values; 54 for
/// [`DEFAULT_LBP_SCALES`]).
pub fn multiscale_histogram(img: &GreyImage, scales: &[LbpScale]) -> Vec<f64> {
    scales.iter().flat_map(|&s| histogram(img, s)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    // The direct per-pixel computation (floor, ceil and bounds per sample), the oracle of the
    // table-driven [`codes`].
    /// The pixel at `(r, c)`, `0` outside the image.
    fn pixel(img: &GreyImage, r: i64, c: i64) -> f64 {
        let (h, w) = (img.height() as i64, img.width() as i64);
        if r < 0 || c < 0 || r >= h || c >= w {
            0.0
        } else {
            img.data()[r as usize * w as usize + c as usize]
        }
    }

    /// Bilinear interpolation at `(r, c)` with `0` outside, in scikit-image's order of operations.
    fn bilinear(img: &GreyImage, r: f64, c: f64) -> f64 {
        let (r0, c0) = (r.floor(), c.floor());
        let (r1, c1) = (r.ceil(), c.ceil());
        let (dr, dc) = (r - r0, c - c0);
        let (r0, c0, r1, c1) = (r0 as i64, c0 as i64, r1 as i64, c1 as i64);
        let top = (1.0 - dc) * pixel(img, r0, c0) + dc * pixel(img, r0, c1);
        let bottom = (1.0 - dc) * pixel(img, r1, c0) + dc * pixel(img, r1, c1);
        (1.0 - dr) * top + dr * bottom
    }

    fn codes_direct(img: &GreyImage, scale: LbpScale) -> Vec<u8> {
        let offsets = scale.offsets();
        let p = scale.points;
        let mut out = Vec::new();
        for r in 0..img.height() {
            for c in 0..img.width() {
                let centre = img.data()[r * img.width() + c];
                let bits: Vec<bool> = offsets
                    .iter()
                    .map(|&(dr, dc)| bilinear(img, r as f64 + dr, c as f64 + dc) - centre >= 0.0)
                    .collect();
                let changes = bits.windows(2).filter(|w| w[0] != w[1]).count();
                let ones = bits.iter().filter(|&&b| b).count();
                out.push(if changes <= 2 { ones } else { p + 1 } as u8);
            }
        }
        out
    }

    /// Random images with few grey levels (ties everywhere) and fine steps, at several scales
    /// and sizes (down to 1 x 1): the tables give the direct computation's codes exactly.
    #[test]
    fn tables_match_the_direct_computation() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let scales = [(8, 1.0), (16, 2.0), (24, 3.0), (4, 1.0), (12, 1.5), (1, 0.5), (64, 5.0)];
        for t in 0..40 {
            let (w, h) = (rng.gen_range(1..30), rng.gen_range(1..30));
            let levels = [2, 3, 256][t % 3];
            let data = (0..w * h).map(|_| rng.gen_range(0..levels) as f64 / 255.0).collect();
            let img = GreyImage::new(w, h, data).unwrap();
            for &(points, radius) in &scales {
                let s = LbpScale { points, radius };
                let direct = codes_direct(&img, s);
                assert_eq!(codes(&img, s), direct, "{w}x{h} P={points} R={radius}");
                assert_eq!(codes_body(&img, s), direct, "{w}x{h} P={points} R={radius}");
            }
        }
    }

    /// The patterns by brute force over every sign vector of `P = 8`: the count of uniform
    /// patterns with the wrap-around change counted (the paper's `U`) equals the count here.
    #[test]
    fn uniform_rule_matches_the_papers() {
        for m in 0u32..256 {
            let s: Vec<bool> = (0..8).map(|i| m >> i & 1 == 1).collect();
            let open = s.windows(2).filter(|w| w[0] != w[1]).count();
            let wrap = open + usize::from(s[7] != s[0]);
            assert_eq!(open <= 2, wrap <= 2, "pattern {m:08b}");
        }
    }

    #[test]
    fn default_offsets_are_the_published_ones() {
        let o = LbpScale { points: 8, radius: 1.0 }.offsets();
        assert_eq!(o[0], (0.0, 1.0));
        assert_eq!(o[2], (-1.0, 0.0));
        // 1/sqrt(2) rounded to 5 decimals, as scikit-image rounds it.
        let s = 70711.0 / 1e5;
        assert_eq!(o[1], (-s, s));
        let bins: usize = DEFAULT_LBP_SCALES.iter().map(LbpScale::bins).sum();
        assert_eq!(bins, 54);
    }

    /// A vertical step edge, with `P = 4, R = 1` (integer offsets, so no interpolation): on
    /// the dark side every neighbour is `>=` the centre; on the bright side the left one is
    /// darker, which leaves three bits, a uniform pattern.
    #[test]
    fn step_edge_codes() {
        let w = 6;
        let img =
            GreyImage::new(w, 5, (0..30).map(|i| if i % w < 3 { 0.0 } else { 1.0 }).collect())
                .unwrap();
        let scale = LbpScale { points: 4, radius: 1.0 };
        assert_eq!(scale.offsets(), [(-0.0, 1.0), (-1.0, 0.0), (-0.0, -1.0), (1.0, 0.0)]);
        let c = codes(&img, scale);
        assert_eq!(c[2 * w + 2], 4);
        assert_eq!(c[2 * w + 3], 3);
        // The top-right corner (bright): right and up are outside (0), left and down are
        // bright: bits 0, 0, 1, 1, one change, two bits.
        assert_eq!(c[w - 1], 2);
        let h = histogram(&img, scale);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(h.len(), 6);
    }
}
