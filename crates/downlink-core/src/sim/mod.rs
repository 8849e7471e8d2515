//! Simulated traverses and the seed paper's experiments.
//!
//! The seed paper's evidence is simulated: traverses where an image's unit label changes with a
//! small probability `P` (`switch`) and the classifier errs with probability `Q` (`error`).
//! With `P = Q = 0.1` the optimal downlink clusters around likely boundaries (its Fig. 3); with
//! `0.33` the same observations give nearly periodic sampling (Fig. 4); a sweep over `(P, Q)`
//! summarised by the variance of the distance between returned samples maps where adaptive
//! return departs from periodic (Fig. 5).
//!
//! * [`simulate`]: draw a traverse (hidden labels and classifications) from [`SimParams`].
//! * Figures of merit against the simulated truth live in [`crate::eval`], shared with the
//!   field protocol on real traverses.
//! * [`sweep`](mod@sweep): many trials over a grid of `(P, Q)`, in parallel, reproducible for a
//!   seed whatever the thread count.

pub mod summary;
pub mod sweep;

use crate::hmm::{Hmm, HmmError};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// The simulated world: `d` units, a switch probability and a classifier error probability.
///
/// The hidden chain starts uniformly; between consecutive images the label changes with
/// probability `switch` (to one of the other `d - 1` units, uniformly); each classification is
/// wrong with probability `error` (one of the other units, uniformly). This is exactly
/// [`Hmm::symmetric`]`(d, 1 - switch, 1 - error)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimParams {
    /// Number of units `d` (default 2, as in the seed paper).
    pub states: usize,
    /// Images per traverse `T` (default 30).
    pub length: usize,
    /// `P(X_t != X_{t-1})` (default 0.1).
    pub switch: f64,
    /// `P(Y_t != X_t)` (default 0.1).
    pub error: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        Self { states: 2, length: 30, switch: 0.1, error: 0.1 }
    }
}

/// Longest simulated traverse, in images.
///
/// Every simulated traverse is planned by every method, and the exact selection needs the
/// `(T + 1) T / 2` segment costs of [`crate::select::SegmentCosts`] in memory: 381 MiB and a
/// few seconds at `T = 10,000`, 37 GiB at `T = 100,000`.
pub const MAX_SIM_LENGTH: usize = 10_000;

/// Largest `T^2 d^3` of a simulated traverse: the segment costs take `O(T^2 d^3)` time, and
/// this bound (`T = 10,000` with 2 units, `T = 1,000` with 10) keeps one traverse to seconds.
/// `--states 1024` on 30 images would otherwise take minutes.
pub const MAX_SIM_WORK: u64 = 1_000_000_000;

/// `T^2 d^3`, saturating.
pub(crate) fn sim_work(length: usize, states: usize) -> u64 {
    let (t, d) = (length as u64, states as u64);
    t.saturating_mul(t).saturating_mul(d.saturating_mul(d).saturating_mul(d))
}

impl SimParams {
    /// Checks `d >= 2`, `T >= 1`, and that both probabilities lie in `[0, 1]`.
    pub fn validate(&self) -> Result<(), HmmError> {
        if self.states < 2 {
            return Err(HmmError::TooFewStates(self.states));
        }
        if self.length == 0 {
            return Err(HmmError::EmptySequence);
        }
        for (name, v) in [("switch", self.switch), ("error", self.error)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(HmmError::InvalidParameter {
                    name,
                    reason: format!("must be a probability in [0, 1], got {v}"),
                });
            }
        }
        Ok(())
    }

    /// [`SimParams::validate`], and the bounds of a traverse that every method then plans
    /// (`simulate` and `sweep`): `T <=` [`MAX_SIM_LENGTH`] and `T^2 d^3 <=` [`MAX_SIM_WORK`].
    /// Drawing a longer traverse with [`simulate`] is fine; planning it is refused here,
    /// before anything is allocated.
    ///
    /// ```
    /// use downlink_core::sim::SimParams;
    /// assert!(SimParams { length: 10_000, ..SimParams::default() }.validate_planned().is_ok());
    /// let long = SimParams { length: 100_000, ..SimParams::default() };
    /// assert!(long.validate().is_ok());
    /// let e = long.validate_planned().unwrap_err();
    /// assert!(e.to_string().contains("at most 10000 images"), "{e}");
    /// assert!(SimParams { states: 1024, ..SimParams::default() }.validate_planned().is_err());
    /// ```
    pub fn validate_planned(&self) -> Result<(), HmmError> {
        self.validate()?;
        if self.length > MAX_SIM_LENGTH {
            let (t, n) = (self.length as f64, MAX_SIM_LENGTH);
            let gib = (t + 1.0) * t / 2.0 * 8.0 / f64::from(1u32 << 30);
            return Err(HmmError::InvalidParameter {
                name: "length",
                reason: format!(
                    "at most {n} images in a simulated traverse (its exact selection would \
                     need {gib:.1} GiB of segment costs), got {}",
                    self.length
                ),
            });
        }
        let work = sim_work(self.length, self.states);
        if work > MAX_SIM_WORK {
            return Err(HmmError::InvalidParameter {
                name: "states",
                reason: format!(
                    "{} units on {} images: length^2 x states^3 = {work:.3e} exceeds the \
                     bound {MAX_SIM_WORK:.0e} of a simulated traverse; use fewer units or \
                     images",
                    self.states,
                    self.length,
                    work = work as f64,
                    MAX_SIM_WORK = MAX_SIM_WORK as f64
                ),
            });
        }
        Ok(())
    }

    /// The model that generates these traverses.
    pub fn model(&self) -> Result<Hmm, HmmError> {
        self.validate()?;
        Hmm::symmetric(self.states, 1.0 - self.switch, 1.0 - self.error)
    }
}

/// A simulated traverse.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimTraverse {
    /// True unit label per image.
    pub truth: Vec<usize>,
    /// Classification per image (a state index; symbols and states share names).
    pub obs: Vec<usize>,
}

/// Draws one traverse from the caller's generator: the start unit, then per image a draw for a
/// change (after the first image) and one for the classification, plus one to pick the new
/// unit at each change or error. The same generator state gives the same traverse.
///
/// # Complexity
/// `O(T)`.
///
/// ```
/// use downlink_core::sim::{simulate, SimParams};
/// use rand::SeedableRng;
/// let p = SimParams { states: 2, length: 1000, switch: 0.0, error: 0.0 };
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let s = simulate(&p, &mut rng).unwrap();
/// // No changes and no errors: one unit throughout, read perfectly.
/// assert!(s.truth.iter().all(|&x| x == s.truth[0]));
/// assert_eq!(s.truth, s.obs);
/// ```
pub fn simulate<R: Rng + ?Sized>(p: &SimParams, rng: &mut R) -> Result<SimTraverse, HmmError> {
    p.validate()?;
    let d = p.states;
    let other = |x: usize, rng: &mut R| {
        let j = rng.gen_range(0..d - 1);
        if j >= x {
            j + 1
        } else {
            j
        }
    };
    let mut truth = Vec::with_capacity(p.length);
    let mut obs = Vec::with_capacity(p.length);
    let mut x = rng.gen_range(0..d);
    for t in 0..p.length {
        if t > 0 && rng.gen::<f64>() < p.switch {
            x = other(x, rng);
        }
        truth.push(x);
        let y = if rng.gen::<f64>() < p.error { other(x, rng) } else { x };
        obs.push(y);
    }
    Ok(SimTraverse { truth, obs })
}
