//! k-fold cross-validation (stratified, or by whole groups) and grid search over `(C, gamma)`.

use super::confusion::ConfusionMatrix;
use super::kernel::KernelPlan;
use super::svm::{
    check_data, check_domain, check_positive, class_pairs, fit_pair, invalid, vote, SolveSettings,
    SvmParams,
};
use super::ClassifyError;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CvParams {
    /// Number of folds `k >= 2`. Default `10`. With groups, `min(folds, number of groups)`
    /// folds are used.
    pub folds: usize,
    /// Values of `C` to try. Default `2^-1, 2^1, .., 2^9` (`0.5, 2, 8, 32, 128, 512`), the
    /// coarse libsvm grid thinned to the range that matters for histogram features.
    pub c_grid: Vec<f64>,
    /// Values of `gamma` to try. Default `2^-1, 2^1, .., 2^9` (`0.5, 2, 8, 32, 128, 512`):
    /// squared distances between L1-normalised 16-bin histograms are of order `1e-3..1e-1`, so
    /// `gamma ||x - z||^2` spans the useful range `~1e-3..~50`.
    pub gamma_grid: Vec<f64>,
    /// Seed of the fold assignment (the shuffle of each class, or the order of equally sized
    /// groups). Default `0`.
    pub seed: u64,
    /// Settings of every fit other than `C` and `gamma` (`tolerance`, `max_iter`, `cache_mb`;
    /// `probability_folds` and `seed` are not used by the cross-validation, which scores the
    /// one-vs-one vote). Copied into [`CvReport::best`] with the chosen `C` and `gamma`.
    /// Default [`SvmParams::default`].
    pub svm: SvmParams,
}

fn pow2_grid() -> Vec<f64> {
    (0..6).map(|i| 2f64.powi(2 * i - 1)).collect()
}

impl Default for CvParams {
    fn default() -> Self {
        Self {
            folds: 10,
            c_grid: pow2_grid(),
            gamma_grid: pow2_grid(),
            seed: 0,
            svm: SvmParams::default(),
        }
    }
}

impl CvParams {
    /// Checks `folds >= 2`, non-empty grids of finite values `> 0`, and
    /// [`SvmParams::validate`] of `svm`.
    pub fn validate(&self) -> Result<(), ClassifyError> {
        if self.folds < 2 {
            return Err(invalid("folds", format!("must be at least 2, got {}", self.folds)));
        }
        for (name, grid) in [("c_grid", &self.c_grid), ("gamma_grid", &self.gamma_grid)] {
            if grid.is_empty() {
                return Err(invalid(name, "must not be empty".to_string()));
            }
            for &v in grid {
                check_positive(name, v)?;
            }
        }
        self.svm.validate()
    }
}

/// The result of [`cross_validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// `CvParams::svm` with the chosen `C` and `gamma`: pass it to [`train`](super::train).
    pub best: SvmParams,
    /// Cross-validated accuracy at `best` (fraction of samples whose out-of-fold prediction is
    /// right).
    pub accuracy: f64,
    /// `(C, gamma, accuracy)` for every grid point, `C`-major in the order of the grids.
    pub grid: Vec<(f64, f64, f64)>,
    /// Out-of-fold prediction of every sample at `best`.
    pub predictions: Vec<usize>,
    /// `predictions` against the true labels: `row_normalised` of it is the emission matrix.
    pub confusion: ConfusionMatrix,
    /// Fold of every sample (the same for every grid point).
    pub folds: Vec<usize>,
    /// Number of binary SMO solves, over the whole grid, that stopped at `max_iter`.
    pub unconverged: usize,
}

/// Assigns samples to folds.
///
/// Without groups: stratified; each class is shuffled (seeded) and dealt round-robin, the count
/// continuing from one class to the next, so every class is spread evenly and folds differ in
/// size by at most one. With groups: whole groups are dealt greedily, largest first (equal
/// sizes in a seeded random order), each to the fold with fewest samples so far (ties to the
/// lowest fold).
fn assign_folds(
    y: &[usize],
    counts: &[usize],
    class_names: &[String],
    groups: Option<&[String]>,
    folds: usize,
    seed: u64,
) -> Result<(Vec<usize>, usize), ClassifyError> {
    let n = y.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut fold_of = vec![0; n];
    match groups {
        None => {
            for (c, &m) in counts.iter().enumerate() {
                if m < folds {
                    return Err(ClassifyError::ClassTooSmall {
                        class: class_names[c].clone(),
                        count: m,
                        needed: folds,
                        reason: "stratified cross-validation puts every class in every fold",
                    });
                }
            }
            let mut dealt = 0;
            for c in 0..counts.len() {
                let mut members: Vec<usize> = (0..n).filter(|&i| y[i] == c).collect();
                members.shuffle(&mut rng);
                for i in members {
                    fold_of[i] = dealt % folds;
                    dealt += 1;
                }
            }
            Ok((fold_of, folds))
        }
        Some(groups) => {
            if groups.len() != n {
                return Err(ClassifyError::LengthMismatch {
                    what: "groups (one per sample)",
                    expected: n,
                    got: groups.len(),
                });
            }
            for (c, &m) in counts.iter().enumerate() {
                if m < 2 {
                    return Err(ClassifyError::ClassTooSmall {
                        class: class_names[c].clone(),
                        count: m,
                        needed: 2,
                        reason: "training needs every class at least twice",
                    });
                }
            }
            // Distinct groups in order of first appearance, and their members.
            let mut names: Vec<&str> = Vec::new();
            let mut index = std::collections::HashMap::new();
            let mut members: Vec<Vec<usize>> = Vec::new();
            for (i, g) in groups.iter().enumerate() {
                let id = *index.entry(g.as_str()).or_insert_with(|| {
                    names.push(g);
                    members.push(Vec::new());
                    members.len() - 1
                });
                members[id].push(i);
            }
            let n_groups = members.len();
            if n_groups < 2 {
                return Err(ClassifyError::TooFewGroups { groups: n_groups });
            }
            let folds = folds.min(n_groups);
            let mut order: Vec<usize> = (0..n_groups).collect();
            order.shuffle(&mut rng);
            order.sort_by_key(|&g| std::cmp::Reverse(members[g].len()));
            let mut sizes = vec![0usize; folds];
            for g in order {
                let mut f = 0;
                for h in 1..folds {
                    if sizes[h] < sizes[f] {
                        f = h;
                    }
                }
                sizes[f] += members[g].len();
                for &i in &members[g] {
                    fold_of[i] = f;
                }
            }
            Ok((fold_of, folds))
        }
    }
}

/// Cross-validates a one-vs-one SVM with the kernel `svm.kernel` over the grid
/// `c_grid x gamma_grid` and picks the point with the best accuracy (ties: smaller `C`, then
/// smaller `gamma`). For [`Kernel::Intersection`](super::Kernel::Intersection), which has no
/// width, the grid is `c_grid x [svm.gamma]`.
///
/// Folds: stratified k-fold when `groups` is `None`; when `groups` gives a group name per
/// sample (a traverse, a site, an image sequence), every group lies in exactly one fold, so
/// that the estimate is not inflated by near-duplicate neighbouring images; see
/// [`CvReport::folds`]. Each sample is predicted by the one-vs-one vote
/// ([`Svm::predict`](super::Svm::predict)) of the machines trained on the other folds; a class
/// missing from a fold's training set is never predicted in that fold.
///
/// For each `gamma` the Gram matrix of all samples is computed once (when it fits in
/// `svm.cache_mb`) and shared by every `C`, fold and pair. The `(C, fold, pair)` solves run in
/// parallel with rayon and are gathered in a fixed order, so the report depends on the data,
/// the parameters and the seed only, not on the number of threads.
///
/// # Errors
/// [`ClassifyError::InvalidParameter`] from [`CvParams::validate`]; the data errors of
/// [`train`](super::train); [`ClassifyError::ClassTooSmall`] when a class has fewer than
/// `folds` samples (stratified) or fewer than 2 (grouped); [`ClassifyError::LengthMismatch`]
/// for `groups` of the wrong length; [`ClassifyError::TooFewGroups`] for fewer than 2 groups.
///
/// # Complexity
/// For each of the `G` values of gamma, `O(n^2 m)` for the Gram matrix (memory `O(n^2)`), then
/// `|c_grid| * folds * k (k - 1) / 2` SMO solves, each `O(l)` per iteration on the `l` training
/// samples of two classes, and `O(n s)` to predict the held-out samples.
///
/// # References
/// * C.-W. Hsu, C.-C. Chang, C.-J. Lin, "A practical guide to support vector classification",
///   2003 (grid search over `(C, gamma)` by cross-validation).
/// * D. R. Thompson, T. Smith, D. Wettergreen, ICRA 2008 (the seed paper: the cross-validated
///   confusion matrix as the emission matrix).
///
/// ```
/// use downlink_texture::classify::{cross_validate, CvParams};
/// use approx::assert_abs_diff_eq;
/// // Two well separated clusters of 6 points each, in 3 groups of 4 (2 + 2 per group).
/// let x: Vec<Vec<f64>> = (0..12)
///     .map(|i| vec![if i < 6 { 0.0 } else { 3.0 } + 0.01 * i as f64, 0.0])
///     .collect();
/// let y: Vec<usize> = (0..12).map(|i| usize::from(i >= 6)).collect();
/// let groups: Vec<String> = (0..12).map(|i| format!("traverse {}", (i % 6) / 2)).collect();
/// let names = ["rock".to_string(), "sand".to_string()];
/// let params = CvParams { c_grid: vec![1.0, 10.0], gamma_grid: vec![0.5], ..CvParams::default() };
/// let report = cross_validate(&x, &y, &names, Some(&groups), &params).unwrap();
/// assert_eq!(report.confusion.counts(), [vec![6, 0], vec![0, 6]]);
/// assert_abs_diff_eq!(report.best.c, 1.0, epsilon = 0.0); // both C perfect: tie to the smaller
/// assert_eq!(report.grid.len(), 2);
/// assert_eq!(report.folds.iter().max(), Some(&2)); // 3 groups -> 3 folds
/// ```
pub fn cross_validate(
    x: &[Vec<f64>],
    y: &[usize],
    class_names: &[String],
    groups: Option<&[String]>,
    params: &CvParams,
) -> Result<CvReport, ClassifyError> {
    params.validate()?;
    let counts = check_data(x, y, class_names)?;
    check_domain(x, params.svm.kernel)?;
    let (fold_of, folds) =
        assign_folds(y, &counts, class_names, groups, params.folds, params.seed)?;
    let n = x.len();
    let k = class_names.len();
    let pairs = class_pairs(k);
    let test: Vec<Vec<usize>> =
        (0..folds).map(|f| (0..n).filter(|&i| fold_of[i] == f).collect()).collect();
    // train_by_class[f][c]: training samples of class c when fold f is held out.
    let train_by_class: Vec<Vec<Vec<usize>>> = (0..folds)
        .map(|f| {
            (0..k).map(|c| (0..n).filter(|&i| fold_of[i] != f && y[i] == c).collect()).collect()
        })
        .collect();
    let nc = params.c_grid.len();
    // A kernel without a width is solved once, at `svm.gamma` (which it ignores).
    let gammas = if params.svm.kernel.uses_gamma() {
        params.gamma_grid.clone()
    } else {
        vec![params.svm.gamma]
    };
    let ng = gammas.len();
    let n_pairs = pairs.len();
    let settings = SolveSettings::new(&params.svm);
    // One task per (fold, pair): its kernel block is set up once and solved for every C.
    let tasks: Vec<(usize, usize)> =
        (0..folds).flat_map(|f| (0..n_pairs).map(move |p| (f, p))).collect();

    // predictions[ci][gi][i]
    let mut predictions = vec![vec![Vec::new(); ng]; nc];
    let mut unconverged = 0;
    for (gi, &gamma) in gammas.iter().enumerate() {
        let plan = KernelPlan::new(x, params.svm.kernel, gamma, params.svm.cache_bytes());
        // results[task][ci] = (decision values of the fold's test samples, converged).
        let results: Vec<Vec<(Vec<f64>, bool)>> = tasks
            .par_iter()
            .map(|&(f, p)| {
                let (a, b) = pairs[p];
                let fits = fit_pair(
                    &plan,
                    &train_by_class[f][a],
                    &train_by_class[f][b],
                    &params.c_grid,
                    settings,
                );
                fits.iter()
                    .map(|fit| {
                        let dec = test[f].iter().map(|&j| fit.decision(&plan, j)).collect();
                        (dec, fit.converged)
                    })
                    .collect()
            })
            .collect();
        unconverged += results.iter().flatten().filter(|r| !r.1).count();
        for ci in 0..nc {
            let mut pred = vec![0; n];
            for f in 0..folds {
                let block = &results[f * n_pairs..(f + 1) * n_pairs];
                let mut dec = vec![0.0; n_pairs];
                for (t, &j) in test[f].iter().enumerate() {
                    for (d, r) in dec.iter_mut().zip(block) {
                        *d = r[ci].0[t];
                    }
                    pred[j] = vote(k, &dec);
                }
            }
            predictions[ci][gi] = pred;
        }
    }

    let correct = |pred: &[usize]| pred.iter().zip(y).filter(|(p, t)| p == t).count();
    let mut grid = Vec::with_capacity(nc * ng);
    let mut best: Option<(usize, usize, usize)> = None; // (correct, ci, gi)
    for ci in 0..nc {
        for gi in 0..ng {
            let right = correct(&predictions[ci][gi]);
            let (c, g) = (params.c_grid[ci], gammas[gi]);
            grid.push((c, g, right as f64 / n as f64));
            let better = match best {
                None => true,
                Some((r, bc, bg)) => {
                    let (cb, gb) = (params.c_grid[bc], gammas[bg]);
                    right > r || (right == r && (c < cb || (c <= cb && g < gb)))
                }
            };
            if better {
                best = Some((right, ci, gi));
            }
        }
    }
    let (right, ci, gi) = best.ok_or_else(|| invalid("c_grid", "must not be empty".into()))?;
    let predictions = std::mem::take(&mut predictions[ci][gi]);
    let confusion = ConfusionMatrix::from_predictions(class_names.to_vec(), y, &predictions)?;
    Ok(CvReport {
        best: SvmParams { c: params.c_grid[ci], gamma: gammas[gi], ..params.svm.clone() },
        accuracy: right as f64 / n as f64,
        grid,
        predictions,
        confusion,
        folds: fold_of,
        unconverged,
    })
}
