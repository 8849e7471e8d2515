//! The multi-class SVM (RBF, chi-squared or intersection kernel): parameters, training, the
//! stored model and prediction.

use super::kernel::{Buffered, DenseRows, GramGather, Kernel, KernelCache, KernelPlan};
use super::probability::{couple, fit_sigmoid, sigmoid, with_mode, MIN_PROB};
use super::smo::{solve, BinarySolution};
use super::ClassifyError;
use downlink_core::field::{all_finite, count, finite, unique_names, FieldError};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Parameters of [`train`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SvmParams {
    /// Box constraint `C > 0` of the soft margin (weight of the hinge losses). Default `1.0`
    /// (libsvm's default). Pick it by [`cross_validate`](super::cross_validate).
    pub c: f64,
    /// The kernel. Default [`Kernel::Rbf`] (also when the field is missing from a file written
    /// before kernels were selectable).
    pub kernel: Kernel,
    /// Kernel width `gamma > 0`, as in the RBF `K(x, z) = exp(-gamma ||x - z||^2)` (and the
    /// chi-squared kernel; ignored, but still checked, for the intersection). Default `1.0`. For
    /// L1-normalised 16-bin histograms squared distances are of order `0.01`, so useful values
    /// are larger (tens to hundreds); pick it by [`cross_validate`](super::cross_validate).
    pub gamma: f64,
    /// SMO stopping tolerance on the maximal KKT violation `m(alpha) - M(alpha)`. Default
    /// `1e-3` (libsvm's `-e`).
    pub tolerance: f64,
    /// Iteration limit of each binary SMO solve. Default `100_000`. A solve that reaches it keeps
    /// its current (feasible, not optimal) solution and is reported by [`Svm::converged`].
    pub max_iter: usize,
    /// Memory budget for kernel values, in MiB. Default `256`. When the `n x n` Gram matrix of
    /// all samples fits, it is computed once; each binary problem then works on a dense copy of
    /// its own block when that fits in `cache_mb / threads`, or reads its rows from the shared
    /// matrix. When the Gram matrix does not fit, kernel rows are computed on demand behind a
    /// least-recently-used cache of `cache_mb / threads` per problem. Peak memory is thus up to
    /// about twice `cache_mb`. Results do not depend on this setting (every path computes the
    /// same kernel values), only speed does.
    pub cache_mb: usize,
    /// Folds of the internal cross-validation that produces the decision values Platt's
    /// sigmoids are fitted to. Default `5` (as libsvm). `0` fits them to the decision values of
    /// the training points themselves: faster, but those are biased towards the margin, so the
    /// probabilities come out overconfident.
    pub probability_folds: usize,
    /// Seed of the internal cross-validation split. Default `0`.
    pub seed: u64,
}

impl Default for SvmParams {
    fn default() -> Self {
        Self {
            c: 1.0,
            kernel: Kernel::Rbf,
            gamma: 1.0,
            tolerance: 1e-3,
            max_iter: 100_000,
            cache_mb: 256,
            probability_folds: 5,
            seed: 0,
        }
    }
}

impl SvmParams {
    /// Checks that `c`, `gamma` and `tolerance` are finite and `> 0`, `max_iter` and `cache_mb`
    /// are at least 1, and `probability_folds` is 0 or at least 2.
    pub fn validate(&self) -> Result<(), ClassifyError> {
        check_positive("c", self.c)?;
        check_positive("gamma", self.gamma)?;
        check_positive("tolerance", self.tolerance)?;
        if self.max_iter == 0 {
            return Err(invalid("max_iter", "must be at least 1".to_string()));
        }
        if self.cache_mb == 0 {
            return Err(invalid("cache_mb", "must be at least 1".to_string()));
        }
        if self.probability_folds == 1 {
            return Err(invalid(
                "probability_folds",
                "must be 0 (fit on training decision values) or at least 2, got 1".to_string(),
            ));
        }
        Ok(())
    }

    pub(crate) fn cache_bytes(&self) -> usize {
        self.cache_mb.saturating_mul(1 << 20)
    }
}

pub(crate) fn invalid(name: &'static str, reason: String) -> ClassifyError {
    ClassifyError::InvalidParameter { name, reason }
}

pub(crate) fn check_positive(name: &'static str, v: f64) -> Result<(), ClassifyError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, format!("must be finite and > 0, got {v}")))
    }
}

/// One-vs-one binary machine between classes `positive` (`f > 0`) and `negative`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PairModel {
    positive: usize,
    negative: usize,
    /// Indices into [`Svm::support_vectors`].
    support: Vec<usize>,
    /// `alpha_i y_i` for each support vector.
    coef: Vec<f64>,
    rho: f64,
    platt_a: f64,
    platt_b: f64,
    iterations: usize,
    converged: bool,
}

/// A trained multi-class SVM (one-vs-one C-SVC with Platt-scaled, pairwise-coupled
/// probabilities). Built by [`train`]; serialisable with serde (every field is plain data: class
/// names, parameters, support vectors, and per pair the coefficients `alpha_i y_i`, the offset
/// `rho` and Platt's `(A, B)`). Deserialisation checks the model's consistency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SvmRaw")]
pub struct Svm {
    classes: Vec<String>,
    params: SvmParams,
    dim: usize,
    support_vectors: Vec<Vec<f64>>,
    pairs: Vec<PairModel>,
}

/// The serialised form of an [`Svm`], checked by [`Svm::check`] before it becomes one.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SvmRaw {
    classes: Vec<String>,
    params: SvmParams,
    dim: usize,
    support_vectors: Vec<Vec<f64>>,
    pairs: Vec<PairModel>,
}

impl TryFrom<SvmRaw> for Svm {
    type Error = FieldError;

    fn try_from(m: SvmRaw) -> Result<Self, FieldError> {
        let svm = Svm {
            classes: m.classes,
            params: m.params,
            dim: m.dim,
            support_vectors: m.support_vectors,
            pairs: m.pairs,
        };
        svm.check()?;
        Ok(svm)
    }
}

impl Svm {
    /// The consistency of a model, checked after [`train`] and on deserialisation: at least two
    /// classes, all different; valid [`SvmParams`] (so `gamma > 0`); `dim >= 1`; every support
    /// vector of `dim` finite entries; one binary machine per pair of classes, in order, each with
    /// as many coefficients as support indices, indices in range, and finite coefficients,
    /// offset `rho` and Platt parameters.
    fn check(&self) -> Result<(), FieldError> {
        unique_names("classes", &self.classes, 2)?;
        self.params
            .validate()
            .map_err(|e| match e {
                ClassifyError::InvalidParameter { name, reason } => FieldError::new(name, reason),
                other => FieldError::new("", other.to_string()),
            })
            .map_err(|e| e.within("params"))?;
        if self.dim == 0 {
            return Err(FieldError::expected("dim", "at least 1", 0));
        }
        for (s, v) in self.support_vectors.iter().enumerate() {
            let at = |e: FieldError| e.within_index(s).within("support_vectors");
            count("", self.dim, v.len(), "entries (dim)").map_err(at)?;
            all_finite("", v).map_err(at)?;
            if self.params.kernel.needs_non_negative() {
                if let Some(i) = v.iter().position(|&f| f < 0.0) {
                    return Err(at(FieldError::expected(
                        "",
                        format!("non-negative entries (the {} kernel)", self.params.kernel),
                        v[i],
                    )
                    .within_index(i)));
                }
            }
        }
        let expected = class_pairs(self.classes.len());
        count(
            "pairs",
            expected.len(),
            self.pairs.len(),
            "binary machines (one per pair of classes)",
        )?;
        let n_sv = self.support_vectors.len();
        for (p, (pair, &(a, b))) in self.pairs.iter().zip(&expected).enumerate() {
            let at = |e: FieldError| e.within_index(p).within("pairs");
            if (pair.positive, pair.negative) != (a, b) {
                return Err(at(FieldError::expected(
                    "",
                    format!("the machine of classes ({a}, {b})"),
                    format!("({}, {})", pair.positive, pair.negative),
                )));
            }
            count(
                "coef",
                pair.support.len(),
                pair.coef.len(),
                "coefficients (one per support index)",
            )
            .map_err(at)?;
            if let Some(i) = pair.support.iter().position(|&s| s >= n_sv) {
                return Err(at(FieldError::new(
                    "",
                    format!(
                        "support vector index out of range: expected < {n_sv}, got {}",
                        pair.support[i]
                    ),
                )
                .within_index(i)
                .within("support")));
            }
            all_finite("coef", &pair.coef).map_err(at)?;
            for (name, v) in
                [("rho", pair.rho), ("platt_a", pair.platt_a), ("platt_b", pair.platt_b)]
            {
                finite(name, v).map_err(at)?;
            }
        }
        Ok(())
    }
}

/// Checks class names: at least two, no duplicates.
pub(crate) fn check_class_names(names: &[String]) -> Result<(), ClassifyError> {
    if names.len() < 2 {
        return Err(ClassifyError::TooFewClasses { classes: names.len() });
    }
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(ClassifyError::DuplicateClassName { name: n.clone() });
        }
    }
    Ok(())
}

/// Checks a single feature vector against the expected dimension.
pub(crate) fn check_vector(x: &[f64], sample: usize, dim: usize) -> Result<(), ClassifyError> {
    if x.len() != dim {
        return Err(ClassifyError::RaggedFeatures { sample, expected: dim, got: x.len() });
    }
    if let Some(f) = x.iter().position(|v| !v.is_finite()) {
        return Err(ClassifyError::NonFiniteFeature { sample, feature: f, value: x[f] });
    }
    Ok(())
}

/// Checks that the features suit the kernel: non-negative for the histogram kernels.
pub(crate) fn check_domain<V: AsRef<[f64]>>(x: &[V], kernel: Kernel) -> Result<(), ClassifyError> {
    if !kernel.needs_non_negative() {
        return Ok(());
    }
    for (sample, v) in x.iter().enumerate() {
        if let Some(feature) = v.as_ref().iter().position(|&f| f < 0.0) {
            return Err(ClassifyError::NegativeFeature {
                sample,
                feature,
                value: v.as_ref()[feature],
                kernel: kernel.name(),
            });
        }
    }
    Ok(())
}

/// Checks a training set; returns the number of samples of each class.
pub(crate) fn check_data(
    x: &[Vec<f64>],
    y: &[usize],
    class_names: &[String],
) -> Result<Vec<usize>, ClassifyError> {
    check_class_names(class_names)?;
    if x.is_empty() {
        return Err(ClassifyError::EmptyInput { what: "no samples" });
    }
    if y.len() != x.len() {
        return Err(ClassifyError::LengthMismatch {
            what: "labels (one per sample)",
            expected: x.len(),
            got: y.len(),
        });
    }
    let dim = x[0].len();
    if dim == 0 {
        return Err(ClassifyError::EmptyInput { what: "feature vectors have length 0" });
    }
    for (i, v) in x.iter().enumerate() {
        check_vector(v, i, dim)?;
    }
    let k = class_names.len();
    let mut counts = vec![0; k];
    for (i, &l) in y.iter().enumerate() {
        if l >= k {
            return Err(ClassifyError::LabelOutOfRange { sample: i, label: l, classes: k });
        }
        counts[l] += 1;
    }
    Ok(counts)
}

/// The one-vs-one pairs `(a, b)`, `a < b`, in libsvm's order.
pub(crate) fn class_pairs(k: usize) -> Vec<(usize, usize)> {
    (0..k).flat_map(|a| (a + 1..k).map(move |b| (a, b))).collect()
}

/// One-vs-one vote: pair `(a, b)` votes `a` when its decision value is `> 0`, else `b`; the
/// class with most votes wins, ties to the smaller index (libsvm's `svm_predict`).
pub(crate) fn vote(k: usize, dec: &[f64]) -> usize {
    let mut votes = vec![0usize; k];
    for (&(a, b), &d) in class_pairs(k).iter().zip(dec) {
        votes[if d > 0.0 { a } else { b }] += 1;
    }
    let mut best = 0;
    for c in 1..k {
        if votes[c] > votes[best] {
            best = c;
        }
    }
    best
}

/// A fitted binary machine in global sample indices.
pub(crate) struct PairFit {
    pub sv: Vec<usize>,
    pub coef: Vec<f64>,
    pub rho: f64,
    pub iterations: usize,
    pub converged: bool,
}

impl PairFit {
    /// Decision value at global sample `j`.
    pub fn decision(&self, plan: &KernelPlan, j: usize) -> f64 {
        let mut s = 0.0;
        for (&i, &c) in self.sv.iter().zip(&self.coef) {
            s += c * plan.k(i, j);
        }
        s - self.rho
    }
}

/// Settings of the binary solves shared by [`train`] and the cross-validation.
#[derive(Clone, Copy)]
pub(crate) struct SolveSettings {
    pub tolerance: f64,
    pub max_iter: usize,
    /// Memory for the kernel of one binary problem (a dense copy of its block of the Gram
    /// matrix when it fits, else an LRU row cache).
    pub problem_bytes: usize,
}

impl SolveSettings {
    /// `cache_mb` split between the worker threads, each of which holds one problem at a time.
    pub fn new(params: &SvmParams) -> Self {
        let threads = rayon::current_num_threads().max(1);
        Self {
            tolerance: params.tolerance,
            max_iter: params.max_iter,
            problem_bytes: params.cache_bytes() / threads,
        }
    }
}

/// Trains the binary machine `pos` (+1) against `neg` (-1), both lists of global indices in
/// increasing order, once for every value in `cs` (the kernel block is set up once and shared).
/// With one side empty the machine is the constant `+1` (only positives), `-1` (only
/// negatives) or `0`.
pub(crate) fn fit_pair(
    plan: &KernelPlan,
    pos: &[usize],
    neg: &[usize],
    cs: &[f64],
    settings: SolveSettings,
) -> Vec<PairFit> {
    if pos.is_empty() || neg.is_empty() {
        let rho = match (pos.is_empty(), neg.is_empty()) {
            (false, true) => -1.0,
            (true, false) => 1.0,
            _ => 0.0,
        };
        let constant =
            || PairFit { sv: Vec::new(), coef: Vec::new(), rho, iterations: 0, converged: true };
        return cs.iter().map(|_| constant()).collect();
    }
    // Merge the two sorted lists, so that kernel rows are read in increasing index order.
    let l = pos.len() + neg.len();
    let mut idx = Vec::with_capacity(l);
    let mut y = Vec::with_capacity(l);
    let (mut p, mut n) = (0, 0);
    while p < pos.len() || n < neg.len() {
        if n == neg.len() || (p < pos.len() && pos[p] < neg[n]) {
            idx.push(pos[p]);
            y.push(1.0);
            p += 1;
        } else {
            idx.push(neg[n]);
            y.push(-1.0);
            n += 1;
        }
    }
    let (tol, max_iter) = (settings.tolerance, settings.max_iter);
    let dense_bytes = l.saturating_mul(l).saturating_mul(std::mem::size_of::<f64>());
    let solutions: Vec<BinarySolution> = match plan {
        KernelPlan::Full { gram, n } if dense_bytes <= settings.problem_bytes => {
            let block = DenseRows::block(gram, *n, &idx);
            let mut rows = DenseRows { data: &block, l };
            cs.iter().map(|&c| solve(&mut rows, &y, c, tol, max_iter)).collect()
        }
        KernelPlan::Full { gram, n } => {
            let mut rows = Buffered::new(GramGather { gram, n: *n, idx: &idx }, l);
            cs.iter().map(|&c| solve(&mut rows, &y, c, tol, max_iter)).collect()
        }
        KernelPlan::OnDemand { x, kernel, gamma } => {
            let points = idx.iter().map(|&i| x[i].as_slice()).collect();
            let cache = KernelCache::new(points, *kernel, *gamma, settings.problem_bytes);
            let mut rows = Buffered::new(cache, l);
            cs.iter().map(|&c| solve(&mut rows, &y, c, tol, max_iter)).collect()
        }
    };
    solutions
        .into_iter()
        .map(|sol| {
            let mut sv = Vec::new();
            let mut coef = Vec::new();
            for (t, &a) in sol.alpha.iter().enumerate() {
                if a > 0.0 {
                    sv.push(idx[t]);
                    coef.push(a * y[t]);
                }
            }
            PairFit { sv, coef, rho: sol.rho, iterations: sol.iterations, converged: sol.converged }
        })
        .collect()
}

/// Splits `pos` and `neg` (global indices) into `folds` stratified folds with a seeded shuffle;
/// returns the fold of each entry of `pos` and of `neg`.
fn split_pair(
    n_pos: usize,
    n_neg: usize,
    folds: usize,
    rng: &mut ChaCha8Rng,
) -> (Vec<usize>, Vec<usize>) {
    let mut order_pos: Vec<usize> = (0..n_pos).collect();
    let mut order_neg: Vec<usize> = (0..n_neg).collect();
    order_pos.shuffle(rng);
    order_neg.shuffle(rng);
    let mut fold_pos = vec![0; n_pos];
    let mut fold_neg = vec![0; n_neg];
    // Deal positives then negatives round-robin, continuing the count, so folds stay balanced.
    for (r, &i) in order_pos.iter().enumerate() {
        fold_pos[i] = r % folds;
    }
    for (r, &i) in order_neg.iter().enumerate() {
        fold_neg[i] = (n_pos + r) % folds;
    }
    (fold_pos, fold_neg)
}

/// Trains a multi-class SVM with the kernel `params.kernel` and probability outputs on `x` (one feature vector per
/// sample) with labels `y` (indices into `class_names`).
///
/// For every pair of classes `a < b` a binary C-SVC (`a` = `+1`) is solved by
/// [SMO](super::smo); Platt's sigmoid is fitted to decision values from an internal
/// `probability_folds`-fold cross-validation of that pair (stratified, seeded with
/// `params.seed`). See the [module docs](super) for the math.
///
/// The binary problems (and their internal folds) run in parallel with rayon; the model does
/// not depend on the number of threads.
///
/// # Errors
/// [`ClassifyError::InvalidParameter`] from [`SvmParams::validate`];
/// [`ClassifyError::TooFewClasses`], [`ClassifyError::DuplicateClassName`],
/// [`ClassifyError::EmptyInput`], [`ClassifyError::LengthMismatch`],
/// [`ClassifyError::RaggedFeatures`], [`ClassifyError::NonFiniteFeature`],
/// [`ClassifyError::LabelOutOfRange`] for bad data; [`ClassifyError::NegativeFeature`] for a
/// negative feature with a histogram kernel; [`ClassifyError::ClassTooSmall`] when a class has
/// fewer than 2 samples.
///
/// # Complexity
/// `O(n^2 m)` for the Gram matrix of `n` samples with `m` features (when it fits in
/// `cache_mb`), then for each of the `k (k - 1) / 2` pairs `1 + probability_folds` SMO solves of
/// `O(l)` per iteration on the `l` samples of the two classes. Memory `O(n^2)` for the Gram
/// matrix, or `cache_mb`.
///
/// # References
/// See the [module docs](super).
///
/// ```
/// use downlink_texture::classify::{train, SvmParams};
/// // Two classes on a line, far apart.
/// let x: Vec<Vec<f64>> =
///     [0.0, 0.1, 0.2, 0.3, 2.0, 2.1, 2.2, 2.3].iter().map(|&v| vec![v]).collect();
/// let y = [0, 0, 0, 0, 1, 1, 1, 1];
/// let names = ["left".to_string(), "right".to_string()];
/// let params = SvmParams { c: 10.0, gamma: 1.0, probability_folds: 2, ..SvmParams::default() };
/// let svm = train(&x, &y, &names, &params).unwrap();
/// assert_eq!(svm.predict(&[0.05]).unwrap(), 0);
/// assert_eq!(svm.predict(&[2.25]).unwrap(), 1);
/// let p = svm.predict_proba(&[2.25]).unwrap();
/// assert!((p[0] + p[1] - 1.0).abs() < 1e-12 && p[1] > 0.5);
/// ```
pub fn train(
    x: &[Vec<f64>],
    y: &[usize],
    class_names: &[String],
    params: &SvmParams,
) -> Result<Svm, ClassifyError> {
    params.validate()?;
    let counts = check_data(x, y, class_names)?;
    for (c, &n) in counts.iter().enumerate() {
        if n < 2 {
            return Err(ClassifyError::ClassTooSmall {
                class: class_names[c].clone(),
                count: n,
                needed: 2,
                reason: "training needs every class at least twice",
            });
        }
    }
    let k = class_names.len();
    let by_class: Vec<Vec<usize>> =
        (0..k).map(|c| (0..x.len()).filter(|&i| y[i] == c).collect()).collect();
    check_domain(x, params.kernel)?;
    let plan = KernelPlan::new(x, params.kernel, params.gamma, params.cache_bytes());
    let settings = SolveSettings::new(params);
    let pairs = class_pairs(k);
    let folds = params.probability_folds;

    // The fold of every sample of each pair for the internal cross-validation.
    let splits: Vec<(Vec<usize>, Vec<usize>)> = pairs
        .iter()
        .enumerate()
        .map(|(p, &(a, b))| {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream(p as u64);
            split_pair(by_class[a].len(), by_class[b].len(), folds.max(1), &mut rng)
        })
        .collect();

    // Task (p, None) is the full fit of pair p; (p, Some(f)) the fit without fold f.
    let tasks: Vec<(usize, Option<usize>)> = (0..pairs.len())
        .flat_map(|p| std::iter::once((p, None)).chain((0..folds).map(move |f| (p, Some(f)))))
        .collect();
    let fits: Vec<(Vec<f64>, Vec<f64>, PairFit)> = tasks
        .par_iter()
        .map(|&(p, fold)| -> Result<_, ClassifyError> {
            let (a, b) = pairs[p];
            let (fold_pos, fold_neg) = &splits[p];
            let keep = |list: &[usize], folds_of: &[usize], f: Option<usize>| -> Vec<usize> {
                list.iter().zip(folds_of).filter(|&(_, &g)| Some(g) != f).map(|(&i, _)| i).collect()
            };
            let pos = keep(&by_class[a], fold_pos, fold);
            let neg = keep(&by_class[b], fold_neg, fold);
            let fit =
                fit_pair(&plan, &pos, &neg, &[params.c], settings).pop().ok_or_else(internal)?;
            // Decision values of the held-out samples of the fold (or all, for folds = 0).
            let held = |list: &[usize], folds_of: &[usize]| -> Vec<f64> {
                list.iter()
                    .zip(folds_of)
                    .filter(|&(_, &g)| fold.is_none_or(|f| g == f))
                    .map(|(&i, _)| fit.decision(&plan, i))
                    .collect()
            };
            let (dp, dn) = match fold {
                Some(_) => (held(&by_class[a], fold_pos), held(&by_class[b], fold_neg)),
                None if folds == 0 => (held(&by_class[a], fold_pos), held(&by_class[b], fold_neg)),
                None => (Vec::new(), Vec::new()),
            };
            Ok((dp, dn, fit))
        })
        .collect::<Result<_, _>>()?;

    // Gather per pair: the full fit and the decision values for Platt's sigmoid.
    let mut sv_of_sample: Vec<Option<usize>> = vec![None; x.len()];
    let mut support_vectors: Vec<Vec<f64>> = Vec::new();
    let mut models = Vec::with_capacity(pairs.len());
    let mut fits = fits.into_iter();
    for (p, &(a, b)) in pairs.iter().enumerate() {
        let (fold_pos, fold_neg) = &splits[p];
        let mut dec_pos = vec![0.0; by_class[a].len()];
        let mut dec_neg = vec![0.0; by_class[b].len()];
        let (dp, dn, full) = fits.next().ok_or_else(internal)?;
        if folds == 0 {
            dec_pos = dp;
            dec_neg = dn;
        }
        for f in 0..folds {
            let (dp, dn, _) = fits.next().ok_or_else(internal)?;
            let mut it = dp.into_iter();
            for (d, _) in dec_pos.iter_mut().zip(fold_pos).filter(|&(_, &g)| g == f) {
                *d = it.next().ok_or_else(internal)?;
            }
            let mut it = dn.into_iter();
            for (d, _) in dec_neg.iter_mut().zip(fold_neg).filter(|&(_, &g)| g == f) {
                *d = it.next().ok_or_else(internal)?;
            }
        }
        let dec: Vec<f64> = dec_pos.iter().chain(&dec_neg).copied().collect();
        let positive: Vec<bool> = (0..dec.len()).map(|i| i < dec_pos.len()).collect();
        let (platt_a, platt_b) = fit_sigmoid(&dec, &positive);
        let support = full
            .sv
            .iter()
            .map(|&i| {
                *sv_of_sample[i].get_or_insert_with(|| {
                    support_vectors.push(x[i].clone());
                    support_vectors.len() - 1
                })
            })
            .collect();
        models.push(PairModel {
            positive: a,
            negative: b,
            support,
            coef: full.coef,
            rho: full.rho,
            platt_a,
            platt_b,
            iterations: full.iterations,
            converged: full.converged,
        });
    }
    let svm = Svm {
        classes: class_names.to_vec(),
        params: params.clone(),
        dim: x[0].len(),
        support_vectors,
        pairs: models,
    };
    svm.check().map_err(|e| ClassifyError::InvalidModel { reason: e.to_string() })?;
    Ok(svm)
}

fn internal() -> ClassifyError {
    ClassifyError::InvalidModel { reason: "internal error: missing binary fit".to_string() }
}

impl Svm {
    /// Class names, in label order.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// The parameters the model was trained with.
    pub fn params(&self) -> &SvmParams {
        &self.params
    }

    /// Length of the feature vectors.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of distinct support vectors over all binary machines.
    pub fn n_support_vectors(&self) -> usize {
        self.support_vectors.len()
    }

    /// `true` when every binary SMO solve met its stopping rule within
    /// [`SvmParams::max_iter`].
    pub fn converged(&self) -> bool {
        self.pairs.iter().all(|p| p.converged)
    }

    /// Decision values `f_ab(x) = sum_i alpha_i y_i K(x_i, x) - rho_ab` of the one-vs-one
    /// machines, in the order `(0, 1), (0, 2), .., (0, k-1), (1, 2), ..`; `f_ab > 0` favours
    /// class `a`.
    ///
    /// # Errors
    /// [`ClassifyError::RaggedFeatures`] for a vector of the wrong length,
    /// [`ClassifyError::NonFiniteFeature`] for a NaN or infinite feature.
    ///
    /// # Complexity
    /// `O(s m)` for `s` support vectors of `m` features, plus `O(sum of support set sizes)`.
    pub fn decision_values(&self, x: &[f64]) -> Result<Vec<f64>, ClassifyError> {
        check_vector(x, 0, self.dim)?;
        check_domain(std::slice::from_ref(&x), self.params.kernel)?;
        let (kernel, gamma) = (self.params.kernel, self.params.gamma);
        let kv: Vec<f64> = self.support_vectors.iter().map(|s| kernel.eval(s, x, gamma)).collect();
        Ok(self
            .pairs
            .iter()
            .map(|p| {
                let mut s = 0.0;
                for (&i, &c) in p.support.iter().zip(&p.coef) {
                    s += c * kv[i];
                }
                s - p.rho
            })
            .collect())
    }

    /// Class probabilities `P(class | x)`, in label order: each machine's decision value goes
    /// through its Platt sigmoid, `r_ab = 1 / (1 + exp(A_ab f_ab + B_ab))` clipped to
    /// `[1e-7, 1 - 1e-7]`, `r_ba = 1 - r_ab`, and the `r` are coupled by Wu, Lin and Weng's
    /// method 2 (see the [module docs](super)). Entries are in `[0, 1]` and sum to 1.
    ///
    /// # Errors
    /// As [`Svm::decision_values`].
    ///
    /// # Complexity
    /// That of [`Svm::decision_values`] plus `O(k^2)` per coupling iteration (at most
    /// `max(100, k)` iterations).
    pub fn predict_proba(&self, x: &[f64]) -> Result<Vec<f64>, ClassifyError> {
        Ok(self.proba_of(&self.decision_values(x)?))
    }

    /// The coupled probabilities of the decision values `dec` ([`Svm::predict_proba`]).
    fn proba_of(&self, dec: &[f64]) -> Vec<f64> {
        let k = self.classes.len();
        let mut r = vec![vec![0.0; k]; k];
        for (p, &d) in self.pairs.iter().zip(dec) {
            let v = sigmoid(d, p.platt_a, p.platt_b).clamp(MIN_PROB, 1.0 - MIN_PROB);
            r[p.positive][p.negative] = v;
            r[p.negative][p.positive] = 1.0 - v;
        }
        let mut prob = couple(&r);
        for v in &mut prob {
            *v = v.clamp(0.0, 1.0);
        }
        let total: f64 = prob.iter().sum();
        if total > 0.0 {
            for v in &mut prob {
                *v /= total;
            }
        }
        prob
    }

    /// The predicted class by the one-vs-one vote ([`Svm::predict`]) and class probabilities
    /// that agree with it: the coupled Platt probabilities ([`Svm::predict_proba`]) moved to
    /// the nearest distribution (Euclidean) in which the voted class is a most probable one:
    /// the voted class and the classes above it that the projection reaches share their mean,
    /// the others keep their values. They differ from [`Svm::predict_proba`] only where the coupling ranks
    /// another class above the vote, which happens near a tie of the pairwise machines (the
    /// Platt offsets `B_ab` move each pair's 50 % point away from `f_ab = 0`): on the 2,600
    /// AI4Mars Navcam images of the shipped classifier, 4. The vote stays the decision because
    /// it is what the cross-validated confusion matrix, the HMM's emission matrix, scores.
    ///
    /// ```
    /// use downlink_texture::classify::{train, SvmParams};
    /// let x: Vec<Vec<f64>> = (0..30).map(|i| vec![(i / 10) as f64 + 0.03 * (i % 10) as f64]).collect();
    /// let y: Vec<usize> = (0..30).map(|i| i / 10).collect();
    /// let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
    /// let svm = train(&x, &y, &names, &SvmParams::default()).unwrap();
    /// for v in [0.1, 0.5, 0.98, 1.5, 2.2] {
    ///     let (class, p) = svm.predict_with_proba(&[v]).unwrap();
    ///     assert_eq!(class, svm.predict(&[v]).unwrap());
    ///     assert!(p.iter().all(|&q| q <= p[class]));
    ///     assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    /// }
    /// ```
    ///
    /// # Errors
    /// As [`Svm::predict`].
    pub fn predict_with_proba(&self, x: &[f64]) -> Result<(usize, Vec<f64>), ClassifyError> {
        let dec = self.decision_values(x)?;
        let class = vote(self.classes.len(), &dec);
        let mut prob = self.proba_of(&dec);
        with_mode(&mut prob, class);
        Ok((class, prob))
    }

    /// Predicted class index by the one-vs-one vote (libsvm's `svm_predict`): machine `(a, b)`
    /// votes `a` when `f_ab(x) > 0`, else `b`; most votes wins, ties to the smaller index. This
    /// is the rule whose cross-validated confusion matrix [`cross_validate`](super::cross_validate)
    /// reports. It usually, but not always, agrees with the argmax of
    /// [`Svm::predict_proba`].
    ///
    /// # Errors
    /// As [`Svm::decision_values`].
    ///
    /// # Complexity
    /// That of [`Svm::decision_values`].
    pub fn predict(&self, x: &[f64]) -> Result<usize, ClassifyError> {
        Ok(vote(self.classes.len(), &self.decision_values(x)?))
    }
}
