//! Maximum Response 8 (MR8) filter responses, by FFT convolution with the RFS bank.
//!
//! For an image `I` (first normalised to zero mean and unit variance,
//! [`GreyImage::normalise_zero_mean_unit_variance`]), the 38 RFS filters `f_i`
//! ([`FilterBank`]) give the responses `R_i = I * f_i`, a linear 2-D **convolution** (the filter
//! is flipped, as MATLAB's `conv2(I, F(:,:,i), 'valid')` in the reference code does). The image is
//! first extended at its borders by `h = (support - 1) / 2 = 24` pixels of symmetric reflection
//! (MATLAB `padarray(I, [h h], 'symmetric')`: `... c b a | a b c ... | z y x ...`, repeated
//! for images narrower than `h`), so that the `'valid'` part has the input's size.
//!
//! At each pixel the 8 MR8 values, in this **order**, are
//!
//! ```text
//! F_s     = max_k |R_{edge, s, k}|,   s = 0, 1, 2   (edge filters, max over 6 orientations)
//! F_{3+s} = max_k |R_{bar, s, k}|,    s = 0, 1, 2   (bar filters)
//! F_6     = R_gaussian,   F_7 = R_log
//! ```
//!
//! followed by the Weber contrast normalisation of the 8-vector ([`contrast_normalise`]),
//!
//! ```text
//! F <- F log(1 + L / 0.03) / L,    L = ||F||_2      (F = 0 when L = 0),
//! ```
//!
//! so the normalised vector has norm `log(1 + L / 0.03)`. Taking the maximum *absolute* response
//! makes the first six values non-negative, invariant to the filter's sign (and so to the
//! convolution-versus-correlation convention, which only flips the sign of the odd edge filters),
//! and, because the orientations are spaced by 30 degrees, exactly invariant to rotations of the
//! image by multiples of 90 degrees.
//!
//! # Implementation
//! Convolution is done by FFT: the extended image (`(H + 2h) x (W + 2h)`) is zero-padded to the
//! smallest sizes `>= H + 2h`, `>= W + 2h` with prime factors 2, 3 and 5 (enough for the kept
//! part of the circular convolution to equal the linear one); its spectrum is computed once;
//! filters are paired so that two real outputs come from one complex inverse transform (real
//! part = filter `2p`, imaginary part = filter `2p + 1`); only the kept rows are transformed
//! along `x`. The inverse transforms run in `f32` on strips of eight columns (then eight rows)
//! side by side, with the spectrum products computed as the first pass reads them, in the same
//! floating-point operations on every processor (fused multiply-adds included; the forward
//! transforms are `rustfft`'s, whose kernels differ by processor in the last bits). The image
//! spectrum is kept as a half plane (it is Hermitian), and so are the pair spectra, since the
//! filters, centred at the origin, are exactly even (bars, Gaussian, LoG) or odd (edges). FFT
//! plans and the 19 pair spectra are cached per padded size in the [`Mr8`], so
//! they are computed once for a run of same-size images and shared by all threads, and each
//! thread's work buffers are pooled and reused. The forward transforms, the maxima's scaling
//! and the Weber normalisation are `f64`; the spectra are rounded to `f32` for the products and
//! the inverse transforms, and the FFT path agrees with direct `f64` summation to a few `1e-7`
//! of the largest response (`2.3e-7` on a Navcam foreground; the tests allow `1e-6`). On the
//! 2,602 AI4Mars frames the built-in classifier's labels are those of the all-`f64` route on
//! every image, and 21 of 85 million pixels change texton (`docs/design/mr8.md`).
//!
//! # References
//! * M. Varma and A. Zisserman, "A statistical approach to texture classification from single
//!   images", IJCV 62(1-2), 2005, section 2.1 (MR8; Weber normalisation after Malik et al.).
//! * J. Malik, S. Belongie, T. Leung and J. Shi, "Contour and texture analysis for image
//!   segmentation", IJCV 43(1), 2001 (the contrast normalisation `log(1 + L / 0.03) / L`).

use super::fft2::{good_size, Plan};
use super::filters::FilterBank;
use super::image::GreyImage;
use super::strip::{Lanes, LANES, Z8};
use super::TextureError;
use rayon::prelude::*;
use std::sync::{Arc, Mutex, OnceLock};

pub use super::weber::{contrast_normalise, MR8_CHANNELS, WEBER_L0};

/// Default number of padded sizes whose FFT plans and filter spectra an [`Mr8`] keeps (each
/// holds `19 * (pw / 2 + 1) * ph` complex numbers, about 9 MB for a 256x128 image, plus about
/// 4 MB of reusable work buffers per thread that used it).
pub const DEFAULT_CACHE_CAPACITY: usize = 4;

/// MR8 responses of one image: 8 values per pixel, pixel-major.
///
/// The value of channel `k` at row `r`, column `c` is `data[(r * width + c) * 8 + k]`; channels in
/// the order of the [module docs](self): edge scales 1-3, bar scales 1-3, Gaussian, LoG, after
/// Weber normalisation.
///
/// Stored as `f64`, as the Weber normalisation computes them (from `f32` filter responses,
/// accurate to a few `1e-7` of the largest response: see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct Responses {
    /// Width of the image in pixels.
    pub width: usize,
    /// Height of the image in pixels.
    pub height: usize,
    /// `width * height * 8` values, pixel-major, rows top to bottom.
    pub data: Vec<f64>,
}

impl Responses {
    /// The 8 values of the pixel at `row`, `col`.
    ///
    /// # Panics
    /// When the pixel is outside the image.
    pub fn pixel(&self, row: usize, col: usize) -> &[f64] {
        assert!(row < self.height && col < self.width, "pixel ({row}, {col}) out of range");
        let i = (row * self.width + col) * MR8_CHANNELS;
        &self.data[i..i + MR8_CHANNELS]
    }

    /// Channel `k` (`0..8`) as a row-major image.
    ///
    /// # Panics
    /// When `k >= 8`.
    pub fn channel(&self, k: usize) -> Vec<f64> {
        assert!(k < MR8_CHANNELS, "channel {k} out of range 0..8");
        self.data.iter().skip(k).step_by(MR8_CHANNELS).copied().collect()
    }

    /// The per-pixel 8-vectors, in row-major pixel order.
    pub fn pixels(&self) -> std::slice::ChunksExact<'_, f64> {
        self.data.chunks_exact(MR8_CHANNELS)
    }
}

/// The MR8 filter (bank, FFT plans and filter spectra), shareable between threads.
///
/// `Mr8` is `Send + Sync`: one value can serve all rayon workers. Plans and spectra are built on
/// first use for each padded FFT size (images of nearby sizes can share one) and kept for the
/// [`DEFAULT_CACHE_CAPACITY`] (or [`Mr8::with_cache_capacity`]) most recently used sizes; a size
/// is built once even when several threads ask for it at the same time.
///
/// ```
/// use downlink_texture::texture::{GreyImage, Mr8};
/// let mr8 = Mr8::rfs();
/// // A 30x20 test pattern and the same pattern rotated by 90 degrees clockwise.
/// let (w, h) = (30, 20);
/// let px = |r: usize, c: usize| ((r * r + 3 * c) % 17) as f64 + (c as f64 / 5.0).sin();
/// let img = GreyImage::new(w, h, (0..w * h).map(|i| px(i / w, i % w)).collect()).unwrap();
/// let rot = GreyImage::new(h, w, (0..w * h).map(|i| px(h - 1 - i % h, i / h)).collect()).unwrap();
/// let (a, b) = (mr8.responses(&img).unwrap(), mr8.responses(&rot).unwrap());
/// assert_eq!((b.width, b.height), (20, 30));
/// // MR8 is invariant to 90-degree rotations: pixel (r, c) of the rotated image is pixel
/// // (h - 1 - c, r) of the original, with the same 8 values.
/// let mut worst = 0.0f64;
/// for r in 0..w {
///     for c in 0..h {
///         for (x, y) in b.pixel(r, c).iter().zip(a.pixel(h - 1 - c, r)) {
///             worst = worst.max((x - y).abs());
///         }
///     }
/// }
/// // (Up to the f32 rounding of the inverse transforms, which the two layouts do differently.)
/// assert!(worst < 1e-5, "{worst}");
/// // A flat image has no texture: every filter has zero mean, so all responses are 0.
/// let flat = GreyImage::new(8, 8, vec![0.5; 64]).unwrap();
/// assert!(mr8.responses(&flat).unwrap().data.iter().all(|&v| v == 0.0));
/// ```
pub struct Mr8 {
    bank: FilterBank,
    cache: Mutex<Cache>,
}

struct Cache {
    capacity: usize,
    tick: u64,
    entries: Vec<Entry>,
}

struct Entry {
    size: (usize, usize),
    plan: Arc<OnceLock<Plan>>,
    used: u64,
}

impl std::fmt::Debug for Mr8 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let sizes: Vec<(usize, usize)> = self.lock_cache().entries.iter().map(|e| e.size).collect();
        f.debug_struct("Mr8")
            .field("support", &self.bank.support())
            .field("cached_fft_sizes", &sizes)
            .finish()
    }
}

impl Default for Mr8 {
    /// [`Mr8::rfs`].
    fn default() -> Self {
        Mr8::rfs()
    }
}

impl Mr8 {
    /// MR8 with the RFS bank of [`FilterBank::rfs`].
    pub fn rfs() -> Mr8 {
        Mr8::new(FilterBank::rfs())
    }

    /// MR8 with a given bank (e.g. the reference file read by [`FilterBank::from_f64le`]), in
    /// the RFS order.
    pub fn new(bank: FilterBank) -> Mr8 {
        Mr8::with_cache_capacity(bank, DEFAULT_CACHE_CAPACITY)
    }

    /// MR8 keeping plans for at most `capacity` padded sizes (at least 1).
    pub fn with_cache_capacity(bank: FilterBank, capacity: usize) -> Mr8 {
        let cache = Cache { capacity: capacity.max(1), tick: 0, entries: Vec::new() };
        Mr8 { bank, cache: Mutex::new(cache) }
    }

    /// The filter bank.
    pub fn bank(&self) -> &FilterBank {
        &self.bank
    }

    /// The padded FFT size `(rows, columns)` used for a `width x height` image: the smallest
    /// numbers `>= height + 2h` and `>= width + 2h` with prime factors 2, 3 and 5.
    ///
    /// ```
    /// use downlink_texture::texture::Mr8;
    /// // 128 + 48 = 176 = 2^4 11 -> 180 = 2^2 3^2 5;  256 + 48 = 304 = 2^4 19 -> 320 = 2^6 5.
    /// assert_eq!(Mr8::rfs().fft_size(256, 128), Some((180, 320)));
    /// ```
    pub fn fft_size(&self, width: usize, height: usize) -> Option<(usize, usize)> {
        let pad = self.bank.support() - 1;
        let ph = good_size(height.checked_add(pad)?)?;
        let pw = good_size(width.checked_add(pad)?)?;
        ph.checked_mul(pw)?.checked_mul(64)?;
        Some((ph, pw))
    }

    /// The MR8 responses of `img` (normalised to zero mean and unit variance first); see the
    /// [module docs](self) for the definition and the channel order.
    ///
    /// # Errors
    /// [`TextureError::ImageTooLarge`] when the FFT buffer sizes overflow.
    ///
    /// # Complexity
    /// With `P = ph * pw` the padded size: `O(P log P)` for the image spectrum and 19 paired
    /// inverse transforms, `O(38 P)` multiplications, `O(N)` for the maxima; `O(P)` extra memory.
    /// Plans and filter spectra for a new size cost about 38 more forward transforms, once.
    /// The inverse transforms and the element-wise loops run vectorised with AVX2 and FMA when
    /// the processor has them, with the same results bit for bit (see `texture/strip.rs`).
    /// Measured (`examples/classify_stages`, one core of the 2-core AMD EPYC (Zen 3)
    /// development machine): about 4.3 ms for a 256x128 image (padded to 180x320); about 40 ms
    /// for the first image of a new size.
    pub fn responses(&self, img: &GreyImage) -> Result<Responses, TextureError> {
        let mut out = Responses { width: 0, height: 0, data: Vec::new() };
        self.responses_into(img, &mut out)?;
        Ok(out)
    }

    /// [`Mr8::responses`] into `out`, whose buffer is reused: for a run of images of one size
    /// on one thread, no new memory is allocated (and no fresh pages touched) per image. The
    /// values are those of [`Mr8::responses`]; `out`'s content on entry does not matter.
    ///
    /// # Errors
    /// As [`Mr8::responses`] (`out` then holds no pixels).
    ///
    /// # Complexity
    /// As [`Mr8::responses`].
    ///
    /// ```
    /// use downlink_texture::texture::{GreyImage, Mr8, Responses};
    /// let mr8 = Mr8::rfs();
    /// let img = GreyImage::new(9, 7, (0..63).map(|i| (i % 5) as f64).collect()).unwrap();
    /// let mut out = Responses { width: 0, height: 0, data: Vec::new() };
    /// mr8.responses_into(&img, &mut out).unwrap();
    /// assert_eq!(out, mr8.responses(&img).unwrap());
    /// ```
    pub fn responses_into(&self, img: &GreyImage, out: &mut Responses) -> Result<(), TextureError> {
        let (w, h) = (img.width(), img.height());
        let n = w * h;
        let normalised = img.normalise_zero_mean_unit_variance();
        // Pairs (2p, 2p + 1) never straddle two channels: 6 orientations per channel.
        let n_pairs_per_channel = super::filters::RFS_ORIENTATIONS / 2;
        let n_oriented_pairs = 2 * super::filters::RFS_SCALES.len() * n_pairs_per_channel;
        (out.width, out.height) = (0, 0);
        out.data.clear();
        let scale = self.scale(img)?;
        // `planes`: the six running maxima, channel-major, in row blocks of eight rows (lane =
        // row), `[k][b][c]`. Filled block by block when the last pair (the Gaussian and the
        // LoG) arrives: by then the six maxima of the block are final, so each output row is
        // written once, while in cache. Rows are appended in order as they are finished (no
        // zero-fill of the whole output).
        let n_blocks = h.div_ceil(LANES);
        let plane_len = n_blocks * w;
        let mut data = std::mem::take(&mut out.data);
        data.clear();
        data.reserve(n * MR8_CHANNELS);
        let on_block = |lanes: &mut Vec<Lanes>, pair: usize, b: usize, block: &[Z8]| {
            if lanes.len() != 6 * plane_len {
                lanes.clear();
                lanes.resize(6 * plane_len, [0.0; LANES]);
            }
            let rows = LANES.min(h - b * LANES);
            if pair < n_oriented_pairs {
                // Channels 0..6: max |response| (unscaled; the scale is positive).
                let k = pair / n_pairs_per_channel;
                let plane = &mut lanes[(k * n_blocks + b) * w..][..w];
                super::product::abs_max_block(plane, block, pair % n_pairs_per_channel == 0);
            } else {
                // Pair 18: the Gaussian (real part) and the LoG (imaginary part) of the block.
                let maxima: [&[Lanes]; 6] =
                    std::array::from_fn(|k| &lanes[(k * n_blocks + b) * w..][..w]);
                debug_assert_eq!(data.len(), b * LANES * w * MR8_CHANNELS, "blocks in order");
                let out = &mut data.spare_capacity_mut()[..rows * w * MR8_CHANNELS];
                super::product::weber_block(maxima, block, scale, rows, out);
                // SAFETY: `weber_block` wrote every value of `out`, the next `rows w 8` values of
                // the capacity reserved above (`n 8` in all).
                unsafe { data.set_len((b * LANES + rows) * w * MR8_CHANNELS) };
            }
        };
        let filtered = self.filter_pairs(&normalised, on_block);
        if filtered.is_ok() {
            *out = Responses { width: w, height: h, data };
        } else {
            data.clear();
            out.data = data;
        }
        filtered
    }

    /// [`Mr8::responses`] of several images in parallel (rayon), results in input order. The
    /// values do not depend on the number of threads.
    ///
    /// # Errors
    /// The error of the first image (in input order) that failed.
    ///
    /// ```
    /// use downlink_texture::texture::{GreyImage, Mr8};
    /// let mr8 = Mr8::rfs();
    /// let imgs: Vec<GreyImage> = (1..4)
    ///     .map(|k| GreyImage::new(9, 7, (0..63).map(|i| ((i * k) % 5) as f64).collect()).unwrap())
    ///     .collect();
    /// let batch = mr8.responses_batch(&imgs).unwrap();
    /// assert_eq!(batch[2], mr8.responses(&imgs[2]).unwrap());
    /// ```
    pub fn responses_batch(&self, images: &[GreyImage]) -> Result<Vec<Responses>, TextureError> {
        super::first_error_in_order(images.par_iter().map(|img| self.responses(img)).collect())
    }

    /// The 38 raw filter responses of `img` **as given** (not normalised), each a row-major image
    /// of the input's size, in the bank's order: `R_i = extend(img) * f_i` (convolution with
    /// symmetric-reflection borders, as in the [module docs](self)). The MR8 values are taken
    /// from these; [`convolve_direct`] computes the same thing the slow way.
    ///
    /// # Errors
    /// [`TextureError::ImageTooLarge`] when the FFT buffer sizes overflow.
    ///
    /// # Complexity
    /// As [`Mr8::responses`], plus `O(38 N)` memory for the output.
    ///
    /// ```
    /// use downlink_texture::texture::{convolve_direct, GreyImage, Mr8};
    /// let img = GreyImage::new(6, 5, (0..30).map(|i| (i % 7) as f64).collect()).unwrap();
    /// let mr8 = Mr8::rfs();
    /// let fft = mr8.filter_responses(&img).unwrap();
    /// let direct = convolve_direct(&img, mr8.bank().filter(20), 49).unwrap();
    /// for (a, b) in fft[20].iter().zip(&direct) {
    ///     approx::assert_abs_diff_eq!(a, b, epsilon = 1e-6);
    /// }
    /// ```
    pub fn filter_responses(&self, img: &GreyImage) -> Result<Vec<Vec<f64>>, TextureError> {
        let (w, n) = (img.width(), img.width() * img.height());
        let mut out = vec![vec![0.0; n]; self.bank.len()];
        let scale = self.scale(img)?;
        let h = img.height();
        self.filter_pairs(img, |_, pair, b, block| {
            let (a, rest) = out.split_at_mut(2 * pair + 1);
            let (a, bb) = (&mut a[2 * pair], &mut rest[0]);
            for l in 0..LANES.min(h - b * LANES) {
                let r = b * LANES + l;
                let (a, bb) = (&mut a[r * w..(r + 1) * w], &mut bb[r * w..(r + 1) * w]);
                for ((a, bb), v) in a.iter_mut().zip(bb.iter_mut()).zip(block) {
                    *a = f64::from(v.re[l]) * scale;
                    *bb = f64::from(v.im[l]) * scale;
                }
            }
        })?;
        Ok(out)
    }

    /// The normalisation `1 / (ph pw)` of the inverse transforms for `img`'s padded size.
    fn scale(&self, img: &GreyImage) -> Result<f64, TextureError> {
        let (w, h) = (img.width(), img.height());
        let (ph, pw) =
            self.fft_size(w, h).ok_or(TextureError::ImageTooLarge { width: w, height: h })?;
        Ok(1.0 / (ph * pw) as f64)
    }

    /// Filters `img` with every filter pair of the bank: `on_block(planes, pair, b, values)` gets
    /// row block `b` of the pair's output (`values[c]`: column `c` of rows `4 b + l` in lane
    /// `l`, lanes of rows beyond the image to be ignored; real part: filter `2 pair`, imaginary
    /// part: filter `2 pair + 1`, unscaled: multiply by [`Mr8::scale`]), pairs in order, blocks
    /// in order. `planes` is a buffer reused across calls (its content on entry is arbitrary).
    fn filter_pairs(
        &self,
        img: &GreyImage,
        mut on_block: impl FnMut(&mut Vec<Lanes>, usize, usize, &[Z8]),
    ) -> Result<(), TextureError> {
        let (w, h) = (img.width(), img.height());
        let too_large = || TextureError::ImageTooLarge { width: w, height: h };
        let (ph, pw) = self.fft_size(w, h).ok_or_else(too_large)?;
        let pad = self.bank.support() - 1;
        let (he, we) = (h + pad, w + pad);
        let cell = self.plan(ph, pw);
        let plan = cell.get_or_init(|| Plan::new(ph, pw, &self.bank));
        let mut work = plan.take_work();
        let mut ext = std::mem::take(&mut work.ext);
        extend_symmetric(img, pad / 2, &mut ext);
        plan.forward(&ext, he, we, &mut work);
        work.ext = ext;
        for p in 0..plan.n_pairs() {
            // Output pixel (r, c) is the response centred on extended pixel (r + h', c + h').
            plan.inverse_pair(p, (pad / 2, h), (pad / 2, w), &mut work, |planes, b, block| {
                on_block(planes, p, b, block)
            });
        }
        plan.give_back(work);
        Ok(())
    }

    /// The cache cell for a padded size; the caller builds the plan on first use with
    /// `get_or_init`, which runs once even when several threads ask at the same time.
    fn plan(&self, ph: usize, pw: usize) -> Arc<OnceLock<Plan>> {
        let cell = {
            let mut cache = self.lock_cache();
            cache.tick += 1;
            let tick = cache.tick;
            if let Some(e) = cache.entries.iter_mut().find(|e| e.size == (ph, pw)) {
                e.used = tick;
                e.plan.clone()
            } else {
                if cache.entries.len() >= cache.capacity {
                    let oldest = (0..cache.entries.len()).min_by_key(|&i| cache.entries[i].used);
                    if let Some(i) = oldest {
                        cache.entries.swap_remove(i);
                    }
                }
                let plan = Arc::new(OnceLock::new());
                cache.entries.push(Entry { size: (ph, pw), plan: plan.clone(), used: tick });
                plan
            }
        };
        cell
    }

    fn lock_cache(&self) -> std::sync::MutexGuard<'_, Cache> {
        // The cache is consistent even if a holder panicked: recover it.
        self.cache.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Index `i` of an extended axis mapped into `0..n` by symmetric reflection (`padarray`
/// 'symmetric': the edge sample is repeated), periodic with period `2n` for any offset.
pub(crate) fn reflect(i: isize, n: usize) -> usize {
    let period = 2 * n as isize;
    let m = i.rem_euclid(period) as usize;
    if m < n {
        m
    } else {
        2 * n - 1 - m
    }
}

/// The image extended by `h` pixels on every side by symmetric reflection, row-major,
/// `(height + 2h) x (width + 2h)`, into `out`.
fn extend_symmetric(img: &GreyImage, h: usize, out: &mut Vec<f64>) {
    let (w, ht) = (img.width(), img.height());
    let we = w + 2 * h;
    let cols: Vec<usize> = (0..we).map(|c| reflect(c as isize - h as isize, w)).collect();
    out.clear();
    out.reserve(we * (ht + 2 * h));
    for r in 0..ht + 2 * h {
        let src = reflect(r as isize - h as isize, ht);
        let row = &img.data()[src * w..(src + 1) * w];
        out.extend(cols.iter().map(|&c| row[c]));
    }
}

/// The filter response of `img` by direct summation, the oracle for the FFT path:
///
/// ```text
/// R(r, c) = sum_{a, b = 0}^{s - 1} f(a, b) E(r + 2h - a, c + 2h - b),     h = (s - 1) / 2,
/// ```
///
/// where `E` is the image extended by `h` pixels of symmetric reflection (`E(r + h, c + h) =
/// I(r, c)`) and `f` is the `s x s` filter stored row-major. This is MATLAB's
/// `conv2(padarray(I, [h h], 'symmetric'), f, 'valid')`: a convolution (the filter flipped).
///
/// # Errors
/// [`TextureError::FilterShape`] when `support` is even or `filter.len() != support^2`.
///
/// # Complexity
/// `O(N s^2)` for `N` pixels: about 0.1 s per 49x49 filter on a 256x128 image.
///
/// ```
/// use downlink_texture::texture::{convolve_direct, GreyImage};
/// // A 3x3 filter that picks the pixel to the left: the flipped filter has its 1 on the right.
/// let img = GreyImage::new(3, 1, vec![1.0, 2.0, 3.0]).unwrap();
/// let f = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
/// // Symmetric reflection repeats the edge: the left neighbour of pixel 0 is pixel 0 itself.
/// assert_eq!(convolve_direct(&img, &f, 3).unwrap(), vec![1.0, 1.0, 2.0]);
/// ```
pub fn convolve_direct(
    img: &GreyImage,
    filter: &[f64],
    support: usize,
) -> Result<Vec<f64>, TextureError> {
    if support % 2 == 0 || support.checked_mul(support) != Some(filter.len()) {
        return Err(TextureError::FilterShape { support, len: filter.len() });
    }
    let h = (support - 1) / 2;
    let (w, ht) = (img.width(), img.height());
    let we = w + 2 * h;
    let mut ext = Vec::new();
    extend_symmetric(img, h, &mut ext);
    let mut out = vec![0.0; w * ht];
    for r in 0..ht {
        for c in 0..w {
            let mut acc = 0.0;
            for a in 0..support {
                let row = &ext[(r + 2 * h - a) * we..];
                let frow = &filter[a * support..(a + 1) * support];
                for (b, f) in frow.iter().enumerate() {
                    acc += f * row[c + 2 * h - b];
                }
            }
            out[r * w + c] = acc;
        }
    }
    Ok(out)
}
