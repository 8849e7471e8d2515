//! The kernels ([`Kernel`]) and the ways the solver reads them: rows of a precomputed Gram
//! matrix, or rows computed on demand behind a least-recently-used cache.
//!
//! Every kernel value in the module, whether precomputed, cached or computed at prediction
//! time, comes from the same function [`Kernel::eval`] with the same order of operations, so the
//! three paths give bit-identical values and results do not depend on which one was taken.
//! Every kernel is computed so that `K(a, b)` and `K(b, a)` are bit-identical (each term is
//! symmetric in its two arguments), so Gram matrices are exactly symmetric.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The kernel `K(x, z)` of the SVM. Serialised as `"rbf"`, `"chi2"` or `"intersection"`.
///
/// * `Rbf`: `K(x, z) = exp(-gamma ||x - z||^2)`, positive definite for every `gamma > 0`.
/// * `Chi2`: the exponential chi-squared kernel `K(x, z) = exp(-gamma D(x, z))` with
///   `D(x, z) = sum_i (x_i - z_i)^2 / (x_i + z_i)` (terms with `x_i + z_i = 0` are 0), the
///   best performer for bag-of-textons histograms in Zhang, Marszalek, Lazebnik and Schmid
///   (2007). For non-negative vectors `D` is conditionally negative definite, so `K` is
///   positive definite for every `gamma > 0` (ibid., after Berg, Christensen and Ressel).
///   Features must be non-negative (histograms).
/// * `Intersection`: the histogram intersection `K(x, z) = sum_i min(x_i, z_i)` (Swain and
///   Ballard 1991), positive definite on non-negative vectors (Maji, Berg and Malik 2008). It has
///   no width: `gamma` is ignored. Features must be non-negative.
///
/// Rounding can still make a Gram matrix very slightly indefinite; the SMO solver guards every
/// curvature `K_ii + K_jj - 2 K_ij <= 0` with libsvm's `tau = 1e-12` ([`super::smo`]), so
/// training stays well defined.
///
/// # Complexity
/// `O(m)` per value for vectors of `m` entries.
///
/// # References
/// * J. Zhang, M. Marszalek, S. Lazebnik, C. Schmid, "Local features and kernels for
///   classification of texture and object categories: a comprehensive study", IJCV 73(2), 2007.
/// * M. J. Swain, D. H. Ballard, "Color indexing", IJCV 7(1), 1991.
/// * S. Maji, A. C. Berg, J. Malik, "Classification using intersection kernel support vector
///   machines is efficient", CVPR 2008.
///
/// ```
/// use downlink_texture::classify::Kernel;
/// use approx::assert_abs_diff_eq;
/// let (x, z) = ([0.5, 0.5, 0.0], [0.25, 0.25, 0.5]);
/// // ||x - z||^2 = 0.0625 + 0.0625 + 0.25 = 0.375
/// assert_abs_diff_eq!(Kernel::Rbf.eval(&x, &z, 2.0), (-0.75f64).exp(), epsilon = 1e-15);
/// // D = 0.0625 / 0.75 + 0.0625 / 0.75 + 0.25 / 0.5 = 2 / 3
/// assert_abs_diff_eq!(Kernel::Chi2.eval(&x, &z, 1.5), (-1.0f64).exp(), epsilon = 1e-15);
/// // min: 0.25 + 0.25 + 0
/// assert_abs_diff_eq!(Kernel::Intersection.eval(&x, &z, 9.0), 0.5, epsilon = 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `exp(-gamma ||x - z||^2)`, the seed paper's kernel (the default).
    #[default]
    Rbf,
    /// `exp(-gamma sum_i (x_i - z_i)^2 / (x_i + z_i))`.
    Chi2,
    /// `sum_i min(x_i, z_i)`.
    Intersection,
}

impl Kernel {
    /// Every kernel, in the order of the variants.
    pub const ALL: [Kernel; 3] = [Kernel::Rbf, Kernel::Chi2, Kernel::Intersection];

    /// The name used in files and on the command line: `rbf`, `chi2`, `intersection`.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Rbf => "rbf",
            Kernel::Chi2 => "chi2",
            Kernel::Intersection => "intersection",
        }
    }

    /// `true` when the kernel has a width `gamma` (all but [`Kernel::Intersection`]).
    pub fn uses_gamma(self) -> bool {
        self != Kernel::Intersection
    }

    /// `true` when the kernel is defined only for non-negative features.
    pub fn needs_non_negative(self) -> bool {
        self != Kernel::Rbf
    }

    /// `K(a, b)` (sums in index order); `gamma` is ignored by [`Kernel::Intersection`].
    #[inline]
    pub fn eval(self, a: &[f64], b: &[f64], gamma: f64) -> f64 {
        match self {
            Kernel::Rbf => (-gamma * sq_dist(a, b)).exp(),
            Kernel::Chi2 => (-gamma * chi2_dist(a, b)).exp(),
            Kernel::Intersection => {
                let mut s = 0.0;
                for (u, v) in a.iter().zip(b) {
                    s += u.min(*v);
                }
                s
            }
        }
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Kernel {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("expected rbf, chi2 or intersection, got {s:?}"))
    }
}

/// Chi-squared distance `sum_i (a_i - b_i)^2 / (a_i + b_i)` over the terms with
/// `a_i + b_i > 0`, summed in index order.
#[inline]
pub(crate) fn chi2_dist(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for (u, v) in a.iter().zip(b) {
        let t = u + v;
        if t > 0.0 {
            let d = u - v;
            s += d * d / t;
        }
    }
    s
}

/// Squared Euclidean distance `sum_k (a_k - b_k)^2`, summed in index order.
#[inline]
pub(crate) fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for (u, v) in a.iter().zip(b) {
        let d = u - v;
        s += d * d;
    }
    s
}

/// Row access to the kernel matrix of one binary problem, in the problem's local indices.
pub(crate) trait KernelRows {
    /// `K(i, i)`.
    fn diag(&self, i: usize) -> f64;
    /// Row `i`: `K(i, t)` for every local `t`.
    fn row(&mut self, i: usize) -> &[f64];
    /// Rows `i` and `j` at once.
    fn two_rows(&mut self, i: usize, j: usize) -> (&[f64], &[f64]);
}

/// A dense `l x l` kernel matrix of the problem itself (row-major): rows are borrowed, not
/// copied.
pub(crate) struct DenseRows<'a> {
    pub data: &'a [f64],
    pub l: usize,
}

impl DenseRows<'_> {
    /// Copies the problem's block `K(idx[a], idx[b])` out of an `n x n` Gram matrix.
    pub fn block(gram: &[f64], n: usize, idx: &[usize]) -> Vec<f64> {
        let mut data = Vec::with_capacity(idx.len() * idx.len());
        for &g in idx {
            let row = &gram[g * n..(g + 1) * n];
            data.extend(idx.iter().map(|&t| row[t]));
        }
        data
    }
}

impl KernelRows for DenseRows<'_> {
    #[inline]
    fn diag(&self, i: usize) -> f64 {
        self.data[i * self.l + i]
    }

    #[inline]
    fn row(&mut self, i: usize) -> &[f64] {
        &self.data[i * self.l..(i + 1) * self.l]
    }

    #[inline]
    fn two_rows(&mut self, i: usize, j: usize) -> (&[f64], &[f64]) {
        let l = self.l;
        (&self.data[i * l..(i + 1) * l], &self.data[j * l..(j + 1) * l])
    }
}

/// Something that can write one kernel row into a buffer.
pub(crate) trait RowFill {
    /// `K(i, i)`.
    fn diag(&self, i: usize) -> f64;
    /// Writes `K(i, t)` for every local `t` into `out`.
    fn fill(&mut self, i: usize, out: &mut [f64]);
}

/// Two row buffers in front of a [`RowFill`]; row `i` is kept between [`KernelRows::row`] and
/// [`KernelRows::two_rows`].
pub(crate) struct Buffered<S> {
    src: S,
    bi: Vec<f64>,
    bi_of: usize,
    bj: Vec<f64>,
}

impl<S: RowFill> Buffered<S> {
    pub fn new(src: S, l: usize) -> Self {
        Self { src, bi: vec![0.0; l], bi_of: usize::MAX, bj: vec![0.0; l] }
    }
}

impl<S: RowFill> KernelRows for Buffered<S> {
    #[inline]
    fn diag(&self, i: usize) -> f64 {
        self.src.diag(i)
    }

    fn row(&mut self, i: usize) -> &[f64] {
        if self.bi_of != i {
            self.src.fill(i, &mut self.bi);
            self.bi_of = i;
        }
        &self.bi
    }

    fn two_rows(&mut self, i: usize, j: usize) -> (&[f64], &[f64]) {
        if self.bi_of != i {
            self.src.fill(i, &mut self.bi);
            self.bi_of = i;
        }
        self.src.fill(j, &mut self.bj);
        (&self.bi, &self.bj)
    }
}

/// Rows gathered from an `n x n` Gram matrix (row-major) at the problem's global indices.
pub(crate) struct GramGather<'a> {
    pub gram: &'a [f64],
    pub n: usize,
    pub idx: &'a [usize],
}

impl RowFill for GramGather<'_> {
    #[inline]
    fn diag(&self, i: usize) -> f64 {
        let g = self.idx[i];
        self.gram[g * self.n + g]
    }

    #[inline]
    fn fill(&mut self, i: usize, out: &mut [f64]) {
        let g = self.idx[i];
        let row = &self.gram[g * self.n..(g + 1) * self.n];
        for (o, &t) in out.iter_mut().zip(self.idx) {
            *o = row[t];
        }
    }
}

/// Kernel rows computed from the feature vectors on demand, with an LRU cache of whole rows.
pub(crate) struct KernelCache<'a> {
    points: Vec<&'a [f64]>,
    kernel: Kernel,
    gamma: f64,
    rows: Vec<Option<Vec<f64>>>,
    last_used: Vec<u64>,
    cached: Vec<usize>,
    clock: u64,
    capacity: usize,
}

impl<'a> KernelCache<'a> {
    /// `cache_bytes` bounds the memory of the cached rows (at least two rows are kept).
    pub fn new(points: Vec<&'a [f64]>, kernel: Kernel, gamma: f64, cache_bytes: usize) -> Self {
        let l = points.len();
        let row_bytes = (l * std::mem::size_of::<f64>()).max(1);
        let capacity = (cache_bytes / row_bytes).clamp(2, l.max(2));
        Self {
            points,
            kernel,
            gamma,
            rows: vec![None; l],
            last_used: vec![0; l],
            cached: Vec::new(),
            clock: 0,
            capacity,
        }
    }
}

impl RowFill for KernelCache<'_> {
    #[inline]
    fn diag(&self, i: usize) -> f64 {
        self.kernel.eval(self.points[i], self.points[i], self.gamma)
    }

    fn fill(&mut self, i: usize, out: &mut [f64]) {
        self.clock += 1;
        self.last_used[i] = self.clock;
        if let Some(row) = &self.rows[i] {
            out.copy_from_slice(row);
            return;
        }
        let mut row = if self.cached.len() >= self.capacity {
            // Evict the least recently used row and reuse its allocation.
            let oldest = self.cached.iter().enumerate().min_by_key(|&(_, &r)| self.last_used[r]);
            match oldest {
                Some((pos, _)) => {
                    let victim = self.cached.swap_remove(pos);
                    self.rows[victim].take().unwrap_or_default()
                }
                None => Vec::with_capacity(self.points.len()),
            }
        } else {
            Vec::with_capacity(self.points.len())
        };
        row.clear();
        let p = self.points[i];
        row.extend(self.points.iter().map(|q| self.kernel.eval(p, q, self.gamma)));
        out.copy_from_slice(&row);
        self.rows[i] = Some(row);
        self.cached.push(i);
    }
}

/// How a training run reads the kernel over the whole training set (global indices).
pub(crate) enum KernelPlan<'a> {
    /// The full `n x n` Gram matrix, row-major.
    Full { gram: Vec<f64>, n: usize },
    /// Computed on demand.
    OnDemand { x: &'a [Vec<f64>], kernel: Kernel, gamma: f64 },
}

impl<'a> KernelPlan<'a> {
    /// The full Gram matrix when `n^2` values fit in `cache_bytes`, otherwise on demand.
    pub fn new(x: &'a [Vec<f64>], kernel: Kernel, gamma: f64, cache_bytes: usize) -> Self {
        let n = x.len();
        let full_bytes = n.saturating_mul(n).saturating_mul(std::mem::size_of::<f64>());
        if full_bytes <= cache_bytes {
            let mut gram = vec![0.0; n * n];
            gram.par_chunks_mut(n.max(1)).enumerate().for_each(|(i, row)| {
                for (j, g) in row.iter_mut().enumerate() {
                    *g = kernel.eval(&x[i], &x[j], gamma);
                }
            });
            KernelPlan::Full { gram, n }
        } else {
            KernelPlan::OnDemand { x, kernel, gamma }
        }
    }

    /// Kernel value between two global indices.
    #[inline]
    pub fn k(&self, i: usize, j: usize) -> f64 {
        match self {
            KernelPlan::Full { gram, n } => gram[i * n + j],
            KernelPlan::OnDemand { x, kernel, gamma } => kernel.eval(&x[i], &x[j], *gamma),
        }
    }
}
