//! Where the posterior places each unit change along the track, against where the track
//! crosses a mapped boundary.
//!
//! The posterior change probability between images `t` and `t + 1` is
//!
//! ```text
//! c_t(a, b) = P(X_t = a, X_{t+1} = b | Y)          (a != b)
//! c_t       = P(X_t != X_{t+1} | Y) = 1 - sum_u P(X_t = u, X_{t+1} = u | Y)
//! ```
//!
//! from the pairwise marginals of the posterior chain ([`PosteriorChain::pairwise`]). A mapped
//! crossing from unit `a` to unit `b` between images `t_c` and `t_c + 1` owns the transitions
//! between the midpoints to its neighbouring mapped crossings, at most [`MAX_REACH`] images on
//! either side; they are weighed by `w_t = c_t(a, b)` (by `c_t` when either side of the mapped
//! crossing is no state, such as off the map). The posterior's crossing is the **median** of
//! that weight along the stretch: the first `t` at which `sum_{u <= t} w_u` reaches half of
//! `sum_u w_u`, interpolated linearly within the step,
//!
//! ```text
//! crossing = t + (W / 2 - W_{t-1}) / w_t      (images; "between t and t + 1" is t + 1/2)
//! ```
//!
//! with `W_{t-1}` the weight of the steps before `t` and `W` the total weight (all of it on one
//! step `t` gives `t + 1/2`), and the same in metres along the track
//! (`s_t + (crossing - t) (s_{t+1} - s_t)`, with `s_t` image `t`'s distance along it). The median, unlike the mean,
//! is not pulled away by a short inclusion of `b` elsewhere in the stretch. The total weight is
//! the expected number of such changes in the stretch: near 1 when the images see the boundary
//! the map predicts, near 0 when the posterior places no change there (the estimate is then
//! `None`). Transitions into an image that starts a new traverse carry no change.
//!
//! # Complexity
//! `O(T d^2)` for all crossings together.

use super::EvalError;
use crate::hmm::PosteriorChain;
use serde::{Deserialize, Serialize};

/// A crossing of a mapped unit boundary by the track.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MappedCrossing {
    /// The crossing lies between images `after_image` and `after_image + 1`.
    pub after_image: usize,
    /// Distance along the track of the crossing point (metres).
    pub along_track_m: f64,
    /// The state of the unit the track leaves, `None` off the map or for a unit that is no
    /// state of the model.
    pub from: Option<usize>,
    /// The state of the unit the track enters, as `from`.
    pub to: Option<usize>,
}

/// The posterior's estimate of one mapped crossing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CrossingEstimate {
    /// The mapped crossing.
    pub mapped: MappedCrossing,
    /// The images whose transitions were weighed: `first..last` means the transitions
    /// `t -> t + 1` for `t` in `first..last`.
    pub first: usize,
    /// End (exclusive) of the weighed transitions.
    pub last: usize,
    /// `sum_t w_t`: the expected number of such changes in the stretch.
    pub change_probability: f64,
    /// The posterior's crossing in images (the weighted median; `t + 1/2` is between `t` and
    /// `t + 1`); `None` when the posterior places no change in the stretch.
    pub expected_image: Option<f64>,
    /// The posterior's crossing in metres along the track.
    pub expected_along_track_m: Option<f64>,
    /// `expected_image - (after_image + 1/2)`: positive when the posterior puts the change
    /// later along the track than the map does.
    pub offset_images: Option<f64>,
    /// `expected_along_track_m - along_track_m` (metres).
    pub offset_m: Option<f64>,
}

/// Changes whose total weight in a stretch is below this are "no change placed".
pub const MIN_CHANGE_WEIGHT: f64 = 1e-9;

/// The most images on either side of a mapped crossing that its stretch reaches.
pub const MAX_REACH: usize = 30;

/// The posterior's expected position of every mapped crossing; `along_track_m[t]` is image
/// `t`'s distance along the track, `segment_starts` the images that begin a new traverse
/// ([`Evidence::segment_starts`](crate::hmm::Evidence::segment_starts)). Crossings are taken in
/// the order of `after_image`.
///
/// ```
/// use downlink_core::eval::{estimate_crossings, MappedCrossing};
/// use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
/// let hmm = Hmm::symmetric(2, 0.9, 0.95).unwrap();
/// // The images say the unit changes between 5 and 6; the map put the boundary between 3 and 4.
/// let obs = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1];
/// let chain = posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &obs).unwrap()).unwrap();
/// let along: Vec<f64> = (0..12).map(|t| 2.0 * t as f64).collect(); // 2 m apart
/// let mapped = MappedCrossing { after_image: 3, along_track_m: 7.0, from: Some(0), to: Some(1) };
/// let est = &estimate_crossings(&chain, &along, &[], &[mapped]).unwrap()[0];
/// assert!((est.expected_image.unwrap() - 5.5).abs() < 0.1);
/// assert!((est.offset_m.unwrap() - 4.0).abs() < 0.2); // 11 m against the map's 7 m
/// ```
///
/// # Errors
/// [`EvalError::Shape`] for an along-track table of another length or with a non-finite
/// value, a crossing past the end, or a state index out of range.
pub fn estimate_crossings(
    chain: &PosteriorChain,
    along_track_m: &[f64],
    segment_starts: &[usize],
    mapped: &[MappedCrossing],
) -> Result<Vec<CrossingEstimate>, EvalError> {
    let n = chain.len();
    let d = chain.n_states();
    let shape = |what: &'static str, expected: String, got: String| EvalError::Shape {
        what,
        expected,
        got,
    };
    if along_track_m.len() != n || along_track_m.iter().any(|v| !v.is_finite()) {
        return Err(shape(
            "along-track distances",
            format!("{n} finite values"),
            format!("{} values", along_track_m.len()),
        ));
    }
    let mut order: Vec<&MappedCrossing> = mapped.iter().collect();
    order.sort_by_key(|c| c.after_image);
    for c in &order {
        if c.after_image + 1 >= n {
            return Err(shape(
                "mapped crossing",
                format!("between two of the {n} images"),
                format!("after image {}", c.after_image),
            ));
        }
        if c.from.is_some_and(|s| s >= d) || c.to.is_some_and(|s| s >= d) {
            return Err(shape(
                "mapped crossing",
                format!("states below {d}"),
                format!("{:?} -> {:?}", c.from, c.to),
            ));
        }
    }
    let mut out = Vec::with_capacity(order.len());
    for (i, c) in order.iter().enumerate() {
        let first = match i {
            0 => 0,
            _ => (order[i - 1].after_image + c.after_image).div_ceil(2),
        }
        .max(c.after_image.saturating_sub(MAX_REACH));
        let last = match order.get(i + 1) {
            Some(next) => (c.after_image + next.after_image) / 2 + 1,
            None => n - 1,
        }
        .min(c.after_image + 1 + MAX_REACH)
        .min(n - 1)
        .max(first);
        let weights: Vec<f64> = (first..last)
            .map(|t| {
                if segment_starts.binary_search(&(t + 1)).is_ok() {
                    return 0.0;
                }
                let p = chain.pairwise(t + 1);
                match (c.from, c.to) {
                    (Some(a), Some(b)) if a != b => p[a * d + b],
                    _ => 1.0 - (0..d).map(|u| p[u * d + u]).sum::<f64>(),
                }
                .max(0.0)
            })
            .collect();
        let w_sum: f64 = weights.iter().sum();
        let placed = w_sum > MIN_CHANGE_WEIGHT;
        let mid = |t: usize| 0.5 * (along_track_m[t] + along_track_m[t + 1]);
        let (expected_image, expected_along_track_m) = if placed {
            let (img, m) = weighted_median(&weights, w_sum);
            let t = first + img;
            // Step t runs from image t to image t + 1: offset m in [-1/2, 1/2] from its middle.
            let metres = mid(t) + m * (along_track_m[t + 1] - along_track_m[t]);
            (Some(t as f64 + 0.5 + m), Some(metres))
        } else {
            (None, None)
        };
        out.push(CrossingEstimate {
            mapped: (*c).clone(),
            first,
            last,
            change_probability: w_sum,
            expected_image,
            offset_images: expected_image.map(|e| e - (c.after_image as f64 + 0.5)),
            offset_m: expected_along_track_m.map(|e| e - c.along_track_m),
            expected_along_track_m,
        });
    }
    Ok(out)
}

/// The weighted median of steps `0..w.len()` with weights `w` (total `total > 0`): the step
/// `k` where the cumulative weight reaches half, and the offset in `[-1/2, 1/2]` within it.
fn weighted_median(w: &[f64], total: f64) -> (usize, f64) {
    let half = 0.5 * total;
    let mut cum = 0.0;
    for (k, &v) in w.iter().enumerate() {
        if v > 0.0 && cum + v >= half {
            return (k, (half - cum) / v - 0.5);
        }
        cum += v;
    }
    (w.len().saturating_sub(1), 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hmm::{posterior_chain, Evidence, Hmm};

    fn chain(obs: &[usize]) -> PosteriorChain {
        let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
        posterior_chain(&hmm, &Evidence::from_symbols(&hmm, obs).unwrap()).unwrap()
    }

    #[test]
    fn weights_are_the_pairwise_change_probabilities() {
        let obs = [0, 0, 1, 0, 1, 1, 1, 0];
        let ch = chain(&obs);
        let along: Vec<f64> = (0..obs.len()).map(|t| t as f64 * 3.0).collect();
        let c = MappedCrossing { after_image: 3, along_track_m: 10.5, from: Some(0), to: Some(1) };
        let est = &estimate_crossings(&ch, &along, &[], &[c]).unwrap()[0];
        // One crossing owns every transition.
        assert_eq!((est.first, est.last), (0, obs.len() - 1));
        let w: Vec<f64> = (0..obs.len() - 1).map(|t| ch.pairwise(t + 1)[1]).collect();
        let ws: f64 = w.iter().sum();
        assert!((est.change_probability - ws).abs() < 1e-12);
        // The median by hand: the step where the running sum reaches half, interpolated.
        let mut cum = 0.0;
        let mut k = 0;
        while cum + w[k] < ws / 2.0 {
            cum += w[k];
            k += 1;
        }
        let median = k as f64 + (ws / 2.0 - cum) / w[k];
        assert!((est.expected_image.unwrap() - median).abs() < 1e-12);
        // Evenly spaced images: metres are 3 x images (1.5 m is the first midpoint).
        assert!((est.expected_along_track_m.unwrap() - 3.0 * median).abs() < 1e-9);
    }

    #[test]
    fn neighbouring_crossings_split_the_track_at_midpoints() {
        let obs = [0; 20];
        let ch = chain(&obs);
        let along: Vec<f64> = (0..20).map(f64::from).collect();
        let a = MappedCrossing { after_image: 4, along_track_m: 4.5, from: Some(0), to: Some(1) };
        let b = MappedCrossing { after_image: 12, along_track_m: 12.5, from: Some(1), to: Some(0) };
        let est = estimate_crossings(&ch, &along, &[], &[b, a]).unwrap();
        assert_eq!((est[0].first, est[0].last), (0, 9));
        assert_eq!((est[1].first, est[1].last), (8, 19));
        // Far from its neighbours, a stretch reaches MAX_REACH images on either side.
        let ch = chain(&[0; 100]);
        let along: Vec<f64> = (0..100).map(f64::from).collect();
        let c = MappedCrossing { after_image: 50, along_track_m: 50.5, from: Some(0), to: Some(1) };
        let est = estimate_crossings(&ch, &along, &[], &[c]).unwrap();
        assert_eq!((est[0].first, est[0].last), (50 - MAX_REACH, 51 + MAX_REACH));
    }

    #[test]
    fn no_change_in_the_images_gives_no_estimate_with_certain_evidence() {
        let hmm = Hmm::symmetric(2, 0.9, 1.0).unwrap();
        let ev = Evidence::from_symbols(&hmm, &[0; 10]).unwrap();
        let ch = posterior_chain(&hmm, &ev).unwrap();
        let along: Vec<f64> = (0..10).map(f64::from).collect();
        let c = MappedCrossing { after_image: 4, along_track_m: 4.5, from: Some(0), to: Some(1) };
        let est = &estimate_crossings(&ch, &along, &[], &[c]).unwrap()[0];
        assert_eq!(est.expected_image, None);
        assert_eq!(est.offset_m, None);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let ch = chain(&[0, 1, 0]);
        let c = MappedCrossing { after_image: 2, along_track_m: 0.0, from: None, to: None };
        assert!(estimate_crossings(&ch, &[0.0, 1.0, 2.0], &[], &[c]).is_err());
        let c = MappedCrossing { after_image: 0, along_track_m: 0.0, from: Some(2), to: None };
        assert!(estimate_crossings(&ch, &[0.0, 1.0, 2.0], &[], std::slice::from_ref(&c)).is_err());
        let c = MappedCrossing { from: None, ..c };
        assert!(
            estimate_crossings(&ch, &[0.0, f64::NAN, 2.0], &[], std::slice::from_ref(&c)).is_err()
        );
        assert!(estimate_crossings(&ch, &[0.0, 1.0], &[], &[c]).is_err());
    }
}
