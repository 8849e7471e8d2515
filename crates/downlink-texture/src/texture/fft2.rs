//! Two-dimensional FFT convolution of one real image with a bank of real filters.
//!
//! Layout: a padded plane of `ph` rows by `pw` columns. Spectra are stored *column-major*
//! (`[kx][ky]`, index `kx * ph + ky`), so that the transforms along `y` run over contiguous
//! lines and a single transpose per inverse transform is needed.
//!
//! The image spectrum is computed once (real-to-complex transforms of the non-zero rows, then
//! complex transforms of the `pw / 2 + 1` columns) and kept as a half plane; the other half is
//! read through the Hermitian symmetry `X(-k) = conj X(k)`. Two real filters `a` and `b` share
//! one complex inverse transform: with the pair spectrum `G = A + i B` precomputed,
//! `IFFT(X G) = (x * a) + i (x * b)` because both circular convolutions are real, so the real and
//! imaginary parts of the result separate the two responses. The filters are centred at the
//! origin (wrapped around the plane), so an even or odd pair has `G(-k) = +-G(k)` and `G` is
//! stored as a half plane too. Only the output rows that are kept are transposed and
//! transformed along `x`.
//!
//! The inverse transforms work on strips ([`super::strip`]) of `f32`: eight stored columns of
//! `X G` at a time along `y` (the products computed as the transform's first pass reads them, so
//! the product plane is never stored), then their mirror images, each strip's kept rows
//! transposed 8x8 into *row blocks* (eight output rows side by side, the lanes of the second
//! pass), then each row block along `x`, handed to the caller while in cache. The forward
//! transforms (the image's, once per image, and the filters', once per size) stay in `f64` with
//! `rustfft`/`realfft`; their spectra are rounded to `f32` once, as they are laid out in strips.
//!
//! Circular convolution of size `P >= n + s - 1` along an axis equals the linear convolution of an
//! `n`-long signal with an `s`-long filter at the `'valid'` indices, which are all that is kept.

use super::filters::FilterBank;
use super::product::{scatter_rows, Products};
use super::strip::{Lanes, StripFft, LANES, Z8};
use realfft::{RealFftPlanner, RealToComplex};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::{Arc, Mutex};

type C = Complex<f64>;

/// The smallest `m >= n` whose prime factors are all 2, 3 or 5, or `None` on overflow.
///
/// `rustfft` also has fast kernels for factors 7, 11 and 13, but measured per point they were
/// slower here (f64, AVX2): 2.3 ns for 315 = 3^2 5 7 against 1.7 ns for 320 = 2^6 5.
pub(crate) fn good_size(n: usize) -> Option<usize> {
    let mut m = n.max(1);
    loop {
        let mut r = m;
        for p in [2, 3, 5] {
            while r % p == 0 {
                r /= p;
            }
        }
        if r == 1 {
            return Some(m);
        }
        m = m.checked_add(1)?;
    }
}

/// FFT plans and the filter-pair spectra for one padded size.
pub(crate) struct Plan {
    ph: usize,
    pw: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    col_fwd: Arc<dyn Fft<f64>>,
    /// The inverse transforms along `y` (length `ph`) and `x` (length `pw`), on strips.
    col_strip: StripFft,
    row_strip: StripFft,
    scratch_len: usize,
    /// `G_p = F_{2p} + i F_{2p+1}` of the centred filters, as strips.
    pairs: Vec<PairSpectrum>,
    /// Buffers returned by finished calls, reused by the next ones (at most one per thread that
    /// ran concurrently), so that a call does not allocate and fault in fresh pages.
    pool: Mutex<Vec<Work>>,
}

/// The spectrum `G = A + i B` of a pair of centred filters.
///
/// When both filters have the same parity under the half turn `f(-p) = sign f(p)` (all pairs
/// of the RFS bank: edge pairs are odd, bar and isotropic pairs even), so does `G`, and only
/// the half plane `kx <= pw / 2` is stored: `G(-k) = sign G(k)`. This halves the memory that
/// every image streams through.
struct PairSpectrum {
    /// The stored columns `kx <= pw / 2` as strips of eight ([`Plan::to_strips`]).
    g: Vec<Z8>,
    /// `Some(+1.0)` or `Some(-1.0)` when the other half follows by symmetry; `None` when it is
    /// stored in `mirror`.
    sign: Option<f32>,
    /// With `sign == None`: the columns `pw - m` of the strips' columns `m`, as strips.
    mirror: Vec<Z8>,
}

/// `Some(1.0)` if the `s x s` filter is even under the half turn `f(-p) = f(p)`, `Some(-1.0)`
/// if odd, `None` otherwise, within `1e-14` of its largest coefficient (the RFS filters are
/// exactly even or odd: negating both coordinates is exact in floating point).
fn parity(f: &[f64]) -> Option<f64> {
    let tol = 1e-14 * f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let n = f.len();
    [1.0, -1.0].into_iter().find(|&sign| (0..n).all(|i| (f[n - 1 - i] - sign * f[i]).abs() <= tol))
}

/// Per-call buffers (one set per thread of work).
pub(crate) struct Work {
    /// Free for the caller (the extended image, the MR8 planes).
    pub(crate) ext: Vec<f64>,
    /// Free for the caller.
    pub(crate) planes: Vec<Lanes>,
    spectrum: Vec<C>,
    /// The image spectrum's stored columns as strips ([`Plan::to_strips`]).
    strips: Vec<Z8>,
    /// A column strip and its scratch.
    za: Vec<Z8>,
    zb: Vec<Z8>,
    /// The row blocks of the kept rows, and the scratch of their transforms.
    t: Vec<Z8>,
    rb: Vec<Z8>,
    rc: Vec<Z8>,
    scratch: Vec<C>,
    line: Vec<f64>,
    half: Vec<C>,
}

impl Plan {
    /// Plans for a `ph x pw` plane and the spectra of the bank's filters, paired `(0, 1)`,
    /// `(2, 3)`, ... (the bank has an even number of filters).
    pub(crate) fn new(ph: usize, pw: usize, bank: &FilterBank) -> Plan {
        let mut planner = FftPlanner::<f64>::new();
        let col_fwd = planner.plan_fft_forward(ph);
        let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(pw);
        let scratch_len = col_fwd.get_inplace_scratch_len().max(r2c.get_scratch_len());
        let strip = |n| StripFft::new(n, true).expect("padded sizes have factors 2, 3 and 5");
        let mut plan = Plan {
            ph,
            pw,
            r2c,
            col_fwd,
            col_strip: strip(ph),
            row_strip: strip(pw),
            scratch_len,
            pairs: vec![],
            pool: Mutex::new(Vec::new()),
        };
        // Each filter is centred at the origin of the plane (wrapped around), so that the
        // circular output at (y, x) is the response centred on pixel (y, x) of the input plane
        // and an even (odd) filter has a real (imaginary) spectrum with G(-k) = +G(k) (-G(k)).
        let s = bank.support();
        let h = s / 2;
        let mut work = plan.work();
        let mut centred = vec![0.0; ph * pw];
        let mut spectra = [Vec::new(), Vec::new()];
        for p in 0..bank.len() / 2 {
            let signs = [parity(bank.filter(2 * p)), parity(bank.filter(2 * p + 1))];
            let sign = if signs[0] == signs[1] { signs[0].map(|s| s as f32) } else { None };
            // A pair with a parity is stored as a half plane, so only the half is transformed.
            let len = if sign.is_some() { (pw / 2 + 1) * ph } else { pw * ph };
            for (j, spectrum) in spectra.iter_mut().enumerate() {
                let f = bank.filter(2 * p + j);
                spectrum.resize(len, C::default());
                centred.fill(0.0);
                for (a, row) in f.chunks_exact(s).enumerate() {
                    let y = (a + ph - h) % ph;
                    for (b, &v) in row.iter().enumerate() {
                        centred[y * pw + (b + pw - h) % pw] = v;
                    }
                }
                plan.forward_into(&centred, ph, pw, spectrum, &mut work);
            }
            let [fa, fb] = &spectra;
            let g: Vec<C> =
                fa.iter().zip(fb).map(|(a, b)| C::new(a.re - b.im, a.im + b.re)).collect();
            let (mut strips, mut mirror) = (vec![], vec![]);
            plan.to_strips(&g, false, &mut strips);
            if sign.is_none() {
                plan.to_strips(&g, true, &mut mirror);
            }
            plan.pairs.push(PairSpectrum { g: strips, sign, mirror });
        }
        plan
    }

    /// Buffers for one call: reused from the pool, or fresh.
    pub(crate) fn take_work(&self) -> Work {
        let reused = self.pool.lock().unwrap_or_else(|e| e.into_inner()).pop();
        reused.unwrap_or_else(|| self.work())
    }

    /// Returns buffers to the pool.
    pub(crate) fn give_back(&self, work: Work) {
        self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(work);
    }

    /// Fresh buffers for this plan.
    fn work(&self) -> Work {
        Work {
            ext: Vec::new(),
            planes: Vec::new(),
            spectrum: Vec::new(),
            strips: Vec::new(),
            za: Vec::new(),
            zb: Vec::new(),
            t: Vec::new(),
            rb: Vec::new(),
            rc: Vec::new(),
            scratch: vec![C::default(); self.scratch_len],
            line: vec![0.0; self.pw],
            half: Vec::new(),
        }
    }

    /// Number of filter pairs.
    pub(crate) fn n_pairs(&self) -> usize {
        self.pairs.len()
    }

    /// The half-plane spectrum (`kx = 0..=pw / 2`, column-major) of the real `nr x nc` array
    /// `rows` (row-major) placed at the top left of the zero plane, into `work.spectrum`.
    pub(crate) fn forward(&self, rows: &[f64], nr: usize, nc: usize, work: &mut Work) {
        let mut out = std::mem::take(&mut work.spectrum);
        out.resize((self.pw / 2 + 1) * self.ph, C::default());
        self.forward_into(rows, nr, nc, &mut out, work);
        self.to_strips(&out, false, &mut work.strips);
        work.spectrum = out;
    }

    /// The spectrum of `rows` as in [`Plan::forward`], into `out`: the half plane when
    /// `out.len() == (pw / 2 + 1) ph`, the full plane (filled in by Hermitian symmetry) when
    /// `out.len() == pw ph`.
    fn forward_into(&self, rows: &[f64], nr: usize, nc: usize, out: &mut [C], work: &mut Work) {
        let (ph, pw) = (self.ph, self.pw);
        debug_assert!(nr <= ph && nc <= pw && rows.len() == nr * nc);
        debug_assert!(out.len() == ph * pw || out.len() == ph * (pw / 2 + 1));
        let half = pw / 2 + 1;
        work.half.resize(nr * half, C::default());
        for r in 0..nr {
            let row = &rows[r * nc..(r + 1) * nc];
            if row.iter().all(|&v| v == 0.0) {
                // The transform of zeros is zeros, exactly (most rows of a centred filter).
                work.half[r * half..(r + 1) * half].fill(C::default());
                continue;
            }
            work.line[..nc].copy_from_slice(row);
            work.line[nc..].fill(0.0);
            self.r2c
                .process_with_scratch(
                    &mut work.line,
                    &mut work.half[r * half..(r + 1) * half],
                    &mut work.scratch,
                )
                .expect("buffer lengths match the plan");
        }
        for kx in 0..half {
            let col = &mut out[kx * ph..(kx + 1) * ph];
            for (r, v) in col[..nr].iter_mut().enumerate() {
                *v = work.half[r * half + kx];
            }
            col[nr..].fill(C::default());
        }
        self.col_fwd.process_with_scratch(&mut out[..half * ph], &mut work.scratch);
        let ncols = out.len() / ph;
        let (lo, hi) = out.split_at_mut(half * ph);
        for kx in half..ncols {
            let src = &lo[(pw - kx) * ph..(pw - kx + 1) * ph];
            let dst = &mut hi[(kx - half) * ph..(kx - half + 1) * ph];
            dst[0] = src[0].conj();
            for ky in 1..ph {
                dst[ky] = src[ph - ky].conj();
            }
        }
    }

    /// Convolves the plane whose spectrum is in `work.strips` (see [`Plan::forward`]) with filter
    /// pair `pair` and hands rows `y0..y0 + ny`, columns `x0..x0 + nx` of the result to
    /// `sink(&mut work.planes, b, values)`, one *row block* `b = 0..ceil(ny / 8)` at a time:
    /// `values[c]` holds column `x0 + c` of rows `y0 + 8 b + l` in lane `l` (lanes of rows
    /// `>= ny` are to be ignored). The real parts are the convolution with filter `2 pair`, the
    /// imaginary parts with filter `2 pair + 1`, both still to be multiplied by `1 / (ph pw)`
    /// (the inverse transforms are unnormalised).
    /// The filters are centred, so output `(y, x)` is the response centred on input `(y, x)`.
    pub(crate) fn inverse_pair(
        &self,
        pair: usize,
        (y0, ny): (usize, usize),
        (x0, nx): (usize, usize),
        work: &mut Work,
        mut sink: impl FnMut(&mut Vec<Lanes>, usize, &[Z8]),
    ) {
        let (ph, pw) = (self.ph, self.pw);
        debug_assert!(y0 + ny <= ph && x0 + nx <= pw);
        let PairSpectrum { g, sign, mirror } = &self.pairs[pair];
        let half = pw / 2 + 1;
        let n_blocks = ny.div_ceil(LANES);
        work.za.resize(ph, Z8::default());
        work.zb.resize(ph, Z8::default());
        work.t.resize(n_blocks * pw, Z8::default());
        // Along y, eight stored columns m = 8 s + l at a time (strip s), then their mirror
        // images pw - m: multiply by the pair spectrum, transform, and transpose the kept rows
        // into the row blocks of `t`. Only the half plane kx <= pw / 2 of the image spectrum is
        // stored; the other half is X(kx, ky) = conj X(pw - kx, -ky), and likewise G(kx, ky) =
        // sign G(pw - kx, -ky) when G is stored as a half plane (else its mirror strips are
        // stored too).
        for s in 0..self.n_strips() {
            let x = &work.strips[s * ph..(s + 1) * ph];
            let gs = &g[s * ph..(s + 1) * ph];
            let direct: [Option<usize>; LANES] =
                std::array::from_fn(|l| Some(LANES * s + l).filter(|&m| m < half));
            let mirrored: [Option<usize>; LANES] =
                std::array::from_fn(|l| self.mirror_column(LANES * s + l));
            // The products are computed as the first pass of each transform reads them.
            // SAFETY (the `unsafe` reads below): `process_with` reads only elements i < ph,
            // the length of every strip here.
            let (za, zb) = (&mut work.za[..], &mut work.zb[..]);
            let products = Products::new(x, gs);
            let out = self.col_strip.process_with(|i| unsafe { products.direct(i) }, za, zb);
            scatter_rows(&mut work.t, pw, direct, out, (y0, ny));
            if mirrored.iter().any(Option::is_some) {
                let out = match sign {
                    Some(parity) => self.col_strip.process_with(
                        |i| unsafe { products.mirrored(*parity, i) },
                        za,
                        zb,
                    ),
                    None => {
                        let p = Products::new(x, &mirror[s * ph..(s + 1) * ph]);
                        self.col_strip.process_with(|i| unsafe { p.mirrored_full(i) }, za, zb)
                    }
                };
                scatter_rows(&mut work.t, pw, mirrored, out, (y0, ny));
            }
        }
        // Along x, a row block at a time, each handed on while in cache.
        work.rb.resize(pw, Z8::default());
        work.rc.resize(pw, Z8::default());
        for (b, block) in work.t.chunks_exact(pw).enumerate() {
            let out = self.row_strip.process_with(
                // SAFETY: `process_with` reads only i < pw = block.len().
                |i| unsafe { *block.get_unchecked(i) },
                &mut work.rb,
                &mut work.rc,
            );
            sink(&mut work.planes, b, &out[x0..x0 + nx]);
        }
    }

    /// The column `pw - m` of the other half (`pw / 2 + 1..pw`) that mirrors stored column `m`,
    /// if there is one (not for `m = 0` and, with `pw` even, `m = pw / 2`).
    fn mirror_column(&self, m: usize) -> Option<usize> {
        let (pw, half) = (self.pw, self.pw / 2 + 1);
        (m >= 1 && m < half && pw - m >= half).then(|| pw - m)
    }

    /// Number of strips of eight stored columns (`ceil((pw / 2 + 1) / 8)`).
    fn n_strips(&self) -> usize {
        (self.pw / 2 + 1).div_ceil(LANES)
    }

    /// The stored columns `m = 8 s + l` (`l < 8`, zero beyond `pw / 2`) of the column-major
    /// plane `cols` (columns of length `ph`), as strips rounded to `f32`; with `mirror`, the
    /// columns `pw - m` instead (zero where `pw - m` is not in the other half `pw / 2 + 1..pw`).
    fn to_strips(&self, cols: &[C], mirror: bool, out: &mut Vec<Z8>) {
        let (ph, half) = (self.ph, self.pw / 2 + 1);
        out.clear();
        out.resize(self.n_strips() * ph, Z8::default());
        for (s, strip) in out.chunks_exact_mut(ph).enumerate() {
            for l in 0..LANES {
                let m = LANES * s + l;
                let kx = if mirror { self.mirror_column(m) } else { (m < half).then_some(m) };
                if let Some(kx) = kx {
                    for (z, v) in strip.iter_mut().zip(&cols[kx * ph..(kx + 1) * ph]) {
                        z.re[l] = v.re as f32;
                        z.im[l] = v.im as f32;
                    }
                }
            }
        }
    }
}
