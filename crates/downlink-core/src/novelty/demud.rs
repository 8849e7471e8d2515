//! DEMUD's incremental selection of the most novel images.

use super::basis::{check_rows, explain_residual, residual};
use super::{NoveltyBasis, NoveltyError};
use serde::{Deserialize, Serialize};

/// One pick of [`demud`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemudPick {
    /// The candidate's index.
    pub index: usize,
    /// Its score under the basis at the time of the pick (the training basis plus the earlier
    /// picks); 0 for a required pick.
    pub score: f64,
    /// Its score under the training basis alone, as a percentile ([`NoveltyBasis::percentile`]).
    pub percentile: f64,
    /// The features with the largest shares of its residual at the time of the pick, largest
    /// first ([`NoveltyBasis::explain`]).
    pub explanation: Vec<(usize, f64)>,
}

/// DEMUD's selection (see the [module docs](super)): `required` first (added to the basis in
/// the order given), then, until `count` picks in all, the candidate of `features` not yet
/// picked nor `excluded` with the largest residual under the current basis (ties to the lower
/// index), each added to the basis once picked. Explanations list up to `top` features.
///
/// Fewer than `count` picks when fewer candidates are left.
///
/// ```
/// use downlink_core::novelty::{demud, NoveltyBasis, NoveltyParams};
/// // Training along x; two images 5 along y and one 4 along z are new.
/// let train: Vec<Vec<f64>> = (0..20).map(|i| vec![i as f64, 0.0, 0.0]).collect();
/// let b = NoveltyBasis::fit(&train, None, &NoveltyParams::default()).unwrap();
/// let cand = vec![vec![3.0, 5.0, 0.0], vec![4.0, 5.0, 0.0], vec![5.0, 0.0, 0.0], vec![6.0, 0.0, -4.0]];
/// let picks = demud(&b, &cand, 2, &[], &[], 1).unwrap();
/// // The first image along y is picked, then its twin is no longer new: the one along z is.
/// let order: Vec<usize> = picks.iter().map(|p| p.index).collect();
/// assert_eq!(order, vec![0, 3]);
/// assert_eq!(picks[0].explanation[0].0, 1);
/// ```
///
/// # Errors
/// [`NoveltyError::Shape`] for feature vectors of another length than the basis's (or not
/// finite), and for a required or excluded index out of range.
///
/// # Complexity
/// `O(R T D (k + R))` for `R = count` picks among `T` candidates of `D` features, `k` the rank.
pub fn demud(
    basis: &NoveltyBasis,
    features: &[Vec<f64>],
    count: usize,
    required: &[usize],
    excluded: &[usize],
    top: usize,
) -> Result<Vec<DemudPick>, NoveltyError> {
    let n = features.len();
    if n == 0 || count == 0 {
        return Ok(Vec::new());
    }
    if n >= 2 {
        check_rows(features)?;
    }
    if features[0].len() != basis.dim() {
        return Err(NoveltyError::shape(
            "features",
            format!("{} numbers per image (the novelty basis's)", basis.dim()),
            features[0].len(),
        ));
    }
    if let Some(&i) = required.iter().chain(excluded).find(|&&i| i >= n) {
        return Err(NoveltyError::shape("pick", format!("an image below {n}"), i));
    }
    let mut taken = vec![false; n];
    excluded.iter().for_each(|&i| taken[i] = true);
    let mut components = basis.components().to_vec();
    let mut picks = Vec::new();
    let add = |i: usize,
               score: f64,
               r: Vec<f64>,
               picks: &mut Vec<DemudPick>,
               components: &mut Vec<Vec<f64>>| {
        let explanation = explain_residual(&r, top);
        let base = basis.percentile(basis.score(&features[i]));
        picks.push(DemudPick { index: i, score, percentile: base, explanation });
        extend(components, r);
    };
    for &i in required {
        if !std::mem::replace(&mut taken[i], true) {
            let r = residual(basis.mean(), &components, &features[i]);
            add(i, 0.0, r, &mut picks, &mut components);
        }
    }
    while picks.len() < count {
        let best = (0..n)
            .filter(|&i| !taken[i])
            .map(|i| {
                let r = residual(basis.mean(), &components, &features[i]);
                (i, r.iter().map(|v| v * v).sum::<f64>(), r)
            })
            .fold(None::<(usize, f64, Vec<f64>)>, |b, c| match b {
                Some(b) if b.1 >= c.1 => Some(b),
                _ => Some(c),
            });
        let Some((i, score, r)) = best else { break };
        taken[i] = true;
        add(i, score, r, &mut picks, &mut components);
    }
    Ok(picks)
}

/// Adds the direction of the residual `r` (orthogonal to `components` up to rounding, which a
/// second Gram-Schmidt step removes) to the basis, unless it is negligible.
fn extend(components: &mut Vec<Vec<f64>>, mut r: Vec<f64>) {
    for u in components.iter() {
        let c: f64 = u.iter().zip(&r).map(|(a, b)| a * b).sum();
        r.iter_mut().zip(u).for_each(|(a, b)| *a -= c * b);
    }
    let norm = r.iter().map(|a| a * a).sum::<f64>().sqrt();
    if norm > 1e-9 {
        r.iter_mut().for_each(|a| *a /= norm);
        components.push(r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::novelty::NoveltyParams;

    fn basis() -> NoveltyBasis {
        let train: Vec<Vec<f64>> =
            (0..30).map(|i| vec![(i % 7) as f64, 0.0, 0.02 * (i % 3) as f64]).collect();
        NoveltyBasis::fit(&train, None, &NoveltyParams::default()).unwrap()
    }

    /// Brute force: the pick order is, at every step, the arg-max of the residual against the
    /// span of the training basis and the earlier picks, computed here from scratch by
    /// Gram-Schmidt over that span.
    #[test]
    fn picks_follow_the_brute_force_order() {
        let b = basis();
        let cand: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                let t = i as f64;
                vec![t.sin(), (0.7 * t).cos() * (i % 4) as f64, (1.3 * t).sin() * 0.5]
            })
            .collect();
        let picks = demud(&b, &cand, 3, &[], &[], 3).unwrap();
        let mut span: Vec<Vec<f64>> = b.components().to_vec();
        let mut chosen: Vec<usize> = Vec::new();
        for p in &picks {
            let scores: Vec<f64> = cand
                .iter()
                .map(|x| residual(b.mean(), &span, x).iter().map(|v| v * v).sum())
                .collect();
            let best = (0..cand.len())
                .filter(|i| !chosen.contains(i))
                .max_by(|&a, &c| scores[a].total_cmp(&scores[c]).then(c.cmp(&a)))
                .unwrap();
            assert_eq!(p.index, best);
            assert!((p.score - scores[best]).abs() < 1e-12);
            chosen.push(best);
            let r = residual(b.mean(), &span, &cand[best]);
            extend(&mut span, r);
        }
    }

    #[test]
    fn a_repeat_is_not_novel_and_constraints_hold() {
        let b = basis();
        let new = vec![1.0, 4.0, 0.0];
        let cand = vec![new.clone(), new.clone(), vec![2.0, 0.0, 0.01], vec![1.0, 0.0, 3.0]];
        let picks = demud(&b, &cand, 3, &[], &[], 2).unwrap();
        assert_eq!(picks[0].index, 0);
        assert_eq!(picks[1].index, 3);
        assert!(picks[2].score < 1e-12, "the twin {}", picks[2].score);
        let req = demud(&b, &cand, 2, &[2], &[0], 2).unwrap();
        assert_eq!(req.iter().map(|p| p.index).collect::<Vec<_>>(), vec![2, 1]);
        assert!(demud(&b, &cand, 2, &[9], &[], 2).is_err());
        assert!(demud(&b, &[vec![1.0]], 1, &[], &[], 2).is_err());
        assert_eq!(demud(&b, &cand, 10, &[], &[], 2).unwrap().len(), 4);
    }
}
