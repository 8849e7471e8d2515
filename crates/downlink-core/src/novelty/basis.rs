//! The low-rank basis of the training features and the calibrated novelty score.

use super::NoveltyError;
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Parameters of [`NoveltyBasis::fit`], validated by [`NoveltyParams::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoveltyParams {
    /// Share of the training features' variance the basis explains, in `(0, 1)` (default 0.9).
    pub explained_variance: f64,
}

impl Default for NoveltyParams {
    fn default() -> Self {
        Self { explained_variance: 0.9 }
    }
}

impl NoveltyParams {
    /// Checks `explained_variance` in `(0, 1)`.
    pub fn validate(&self) -> Result<(), NoveltyError> {
        let v = self.explained_variance;
        if !(v > 0.0 && v < 1.0) {
            return Err(NoveltyError::InvalidParameter {
                name: "explained_variance",
                reason: format!("expected a share in (0, 1), got {v}"),
            });
        }
        Ok(())
    }
}

/// Largest `|u_i . u_j - delta_ij|` a stored basis may have.
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

/// The novelty model of a classifier's feature space (see the [module docs](super)): the
/// training mean, the orthonormal basis of the leading principal components and the sorted
/// out-of-fold scores that calibrate a score into a percentile.
///
/// Deserialisation checks that every number is finite, the components have the mean's length
/// and are orthonormal within [`ORTHONORMAL_TOLERANCE`], and the calibration scores are at
/// least one, non-negative and sorted.
///
/// ```
/// use downlink_core::novelty::{NoveltyBasis, NoveltyParams};
/// // Training features along the line y = x; the basis keeps that one direction.
/// let rows: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64, i as f64 + 0.01 * (i % 2) as f64]).collect();
/// let folds: Vec<usize> = (0..10).map(|i| i % 2).collect();
/// let b = NoveltyBasis::fit(&rows, Some(&folds), &NoveltyParams::default()).unwrap();
/// assert_eq!(b.rank(), 1);
/// // A point on the line is not novel; one off it is, and its residual is all off the line.
/// assert!(b.score(&[3.0, 3.0]) < 1e-3);
/// assert!((b.score(&[3.0, 5.0]) - 2.0).abs() < 0.01);
/// assert_eq!(b.percentile(b.score(&[3.0, 5.0])), 100.0);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NoveltyBasisRaw")]
pub struct NoveltyBasis {
    explained_variance: f64,
    mean: Vec<f64>,
    components: Vec<Vec<f64>>,
    calibration: Vec<f64>,
}

/// The serialised form of a [`NoveltyBasis`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoveltyBasisRaw {
    explained_variance: f64,
    mean: Vec<f64>,
    components: Vec<Vec<f64>>,
    calibration: Vec<f64>,
}

impl TryFrom<NoveltyBasisRaw> for NoveltyBasis {
    type Error = NoveltyError;

    fn try_from(r: NoveltyBasisRaw) -> Result<Self, NoveltyError> {
        let b = NoveltyBasis {
            explained_variance: r.explained_variance,
            mean: r.mean,
            components: r.components,
            calibration: r.calibration,
        };
        b.check()?;
        Ok(b)
    }
}

impl NoveltyBasis {
    /// The checks of the type's docs.
    fn check(&self) -> Result<(), NoveltyError> {
        NoveltyParams { explained_variance: self.explained_variance }.validate()?;
        let d = self.mean.len();
        if d == 0 {
            return Err(NoveltyError::shape("mean", "at least one feature", "none"));
        }
        finite("mean", &self.mean)?;
        if self.components.len() >= d {
            return Err(NoveltyError::shape(
                "components",
                format!("fewer than {d} (the number of features)"),
                self.components.len(),
            ));
        }
        for (i, u) in self.components.iter().enumerate() {
            let what = format!("components[{i}]");
            if u.len() != d {
                return Err(NoveltyError::shape(what, format!("{d} numbers"), u.len()));
            }
            finite(&what, u)?;
            for (j, w) in self.components[..=i].iter().enumerate() {
                let dot: f64 = u.iter().zip(w).map(|(a, b)| a * b).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                if (dot - want).abs() > ORTHONORMAL_TOLERANCE {
                    return Err(NoveltyError::shape(
                        what,
                        format!("orthonormal components (dot product with [{j}] {want})"),
                        dot,
                    ));
                }
            }
        }
        let c = &self.calibration;
        if c.is_empty() {
            return Err(NoveltyError::shape("calibration", "at least one score", "none"));
        }
        finite("calibration", c)?;
        if let Some(i) = (0..c.len()).find(|&i| c[i] < 0.0 || (i > 0 && c[i] < c[i - 1])) {
            return Err(NoveltyError::shape(
                format!("calibration[{i}]"),
                "non-negative scores in ascending order",
                c[i],
            ));
        }
        Ok(())
    }

    /// Fits the basis on the training features `rows` (one vector per image) and calibrates it
    /// against out-of-fold scores: `folds[i]` is row `i`'s cross-validation fold (as the
    /// classifier's cross-validation assigned them); without folds, or with a single fold, the
    /// in-sample scores calibrate it.
    ///
    /// Deterministic: the same rows give the same basis (up to the signs of the components,
    /// which no score depends on).
    ///
    /// # Errors
    /// [`NoveltyError::InvalidParameter`] for invalid `params`; [`NoveltyError::Shape`] for
    /// fewer than two rows, rows of different lengths, values that are not finite, or `folds`
    /// of another length.
    ///
    /// # Complexity
    /// `O((1 + F) (n D^2 + D^3))` for `F` folds.
    pub fn fit(
        rows: &[Vec<f64>],
        folds: Option<&[usize]>,
        params: &NoveltyParams,
    ) -> Result<Self, NoveltyError> {
        Ok(Self::fit_scored(rows, folds, params)?.0)
    }

    /// [`NoveltyBasis::fit`], and the calibration scores in the order of `rows`: each row's
    /// out-of-fold score (in-sample without folds), from which the training images' own
    /// percentiles follow ([`NoveltyBasis::percentile`]).
    ///
    /// # Errors
    /// As [`NoveltyBasis::fit`].
    pub fn fit_scored(
        rows: &[Vec<f64>],
        folds: Option<&[usize]>,
        params: &NoveltyParams,
    ) -> Result<(Self, Vec<f64>), NoveltyError> {
        params.validate()?;
        check_rows(rows)?;
        let (mean, eig) = principal_components(rows.iter())?;
        let rank = rank_for(&eig.0, params.explained_variance, rows[0].len());
        let components = leading(&eig, rank);
        let mut calibration = match folds.filter(|f| distinct(f) >= 2) {
            Some(f) => out_of_fold_scores(rows, f, rank)?,
            None => rows.iter().map(|x| residual_norm2(&mean, &components, x)).collect(),
        };
        if let Some(f) = folds {
            if f.len() != rows.len() {
                return Err(NoveltyError::shape("folds", format!("{} folds", rows.len()), f.len()));
            }
        }
        let scores = calibration.clone();
        calibration.sort_by(f64::total_cmp);
        let basis = NoveltyBasis {
            explained_variance: params.explained_variance,
            mean,
            components,
            calibration,
        };
        Ok((basis, scores))
    }

    /// Number of features `D`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Number of components `k` of the basis.
    pub fn rank(&self) -> usize {
        self.components.len()
    }

    /// The share of the variance the rank was chosen to explain.
    pub fn explained_variance(&self) -> f64 {
        self.explained_variance
    }

    /// The training mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The components, `k` orthonormal vectors of `D` numbers.
    pub fn components(&self) -> &[Vec<f64>] {
        &self.components
    }

    /// The out-of-fold scores of the training images, ascending.
    pub fn calibration(&self) -> &[f64] {
        &self.calibration
    }

    /// The residual `r(x)` of a feature vector of [`Self::dim`] numbers.
    ///
    /// # Panics
    /// Never for a vector of [`Self::dim`] numbers; a shorter or longer one is read only as far
    /// as both go.
    pub fn residual(&self, x: &[f64]) -> Vec<f64> {
        residual(&self.mean, &self.components, x)
    }

    /// The novelty score `s(x) = |r(x)|^2`.
    pub fn score(&self, x: &[f64]) -> f64 {
        residual_norm2(&self.mean, &self.components, x)
    }

    /// The percentile of a score among the calibration scores, in `[0, 100]`.
    pub fn percentile(&self, score: f64) -> f64 {
        let c = &self.calibration;
        let below = c.partition_point(|&v| v < score);
        let equal = c[below..].partition_point(|&v| v <= score);
        100.0 * (below as f64 + 0.5 * equal as f64) / c.len() as f64
    }

    /// The `top` features with the largest shares `r_j^2 / s(x)` of the residual, largest first
    /// (ties to the lower index): the explanation of the score. Empty for a zero residual.
    pub fn explain(&self, x: &[f64], top: usize) -> Vec<(usize, f64)> {
        explain_residual(&self.residual(x), top)
    }
}

/// The `top` largest shares of the squared residual `r`.
pub(super) fn explain_residual(r: &[f64], top: usize) -> Vec<(usize, f64)> {
    let total: f64 = r.iter().map(|v| v * v).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    let mut shares: Vec<(usize, f64)> = r.iter().map(|v| v * v / total).enumerate().collect();
    shares.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    shares.truncate(top);
    shares
}

/// `(x - mu) - sum_j u_j (u_j . (x - mu))`.
pub(super) fn residual(mean: &[f64], components: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    let mut r: Vec<f64> = x.iter().zip(mean).map(|(a, m)| a - m).collect();
    for u in components {
        let c: f64 = u.iter().zip(&r).map(|(a, b)| a * b).sum();
        r.iter_mut().zip(u).for_each(|(v, a)| *v -= c * a);
    }
    r
}

fn residual_norm2(mean: &[f64], components: &[Vec<f64>], x: &[f64]) -> f64 {
    residual(mean, components, x).iter().map(|v| v * v).sum()
}

fn finite(what: &str, v: &[f64]) -> Result<(), NoveltyError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(NoveltyError::shape(format!("{what}[{i}]"), "a finite number", v[i])),
        None => Ok(()),
    }
}

/// At least two rows of one length, all finite.
pub(super) fn check_rows(rows: &[Vec<f64>]) -> Result<(), NoveltyError> {
    if rows.len() < 2 {
        return Err(NoveltyError::shape("features", "at least two images", rows.len()));
    }
    let d = rows[0].len();
    if d == 0 {
        return Err(NoveltyError::shape("features", "at least one feature", 0));
    }
    for (i, r) in rows.iter().enumerate() {
        if r.len() != d {
            return Err(NoveltyError::shape(
                format!("features[{i}]"),
                format!("{d} numbers"),
                r.len(),
            ));
        }
        finite(&format!("features[{i}]"), r)?;
    }
    Ok(())
}

/// Eigenvalues (descending) and the matching eigenvectors (columns of `D` numbers).
type Eigen = (Vec<f64>, Vec<Vec<f64>>);

/// The mean and the eigendecomposition of the covariance of `rows` (at least one).
fn principal_components<'a>(
    rows: impl Iterator<Item = &'a Vec<f64>> + Clone,
) -> Result<(Vec<f64>, Eigen), NoveltyError> {
    let n = rows.clone().count();
    let d = rows.clone().next().map_or(0, Vec::len);
    let mut mean = vec![0.0; d];
    for r in rows.clone() {
        mean.iter_mut().zip(r).for_each(|(m, v)| *m += v);
    }
    mean.iter_mut().for_each(|m| *m /= n as f64);
    let mut cov = DMatrix::<f64>::zeros(d, d);
    let mut z = vec![0.0; d];
    for r in rows {
        z.iter_mut().zip(r.iter().zip(&mean)).for_each(|(z, (v, m))| *z = v - m);
        for i in 0..d {
            for j in 0..=i {
                cov[(i, j)] += z[i] * z[j];
            }
        }
    }
    for i in 0..d {
        for j in 0..i {
            cov[(j, i)] = cov[(i, j)];
        }
    }
    cov /= n as f64;
    let eig = SymmetricEigen::new(cov);
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]).then(a.cmp(&b)));
    let values = order.iter().map(|&j| eig.eigenvalues[j].max(0.0)).collect();
    let vectors =
        order.iter().map(|&j| eig.eigenvectors.column(j).iter().copied().collect()).collect();
    Ok((mean, (values, vectors)))
}

/// The fewest leading components explaining the share `v` of the variance, at most `d - 1`.
fn rank_for(values: &[f64], v: f64, d: usize) -> usize {
    let total: f64 = values.iter().sum();
    if total <= 0.0 {
        return 0;
    }
    let mut acc = 0.0;
    for (k, &l) in values.iter().enumerate() {
        if acc >= v * total {
            return k.min(d - 1);
        }
        acc += l;
    }
    d - 1
}

/// The `rank` leading eigenvectors, orthonormalised once more (Gram-Schmidt) against rounding.
fn leading(eig: &Eigen, rank: usize) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(rank);
    for u in eig.1.iter().take(rank) {
        let mut u = u.clone();
        for w in &out {
            let c: f64 = u.iter().zip(w).map(|(a, b)| a * b).sum();
            u.iter_mut().zip(w).for_each(|(a, b)| *a -= c * b);
        }
        let norm = u.iter().map(|a| a * a).sum::<f64>().sqrt();
        u.iter_mut().for_each(|a| *a /= norm);
        out.push(u);
    }
    out
}

fn distinct(folds: &[usize]) -> usize {
    let mut f = folds.to_vec();
    f.sort_unstable();
    f.dedup();
    f.len()
}

/// Each row's score under the basis (rank `rank`) fitted on the rows of the other folds.
fn out_of_fold_scores(
    rows: &[Vec<f64>],
    folds: &[usize],
    rank: usize,
) -> Result<Vec<f64>, NoveltyError> {
    if folds.len() != rows.len() {
        return Err(NoveltyError::shape("folds", format!("{} folds", rows.len()), folds.len()));
    }
    let mut f: Vec<usize> = folds.to_vec();
    f.sort_unstable();
    f.dedup();
    let mut scores = vec![0.0; rows.len()];
    for &fold in &f {
        let train = rows.iter().zip(folds).filter(|(_, &g)| g != fold).map(|(r, _)| r);
        let (mean, eig) = principal_components(train)?;
        let components = leading(&eig, rank);
        for (i, r) in rows.iter().enumerate().filter(|(i, _)| folds[*i] == fold) {
            scores[i] = residual_norm2(&mean, &components, r);
        }
    }
    Ok(scores)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Points near a plane in 4-D: the basis is the plane, found to within rounding.
    fn plane_rows(n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let (a, b): (f64, f64) = (rng.gen_range(-3.0..3.0), rng.gen_range(-2.0..2.0));
                let e: f64 = rng.gen_range(-0.01..0.01);
                vec![a + 1.0, b - 2.0, a + b + e, 0.5 * a - e]
            })
            .collect()
    }

    #[test]
    fn the_basis_is_the_plane_and_the_residual_is_orthogonal_to_it() {
        let rows = plane_rows(200, 1);
        let folds: Vec<usize> = (0..200).map(|i| i % 5).collect();
        let b = NoveltyBasis::fit(&rows, Some(&folds), &NoveltyParams::default()).unwrap();
        assert_eq!(b.rank(), 2);
        // A point of the plane has (almost) no residual, any point's residual is orthogonal
        // to every component, and the residual of a point off the plane is the offset's part
        // orthogonal to the plane (computed here independently of the eigenvectors, by least
        // squares on the plane's own spanning vectors).
        let on = [1.0 + 0.7, -2.0 - 0.4, 0.3, 0.35];
        assert!(b.score(&on) < 1e-3, "{}", b.score(&on));
        let off = [1.0, -2.0, 0.0, 2.0];
        let r = b.residual(&off);
        for u in b.components() {
            let dot: f64 = u.iter().zip(&r).map(|(a, b)| a * b).sum();
            assert!(dot.abs() < 1e-9);
        }
        let (p, q) = ([1.0, 0.0, 1.0, 0.5], [0.0, 1.0, 1.0, 0.0]);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let z = [0.0, 0.0, 0.0, 2.0];
        let (pp, pq, qq, pz, qz) =
            (dot(&p, &p), dot(&p, &q), dot(&q, &q), dot(&p, &z), dot(&q, &z));
        let det = pp * qq - pq * pq;
        let (s, t) = ((qq * pz - pq * qz) / det, (pp * qz - pq * pz) / det);
        let expect: f64 = (0..4).map(|j| (z[j] - s * p[j] - t * q[j]).powi(2)).sum();
        assert!((b.score(&off) - expect).abs() < 0.02 * expect, "{} vs {expect}", b.score(&off));
        assert!(b.percentile(b.score(&off)) > 99.999);
        assert!(b.percentile(0.0) < 1.0);
        let why = b.explain(&off, 2);
        assert_eq!(why.len(), 2);
        assert!(why[0].1 >= why[1].1);
    }

    #[test]
    fn out_of_fold_scores_exceed_in_sample_ones() {
        let rows = plane_rows(100, 2);
        let folds: Vec<usize> = (0..100).map(|i| i % 4).collect();
        let oof = NoveltyBasis::fit(&rows, Some(&folds), &NoveltyParams::default()).unwrap();
        let ins = NoveltyBasis::fit(&rows, None, &NoveltyParams::default()).unwrap();
        let sum = |b: &NoveltyBasis| b.calibration().iter().sum::<f64>();
        assert!(sum(&oof) >= sum(&ins));
        assert_eq!(oof.components(), ins.components());
    }

    #[test]
    fn bad_input_and_hostile_files() {
        let p = NoveltyParams::default();
        assert!(NoveltyBasis::fit(&[vec![1.0]], None, &p).is_err());
        assert!(NoveltyBasis::fit(&[vec![1.0], vec![f64::NAN]], None, &p).is_err());
        assert!(NoveltyBasis::fit(&[vec![1.0], vec![1.0, 2.0]], None, &p).is_err());
        let bad = NoveltyParams { explained_variance: f64::NAN };
        assert!(NoveltyBasis::fit(&[vec![1.0], vec![2.0]], None, &bad).is_err());
        let b = NoveltyBasis::fit(&plane_rows(20, 3), None, &p).unwrap();
        let json = serde_json::to_string(&b).unwrap();
        let back: NoveltyBasis = serde_json::from_str(&json).unwrap();
        assert_eq!(back, b);
        let skewed = json.replacen("\"components\":[[", "\"components\":[[5.0,", 1);
        assert!(serde_json::from_str::<NoveltyBasis>(&skewed).is_err());
        let unsorted = json.replacen("\"calibration\":[", "\"calibration\":[1e9,", 1);
        let e = serde_json::from_str::<NoveltyBasis>(&unsorted).unwrap_err().to_string();
        assert!(e.contains("calibration[1]"), "{e}");
        // Constant features: no variance to explain, rank 0, every score 0.
        let flat = NoveltyBasis::fit(&[vec![1.0, 1.0], vec![1.0, 1.0]], None, &p).unwrap();
        assert_eq!(flat.rank(), 0);
        assert!(flat.score(&[1.0, 1.0]).abs() < 1e-300);
    }
}
