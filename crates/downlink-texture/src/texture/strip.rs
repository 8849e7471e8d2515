//! Strip FFTs: eight complex `f32` transforms of the same length computed side by side.
//!
//! A *strip* holds `n` elements [`Z8`], each eight complex numbers in split format (eight real
//! parts, then eight imaginary parts), one per *lane*. Lane `l` of the strip is one signal
//! `x_l[0..n]`, and the transform computes
//!
//! ```text
//! X_l[k] = sum_j x_l[j] exp(s 2 pi i j k / n),    s = -1 (forward) or +1 (inverse, unnormalised)
//! ```
//!
//! for the eight lanes at once. Every butterfly is then plain lane-wise arithmetic with a
//! broadcast twiddle factor (no shuffles): 256-bit AVX2/FMA instructions where the processor has
//! them, portable code elsewhere. The MR8 convolution uses it for its inverse transforms: along
//! `y` the lanes are eight columns of the spectrum, along `x` eight rows of the output, and the
//! layout change between the two passes is an 8x8 transpose that replaces the copy into a
//! row-major plane.
//!
//! # Algorithm
//! Stockham autosort, decimation in frequency, with radices 3, 5, 4 and 2 (in this order; `n`
//! must have no other prime factor, which [`super::fft2::good_size`] guarantees): a pass of
//! radix `r` on a sub-length `m r` with stride `s` reads `a_j = x[q + s (p + j m)]` and writes
//! `y[q + s (r p + k)] = w^(p k) sum_j a_j exp(s 2 pi i j k / r)`, `w = exp(s 2 pi i / (m r))`,
//! for `p < m`, `q < s`, `k < r`; the next pass has sub-length `m` and stride `s r`. The output
//! is in natural order with no bit reversal. `O(n log n)` operations per lane, `O(n)` scratch.
//!
//! # Rounding
//! The twiddle products and the constant multiplications of the radix-3 and radix-5 butterflies
//! use fused multiply-add ([`f32::mul_add`], one rounding). The same operations run in the same
//! order on every processor: on x86-64 with AVX2 and FMA (detected at run time) as vector
//! instructions, elsewhere as scalar code (where the processor lacks FMA, `mul_add` is computed
//! exactly in software: slower, the same bits). The error is that of any mixed-radix FFT, about
//! `6e-8 log n` relative to the largest value in `f32` (tested against a naive `f64` DFT below);
//! the twiddles are computed in `f64` and rounded once.
//!
//! # References
//! * T. G. Stockham, "High-speed convolution and correlation", AFIPS 1966 (the autosort
//!   formulation); C. Van Loan, *Computational Frameworks for the Fast Fourier Transform*, SIAM
//!   1992, section 1.7.
//!
//! Measured against rustfft's planner on the development machines: `docs/design/mr8.md`.

/// Number of transforms in a strip.
pub(crate) const LANES: usize = 8;

/// Eight real numbers, one per lane.
pub(crate) type Lanes = [f32; LANES];

/// One element of a strip: lane `l` holds the complex number `re[l] + i im[l]`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Z8 {
    /// Real parts.
    pub(crate) re: Lanes,
    /// Imaginary parts.
    pub(crate) im: Lanes,
}

/// Lane-wise `a + b`, `a - b`, `a b`, `fma(a, b, c)` and `fma(a, b, -c)`. With `V = true` as
/// AVX2/FMA intrinsics (instantiated only inside [`run_avx2_fma`], where the processor has
/// been checked to have them), else portable code: the same IEEE operations, the same bits.
/// Written out with intrinsics because the compiler's own vectorisation of the portable code
/// mixed 128- and 256-bit operations and spilled more (6-8 % slower strips on Zen 1).
mod ops {
    use super::{Lanes, LANES};
    #[cfg(target_arch = "x86_64")]
    use std::arch::x86_64::{
        __m256, _mm256_add_ps, _mm256_fmadd_ps, _mm256_fmsub_ps, _mm256_mul_ps, _mm256_sub_ps,
    };

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn v(a: Lanes) -> __m256 {
        // SAFETY: both are 32 bytes of eight f32, every bit pattern valid.
        unsafe { std::mem::transmute::<Lanes, __m256>(a) }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn l(a: __m256) -> Lanes {
        // SAFETY: as in `v`.
        unsafe { std::mem::transmute::<__m256, Lanes>(a) }
    }

    #[inline(always)]
    fn lanes(f: impl Fn(usize) -> f32) -> Lanes {
        let mut v = [0.0; LANES];
        for (l, v) in v.iter_mut().enumerate() {
            *v = f(l);
        }
        v
    }

    macro_rules! lane_op {
        ($name:ident, ($($arg:ident),*), $intr:ident, $portable:expr) => {
            #[inline(always)]
            pub(super) fn $name<const V: bool>($($arg: Lanes),*) -> Lanes {
                #[cfg(target_arch = "x86_64")]
                if V {
                    // SAFETY: V = true is instantiated only inside `run_avx2_fma`, which takes an
                    // `Avx2Fma`: the processor has AVX2 and FMA.
                    return l(unsafe { $intr($(v($arg)),*) });
                }
                lanes($portable)
            }
        };
    }

    lane_op!(add, (a, b), _mm256_add_ps, |i| a[i] + b[i]);
    lane_op!(sub, (a, b), _mm256_sub_ps, |i| a[i] - b[i]);
    lane_op!(mul, (a, b), _mm256_mul_ps, |i| a[i] * b[i]);
    lane_op!(fma, (a, b, c), _mm256_fmadd_ps, |i| a[i].mul_add(b[i], c[i]));
    lane_op!(fms, (a, b, c), _mm256_fmsub_ps, |i| a[i].mul_add(b[i], -c[i]));
}

impl Z8 {
    #[inline(always)]
    fn add<const V: bool>(self, b: Z8) -> Z8 {
        Z8 { re: ops::add::<V>(self.re, b.re), im: ops::add::<V>(self.im, b.im) }
    }

    #[inline(always)]
    fn sub<const V: bool>(self, b: Z8) -> Z8 {
        Z8 { re: ops::sub::<V>(self.re, b.re), im: ops::sub::<V>(self.im, b.im) }
    }

    #[inline(always)]
    fn scale<const V: bool>(self, c: f32) -> Z8 {
        let c = [c; LANES];
        Z8 { re: ops::mul::<V>(self.re, c), im: ops::mul::<V>(self.im, c) }
    }

    /// `self c + b`, one rounding per lane and part.
    #[inline(always)]
    fn mul_add<const V: bool>(self, c: f32, b: Z8) -> Z8 {
        let c = [c; LANES];
        Z8 { re: ops::fma::<V>(self.re, c, b.re), im: ops::fma::<V>(self.im, c, b.im) }
    }

    /// `self + i b`.
    #[inline(always)]
    fn add_i<const V: bool>(self, b: Z8) -> Z8 {
        Z8 { re: ops::sub::<V>(self.re, b.im), im: ops::add::<V>(self.im, b.re) }
    }

    /// `self - i b`.
    #[inline(always)]
    fn sub_i<const V: bool>(self, b: Z8) -> Z8 {
        Z8 { re: ops::add::<V>(self.re, b.im), im: ops::sub::<V>(self.im, b.re) }
    }

    /// The complex product `self w` lane by lane (a twiddle has the same `w` in every lane):
    /// `(a + ib)(c + id) = fma(a, c, -(b d)) + i fma(a, d, b c)`, one rounding less than
    /// `num_complex`'s `Mul`.
    #[inline(always)]
    pub(crate) fn mul<const V: bool>(self, w: &Z8) -> Z8 {
        Z8 {
            re: ops::fms::<V>(self.re, w.re, ops::mul::<V>(self.im, w.im)),
            im: ops::fma::<V>(self.re, w.im, ops::mul::<V>(self.im, w.re)),
        }
    }
}

/// One Stockham pass: radix `r`, sub-length `ncur = m r`, stride `s`, and the twiddles
/// `w^(p k)` for `p < m`, `k = 1..r` (`(r - 1) m` of them, `p`-major), each stored in all eight
/// lanes so that the products read it as a vector operand.
#[derive(Debug, Clone)]
struct Pass {
    radix: usize,
    m: usize,
    stride: usize,
    twiddles: Vec<Z8>,
}

/// A plan for strip transforms of one length and direction.
#[derive(Debug, Clone)]
pub(crate) struct StripFft {
    n: usize,
    sign: f64,
    passes: Vec<Pass>,
}

/// The radices of `n` in the order the passes use them, or `None` if `n` has a prime factor
/// above 5 (or is 0).
fn radices(n: usize) -> Option<Vec<usize>> {
    if n == 0 {
        return None;
    }
    let mut rest = n;
    let mut out = vec![];
    for r in [3, 5, 4, 2] {
        while rest % r == 0 {
            out.push(r);
            rest /= r;
        }
    }
    (rest == 1).then_some(out)
}

impl StripFft {
    /// A plan for length `n` (factors 2, 3 and 5 only, else `None`); `inverse` selects the sign
    /// `+1` (unnormalised inverse) over `-1` (forward).
    pub(crate) fn new(n: usize, inverse: bool) -> Option<StripFft> {
        let sign = if inverse { 1.0 } else { -1.0 };
        let mut passes = vec![];
        let (mut ncur, mut stride) = (n, 1);
        for radix in radices(n)? {
            let m = ncur / radix;
            let mut twiddles = Vec::with_capacity(m * (radix - 1));
            for p in 0..m {
                for k in 1..radix {
                    // The exact angle index p k mod ncur keeps the argument small.
                    let a = sign * std::f64::consts::TAU * ((p * k) % ncur) as f64 / ncur as f64;
                    twiddles.push(Z8 { re: [a.cos() as f32; LANES], im: [a.sin() as f32; LANES] });
                }
            }
            passes.push(Pass { radix, m, stride, twiddles });
            ncur = m;
            stride *= radix;
        }
        Some(StripFft { n, sign, passes })
    }

    /// Transforms the strip whose element `i` is `at(i)` (called only with `i < n`, which
    /// callers may rely on for unchecked reads), using the two buffers
    /// `a` and `b` (length `n`); returns the one that holds the result (the first pass reads
    /// through `at` and writes into `a`, then the passes alternate). Reading the input through
    /// a function lets the caller compute it on the fly (the spectrum products), without
    /// storing it first.
    pub(crate) fn process_with<'a>(
        &self,
        at: impl Fn(usize) -> Z8 + Copy,
        a: &'a mut [Z8],
        b: &'a mut [Z8],
    ) -> &'a mut [Z8] {
        assert!(a.len() == self.n && b.len() == self.n, "strip length differs from plan");
        #[cfg(target_arch = "x86_64")]
        if let Some(cpu) = Avx2Fma::detect() {
            // SAFETY: `cpu` proves AVX2 and FMA; `run` only indexes within the checked lengths.
            return unsafe { run_avx2_fma(cpu, self, at, a, b) };
        }
        run::<false>(self, at, a, b)
    }

    /// Transforms the strip in `data` (length `n`), using `scratch` (length `n`); returns the
    /// one of the two that holds the result.
    #[cfg(test)]
    pub(crate) fn process<'a>(&self, data: &'a mut [Z8], scratch: &'a mut [Z8]) -> &'a mut [Z8] {
        let input = data.to_vec();
        self.process_with(|i| input[i], data, scratch)
    }
}

/// Proof that the processor running this code has AVX2 and FMA. The field is private, so the only
/// way to get one is [`Avx2Fma::detect`], which asks the processor at run time: every
/// `#[target_feature(enable = "avx2,fma")]` function of the texture code takes one, so no code
/// can reach those instructions on a processor that lacks them. Zero-sized: passing it costs
/// nothing.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2Fma(());

impl Avx2Fma {
    /// The proof, when this processor has AVX2 and FMA (`is_x86_feature_detected!`, checked once
    /// by the standard library and then a cached flag); `None` elsewhere, and always on other
    /// architectures.
    #[inline]
    pub(crate) fn detect() -> Option<Avx2Fma> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            return Some(Avx2Fma(()));
        }
        None
    }
}

/// [`run`] compiled for AVX2 and FMA, the one place where the intrinsic lane operations
/// (`V = true`) are instantiated.
///
/// # Safety
/// `cpu` proves that the processor has AVX2 and FMA, which is what `#[target_feature]` requires
/// of the caller; there is no other condition (`run` checks nothing more than the plain build
/// does: `a` and `b` hold `n` elements, checked by [`StripFft::process_with`], and `at` is
/// called with `i < n` only).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2_fma<'a>(
    _cpu: Avx2Fma,
    plan: &StripFft,
    at: impl Fn(usize) -> Z8 + Copy,
    a: &'a mut [Z8],
    b: &'a mut [Z8],
) -> &'a mut [Z8] {
    run::<true>(plan, at, a, b)
}

#[inline(always)]
fn run<'a, const V: bool>(
    plan: &StripFft,
    at: impl Fn(usize) -> Z8 + Copy,
    a: &'a mut [Z8],
    b: &'a mut [Z8],
) -> &'a mut [Z8] {
    let Some((first, rest)) = plan.passes.split_first() else {
        // n = 1: the transform is the identity.
        a[0] = at(0);
        return a;
    };
    one_pass::<V>(first, plan.sign, at, a);
    let (mut x, mut y) = (a, b);
    for p in rest {
        let src: &[Z8] = x;
        // SAFETY: `x` has length n (checked by the caller).
        one_pass::<V>(p, plan.sign, |i| unsafe { *src.get_unchecked(i) }, y);
        std::mem::swap(&mut x, &mut y);
    }
    x
}

#[inline(always)]
fn one_pass<const V: bool>(p: &Pass, sign: f64, at: impl Fn(usize) -> Z8 + Copy, y: &mut [Z8]) {
    match p.radix {
        2 => pass::<2, V>(p, sign, at, y),
        3 => pass::<3, V>(p, sign, at, y),
        4 => pass::<4, V>(p, sign, at, y),
        5 => pass::<5, V>(p, sign, at, y),
        _ => unreachable!("radices are 2, 3, 4 or 5"),
    }
}

/// One radix-`R` pass from the strip read through `x` into `y` (both of length `m R s`).
#[inline(always)]
fn pass<const R: usize, const V: bool>(p: &Pass, sign: f64, x: impl Fn(usize) -> Z8, y: &mut [Z8]) {
    let (m, s) = (p.m, p.stride);
    let n = m * R * s;
    assert!(y.len() == n && p.twiddles.len() == m * (R - 1));
    let tau = std::f64::consts::TAU;
    let s3 = (sign * 0.75f64.sqrt()) as f32;
    let (c1, c2) = ((tau / 5.0).cos() as f32, (2.0 * tau / 5.0).cos() as f32);
    let (s1, s2) = ((sign * (tau / 5.0).sin()) as f32, (sign * (2.0 * tau / 5.0).sin()) as f32);
    // The last pass (m = 1): every twiddle is 1. The inputs are gathered in a plain loop in
    // both loops below: through a shared closure or `std::array::from_fn` the strips ran two
    // to six times slower (measured in place with `examples/mr8_time`).
    if m == 1 {
        for q in 0..s {
            let mut a = [Z8::default(); R];
            for (j, a) in a.iter_mut().enumerate() {
                *a = x(q + s * j);
            }
            let b = butterfly::<R, V>(a, sign, s3, (c1, c2, s1, s2));
            for (k, bk) in b.iter().enumerate() {
                // SAFETY: q + s k < s R = n.
                unsafe { *y.get_unchecked_mut(q + s * k) = *bk };
            }
        }
        return;
    }
    for pp in 0..m {
        let tw = &p.twiddles[pp * (R - 1)..(pp + 1) * (R - 1)];
        for q in 0..s {
            // SAFETY (the stores): q + s (R pp + k) < s m R = n. The reads q + s (pp + j m) < n too.
            let mut a = [Z8::default(); R];
            for (j, a) in a.iter_mut().enumerate() {
                *a = x(q + s * (pp + j * m));
            }
            let b = butterfly::<R, V>(a, sign, s3, (c1, c2, s1, s2));
            let out = |k: usize| q + s * (R * pp + k);
            unsafe { *y.get_unchecked_mut(out(0)) = b[0] };
            for (k, bk) in b.iter().enumerate().skip(1) {
                unsafe { *y.get_unchecked_mut(out(k)) = bk.mul::<V>(&tw[k - 1]) };
            }
        }
    }
}

/// The `R`-point DFT with kernel `exp(sign 2 pi i j k / R)` of eight lanes.
#[inline(always)]
fn butterfly<const R: usize, const V: bool>(
    a: [Z8; R],
    sign: f64,
    s3: f32,
    (c1, c2, s1, s2): (f32, f32, f32, f32),
) -> [Z8; R] {
    let mut b = a;
    match R {
        2 => {
            b[0] = a[0].add::<V>(a[1]);
            b[1] = a[0].sub::<V>(a[1]);
        }
        3 => {
            // b1,2 = a0 - (a1 + a2) / 2 +- i s (sqrt 3 / 2) (a1 - a2)
            let t = a[1].add::<V>(a[2]);
            b[0] = a[0].add::<V>(t);
            let u = t.mul_add::<V>(-0.5, a[0]);
            let v = a[1].sub::<V>(a[2]).scale::<V>(s3);
            b[1] = u.add_i::<V>(v);
            b[2] = u.sub_i::<V>(v);
        }
        4 => {
            let t0 = a[0].add::<V>(a[2]);
            let t1 = a[0].sub::<V>(a[2]);
            let t2 = a[1].add::<V>(a[3]);
            // b1,3 = t1 +- sign i (a1 - a3)
            let t3 = a[1].sub::<V>(a[3]);
            b[0] = t0.add::<V>(t2);
            b[2] = t0.sub::<V>(t2);
            let (plus, minus) = (t1.add_i::<V>(t3), t1.sub_i::<V>(t3));
            (b[1], b[3]) = if sign > 0.0 { (plus, minus) } else { (minus, plus) };
        }
        5 => {
            // With c_j = cos(2 pi j / 5), s_j = sign sin(2 pi j / 5):
            // b1,4 = a0 + c1 t1 + c2 t2 +- i (s1 t3 + s2 t4),
            // b2,3 = a0 + c2 t1 + c1 t2 +- i (s2 t3 - s1 t4).
            let t1 = a[1].add::<V>(a[4]);
            let t2 = a[2].add::<V>(a[3]);
            let t3 = a[1].sub::<V>(a[4]);
            let t4 = a[2].sub::<V>(a[3]);
            b[0] = a[0].add::<V>(t1.add::<V>(t2));
            let r1 = t2.mul_add::<V>(c2, t1.mul_add::<V>(c1, a[0]));
            let r2 = t2.mul_add::<V>(c1, t1.mul_add::<V>(c2, a[0]));
            let i1 = t4.mul_add::<V>(s2, t3.scale::<V>(s1));
            let i2 = t4.mul_add::<V>(-s1, t3.scale::<V>(s2));
            b[1] = r1.add_i::<V>(i1);
            b[4] = r1.sub_i::<V>(i1);
            b[2] = r2.add_i::<V>(i2);
            b[3] = r2.sub_i::<V>(i2);
        }
        _ => unreachable!("radices are 2, 3, 4 or 5"),
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The DFT in `f64`, lane by lane: `(re, im)` per element.
    struct Wide {
        re: [f64; LANES],
        im: [f64; LANES],
    }

    fn naive(x: &[Z8], sign: f64) -> Vec<Wide> {
        let n = x.len();
        (0..n)
            .map(|k| {
                let mut out = Wide { re: [0.0; LANES], im: [0.0; LANES] };
                for l in 0..LANES {
                    let (mut re, mut im) = (0.0f64, 0.0f64);
                    for (j, v) in x.iter().enumerate() {
                        let a = sign * std::f64::consts::TAU * ((j * k) % n) as f64 / n as f64;
                        let (c, s) = (a.cos(), a.sin());
                        let (vr, vi) = (f64::from(v.re[l]), f64::from(v.im[l]));
                        re += vr * c - vi * s;
                        im += vr * s + vi * c;
                    }
                    out.re[l] = re;
                    out.im[l] = im;
                }
                out
            })
            .collect()
    }

    fn random(n: usize, seed: u64) -> Vec<Z8> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| Z8 {
                re: std::array::from_fn(|_| rng.gen_range(-1.0..1.0)),
                im: std::array::from_fn(|_| rng.gen_range(-1.0..1.0)),
            })
            .collect()
    }

    #[test]
    fn radices_cover_smooth_lengths_only() {
        assert_eq!(radices(180), Some(vec![3, 3, 5, 4]));
        assert_eq!(radices(320), Some(vec![5, 4, 4, 4]));
        assert_eq!(radices(8), Some(vec![4, 2]));
        assert_eq!(radices(1), Some(vec![]));
        assert_eq!(radices(7), None);
        assert_eq!(radices(0), None);
        assert!(StripFft::new(14, true).is_none());
    }

    #[test]
    fn matches_a_naive_dft_in_both_directions() {
        // The oracle: the definition summed directly (O(n^2)), in the module docs' convention.
        for (i, n) in [1usize, 2, 3, 4, 5, 6, 8, 9, 10, 12, 15, 16, 25, 27, 30, 45, 54, 64, 180]
            .into_iter()
            .enumerate()
        {
            for inverse in [false, true] {
                let plan = StripFft::new(n, inverse).unwrap();
                let x = random(n, 7 + i as u64);
                let want = naive(&x, if inverse { 1.0 } else { -1.0 });
                let (mut a, mut b) = (x.clone(), vec![Z8::default(); n]);
                let got = plan.process(&mut a, &mut b).to_vec();
                // Inputs in [-1, 1): values up to n; f32 rounding of about 6e-8 per pass.
                let tol = 4e-7 * n as f64;
                for (g, w) in got.iter().zip(&want) {
                    for l in 0..LANES {
                        let (gr, gi) = (f64::from(g.re[l]), f64::from(g.im[l]));
                        assert!((gr - w.re[l]).abs() <= tol, "n = {n}: {g:?}");
                        assert!((gi - w.im[l]).abs() <= tol, "n = {n}: {g:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn inverse_of_forward_is_n_times_the_input() {
        for n in [60usize, 320, 360] {
            let x = random(n, n as u64);
            let (f, i) = (StripFft::new(n, false).unwrap(), StripFft::new(n, true).unwrap());
            let (mut a, mut b) = (x.clone(), vec![Z8::default(); n]);
            let mut y = f.process(&mut a, &mut b).to_vec();
            let mut s = vec![Z8::default(); n];
            let z = i.process(&mut y, &mut s);
            for (z, x) in z.iter().zip(&x) {
                for l in 0..LANES {
                    approx::assert_abs_diff_eq!(z.re[l] / n as f32, x.re[l], epsilon = 2e-6);
                    approx::assert_abs_diff_eq!(z.im[l] / n as f32, x.im[l], epsilon = 2e-6);
                }
            }
        }
    }

    #[test]
    fn vectorised_and_plain_builds_agree_bit_for_bit() {
        // Plain and strip inputs, and the spectrum products read through the first pass.
        let plan = StripFft::new(180, true).unwrap();
        let (x, g) = (random(180, 3), random(180, 4));
        let p = super::super::product::Products::new(&x, &g);
        let bits = |v: &[Z8]| -> Vec<u32> {
            v.iter().flat_map(|z| z.re.iter().chain(&z.im).map(|v| v.to_bits())).collect()
        };
        let mut b = vec![Z8::default(); 180];
        let mut c = vec![Z8::default(); 180];
        let inputs: [&dyn Fn(usize) -> Z8; 3] = [
            &|i| x[i],
            // SAFETY: the transform reads only i < 180.
            &|i| unsafe { p.direct(i) },
            &|i| unsafe { p.mirrored(-1.0, i) },
        ];
        for at in inputs {
            let fast = plan.process_with(at, &mut b, &mut c).to_vec();
            let plain = run::<false>(&plan, at, &mut b, &mut c).to_vec();
            assert_eq!(bits(&fast), bits(&plain));
        }
    }
}
