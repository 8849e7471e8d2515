use super::{Hmm, HmmError};
use crate::Matrix;

/// Per-image evidence `e_t(x) = P(Y_t | X_t = x)`, a `T x d` table of likelihoods, together with
/// the labels already known for some images.
///
/// Discrete classifications become rows of the emission matrix ([`Evidence::from_symbols`]);
/// soft evidence is given directly ([`Evidence::from_likelihoods`]). A known label `x*` at
/// image `t` (from an earlier downlink) multiplies `e_t` by the indicator `[x = x*]`, so it is
/// conditioned on like any other evidence and splits the chain for free.
///
/// Likelihoods need not be normalised; only ratios within a row matter for the posterior (the
/// log-likelihood is that of the given numbers). A row is impossible evidence only when it is all
/// zero: a row of tiny likelihoods (its largest entry below `2^-500`, e.g. `[5e-324, 5e-324]`)
/// is stored scaled up by a power of two, which is exact and keeps its ratios, so that the
/// recursions do not underflow; [`Evidence::log_scale`] carries the factor back into the
/// log-likelihood.
///
/// ```
/// use downlink_core::hmm::{posterior, Evidence, Hmm};
/// use downlink_core::Matrix;
/// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
/// let tiny = Matrix::from_rows(&[[5e-324, 5e-324], [1.0, 1.0]]).unwrap();
/// let post = posterior(&hmm, &Evidence::from_likelihoods(&hmm, tiny).unwrap()).unwrap();
/// // Equal likelihoods say nothing: the posterior stays uniform.
/// approx::assert_abs_diff_eq!(post.marginals.get(0, 0), 0.5, epsilon = 1e-12);
/// // ln P(Y) = ln(5e-324) (the smallest positive f64 is 2^-1074).
/// approx::assert_abs_diff_eq!(post.log_likelihood, -1074.0 * 2f64.ln(), epsilon = 1e-9);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Evidence {
    lik: Matrix,
    known: Vec<Option<usize>>,
    /// Images (ascending, none 0) that start a new traverse: the transition into them is
    /// replaced by the initial distribution, so nothing carries across.
    starts: Vec<usize>,
    /// Rows scaled up to avoid underflow, with the number of `2^RESCALE_STEP` steps of each.
    rescaled: Vec<(usize, u32)>,
}

/// Rows whose largest entry is below `2^TINY_EXPONENT` are scaled up by `2^RESCALE_STEP` until
/// it is not.
const TINY_EXPONENT: i32 = -500;
/// Exponent of one rescaling step (exact: a multiplication by a power of two).
const RESCALE_STEP: i32 = 512;

/// Scales every row of `lik` whose largest entry is below `2^TINY_EXPONENT` by powers of two
/// (exactly) until it is not; returns the rows scaled and their numbers of steps. All-zero rows
/// are left alone.
fn rescale_tiny_rows(lik: &mut Matrix) -> Vec<(usize, u32)> {
    let step = 2f64.powi(RESCALE_STEP);
    let tiny = 2f64.powi(TINY_EXPONENT);
    let mut out = Vec::new();
    for t in 0..lik.rows() {
        let row = lik.row_mut(t);
        let mut max = row.iter().fold(0.0f64, |m, &v| m.max(v));
        let mut steps = 0u32;
        while max > 0.0 && max < tiny {
            row.iter_mut().for_each(|v| *v *= step);
            max *= step;
            steps += 1;
        }
        if steps > 0 {
            out.push((t, steps));
        }
    }
    out
}

impl Evidence {
    /// Evidence from discrete observations (symbol indices of `hmm`): `e_t = B(., y_t)`.
    pub fn from_symbols(hmm: &Hmm, obs: &[usize]) -> Result<Self, HmmError> {
        let b = hmm.emission().ok_or(HmmError::NoEmission)?;
        if obs.is_empty() {
            return Err(HmmError::EmptySequence);
        }
        let d = hmm.n_states();
        let mut lik = Matrix::zeros(obs.len(), d);
        for (t, &y) in obs.iter().enumerate() {
            if y >= b.cols() {
                return Err(HmmError::UnknownSymbol { t, symbol: y, symbols: b.cols() });
            }
            for x in 0..d {
                lik.set(t, x, b.get(x, y));
            }
        }
        let rescaled = rescale_tiny_rows(&mut lik);
        Ok(Self { lik, known: vec![None; obs.len()], starts: Vec::new(), rescaled })
    }

    /// Soft evidence from a calibrated classifier: image `t`'s class probabilities
    /// `P(class | image_t)` divided by the classes' frequencies in the classifier's training set
    /// `P(class)`, which by Bayes' rule is proportional to `P(image_t | class)`, the likelihood
    /// the HMM needs: `e_t(x) = max(p_t(x), FLOOR) / prior(x)`. The floor (`1e-6`) keeps a class
    /// the classifier all but rules out possible for the chain, so one overconfident image
    /// cannot veto a run of neighbours. States and classes are in the same order.
    ///
    /// # Errors
    /// [`HmmError::Shape`] when a row or `prior` does not have one entry per state;
    /// [`HmmError::BadLikelihood`] for a probability or frequency that is not finite and
    /// non-negative, or a frequency of 0.
    ///
    /// ```
    /// use downlink_core::hmm::{Evidence, Hmm};
    /// let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    /// // A classifier trained on 3 times as many images of class 0: 0.75 for class 0 is no
    /// // evidence at all once the prior is divided out.
    /// let ev = Evidence::from_class_probabilities(&hmm, &[vec![0.75, 0.25]], &[0.75, 0.25]).unwrap();
    /// let row = ev.likelihoods().row(0);
    /// approx::assert_relative_eq!(row[0], row[1], max_relative = 1e-12);
    /// ```
    pub fn from_class_probabilities(
        hmm: &Hmm,
        probabilities: &[Vec<f64>],
        prior: &[f64],
    ) -> Result<Self, HmmError> {
        const FLOOR: f64 = 1e-6;
        let d = hmm.n_states();
        if prior.len() != d {
            return Err(HmmError::Shape {
                what: "class frequencies",
                expected: format!("{d} (one per state)"),
                got: prior.len().to_string(),
            });
        }
        if prior.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
            return Err(HmmError::BadLikelihood { t: 0 });
        }
        let mut lik = Matrix::zeros(probabilities.len(), d);
        for (t, p) in probabilities.iter().enumerate() {
            if p.len() != d {
                return Err(HmmError::Shape {
                    what: "class probabilities",
                    expected: format!("{d} per image (one per state)"),
                    got: format!("{} at image {t}", p.len()),
                });
            }
            if p.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(HmmError::BadLikelihood { t });
            }
            for x in 0..d {
                lik.set(t, x, p[x].max(FLOOR) / prior[x]);
            }
        }
        Self::from_likelihoods(hmm, lik)
    }

    /// Soft evidence: row `t` of `lik` is `e_t`, one column per state of `hmm`.
    pub fn from_likelihoods(hmm: &Hmm, mut lik: Matrix) -> Result<Self, HmmError> {
        if lik.rows() == 0 {
            return Err(HmmError::EmptySequence);
        }
        if lik.cols() != hmm.n_states() {
            return Err(HmmError::Shape {
                what: "likelihoods",
                expected: format!("{} columns (one per state)", hmm.n_states()),
                got: format!("{} columns", lik.cols()),
            });
        }
        for t in 0..lik.rows() {
            let row = lik.row(t);
            if row.iter().any(|v| !v.is_finite() || *v < 0.0) || row.iter().all(|v| *v == 0.0) {
                return Err(HmmError::BadLikelihood { t });
            }
        }
        let known = vec![None; lik.rows()];
        let rescaled = rescale_tiny_rows(&mut lik);
        Ok(Self { lik, known, starts: Vec::new(), rescaled })
    }

    /// Makes image `t`'s observation missing: its likelihood row becomes uniform (all ones), so
    /// that it says nothing about the state (a frame that is no terrain, an observation marked
    /// missing). A known label stays known.
    ///
    /// ```
    /// use downlink_core::hmm::{posterior, Evidence, Hmm};
    /// let hmm = Hmm::symmetric(2, 0.5, 0.9).unwrap();
    /// let mut ev = Evidence::from_symbols(&hmm, &[1, 1]).unwrap();
    /// ev.set_missing(0).unwrap();
    /// let post = posterior(&hmm, &ev).unwrap();
    /// // Independent images (stay 0.5): the missing one is back at the prior.
    /// approx::assert_abs_diff_eq!(post.marginals.get(0, 0), 0.5, epsilon = 1e-12);
    /// ```
    ///
    /// # Errors
    /// [`HmmError::Shape`] for `t` past the end.
    pub fn set_missing(&mut self, t: usize) -> Result<(), HmmError> {
        if t >= self.len() {
            return Err(HmmError::Shape {
                what: "missing observation",
                expected: format!("an image index < {}", self.len()),
                got: t.to_string(),
            });
        }
        self.lik.row_mut(t).iter_mut().for_each(|v| *v = 1.0);
        self.rescaled.retain(|&(r, _)| r != t);
        Ok(())
    }

    /// Tempers image `t`'s likelihoods toward uninformative: the row `l` becomes
    /// `(1 - weight) l / max(l) + weight` (`weight` 1 makes the observation missing, 0 keeps
    /// it). A known label stays known.
    ///
    /// # Errors
    /// [`HmmError::Shape`] for `t` past the end or a weight outside `[0, 1]`.
    pub fn temper_row(&mut self, t: usize, weight: f64) -> Result<(), HmmError> {
        if t >= self.len() || !(0.0..=1.0).contains(&weight) {
            return Err(HmmError::Shape {
                what: "tempered observation",
                expected: format!("an image index < {} and a weight in [0, 1]", self.len()),
                got: format!("image {t}, weight {weight}"),
            });
        }
        let row = self.lik.row_mut(t);
        let max = row.iter().fold(0.0f64, |m, &v| m.max(v));
        row.iter_mut().for_each(|v| *v = (1.0 - weight) * *v / max + weight);
        self.rescaled.retain(|&(r, _)| r != t);
        Ok(())
    }

    /// Marks the true label of image `t` as known to be `state`.
    pub fn set_known(&mut self, t: usize, state: usize) -> Result<(), HmmError> {
        let d = self.lik.cols();
        if t >= self.len() {
            return Err(HmmError::Shape {
                what: "known label",
                expected: format!("an image index < {}", self.len()),
                got: t.to_string(),
            });
        }
        if state >= d {
            return Err(HmmError::UnknownState { t, state, states: d });
        }
        self.known[t] = Some(state);
        Ok(())
    }

    /// The evidence of images `range` alone (a window of the traverse), known labels
    /// included, re-indexed from 0.
    ///
    /// # Errors
    /// [`HmmError::EmptySequence`] for an empty range, [`HmmError::Shape`] for one past the end.
    pub fn window(&self, range: std::ops::Range<usize>) -> Result<Self, HmmError> {
        if range.start >= range.end {
            return Err(HmmError::EmptySequence);
        }
        if range.end > self.len() {
            return Err(HmmError::Shape {
                what: "window",
                expected: format!("images within 0..{}", self.len()),
                got: format!("{}..{}", range.start, range.end),
            });
        }
        let d = self.n_states();
        let data = self.lik.as_slice()[range.start * d..range.end * d].to_vec();
        let lik = Matrix::from_vec(range.len(), d, data).ok_or(HmmError::EmptySequence)?;
        let starts = self
            .starts
            .iter()
            .filter(|&&s| s > range.start && s < range.end)
            .map(|&s| s - range.start)
            .collect();
        let rescaled = self
            .rescaled
            .iter()
            .filter(|&&(t, _)| range.contains(&t))
            .map(|&(t, k)| (t - range.start, k))
            .collect();
        Ok(Self { lik, known: self.known[range].to_vec(), starts, rescaled })
    }

    /// Declares that each image of `starts` begins a new, independent traverse (a new site of
    /// a manifest that spans several): the model's transition into it is replaced by the
    /// initial distribution `pi`, `P(X_s = v | X_{s-1} = u) = pi(v)`, so forward-backward,
    /// Viterbi and the selection treat the pieces as separate chains that share one budget.
    /// Image 0 always starts one; listing it is allowed and has no effect.
    ///
    /// # Errors
    /// [`HmmError::Shape`] for an index past the end.
    pub fn set_segment_starts(&mut self, starts: &[usize]) -> Result<(), HmmError> {
        if let Some(&s) = starts.iter().find(|&&s| s >= self.len()) {
            return Err(HmmError::Shape {
                what: "segment start",
                expected: format!("an image index < {}", self.len()),
                got: s.to_string(),
            });
        }
        let mut v: Vec<usize> = starts.iter().copied().filter(|&s| s > 0).collect();
        v.sort_unstable();
        v.dedup();
        self.starts = v;
        Ok(())
    }

    /// The images that start a new traverse, ascending (image 0 not listed).
    pub fn segment_starts(&self) -> &[usize] {
        &self.starts
    }

    /// Whether image `t > 0` starts a new traverse ([`Evidence::set_segment_starts`]).
    #[inline]
    pub fn starts_segment(&self, t: usize) -> bool {
        !self.starts.is_empty() && self.starts.binary_search(&t).is_ok()
    }

    /// Multiplies every row by a factor per state, `e_t(x) <- e_t(x) f_t(x)`: independent
    /// evidence about the same images, such as the unit a map gives at each image's position.
    /// Known labels and segment starts are kept; rows that become tiny are rescaled as in
    /// [`Evidence::from_likelihoods`] (the log-likelihood stays that of the products).
    ///
    /// # Errors
    /// [`HmmError::Shape`] unless `factors` is `T x d`; [`HmmError::BadLikelihood`] for a
    /// negative or non-finite factor, or for an image whose effective row (with its known
    /// label) becomes all zero: the two pieces of evidence rule each other out there. On error
    /// `self` is unchanged.
    ///
    /// # Complexity
    /// `O(T d)`.
    ///
    /// ```
    /// use downlink_core::hmm::{posterior, Evidence, Hmm};
    /// use downlink_core::Matrix;
    /// let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    /// let mut ev = Evidence::from_symbols(&hmm, &[0, 1]).unwrap();
    /// // A second, independent source that favours state 1 four to one at image 0: with the
    /// // classifier's 0.8 against 0.2, the two states become equally likely there.
    /// ev.multiply_rows(&Matrix::from_rows(&[[0.2, 0.8], [1.0, 1.0]]).unwrap()).unwrap();
    /// let row = ev.likelihoods().row(0);
    /// approx::assert_abs_diff_eq!(row[0], 0.16, epsilon = 1e-15);
    /// approx::assert_abs_diff_eq!(row[1], 0.16, epsilon = 1e-15);
    /// ```
    pub fn multiply_rows(&mut self, factors: &Matrix) -> Result<(), HmmError> {
        let (n, d) = (self.len(), self.n_states());
        if factors.rows() != n || factors.cols() != d {
            return Err(HmmError::Shape {
                what: "evidence factors",
                expected: format!("{n} x {d} (one row per image, one column per state)"),
                got: format!("{} x {}", factors.rows(), factors.cols()),
            });
        }
        for t in 0..n {
            let f = factors.row(t);
            if f.iter().any(|v| !v.is_finite() || *v < 0.0) {
                return Err(HmmError::BadLikelihood { t });
            }
            let alive = (0..d).any(|x| self.at(t, x) * f[x] > 0.0);
            if !alive {
                return Err(HmmError::BadLikelihood { t });
            }
        }
        for t in 0..n {
            let f = factors.row(t);
            self.lik.row_mut(t).iter_mut().zip(f).for_each(|(v, &g)| *v *= g);
        }
        // Rows that became tiny are scaled up again; their steps add to any earlier ones.
        for (t, k) in rescale_tiny_rows(&mut self.lik) {
            match self.rescaled.iter_mut().find(|(r, _)| *r == t) {
                Some(entry) => entry.1 += k,
                None => self.rescaled.push((t, k)),
            }
        }
        self.rescaled.sort_unstable();
        Ok(())
    }

    /// Builder form of [`Evidence::set_known`].
    pub fn with_known(mut self, t: usize, state: usize) -> Result<Self, HmmError> {
        self.set_known(t, state)?;
        Ok(self)
    }

    /// Number of images `T`.
    pub fn len(&self) -> usize {
        self.lik.rows()
    }

    /// True when there are no images (never, for a constructed value).
    pub fn is_empty(&self) -> bool {
        self.lik.rows() == 0
    }

    /// Number of states `d`.
    pub fn n_states(&self) -> usize {
        self.lik.cols()
    }

    /// The likelihood table as stored (without the known-label indicators): the given numbers,
    /// except that rows of tiny likelihoods are scaled up (see the type's docs).
    pub fn likelihoods(&self) -> &Matrix {
        &self.lik
    }

    /// `ln` of the factor by which the stored likelihoods ([`Evidence::likelihoods`]) must be
    /// multiplied to give the ones given: `0.0` unless some row was scaled up. Add it to a
    /// log-likelihood computed from the stored table.
    pub fn log_scale(&self) -> f64 {
        let steps: u64 = self.rescaled.iter().map(|&(_, k)| u64::from(k)).sum();
        -(steps as f64) * f64::from(RESCALE_STEP) * std::f64::consts::LN_2
    }

    /// `ln` of one rescaling step, `512 ln 2`: a row listed by [`Evidence::rescaled_rows`] with
    /// `k` steps is stored multiplied by `exp(k RESCALE_LN)`.
    pub const RESCALE_LN: f64 = RESCALE_STEP as f64 * std::f64::consts::LN_2;

    /// The rows stored scaled up (to avoid underflow), with their numbers of steps, by row.
    pub fn rescaled_rows(&self) -> &[(usize, u32)] {
        &self.rescaled
    }

    /// Known labels, one entry per image.
    pub fn known(&self) -> &[Option<usize>] {
        &self.known
    }

    /// The effective likelihood `e_t(x)`, including a known label's indicator.
    #[inline]
    pub fn at(&self, t: usize, x: usize) -> f64 {
        match self.known[t] {
            Some(k) if k != x => 0.0,
            _ => self.lik.get(t, x),
        }
    }

    /// Fills `out` with the effective likelihood row `e_t`.
    #[inline]
    pub fn row_into(&self, t: usize, out: &mut [f64]) {
        for (x, o) in out.iter_mut().enumerate() {
            *o = self.at(t, x);
        }
    }
}
