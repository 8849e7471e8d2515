//! The element-wise loops of the FFT convolution: spectrum products, the MR8 maxima and the
//! Weber normalisation of output rows.
//!
//! Each loop has a plain version and, on x86-64 processors with AVX2 (detected at run time), a
//! vectorised one that works on two complex numbers per instruction. The vectorised versions do
//! **the same floating-point operations in the same order** as the plain ones (no fused
//! multiply-add, which would round once instead of twice), so both give bit-identical results;
//! the tests below check this on random data. The plain versions are the reference:
//!
//! ```text
//! mul:                z[i] = x[i] g[i]
//! mul_conj_reversed:  z[0] = s conj(x[0]) g[0],   z[j] = s conj(x[n - j]) g[n - j]   (j >= 1)
//! mul_and_mirror:     both of the above from one pass over x and g
//! abs_max:            m[i] = max(|Re v[i]|, |Im v[i]|)              (first orientation)
//!                     m[i] = max(m[i], |Re v[i]|, |Im v[i]|)        (the others)
//! ```
//!
//! with the complex product `(a + ib)(c + id) = (ac - bd) + i(ad + bc)` rounded after each
//! multiplication and each addition (`num_complex`'s `Mul`). `mul_conj_reversed` reads the
//! half-plane spectra of real signals at `-k` (`X(-k) = conj X(k)`), `s = +-1` the parity of the
//! filter pair. Each is `O(n)`; they are memory bound once vectorised.

use rustfft::num_complex::Complex;
use std::mem::MaybeUninit;

type C = Complex<f64>;

/// Whether the vectorised loops can run here (checked once by the standard library, then a
/// cached flag).
#[inline]
pub(crate) fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `z[i] = x[i] g[i]` for `i < z.len()` (`x` and `g` at least as long).
#[inline]
pub(crate) fn mul(z: &mut [C], x: &[C], g: &[C], simd: bool) {
    let (x, g) = (&x[..z.len()], &g[..z.len()]);
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` is true only when `simd_available()` found AVX2; the lengths match.
        unsafe { avx::mul(z, x, g) };
        return;
    }
    let _ = simd;
    for ((z, x), g) in z.iter_mut().zip(x).zip(g) {
        *z = x * g;
    }
}

/// `z[0] = s conj(x[0]) g[0]`, `z[j] = s conj(x[n - j]) g[n - j]` for `j = 1..n`, `n = z.len()`
/// (`x` and `g` of length `n` too), `s` = `sign`. Plain only: the vectorised path computes it
/// inside [`mul_and_mirror`], and this is its reference.
#[inline]
pub(crate) fn mul_conj_reversed(z: &mut [C], x: &[C], g: &[C], sign: f64) {
    let n = z.len();
    assert!(x.len() == n && g.len() == n, "mul_conj_reversed: lengths differ");
    if n == 0 {
        return;
    }
    z[0] = x[0].conj() * g[0] * sign;
    let xg = x[1..].iter().rev().zip(g[1..].iter().rev());
    for (z, (x, g)) in z[1..].iter_mut().zip(xg) {
        *z = x.conj() * g * sign;
    }
}

/// Both products of a column and its mirror image in one pass over `x` and `g`:
/// `direct[i] = x[i] g[i]` ([`mul`]) and `mirror[j] = s conj(x[n - j]) g[n - j]`
/// ([`mul_conj_reversed`]), all of length `n`. Each input is read once for the two outputs.
#[inline]
pub(crate) fn mul_and_mirror(
    direct: &mut [C],
    mirror: &mut [C],
    x: &[C],
    g: &[C],
    sign: f64,
    simd: bool,
) {
    let n = direct.len();
    assert!(mirror.len() == n && x.len() == n && g.len() == n, "mul_and_mirror: lengths differ");
    #[cfg(target_arch = "x86_64")]
    if simd && n > 0 {
        mirror[0] = x[0].conj() * g[0] * sign;
        direct[0] = x[0] * g[0];
        // SAFETY: `simd` is true only when `simd_available()` found AVX2; the lengths match.
        unsafe { avx::mul_and_mirror_tail(direct, mirror, x, g, sign) };
        return;
    }
    mul(direct, x, g, simd);
    mul_conj_reversed(mirror, x, g, sign);
}

/// The running MR8 maximum over orientations: `m[i] = max(|Re v[i]|, |Im v[i]|)` when `first`,
/// else `m[i] = max(m[i], |Re v[i]|, |Im v[i]|)` (`m` and `v` of the same length).
#[inline]
pub(crate) fn abs_max(m: &mut [f64], v: &[C], first: bool, simd: bool) {
    assert_eq!(m.len(), v.len(), "abs_max: lengths differ");
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` is true only when `simd_available()` found AVX2; the lengths match.
        unsafe { avx::abs_max(m, v, first) };
        return;
    }
    let _ = simd;
    for (m, v) in m.iter_mut().zip(v) {
        let a = v.re.abs().max(v.im.abs());
        *m = if first || a > *m { a } else { *m };
    }
}

/// Copies rows `y0..y0 + ny` of `cols` (`ncols` columns of length `ph`, one after another)
/// into columns `kx..kx + ncols` of the row-major plane `t` (rows of length `pw`):
/// `t[r pw + kx + c] = cols[c ph + y0 + r]`. `O(ny ncols)`. (A vectorised version that moved
/// 2x2 blocks of complex numbers was no faster: the loop is bound by the caches.)
pub(crate) fn transpose_rows(
    t: &mut [C],
    pw: usize,
    kx: usize,
    cols: &[C],
    ph: usize,
    (y0, ny): (usize, usize),
) {
    let ncols = cols.len() / ph;
    assert!(cols.len() == ncols * ph && y0 + ny <= ph, "transpose_rows: column shape");
    assert!(kx + ncols <= pw && t.len() >= ny * pw, "transpose_rows: plane shape");
    for (r, row) in t.chunks_exact_mut(pw).take(ny).enumerate() {
        for (t, col) in row[kx..kx + ncols].iter_mut().zip(cols.chunks_exact(ph)) {
            *t = col[y0 + r];
        }
    }
}

/// One row of Weber-normalised MR8 vectors: `out[8 c + k] = F_k` for pixel `c`, with
/// `F = contrast_normalise(scale [maxima[0][c], ..., maxima[5][c], Re gl[c], Im gl[c]])`
/// (the six orientation maxima, then the Gaussian and LoG responses of the pair packed as one
/// complex number). Computes exactly what [`super::mr8::contrast_normalise`] computes, four
/// pixels at a time (the same operations in the same order in each lane, so the vectorised
/// build gives the same bits). Every element of `out` is written (it may start uninitialised, so
/// that the caller need not zero-fill the output first). `O(w)` for `w` pixels.
pub(crate) fn weber_row(
    maxima: [&[f64]; 6],
    gl: &[C],
    scale: f64,
    out: &mut [MaybeUninit<f64>],
    simd: bool,
) {
    let w = gl.len();
    assert!(maxima.iter().all(|m| m.len() == w), "weber_row: maxima shape");
    assert_eq!(out.len(), super::MR8_CHANNELS * w, "weber_row: output shape");
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` is true only when `simd_available()` found AVX2.
        unsafe { avx::weber_row(maxima, gl, scale, out) };
        return;
    }
    let _ = simd;
    weber_body(maxima, gl, scale, out);
}

/// The loop of [`weber_row`], written in blocks of four pixels so that it vectorises.
#[inline(always)]
fn weber_body(maxima: [&[f64]; 6], gl: &[C], scale: f64, out: &mut [MaybeUninit<f64>]) {
    const K: usize = super::MR8_CHANNELS;
    const L: usize = 4;
    let w = gl.len();
    let full = w / L * L;
    for p0 in (0..full).step_by(L) {
        let mut f = [[0.0; L]; K];
        let mut ss = [-0.0; L];
        for (k, fk) in f.iter_mut().enumerate() {
            for l in 0..L {
                fk[l] = match k {
                    6 => gl[p0 + l].re,
                    7 => gl[p0 + l].im,
                    _ => maxima[k][p0 + l],
                } * scale;
                ss[l] += fk[l] * fk[l];
            }
        }
        // `weber_factor` lane by lane, its square root and divisions as whole-block operations
        // (correctly rounded either way) and only the logarithm per lane.
        let mut len = [0.0; L];
        let mut x = [0.0; L];
        for l in 0..L {
            len[l] = ss[l].sqrt();
            x[l] = len[l] / super::mr8::WEBER_L0;
        }
        let mut factor = [0.0; L];
        for l in 0..L {
            factor[l] = super::mr8::weber_log(x[l]);
        }
        for l in 0..L {
            factor[l] /= len[l];
        }
        // A vector of length 0 becomes +0 (its factor is 0 / 0; not `f * 0`, which could be -0).
        let block = &mut out[K * p0..K * (p0 + L)];
        for (l, v) in block.chunks_exact_mut(K).enumerate() {
            for k in 0..K {
                v[k].write(if len[l] > 0.0 { f[k][l] * factor[l] } else { 0.0 });
            }
        }
    }
    for c in full..w {
        let mut v: [f64; K] = std::array::from_fn(|k| {
            let raw = match k {
                6 => gl[c].re,
                7 => gl[c].im,
                _ => maxima[k][c],
            };
            raw * scale
        });
        super::mr8::contrast_normalise(&mut v);
        for (o, v) in out[K * c..K * (c + 1)].iter_mut().zip(v) {
            o.write(v);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    //! AVX2 versions: one 256-bit register holds two complex numbers `[re0, im0, re1, im1]`.
    use super::C;
    use std::arch::x86_64::*;

    /// `x g` for two complex numbers per register, with the operations of `num_complex`:
    /// `[xr gr - xi gi, xi gr + xr gi]` (the second sum in the other order: addition commutes
    /// exactly).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn cmul(x: __m256d, g: __m256d) -> __m256d {
        let g_re = _mm256_movedup_pd(g); // [gr, gr]
        let g_im = _mm256_permute_pd::<0b1111>(g); // [gi, gi]
        let x_swap = _mm256_permute_pd::<0b0101>(x); // [xi, xr]
        _mm256_addsub_pd(_mm256_mul_pd(x, g_re), _mm256_mul_pd(x_swap, g_im))
    }

    /// # Safety
    /// AVX2 must be available; `x` and `g` at least as long as `z`.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn mul(z: &mut [C], x: &[C], g: &[C]) {
        let n = z.len();
        debug_assert!(x.len() >= n && g.len() >= n);
        let (zp, xp, gp) =
            (z.as_mut_ptr() as *mut f64, x.as_ptr() as *const f64, g.as_ptr() as *const f64);
        let mut i = 0;
        while i + 2 <= n {
            // SAFETY: elements i and i + 1 are in bounds of all three slices.
            unsafe {
                let v = cmul(_mm256_loadu_pd(xp.add(2 * i)), _mm256_loadu_pd(gp.add(2 * i)));
                _mm256_storeu_pd(zp.add(2 * i), v);
            }
            i += 2;
        }
        if i < n {
            z[i] = x[i] * g[i];
        }
    }

    /// `direct[i] = x[i] g[i]` and `mirror[n - i] = s conj(x[i]) g[i]` for `i = 1..n`.
    ///
    /// # Safety
    /// AVX2 must be available; all four slices of the same length.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn mul_and_mirror_tail(
        direct: &mut [C],
        mirror: &mut [C],
        x: &[C],
        g: &[C],
        sign: f64,
    ) {
        let n = direct.len();
        debug_assert!(mirror.len() == n && x.len() == n && g.len() == n);
        let dp = direct.as_mut_ptr() as *mut f64;
        let mp = mirror.as_mut_ptr() as *mut f64;
        let (xp, gp) = (x.as_ptr() as *const f64, g.as_ptr() as *const f64);
        // With P1 = [xr gr, xi gr] and P2 = [xi gi, xr gi] (the two products of `cmul`), the
        // direct product is addsub(P1, P2) and the conjugate one `conj(x) g = [xr gr + xi gi,
        // xr gi - xi gr]` is addsub(P2, -P1): from the same four multiplications, with the
        // roundings and signed zeros of `num_complex` (`a - (-b)` is `a + b` and `a + (-b)` is
        // `a - b` exactly, and addition commutes).
        let s = _mm256_set1_pd(sign);
        let neg = _mm256_set1_pd(-0.0);
        let mut i = 1;
        while i + 2 <= n {
            // SAFETY: elements i, i + 1 of every slice and mirror[n - i - 1], mirror[n - i] are
            // in bounds (1 <= i, i + 1 < n).
            unsafe {
                let xv = _mm256_loadu_pd(xp.add(2 * i));
                let gv = _mm256_loadu_pd(gp.add(2 * i));
                let p1 = _mm256_mul_pd(xv, _mm256_movedup_pd(gv));
                let p2 =
                    _mm256_mul_pd(_mm256_permute_pd::<0b0101>(xv), _mm256_permute_pd::<0b1111>(gv));
                _mm256_storeu_pd(dp.add(2 * i), _mm256_addsub_pd(p1, p2));
                let q = _mm256_mul_pd(_mm256_addsub_pd(p2, _mm256_xor_pd(p1, neg)), s);
                // [q(i), q(i + 1)] go to mirror[n - i], mirror[n - i - 1]: swap and store at
                // n - i - 1.
                _mm256_storeu_pd(mp.add(2 * (n - i - 1)), _mm256_permute2f128_pd::<1>(q, q));
            }
            i += 2;
        }
        if i < n {
            direct[i] = x[i] * g[i];
            mirror[n - i] = x[i].conj() * g[i] * sign;
        }
    }

    /// [`super::weber_body`] compiled for AVX2 (the compiler vectorises the lanes; the values
    /// are those of the plain build).
    ///
    /// # Safety
    /// AVX2 must be available.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn weber_row(
        maxima: [&[f64]; 6],
        gl: &[C],
        scale: f64,
        out: &mut [std::mem::MaybeUninit<f64>],
    ) {
        super::weber_body(maxima, gl, scale, out)
    }

    /// # Safety
    /// AVX2 must be available; `m` and `v` of the same length.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn abs_max(m: &mut [f64], v: &[C], first: bool) {
        let n = m.len();
        debug_assert_eq!(v.len(), n);
        let (mp, vp) = (m.as_mut_ptr(), v.as_ptr() as *const f64);
        let abs = _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX));
        let mut i = 0;
        while i + 4 <= n {
            // SAFETY: v[i..i + 4] and m[i..i + 4] are in bounds.
            unsafe {
                let a = _mm256_and_pd(_mm256_loadu_pd(vp.add(2 * i)), abs);
                let b = _mm256_and_pd(_mm256_loadu_pd(vp.add(2 * i + 4)), abs);
                // max(|re|, |im|): exact (one of the two operands).
                let a = _mm256_max_pd(_mm256_permute_pd::<0b0101>(a), a); // [a0, a0, a1, a1]
                let b = _mm256_max_pd(_mm256_permute_pd::<0b0101>(b), b); // [a2, a2, a3, a3]
                                                                          // [a0, a2, a1, a3] -> [a0, a1, a2, a3]
                let v4 = _mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_unpacklo_pd(a, b));
                let out = if first {
                    v4
                } else {
                    // maxpd(v, m) is `v > m ? v : m`, the plain version's rule.
                    _mm256_max_pd(v4, _mm256_loadu_pd(mp.add(i)))
                };
                _mm256_storeu_pd(mp.add(i), out);
            }
            i += 4;
        }
        for (m, v) in m[i..].iter_mut().zip(&v[i..]) {
            let a = v.re.abs().max(v.im.abs());
            *m = if first || a > *m { a } else { *m };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(n: usize, seed: u64) -> Vec<C> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        // Mixed magnitudes, signs and exact zeros, so that rounding differences would show.
        (0..n)
            .map(|i| {
                let mut v = || {
                    let e: i32 = rng.gen_range(-40..40);
                    let x: f64 = rng.gen_range(-1.0..1.0) * 2f64.powi(e);
                    if i % 17 == 0 {
                        0.0
                    } else {
                        x
                    }
                };
                C::new(v(), v())
            })
            .collect()
    }

    fn bits(v: &[C]) -> Vec<(u64, u64)> {
        v.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
    }

    #[test]
    fn vectorised_products_are_bit_identical_to_plain_ones() {
        if !simd_available() {
            eprintln!("AVX2 not available: only the plain loops run here");
            return;
        }
        for n in [0, 1, 2, 3, 4, 5, 17, 180, 181] {
            let (x, g) = (random(n, 1 + n as u64), random(n, 100 + n as u64));
            let (mut a, mut b) = (vec![C::default(); n], vec![C::default(); n]);
            mul(&mut a, &x, &g, false);
            mul(&mut b, &x, &g, true);
            assert_eq!(bits(&a), bits(&b), "mul, n = {n}");
        }
    }

    #[test]
    fn fused_products_equal_the_separate_ones() {
        for n in [0, 1, 2, 3, 4, 5, 180, 181] {
            let (x, g) = (random(n, 3 + n as u64), random(n, 30 + n as u64));
            for sign in [1.0, -1.0] {
                let (mut a, mut b) = (vec![C::default(); n], vec![C::default(); n]);
                mul(&mut a, &x, &g, false);
                mul_conj_reversed(&mut b, &x, &g, sign);
                for simd in [false, simd_available()] {
                    let (mut c, mut d) = (vec![C::default(); n], vec![C::default(); n]);
                    mul_and_mirror(&mut c, &mut d, &x, &g, sign, simd);
                    assert_eq!(bits(&a), bits(&c), "direct, n = {n}, simd {simd}");
                    assert_eq!(bits(&b), bits(&d), "mirror, n = {n}, simd {simd}");
                }
            }
        }
    }

    #[test]
    fn transposes_agree_with_the_definition() {
        let (ph, pw, ncols) = (9, 13, 5);
        let cols = random(ph * ncols, 11);
        for (y0, ny) in [(0, 9), (2, 5), (3, 4), (1, 0)] {
            {
                let mut t = vec![C::new(7.0, 7.0); ny * pw];
                transpose_rows(&mut t, pw, 6, &cols, ph, (y0, ny));
                for r in 0..ny {
                    for kx in 0..pw {
                        let want = if (6..11).contains(&kx) {
                            cols[(kx - 6) * ph + y0 + r]
                        } else {
                            C::new(7.0, 7.0)
                        };
                        assert_eq!(t[r * pw + kx], want, "r {r} kx {kx}");
                    }
                }
            }
        }
    }

    #[test]
    fn weber_rows_match_contrast_normalise_bit_for_bit() {
        // Oracle: `contrast_normalise` pixel by pixel. Rows include all-zero pixels (L = 0)
        // and tiny ones (the ln_1p branch).
        for w in [0, 1, 3, 4, 9, 64] {
            let mut maxima: Vec<Vec<f64>> = (0..6)
                .map(|k| random(w, 40 + (6 * w + k) as u64).iter().map(|c| c.re.abs()).collect())
                .collect();
            let mut gl = random(w, 90 + w as u64);
            for c in (0..w).step_by(5) {
                let tiny = if c % 2 == 0 { 0.0 } else { 1e-6 };
                maxima.iter_mut().for_each(|m| m[c] = tiny);
                gl[c] = C::new(tiny, -tiny);
            }
            let scale = 1.0 / 57_600.0;
            let mut want = vec![0.0; 8 * w];
            for c in 0..w {
                for k in 0..6 {
                    want[8 * c + k] = maxima[k][c] * scale;
                }
                want[8 * c + 6] = gl[c].re * scale;
                want[8 * c + 7] = gl[c].im * scale;
                crate::texture::contrast_normalise(&mut want[8 * c..8 * c + 8]);
            }
            let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            for simd in [false, simd_available()] {
                // Written into uninitialised spare capacity, as `Mr8::responses` does.
                let mut got = Vec::with_capacity(8 * w);
                let rows: [&[f64]; 6] = std::array::from_fn(|k| maxima[k].as_slice());
                weber_row(rows, &gl, scale, &mut got.spare_capacity_mut()[..8 * w], simd);
                // SAFETY: weber_row wrote all 8 w values.
                unsafe { got.set_len(8 * w) };
                assert_eq!(bits(&got), bits(&want), "w = {w}, simd {simd}");
            }
        }
    }

    #[test]
    fn plain_products_follow_their_definitions() {
        // Oracle: the formulas of the module docs, term by term.
        let (x, g) = (random(7, 5), random(7, 6));
        let mut z = vec![C::default(); 7];
        mul_conj_reversed(&mut z, &x, &g, -1.0);
        for j in 0..7 {
            let k = (7 - j) % 7;
            let (xr, xi, gr, gi) = (x[k].re, -x[k].im, g[k].re, g[k].im);
            assert_eq!(z[j], C::new(-(xr * gr - xi * gi), -(xr * gi + xi * gr)), "j = {j}");
        }
        mul(&mut z, &x, &g, false);
        for i in 0..7 {
            let (xr, xi, gr, gi) = (x[i].re, x[i].im, g[i].re, g[i].im);
            assert_eq!(z[i], C::new(xr * gr - xi * gi, xr * gi + xi * gr));
        }
    }

    #[test]
    fn vectorised_maxima_are_identical_to_plain_ones() {
        for n in [0, 1, 3, 4, 5, 8, 255, 256] {
            let v = random(n, 7 + n as u64);
            let start: Vec<f64> = random(n, 50 + n as u64).iter().map(|c| c.re.abs()).collect();
            for first in [true, false] {
                let (mut a, mut b) = (start.clone(), start.clone());
                abs_max(&mut a, &v, first, false);
                abs_max(&mut b, &v, first, simd_available());
                let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "n = {n}, first = {first}");
                for i in 0..n {
                    let want = v[i].re.abs().max(v[i].im.abs());
                    let want = if first { want } else { want.max(start[i]) };
                    assert_eq!(a[i].to_bits(), want.to_bits());
                }
            }
        }
    }
}
