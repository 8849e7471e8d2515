//! Figures of merit of a returned subset, as in the seed paper's simulations and field trials.
//!
//! * [`gap_variance`]: the variance of the distance between consecutive returned images (the
//!   seed paper's Fig. 5 statistic; 0 for perfectly periodic sampling).
//! * [`realised_residual_entropy`]: `sum_{t not in S} H(X_t | X_S = x*_S, Y)` once the *true*
//!   labels `x*_S` of the returned images are revealed (the outcome whose expectation is ER).
//! * [`label_error`]: the fraction of images whose most probable label after the return
//!   differs from the truth.
//! * [`boundary_distance`]: the mean distance from each true unit boundary to the nearest
//!   returned image; [`boundary_distance_along`] the same in metres along the track.

use crate::entropy::entropy_bits;
use crate::hmm::{forward_backward, Evidence, Hmm, HmmError};

/// Population variance of the gaps `s_{i+1} - s_i` between consecutive returned images (in
/// images squared). Fewer than two gaps give 0.
///
/// ```
/// use downlink_core::eval::metrics::gap_variance;
/// assert_eq!(gap_variance(&[2, 7, 12, 17]), 0.0);      // periodic
/// // Gaps 1, 1, 7: mean 3, variance ((4 + 4 + 16) / 3) = 8.
/// approx::assert_abs_diff_eq!(gap_variance(&[10, 11, 12, 19]), 8.0, epsilon = 1e-12);
/// ```
pub fn gap_variance(selected: &[usize]) -> f64 {
    let mut s = selected.to_vec();
    s.sort_unstable();
    if s.len() < 3 {
        return 0.0;
    }
    let gaps: Vec<f64> = s.windows(2).map(|w| (w[1] - w[0]) as f64).collect();
    let mean = gaps.iter().sum::<f64>() / gaps.len() as f64;
    gaps.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / gaps.len() as f64
}

/// The posterior after revealing the true labels of `selected`: `evidence` with
/// `known = truth` at the returned images. A returned image whose true label is no state of the
/// model (an index `>= d`: a foreign object, a class the model was built without) reveals that
/// its classification said nothing about the terrain: its observation becomes missing.
fn revealed(
    hmm: &Hmm,
    evidence: &Evidence,
    truth: &[usize],
    selected: &[usize],
) -> Result<crate::Matrix, HmmError> {
    let mut ev = evidence.clone();
    for &s in selected {
        if truth[s] < hmm.n_states() {
            ev.set_known(s, truth[s])?;
        } else {
            ev.set_missing(s)?;
        }
    }
    Ok(forward_backward(hmm, &ev)?.marginals())
}

/// Residual entropy in bits once the true labels of the returned images are seen:
/// `sum_{t not in S} H(X_t | X_S = truth_S, Y)` under `hmm` (the model the rover assumed), over
/// the images whose truth is a state of the model (index `< d`).
///
/// # Errors
/// [`HmmError::ImpossibleEvidence`] if the truth has probability zero under `hmm` (possible
/// only when the assumed model has zero entries the world does not).
///
/// # Complexity
/// One forward-backward pass: `O(T d^2)`.
pub fn realised_residual_entropy(
    hmm: &Hmm,
    evidence: &Evidence,
    truth: &[usize],
    selected: &[usize],
) -> Result<f64, HmmError> {
    let g = revealed(hmm, evidence, truth, selected)?;
    let mut returned = vec![false; truth.len()];
    selected.iter().for_each(|&s| returned[s] = true);
    let d = hmm.n_states();
    Ok((0..truth.len())
        .filter(|&t| !returned[t] && truth[t] < d)
        .map(|t| entropy_bits(g.row(t)))
        .sum())
}

/// Both realised figures from one forward-backward pass: (residual entropy in bits, label
/// error rate). The label error is over all `T` images (returned ones are right by
/// construction); ties in the posterior go to the lowest state index. An image whose true label
/// is no state of the model (an index `>= d`) is always wrong and has no residual entropy of its
/// own (no state of the model is its truth).
pub fn realised_outcome(
    hmm: &Hmm,
    evidence: &Evidence,
    truth: &[usize],
    selected: &[usize],
) -> Result<(f64, f64), HmmError> {
    let g = revealed(hmm, evidence, truth, selected)?;
    let mut returned = vec![false; truth.len()];
    selected.iter().for_each(|&s| returned[s] = true);
    let mut h = 0.0;
    let mut wrong = 0usize;
    for t in 0..truth.len() {
        let row = g.row(t);
        if !returned[t] && truth[t] < row.len() {
            h += entropy_bits(row);
        }
        let mut best = 0;
        for x in 1..row.len() {
            if row[x] > row[best] {
                best = x;
            }
        }
        wrong += usize::from(best != truth[t]);
    }
    Ok((h, wrong as f64 / truth.len() as f64))
}

/// Fraction of images whose most probable label after the return differs from the truth; see
/// [`realised_outcome`].
pub fn label_error(
    hmm: &Hmm,
    evidence: &Evidence,
    truth: &[usize],
    selected: &[usize],
) -> Result<f64, HmmError> {
    Ok(realised_outcome(hmm, evidence, truth, selected)?.1)
}

/// Mean distance, in images, from each true unit boundary to the nearest returned image. A
/// boundary between images `t - 1` and `t` is at distance 0 from either of them, 1 from
/// `t - 2` and `t + 1`, and so on. `None` when the truth has no boundary or nothing is
/// returned.
///
/// ```
/// use downlink_core::eval::metrics::boundary_distance;
/// let truth = [0, 0, 0, 1, 1, 1, 1, 0];        // boundaries before images 3 and 7
/// // Image 3 touches the first boundary; image 4 is 2 away from the second (4 -> 6 | 7).
/// assert_eq!(boundary_distance(&truth, &[3, 4]), Some(1.0));
/// assert_eq!(boundary_distance(&[1, 1], &[0]), None);
/// ```
///
/// # Complexity
/// `O(T + |S| log |S|)`.
pub fn boundary_distance(truth: &[usize], selected: &[usize]) -> Option<f64> {
    boundary_distance_by(truth, selected, |t| t as f64)
}

/// [`boundary_distance`] along the track, in metres: `along_track_m[t]` is image `t`'s distance
/// along the track from its start. The distance from a true boundary between images `t - 1`
/// and `t` to a returned image `s` is `along[t - 1] - along[s]` for `s <= t - 1` and
/// `along[s] - along[t]` for `s >= t` (0 when `s` is on either side of it), so it is 0 exactly
/// when [`boundary_distance`] is.
///
/// ```
/// use downlink_core::eval::metrics::boundary_distance_along;
/// let truth = [0, 0, 1, 1];                        // a boundary between images 1 and 2
/// let along = [0.0, 4.0, 10.0, 25.0];              // metres along the track
/// assert_eq!(boundary_distance_along(&truth, &[3], &along), Some(15.0));
/// assert_eq!(boundary_distance_along(&truth, &[0], &along), Some(4.0));
/// ```
///
/// # Complexity
/// `O(T + |S| log |S|)`.
///
/// # Panics
/// Never for `along_track_m.len() >= truth.len()`; shorter tables give `None`.
pub fn boundary_distance_along(
    truth: &[usize],
    selected: &[usize],
    along_track_m: &[f64],
) -> Option<f64> {
    if along_track_m.len() < truth.len() || selected.iter().any(|&s| s >= along_track_m.len()) {
        return None;
    }
    boundary_distance_by(truth, selected, |t| along_track_m[t])
}

/// The mean over true boundaries of the distance to the nearest returned image, distances
/// measured by the increasing position `at` of each image.
fn boundary_distance_by(
    truth: &[usize],
    selected: &[usize],
    at: impl Fn(usize) -> f64,
) -> Option<f64> {
    let mut s = selected.to_vec();
    s.sort_unstable();
    if s.is_empty() {
        return None;
    }
    let mut total = 0.0;
    let mut n = 0usize;
    for t in 1..truth.len() {
        if truth[t] == truth[t - 1] {
            continue;
        }
        // Nearest returned image at or before t - 1, and at or after t.
        let i = s.partition_point(|&x| x < t);
        let right = s.get(i).map(|&x| at(x) - at(t));
        let left = i.checked_sub(1).map(|j| at(t - 1) - at(s[j]));
        let d = match (left, right) {
            (Some(l), Some(r)) => l.min(r),
            (Some(l), None) => l,
            (None, Some(r)) => r,
            (None, None) => unreachable!("s is not empty"),
        };
        total += d;
        n += 1;
    }
    (n > 0).then(|| total / n as f64)
}
