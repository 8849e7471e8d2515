//! The element-wise loops of the FFT convolution on strips ([`Z8`]: eight `f32` lanes in split
//! format): spectrum products, the 8x8 transposes between the two transform passes, the MR8
//! maxima and the Weber normalisation (in `f64`, from the `f32` responses).
//!
//! Each loop is written once, lane by lane, and compiled twice: for x86-64 processors with AVX2
//! and FMA (detected at run time: [`Avx2Fma`]), where the compiler turns the lanes
//! into vector instructions, and plain. Both builds do **the same floating-point operations in
//! the same order**, so they give the same bits (the tests below check this on random data):
//!
//! ```text
//! Products::direct:         z[i] = x[i] g[i]
//! Products::mirrored:       z[i] = conj(x[-i]) s g[-i]   (index mod n; s = +-1, the pair's parity)
//! Products::mirrored_full:  z[i] = conj(x[-i]) g[i]      (a full-plane pair: g its mirror strip)
//! abs_max_block:            m[i] = max(|Re v[i]|, |Im v[i]|)            (first orientation)
//!                           m[i] = max(m[i], |Re v[i]|, |Im v[i]|)      (the others)
//! ```
//!
//! with the complex product [`Z8::mul`] (the strip FFTs' twiddle product),
//! `(a + ib)(c + id) = fma(a, c, -(b d)) + i fma(a, d, b c)`, one rounding less than
//! `num_complex`'s `Mul`, and its conjugate form `conj(a + ib)(c + id) = fma(a, c, b d) +
//! i fma(a, d, -(b c))`. The mirrored product reads the half-plane spectra of real signals at
//! `-k` (`X(-k) = conj X(k)`). Each is `O(n)`; they are memory bound.

use super::strip::{Lanes, LANES, Z8};
use std::mem::MaybeUninit;

use super::strip::Avx2Fma;

/// `conj(a + ib)(c + id) = fma(a, c, b d) + i fma(a, d, -(b c))`.
#[inline(always)]
fn cmul_conj(x: &Z8, g: &Z8) -> Z8 {
    let mut z = Z8::default();
    for l in 0..LANES {
        z.re[l] = x.re[l].mul_add(g.re[l], x.im[l] * g.im[l]);
        z.im[l] = x.re[l].mul_add(g.im[l], -(x.im[l] * g.re[l]));
    }
    z
}

/// The product strips that the first pass of a column transform reads, element by element
/// ([`super::strip::StripFft::process_with`]): `x` the image spectrum's strip, `g` the pair's,
/// all of one length `n` (checked once here, so that the element reads need no checks).
#[derive(Clone, Copy)]
pub(crate) struct Products<'a> {
    x: &'a [Z8],
    g: &'a [Z8],
}

impl<'a> Products<'a> {
    /// The strips `x` and `g` (panics unless of the same length).
    pub(crate) fn new(x: &'a [Z8], g: &'a [Z8]) -> Products<'a> {
        assert_eq!(x.len(), g.len(), "product strips of different lengths");
        Products { x, g }
    }

    /// # Safety
    /// `i < n`.
    #[inline(always)]
    unsafe fn at(&self, i: usize) -> (&Z8, &Z8) {
        debug_assert!(i < self.x.len());
        // SAFETY: i < n = x.len() = g.len() (the caller's contract, and `new`).
        unsafe { (self.x.get_unchecked(i), self.g.get_unchecked(i)) }
    }

    /// `x[i] g[i]`.
    ///
    /// # Safety
    /// `i < n`.
    #[inline(always)]
    pub(crate) unsafe fn direct(&self, i: usize) -> Z8 {
        // SAFETY: the caller's contract.
        let (x, g) = unsafe { self.at(i) };
        // The portable lane code, vectorised by the compiler in the AVX2 build of the transform.
        x.mul::<false>(g)
    }

    /// `conj(x[-i]) s g[-i]` (index mod `n`, `s = +-1`): the columns `pw - m` of a pair stored
    /// as a half plane.
    ///
    /// # Safety
    /// `i < n`.
    #[inline(always)]
    pub(crate) unsafe fn mirrored(&self, s: f32, i: usize) -> Z8 {
        // SAFETY: n - i < n for 0 < i < n (the caller's contract).
        let (x, g) = unsafe { self.at(if i == 0 { 0 } else { self.x.len() - i }) };
        cmul_conj(x, &signed(g, s))
    }

    /// `conj(x[-i]) g[i]`: the columns `pw - m` of a pair stored as a full plane (`g` then its
    /// stored mirror strip).
    ///
    /// # Safety
    /// `i < n`.
    #[inline(always)]
    pub(crate) unsafe fn mirrored_full(&self, i: usize) -> Z8 {
        // SAFETY: i < n and n - i < n for 0 < i < n (the caller's contract).
        let (x, _) = unsafe { self.at(if i == 0 { 0 } else { self.x.len() - i }) };
        let (_, g) = unsafe { self.at(i) };
        cmul_conj(x, g)
    }
}

/// `s g` (exact for `s = +-1`).
#[inline(always)]
fn signed(g: &Z8, s: f32) -> Z8 {
    let mut z = *g;
    for l in 0..LANES {
        z.re[l] *= s;
        z.im[l] *= s;
    }
    z
}

/// Copies elements `y0..y0 + ny` of the strip `col` (lanes: columns `kx[l]` of the plane;
/// `None` for a lane that is not kept) into the row-block strips `t` (`ceil(ny / 8)` blocks of
/// `pw` elements, lanes: rows): `t[(r / 8) pw + kx[l]].{re,im}[r % 8] = col[y0 + r].{re,im}[l]`.
/// The lanes of rows `r >= ny` in the last block are set to zero. `O(ny)`.
pub(crate) fn scatter_rows(
    t: &mut [Z8],
    pw: usize,
    kx: [Option<usize>; LANES],
    col: &[Z8],
    rows: (usize, usize),
) {
    let (y0, ny) = rows;
    assert!(y0 + ny <= col.len(), "scatter_rows: rows outside the strip");
    assert!(kx.iter().flatten().all(|&k| k < pw), "scatter_rows: column outside the plane");
    assert!(t.len() >= ny.div_ceil(LANES) * pw, "scatter_rows: plane too small");
    for (b, block) in t.chunks_exact_mut(pw).take(ny.div_ceil(LANES)).enumerate() {
        let r0 = b * LANES;
        #[cfg(target_arch = "x86_64")]
        if r0 + LANES <= ny {
            if let Some(cpu) = Avx2Fma::detect() {
                // SAFETY: `cpu` proves AVX; rows y0 + r0 + 0..8 <= y0 + ny are in `col`.
                unsafe { avx::transpose_into(cpu, block, kx, &col[y0 + r0..][..LANES]) };
                continue;
            }
        }
        let rows: [Z8; LANES] =
            std::array::from_fn(|i| if r0 + i < ny { col[y0 + r0 + i] } else { Z8::default() });
        for (l, k) in kx.iter().enumerate() {
            if let Some(k) = *k {
                block[k] = Z8 {
                    re: std::array::from_fn(|i| rows[i].re[l]),
                    im: std::array::from_fn(|i| rows[i].im[l]),
                };
            }
        }
    }
}

/// The running MR8 maximum over orientations, lane by lane: `m[i] = max(|Re v[i]|, |Im v[i]|)`
/// when `first`, else `m[i] = max(m[i], |Re v[i]|, |Im v[i]|)` (`m` and `v` of the same length).
pub(crate) fn abs_max_block(m: &mut [Lanes], v: &[Z8], first: bool) {
    assert_eq!(m.len(), v.len(), "abs_max_block: lengths differ");
    #[cfg(target_arch = "x86_64")]
    if let Some(cpu) = Avx2Fma::detect() {
        // SAFETY: `cpu` proves AVX2 and FMA.
        unsafe { avx::abs_max_block(cpu, m, v, first) };
        return;
    }
    for (m, v) in m.iter_mut().zip(v) {
        for l in 0..LANES {
            let a = v.re[l].abs().max(v.im[l].abs());
            m[l] = if first || a > m[l] { a } else { m[l] };
        }
    }
}

/// Weber-normalised MR8 vectors of one row block: for column `c < w` and lane (row) `l < rows`,
/// `out[(l w + c) 8 + k] = F_k` with `F = contrast_normalise(scale [maxima[0][c][l], ...,
/// maxima[5][c][l], Re gl[c][l], Im gl[c][l]])` (the six orientation maxima, then the Gaussian
/// and LoG responses of the last pair). Computes exactly what
/// [`super::weber::contrast_normalise`] computes, the same operations in the same order in each
/// lane. Every element of `out` (`rows w 8` of them) is written, so it may start
/// uninitialised. `O(w)`.
pub(crate) fn weber_block(
    maxima: [&[Lanes]; 6],
    gl: &[Z8],
    scale: f64,
    rows: usize,
    out: &mut [MaybeUninit<f64>],
) {
    #[cfg(target_arch = "x86_64")]
    if let Some(cpu) = Avx2Fma::detect() {
        // SAFETY: `cpu` proves AVX2 and FMA.
        unsafe { avx::weber_block(cpu, maxima, gl, scale, rows, out) };
        return;
    }
    weber_body(maxima, gl, scale, rows, out);
}

/// The loop of [`weber_block`], lane by lane so that it vectorises.
#[inline(always)]
fn weber_body(
    maxima: [&[Lanes]; 6],
    gl: &[Z8],
    scale: f64,
    rows: usize,
    out: &mut [MaybeUninit<f64>],
) {
    const K: usize = super::weber::MR8_CHANNELS;
    let w = gl.len();
    assert!(maxima.iter().all(|m| m.len() == w), "weber_block: maxima shape");
    assert!(rows <= LANES && out.len() == rows * w * K, "weber_block: output shape");
    for c in 0..w {
        let mut f = [[0.0; LANES]; K];
        let mut ss = [-0.0; LANES];
        for (k, fk) in f.iter_mut().enumerate() {
            for l in 0..LANES {
                fk[l] = f64::from(match k {
                    6 => gl[c].re[l],
                    7 => gl[c].im[l],
                    _ => maxima[k][c][l],
                }) * scale;
                ss[l] += fk[l] * fk[l];
            }
        }
        // `weber_factor` lane by lane: its square root and divisions as whole-block
        // operations (correctly rounded either way) and only the logarithm per lane.
        let mut len = [0.0; LANES];
        let mut x = [0.0; LANES];
        for l in 0..LANES {
            len[l] = ss[l].sqrt();
            x[l] = len[l] / super::weber::WEBER_L0;
        }
        let mut factor = [0.0; LANES];
        for l in 0..rows {
            factor[l] = super::weber::weber_log(x[l]);
        }
        for l in 0..LANES {
            factor[l] /= len[l];
        }
        // A vector of length 0 becomes +0 (its factor is 0 / 0; not `f * 0`, could be -0).
        for l in 0..rows {
            let v = &mut out[(l * w + c) * K..(l * w + c + 1) * K];
            for k in 0..K {
                v[k].write(if len[l] > 0.0 { f[k][l] * factor[l] } else { 0.0 });
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    //! AVX2 + FMA versions: one 256-bit register holds the eight lanes of a real or imaginary
    //! part. The same operations as the plain code (`_mm256_fmadd_ps` is `mul_add`, exactly).
    use super::{Avx2Fma, Lanes, Z8};
    use std::arch::x86_64::*;

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn load(v: &Lanes) -> __m256 {
        // SAFETY: eight f32 in bounds.
        unsafe { _mm256_loadu_ps(v.as_ptr()) }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn store(v: &mut Lanes, x: __m256) {
        // SAFETY: eight f32 in bounds.
        unsafe { _mm256_storeu_ps(v.as_mut_ptr(), x) }
    }

    /// [`super::weber_body`] compiled for AVX2 and FMA (the compiler vectorises the lanes; the
    /// values are those of the plain build).
    ///
    /// # Safety
    /// `_cpu` proves AVX2 and FMA, which `#[target_feature]` requires of the caller; nothing
    /// else is required (the body is the plain code's, whose slices are checked).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn weber_block(
        _cpu: Avx2Fma,
        maxima: [&[Lanes]; 6],
        gl: &[Z8],
        scale: f64,
        rows: usize,
        out: &mut [std::mem::MaybeUninit<f64>],
    ) {
        super::weber_body(maxima, gl, scale, rows, out)
    }

    /// [`super::abs_max_block`] with 256-bit AND and MAX (the same values as the plain loop).
    ///
    /// # Safety
    /// `_cpu` proves AVX2 and FMA, which `#[target_feature]` requires of the caller; nothing
    /// else is required (the loop zips `m` with `v`, so it never reads past either).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn abs_max_block(_cpu: Avx2Fma, m: &mut [Lanes], v: &[Z8], first: bool) {
        let abs = _mm256_castsi256_ps(_mm256_set1_epi32(i32::MAX));
        for (m, v) in m.iter_mut().zip(v) {
            let re = _mm256_and_ps(load(&v.re), abs);
            let im = _mm256_and_ps(load(&v.im), abs);
            // maxps(a, b) is `a > b ? a : b`: f32::max for these (non-NaN, non-negative)
            // values, and the plain code's rule for the running maximum.
            let a = _mm256_max_ps(re, im);
            store(m, if first { a } else { _mm256_max_ps(a, load(m)) });
        }
    }

    /// `block[kx[l]].{re,im}[i] = rows[i].{re,im}[l]` for the lanes with a column: two 8x8
    /// transposes (exact copies) with 256-bit unpacks, shuffles and lane permutes.
    ///
    /// # Safety
    /// `_cpu` proves AVX, which `#[target_feature]` requires of the caller; `rows` has eight
    /// elements and every `kx[l]` is inside `block` (checked by the caller; indexing checks
    /// them again).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn transpose_into(
        _cpu: Avx2Fma,
        block: &mut [Z8],
        kx: [Option<usize>; super::LANES],
        rows: &[Z8],
    ) {
        for im in [false, true] {
            let r: [__m256; 8] =
                std::array::from_fn(|i| load(if im { &rows[i].im } else { &rows[i].re }));
            let t0 = _mm256_unpacklo_ps(r[0], r[1]);
            let t1 = _mm256_unpackhi_ps(r[0], r[1]);
            let t2 = _mm256_unpacklo_ps(r[2], r[3]);
            let t3 = _mm256_unpackhi_ps(r[2], r[3]);
            let t4 = _mm256_unpacklo_ps(r[4], r[5]);
            let t5 = _mm256_unpackhi_ps(r[4], r[5]);
            let t6 = _mm256_unpacklo_ps(r[6], r[7]);
            let t7 = _mm256_unpackhi_ps(r[6], r[7]);
            let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
            let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
            let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
            let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
            let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
            let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
            let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
            let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
            let c = [
                _mm256_permute2f128_ps::<0x20>(u0, u4),
                _mm256_permute2f128_ps::<0x20>(u1, u5),
                _mm256_permute2f128_ps::<0x20>(u2, u6),
                _mm256_permute2f128_ps::<0x20>(u3, u7),
                _mm256_permute2f128_ps::<0x31>(u0, u4),
                _mm256_permute2f128_ps::<0x31>(u1, u5),
                _mm256_permute2f128_ps::<0x31>(u2, u6),
                _mm256_permute2f128_ps::<0x31>(u3, u7),
            ];
            for (l, k) in kx.iter().enumerate() {
                if let Some(k) = *k {
                    let dst = &mut block[k];
                    store(if im { &mut dst.im } else { &mut dst.re }, c[l]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(n: usize, seed: u64) -> Vec<Z8> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut lane = || std::array::from_fn(|_| rng.gen_range(-2.0..2.0));
        (0..n).map(|_| Z8 { re: lane(), im: lane() }).collect()
    }

    type C = rustfft::num_complex::Complex<f64>;
    fn lane(z: &Z8, l: usize) -> C {
        C::new(f64::from(z.re[l]), f64::from(z.im[l]))
    }

    #[test]
    fn products_follow_their_definitions() {
        // The oracle: num_complex's products (two roundings per part; ours fuse one).
        let n = 37;
        let (x, g) = (random(n, 1), random(n, 2));
        let p = Products::new(&x, &g);
        for i in 0..n {
            let j = (n - i) % n;
            // SAFETY: i < n.
            let (d, mp, mm, mf) = unsafe {
                (p.direct(i), p.mirrored(1.0, i), p.mirrored(-1.0, i), p.mirrored_full(i))
            };
            for l in 0..LANES {
                let close = |a: C, b: C| (a - b).norm() <= 1e-6 * 8.0;
                assert!(close(lane(&d, l), lane(&x[i], l) * lane(&g[i], l)));
                let m = lane(&x[j], l).conj() * lane(&g[j], l);
                assert!(close(lane(&mp, l), m) && close(lane(&mm, l), -m));
                assert!(close(lane(&mf, l), lane(&x[j], l).conj() * lane(&g[i], l)));
            }
        }
    }

    #[test]
    fn scatter_is_the_transpose_it_claims() {
        let (pw, ph, y0, ny) = (11, 27, 2, 13);
        let col = random(ph, 3);
        let kx = [Some(4), None, Some(0), Some(10), Some(7), None, Some(1), Some(9)];
        let mut t = random(2 * pw, 4);
        let before = t.clone();
        scatter_rows(&mut t, pw, kx, &col, (y0, ny));
        for b in 0..2 {
            for c in 0..pw {
                for i in 0..LANES {
                    let r = b * LANES + i;
                    let lane_of = kx.iter().position(|&k| k == Some(c));
                    let got = lane(&t[b * pw + c], i);
                    let want = match lane_of {
                        Some(l) if r < ny => lane(&col[y0 + r], l),
                        Some(_) => C::default(),
                        None => lane(&before[b * pw + c], i),
                    };
                    assert_eq!(got, want, "block {b}, column {c}, row lane {i}");
                }
            }
        }
    }

    #[test]
    fn vectorised_and_plain_maxima_agree_bit_for_bit() {
        // The strip FFT's test checks the products read through its first pass.
        let n = 29;
        let x = random(n, 5);
        let mut m: Vec<Lanes> = random(n, 7).iter().map(|z| z.re).collect();
        let want: Vec<Lanes> = m
            .iter()
            .zip(&x)
            .map(|(m, v)| {
                std::array::from_fn(|l| {
                    let a = v.re[l].abs().max(v.im[l].abs());
                    if a > m[l] {
                        a
                    } else {
                        m[l]
                    }
                })
            })
            .collect();
        abs_max_block(&mut m, &x, false);
        assert_eq!(m, want);
    }

    #[test]
    fn weber_blocks_match_contrast_normalise_bit_for_bit() {
        let w = 9;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let mut maxima: Vec<Vec<Lanes>> = (0..6)
            .map(|_| (0..w).map(|_| std::array::from_fn(|_| rng.gen_range(0.0..3.0))).collect())
            .collect();
        // A zero vector (every channel 0 at column 4, lane 1) and a tiny one (ln_1p branch).
        let mut gl = random(w, 9);
        for m in maxima.iter_mut() {
            m[4][1] = 0.0;
            m[5][2] = 1e-6;
        }
        gl[4].re[1] = 0.0;
        gl[4].im[1] = 0.0;
        gl[5].re[2] = 1e-6;
        gl[5].im[2] = -1e-6;
        let scale = 0.37;
        for rows in [8, 3] {
            let mut out = vec![MaybeUninit::new(f64::NAN); rows * w * 8];
            let m: [&[Lanes]; 6] = std::array::from_fn(|k| &maxima[k][..]);
            weber_block(m, &gl, scale, rows, &mut out);
            for l in 0..rows {
                for c in 0..w {
                    let mut want: Vec<f64> = (0..8)
                        .map(|k| {
                            f64::from(match k {
                                6 => gl[c].re[l],
                                7 => gl[c].im[l],
                                _ => maxima[k][c][l],
                            }) * scale
                        })
                        .collect();
                    super::super::weber::contrast_normalise(&mut want);
                    for k in 0..8 {
                        // SAFETY: weber_block wrote every element (they started as NaN anyway).
                        let got = unsafe { out[(l * w + c) * 8 + k].assume_init() };
                        assert_eq!(got.to_bits(), want[k].to_bits(), "row {l}, column {c}");
                    }
                }
            }
        }
    }
}
