//! Textons: k-means++ cluster centres of filter-response vectors (Varma and Zisserman 2005).
//!
//! A texton is a prototype response vector; an image is then described by how often each
//! texton is the nearest one to its pixels' responses ([`super::histogram`]).
//!
//! # Why our own k-means
//! The data are millions of 8-dimensional points and a handful of centres; the whole algorithm is
//! some forty lines here, while `linfa-clustering` would bring `ndarray` conversions of every
//! response image and its own RNG plumbing. Ours is seeded explicitly and its parallel
//! reductions run over fixed chunks summed in order, so the same seed gives the same textons
//! whatever the thread count.
//!
//! # Method
//! k-means++ seeding (Arthur and Vassilvitskii 2007): the first centre uniformly at random, each
//! next one drawn with probability proportional to the squared distance to the nearest centre
//! chosen so far. Then Lloyd iterations: assign every point to its nearest centre, move each
//! centre to the mean of its points; an empty cluster takes the point farthest from its centre.
//! Stops when no assignment changes or after `max_iter` iterations.
//!
//! # Complexity
//! `O(n k D)` per iteration and for the seeding (`n` points, `k` centres, `D` dimensions).
//!
//! # References
//! * D. Arthur, S. Vassilvitskii, "k-means++: the advantages of careful seeding", SODA 2007.
//! * M. Varma, A. Zisserman, "A statistical approach to texture classification from single
//!   images", IJCV 62(1-2), 2005.

use downlink_core::field::{all_finite, number, FieldError};
use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Points per parallel chunk (fixed, so reductions do not depend on the thread count).
const CHUNK: usize = 4096;

/// k-means parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KMeansParams {
    /// Number of centres (default 16, as in the seed paper).
    pub k: usize,
    /// Iteration cap of Lloyd's algorithm (default 100).
    pub max_iter: usize,
}

impl Default for KMeansParams {
    fn default() -> Self {
        Self { k: 16, max_iter: 100 }
    }
}

/// Learned centres, each of dimension `dim`.
///
/// Built by [`kmeans`] or [`Textons::new`]; deserialisation goes through [`Textons::new`] too,
/// so there is always at least one centre, of dimension at least 1, and every coordinate is
/// finite. (That the dimension is the one of the filter responses they are applied to is
/// checked by whoever pairs them, e.g. [`TextureClassifier`](super::pipeline::TextureClassifier).)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TextonsRaw")]
pub struct Textons {
    dim: usize,
    centres: Vec<f64>,
    iterations: usize,
    inertia: f64,
}

/// The serialised form of [`Textons`], checked by [`Textons::new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TextonsRaw {
    dim: usize,
    centres: Vec<f64>,
    iterations: usize,
    inertia: f64,
}

impl TryFrom<TextonsRaw> for Textons {
    type Error = FieldError;

    fn try_from(t: TextonsRaw) -> Result<Self, FieldError> {
        Textons::new(t.dim, t.centres, t.iterations, t.inertia)
    }
}

/// Most centres a texton set may have: texton maps store indices as `u16`.
pub const MAX_TEXTONS: usize = u16::MAX as usize + 1;

impl Textons {
    /// Checked textons: `dim >= 1`; `centres` row-major, `k x dim` with `1 <= k <=`
    /// [`MAX_TEXTONS`]; every coordinate finite; `inertia` finite and `>= 0`. `iterations` and
    /// `inertia` only describe the k-means run.
    ///
    /// ```
    /// use downlink_texture::texture::textons::Textons;
    /// let t = Textons::new(2, vec![0.0, 1.0, 5.0, 5.0], 3, 0.5).unwrap();
    /// assert_eq!((t.k(), t.centre(1)), (2, &[5.0, 5.0][..]));
    /// let e = Textons::new(0, vec![], 0, 0.0).unwrap_err();
    /// assert_eq!(e.to_string(), "dim: expected at least 1, got 0");
    /// let e = Textons::new(2, vec![0.0, 1.0, 5.0], 0, 0.0).unwrap_err();
    /// assert_eq!(e.to_string(), "centres: expected a multiple of dim = 2 entries, got 3");
    /// ```
    pub fn new(
        dim: usize,
        centres: Vec<f64>,
        iterations: usize,
        inertia: f64,
    ) -> Result<Self, FieldError> {
        if dim == 0 {
            return Err(FieldError::expected("dim", "at least 1", 0));
        }
        if centres.is_empty() {
            return Err(FieldError::expected("centres", "at least one centre", "none"));
        }
        if centres.len() % dim != 0 {
            return Err(FieldError::expected(
                "centres",
                format!("a multiple of dim = {dim} entries"),
                centres.len(),
            ));
        }
        let k = centres.len() / dim;
        if k > MAX_TEXTONS {
            return Err(FieldError::expected(
                "centres",
                format!("at most {MAX_TEXTONS} centres"),
                k,
            ));
        }
        all_finite("centres", &centres)?;
        if !(inertia.is_finite() && inertia >= 0.0) {
            return Err(FieldError::expected("inertia", "a finite number >= 0", number(inertia)));
        }
        Ok(Self { dim, centres, iterations, inertia })
    }

    /// Dimension of each centre.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Centres, row-major (`k x dim`).
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// Lloyd iterations used.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Sum of squared distances of the points to their centres at the end.
    pub fn inertia(&self) -> f64 {
        self.inertia
    }

    /// Number of centres.
    pub fn k(&self) -> usize {
        self.centres.len() / self.dim
    }

    /// Centre `j`.
    ///
    /// # Panics
    /// When `j >= k()`.
    pub fn centre(&self, j: usize) -> &[f64] {
        &self.centres[j * self.dim..(j + 1) * self.dim]
    }

    /// Index of the nearest centre to `x` (ties to the lower index) and its squared distance.
    #[inline]
    pub fn nearest(&self, x: &[f64]) -> (usize, f64) {
        nearest(&self.centres, self.dim, x)
    }
}

/// The squared distance of `x` to the centre `c`, summed in coordinate order: the one sum every
/// texton search uses, so that they all give a pixel the same texton bit for bit.
#[inline(always)]
pub(super) fn squared_distance(c: &[f64], x: &[f64]) -> f64 {
    c.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum()
}

#[inline]
fn nearest(centres: &[f64], dim: usize, x: &[f64]) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, c) in centres.chunks_exact(dim).enumerate() {
        let d2 = squared_distance(c, x);
        if d2 < best.1 {
            best = (j, d2);
        }
    }
    best
}

/// Errors of k-means.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum KMeansError {
    /// Fewer distinct points than centres, or no points.
    #[error("k-means needs at least {k} points, got {n}")]
    TooFewPoints {
        /// Centres asked for.
        k: usize,
        /// Points given.
        n: usize,
    },
    /// `k = 0`, `dim = 0`, or data not a multiple of `dim`.
    #[error("k-means: {0}")]
    Invalid(String),
    /// A NaN or infinite coordinate.
    #[error("k-means: point {0} has a non-finite coordinate")]
    NotFinite(usize),
}

/// Clusters `points` (row-major, `n x dim`) into `params.k` centres with k-means++ seeding from
/// the caller's generator.
///
/// ```
/// use downlink_texture::texture::textons::{kmeans, KMeansParams};
/// use rand::SeedableRng;
/// // Two tight groups around 0 and 10 on a line.
/// let pts = [0.0, 0.1, -0.1, 10.0, 10.2, 9.8];
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let t = kmeans(&pts, 1, &KMeansParams { k: 2, max_iter: 50 }, &mut rng).unwrap();
/// let mut c = t.centres().to_vec();
/// c.sort_by(f64::total_cmp);
/// approx::assert_abs_diff_eq!(c[0], 0.0, epsilon = 1e-12);
/// approx::assert_abs_diff_eq!(c[1], 10.0, epsilon = 1e-12);
/// ```
pub fn kmeans<R: Rng + ?Sized>(
    points: &[f64],
    dim: usize,
    params: &KMeansParams,
    rng: &mut R,
) -> Result<Textons, KMeansError> {
    let k = params.k;
    if k == 0 || dim == 0 || points.len() % dim != 0 {
        return Err(KMeansError::Invalid(format!(
            "k = {k}, dimension {dim}, {} coordinates",
            points.len()
        )));
    }
    let n = points.len() / dim;
    if n < k {
        return Err(KMeansError::TooFewPoints { k, n });
    }
    if let Some(i) = points.iter().position(|v| !v.is_finite()) {
        return Err(KMeansError::NotFinite(i / dim));
    }
    let pt = |i: usize| &points[i * dim..(i + 1) * dim];
    // k-means++ seeding.
    let mut centres = Vec::with_capacity(k * dim);
    centres.extend_from_slice(pt(rng.gen_range(0..n)));
    let mut d2: Vec<f64> = (0..n).map(|i| sq(pt(i), &centres[..dim])).collect();
    for _ in 1..k {
        let total: f64 = chunked_sum(&d2);
        let next = if total > 0.0 {
            let mut u = rng.gen::<f64>() * total;
            let mut pick = n - 1;
            for (i, &w) in d2.iter().enumerate() {
                if u < w {
                    pick = i;
                    break;
                }
                u -= w;
            }
            pick
        } else {
            rng.gen_range(0..n)
        };
        let c = pt(next).to_vec();
        centres.extend_from_slice(&c);
        d2.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, chunk)| {
            for (j, v) in chunk.iter_mut().enumerate() {
                let i = ci * CHUNK + j;
                *v = v.min(sq(&points[i * dim..(i + 1) * dim], &c));
            }
        });
    }
    // Lloyd iterations.
    let mut assign = vec![usize::MAX; n];
    let mut iterations = 0;
    let mut inertia;
    loop {
        let parts: Vec<(Vec<f64>, Vec<usize>, usize, f64)> = assign
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(ci, chunk)| {
                let mut sums = vec![0.0; k * dim];
                let mut counts = vec![0usize; k];
                let mut changed = 0;
                let mut inertia = 0.0;
                for (j, a) in chunk.iter_mut().enumerate() {
                    let i = ci * CHUNK + j;
                    let x = &points[i * dim..(i + 1) * dim];
                    let (c, d) = nearest(&centres, dim, x);
                    if *a != c {
                        changed += 1;
                        *a = c;
                    }
                    inertia += d;
                    counts[c] += 1;
                    for (s, v) in sums[c * dim..(c + 1) * dim].iter_mut().zip(x) {
                        *s += v;
                    }
                }
                (sums, counts, changed, inertia)
            })
            .collect();
        let mut sums = vec![0.0; k * dim];
        let mut counts = vec![0usize; k];
        let mut changed = 0;
        inertia = 0.0;
        for (s, c, ch, ine) in parts {
            sums.iter_mut().zip(&s).for_each(|(a, b)| *a += b);
            counts.iter_mut().zip(&c).for_each(|(a, b)| *a += b);
            changed += ch;
            inertia += ine;
        }
        if changed == 0 || iterations >= params.max_iter {
            break;
        }
        iterations += 1;
        for j in 0..k {
            if counts[j] > 0 {
                for t in 0..dim {
                    centres[j * dim + t] = sums[j * dim + t] / counts[j] as f64;
                }
            } else {
                // Empty cluster: the point farthest from its centre (lowest index on ties).
                let mut far = (0, -1.0);
                for i in 0..n {
                    let d = sq(pt(i), &centres[assign[i] * dim..(assign[i] + 1) * dim]);
                    if d > far.1 {
                        far = (i, d);
                    }
                }
                centres[j * dim..(j + 1) * dim].copy_from_slice(pt(far.0));
                assign[far.0] = j;
            }
        }
    }
    Textons::new(dim, centres, iterations, inertia)
        .map_err(|e| KMeansError::Invalid(format!("result: {e}")))
}

#[inline]
fn sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Sum in fixed chunks, in order (independent of the thread count).
fn chunked_sum(v: &[f64]) -> f64 {
    let parts: Vec<f64> = v.par_chunks(CHUNK).map(|c| c.iter().sum()).collect();
    parts.iter().sum()
}
