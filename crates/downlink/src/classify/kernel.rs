//! The RBF kernel and the ways the solver reads it: rows of a precomputed Gram matrix, or rows
//! computed on demand behind a least-recently-used cache.
//!
//! Every kernel value in the module, whether precomputed, cached or computed at prediction
//! time, comes from the same function [`rbf`] with the same order of operations, so the three
//! paths give bit-identical values and results do not depend on which one was taken.

use rayon::prelude::*;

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

/// `K(a, b) = exp(-gamma ||a - b||^2)`.
#[inline]
pub(crate) fn rbf(a: &[f64], b: &[f64], gamma: f64) -> f64 {
    (-gamma * sq_dist(a, b)).exp()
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
pub(crate) struct RbfCache<'a> {
    points: Vec<&'a [f64]>,
    gamma: f64,
    rows: Vec<Option<Vec<f64>>>,
    last_used: Vec<u64>,
    cached: Vec<usize>,
    clock: u64,
    capacity: usize,
}

impl<'a> RbfCache<'a> {
    /// `cache_bytes` bounds the memory of the cached rows (at least two rows are kept).
    pub fn new(points: Vec<&'a [f64]>, gamma: f64, cache_bytes: usize) -> Self {
        let l = points.len();
        let row_bytes = (l * std::mem::size_of::<f64>()).max(1);
        let capacity = (cache_bytes / row_bytes).clamp(2, l.max(2));
        Self {
            points,
            gamma,
            rows: vec![None; l],
            last_used: vec![0; l],
            cached: Vec::new(),
            clock: 0,
            capacity,
        }
    }
}

impl RowFill for RbfCache<'_> {
    #[inline]
    fn diag(&self, i: usize) -> f64 {
        rbf(self.points[i], self.points[i], self.gamma)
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
        row.extend(self.points.iter().map(|q| rbf(p, q, self.gamma)));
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
    OnDemand { x: &'a [Vec<f64>], gamma: f64 },
}

impl<'a> KernelPlan<'a> {
    /// The full Gram matrix when `n^2` values fit in `cache_bytes`, otherwise on demand.
    pub fn new(x: &'a [Vec<f64>], gamma: f64, cache_bytes: usize) -> Self {
        let n = x.len();
        let full_bytes = n.saturating_mul(n).saturating_mul(std::mem::size_of::<f64>());
        if full_bytes <= cache_bytes {
            let mut gram = vec![0.0; n * n];
            gram.par_chunks_mut(n.max(1)).enumerate().for_each(|(i, row)| {
                for (j, g) in row.iter_mut().enumerate() {
                    *g = rbf(&x[i], &x[j], gamma);
                }
            });
            KernelPlan::Full { gram, n }
        } else {
            KernelPlan::OnDemand { x, gamma }
        }
    }

    /// Kernel value between two global indices.
    #[inline]
    pub fn k(&self, i: usize, j: usize) -> f64 {
        match self {
            KernelPlan::Full { gram, n } => gram[i * n + j],
            KernelPlan::OnDemand { x, gamma } => rbf(&x[i], &x[j], *gamma),
        }
    }
}
