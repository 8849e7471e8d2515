//! Returning what is new: DEMUD's picks as a method of their own ([`Method::Demud`]) and as a
//! share of the budget that the exact information objective then completes (the novelty budget).
//!
//! With a novelty budget `R`, the `R` most novel images `N` are picked DEMUD's way
//! ([`demud`](crate::novelty::demud): the most novel image, the basis updated with it, and so
//! on) and returned; the rest of the budget goes to the exact optimum of `ER` planned as if the
//! novel images revealed nothing about the terrain: their observations are treated as missing
//! (uniform likelihoods) and they are not candidates, so the optimum spends the rest where the
//! known terrain is uncertain rather than on the classifier's reading of images that are
//! probably of no class it knows. The reported `ER` is the returned subset's under the
//! traverse's own evidence, as for every other method (and as `evaluate` gives it), so that
//! the methods compare. `R = 0` is the plain optimum, unchanged.
//!
//! # Complexity
//! `O(R T D (k + R))` for the picks (`D` features, `k` the basis's rank) on top of the method's
//! own cost.

use super::baselines::scored;
use super::problem::{within, Problem};
use super::{Budget, Constraints, Method, Prepared, SelectError, Selection};
use crate::hmm::{posterior_chain, Evidence, Hmm};
use crate::novelty::{demud, DemudPick, NoveltyBasis};
use serde::{Deserialize, Serialize};

/// What DEMUD needs: the novelty model and each image's feature vector (one per image of the
/// chain), and the novelty budget.
#[derive(Debug, Clone, Copy)]
pub struct NoveltyInput<'a> {
    /// The novelty model of the classifier's feature space.
    pub basis: &'a NoveltyBasis,
    /// Each image's feature vector, in traverse order.
    pub features: &'a [Vec<f64>],
    /// The novelty budget `R` of [`Method::Optimal`]: a count of images with a count budget, a
    /// share in `[0, 1]` of the budget with a cost budget ([`NoveltyInput::validate`]).
    pub budget: f64,
    /// Features named in each pick's explanation.
    pub top: usize,
}

/// A selection with the novelty picks that are part of it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NovelSelection {
    /// The returned images and their `ER`.
    pub selection: Selection,
    /// The images picked for their novelty, in the order picked (all of them for
    /// [`Method::Demud`], the novelty budget's for [`Method::Optimal`], none otherwise).
    pub novel: Vec<DemudPick>,
}

impl NoveltyInput<'_> {
    /// Checks the novelty budget against `budget`: a whole number of images at most `k` for a
    /// count budget `k`, a share in `[0, 1]` for a cost budget; and one feature vector per image.
    ///
    /// # Errors
    /// [`SelectError::Novelty`] naming `--novelty-budget`.
    pub fn validate(&self, budget: &Budget, len: usize) -> Result<(), SelectError> {
        let r = self.budget;
        let bad = |reason: String| Err(SelectError::Novelty(format!("--novelty-budget: {reason}")));
        match budget {
            Budget::Count(k) => {
                if !(r >= 0.0 && r.fract() == 0.0) {
                    return bad(format!("expected a whole number of images, got {r}"));
                }
                if r > *k as f64 {
                    return bad(format!("{r} novel images do not fit in a budget of {k}"));
                }
            }
            Budget::Cost { .. } => {
                if !(0.0..=1.0).contains(&r) {
                    return bad(format!(
                        "with a cost budget, expected the share of it in [0, 1], got {r}"
                    ));
                }
            }
        }
        if self.features.len() != len {
            return Err(SelectError::Novelty(format!(
                "novelty: expected one feature vector per image ({len}), got {}",
                self.features.len()
            )));
        }
        Ok(())
    }
}

/// Runs `method` on `prepared` as [`Prepared::run`] does, with `novelty` for
/// [`Method::Demud`] and for the novelty budget of [`Method::Optimal`] (see the
/// [module docs](self)); the other methods ignore it. `model` is the model and the evidence
/// `prepared`'s chain was computed from (the novelty budget replans on it).
///
/// # Errors
/// [`SelectError::Novelty`] for [`Method::Demud`] without `novelty`, or an invalid novelty
/// budget; otherwise the method's errors (required images that no longer fit once the novel
/// picks are added among them: the novelty budget is spent after the required images).
#[allow(clippy::too_many_arguments)]
pub fn run_with_novelty(
    model: (&Hmm, &Evidence),
    prepared: &Prepared<'_>,
    method: Method,
    budget: &Budget,
    constraints: &Constraints,
    seed: u64,
    novelty: Option<&NoveltyInput<'_>>,
) -> Result<NovelSelection, SelectError> {
    let chain = prepared.chain();
    if let Some(n) = novelty {
        n.validate(budget, chain.len())?;
    }
    match (method, novelty) {
        (Method::Demud, None) => Err(SelectError::Novelty(
            "demud needs the images' feature vectors and a classifier with a novelty model".into(),
        )),
        (Method::Demud, Some(n)) => {
            let prob = Problem::new(chain.known(), budget, constraints)?;
            let novel = picks(&prob, budget, constraints, n, prob.budget)?;
            let mut selected = prob.must();
            selected.extend(novel.iter().map(|p| p.index).filter(|i| !prob.must().contains(i)));
            selected.sort_unstable();
            Ok(NovelSelection { selection: scored(chain, selected)?, novel })
        }
        (Method::Optimal, Some(n)) if n.budget > 0.0 => {
            let (hmm, evidence) = model;
            let prob = Problem::new(chain.known(), budget, constraints)?;
            let spent: u64 = prob.must().iter().map(|&t| budget.image_cost(t)).sum();
            let cap = match budget {
                Budget::Count(_) => spent + n.budget as u64,
                Budget::Cost { budget: b, .. } => {
                    spent.saturating_add((n.budget * *b as f64).floor() as u64).min(*b)
                }
            };
            let novel: Vec<DemudPick> = picks(&prob, budget, constraints, n, cap)?
                .into_iter()
                .filter(|p| !constraints.must.contains(&p.index))
                .collect();
            let mut flat = evidence.clone();
            let mut rest = constraints.clone();
            let mut used = 0u64;
            for p in &novel {
                flat.set_missing(p.index).map_err(|e| SelectError::Novelty(e.to_string()))?;
                rest.must_not.push(p.index);
                used += budget.image_cost(p.index);
            }
            let remaining = match budget {
                Budget::Count(k) => Budget::Count(k - novel.len()),
                Budget::Cost { costs, budget: b } => {
                    Budget::Cost { costs: costs.clone(), budget: b - used }
                }
            };
            let flat_chain =
                posterior_chain(hmm, &flat).map_err(|e| SelectError::Novelty(e.to_string()))?;
            let plan = Prepared::with_options(&flat_chain, prepared.options().clone()).run(
                Method::Optimal,
                &remaining,
                &rest,
                seed,
            )?;
            let mut selected = plan.selected;
            selected.extend(novel.iter().map(|p| p.index));
            selected.sort_unstable();
            Ok(NovelSelection { selection: scored(chain, selected)?, novel })
        }
        _ => Ok(NovelSelection {
            selection: prepared.run(method, budget, constraints, seed)?,
            novel: Vec::new(),
        }),
    }
}

/// DEMUD's picks among the candidates of `prob`, the required images first, while the spent
/// units stay within `cap` (a count or a size, as the budget): the required images, then each
/// most novel candidate that still fits (one that does not is passed over).
fn picks(
    prob: &Problem,
    budget: &Budget,
    constraints: &Constraints,
    n: &NoveltyInput<'_>,
    cap: u64,
) -> Result<Vec<DemudPick>, SelectError> {
    let len = prob.t_len;
    let mut excluded = vec![true; len];
    prob.cands.iter().for_each(|&t| excluded[t] = false);
    let excluded: Vec<usize> = (0..len).filter(|&t| excluded[t]).collect();
    let required = prob.must();
    let err = |e: crate::novelty::NoveltyError| SelectError::Novelty(e.to_string());
    // Every candidate in DEMUD's order (count budgets need only the first `cap`).
    let limit = match budget {
        Budget::Count(_) => (cap as usize).min(len),
        Budget::Cost { .. } => len,
    };
    let order = demud(n.basis, n.features, limit, &required, &excluded, n.top).map_err(err)?;
    let mut spent: u64 = 0;
    let mut out = Vec::new();
    for p in order {
        let forced = constraints.must.contains(&p.index);
        if let Some(s) = within(spent, budget.image_cost(p.index), cap) {
            spent = s;
            out.push(p);
        } else if forced {
            spent += budget.image_cost(p.index);
            out.push(p);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::novelty::NoveltyParams;
    use crate::select::expected_residual_entropy;

    /// A 30-image traverse of two states; the features of images 8 and 21 leave the training
    /// span (the only novel ones).
    fn setup() -> (Hmm, Evidence, NoveltyBasis, Vec<Vec<f64>>) {
        let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
        let obs: Vec<usize> =
            (0..30).map(|t| usize::from((t / 6) % 2 == 1) ^ (t == 13) as usize).collect();
        let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
        let train: Vec<Vec<f64>> =
            (0..40).map(|i| vec![(i % 5) as f64, 0.1 * (i % 3) as f64, 0.0]).collect();
        let basis = NoveltyBasis::fit(&train, None, &NoveltyParams::default()).unwrap();
        let features = (0..30)
            .map(|t| {
                vec![
                    (t % 5) as f64,
                    0.1 * (t % 3) as f64,
                    if t == 8 || t == 21 { 5.0 } else { 0.0 },
                ]
            })
            .collect();
        (hmm, ev, basis, features)
    }

    #[test]
    fn novelty_budget_returns_the_novel_images_and_reports_the_subsets_own_er() {
        let (hmm, ev, basis, features) = setup();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let prepared = Prepared::new(&chain);
        let budget = Budget::Count(6);
        let none = Constraints::default();
        let run = |r: f64| {
            let n = NoveltyInput { basis: &basis, features: &features, budget: r, top: 2 };
            run_with_novelty((&hmm, &ev), &prepared, Method::Optimal, &budget, &none, 1, Some(&n))
                .unwrap()
        };
        // R = 0 is the plain optimum.
        let plain = prepared.run(Method::Optimal, &budget, &none, 1).unwrap();
        assert_eq!(run(0.0).selection, plain);
        // R = 2: both novel images, six in all, and the ER that `evaluate` gives the subset.
        let two = run(2.0);
        let s = &two.selection.selected;
        assert!(s.contains(&8) && s.contains(&21) && s.len() == 6, "{s:?}");
        let novel: Vec<usize> = two.novel.iter().map(|p| p.index).collect();
        assert_eq!(novel, vec![8, 21]);
        let er = expected_residual_entropy(&chain, s).unwrap();
        assert!((two.selection.expected_residual_entropy_bits - er).abs() < 1e-12);
        assert!(er >= plain.expected_residual_entropy_bits - 1e-12);
        // Pure novelty: the two novel images first.
        let n = NoveltyInput { basis: &basis, features: &features, budget: 0.0, top: 2 };
        let d =
            run_with_novelty((&hmm, &ev), &prepared, Method::Demud, &budget, &none, 1, Some(&n))
                .unwrap();
        assert_eq!(d.novel[..2].iter().map(|p| p.index).collect::<Vec<_>>(), vec![8, 21]);
        // A novelty budget above the budget is refused.
        let n = NoveltyInput { budget: 7.0, ..n };
        let e =
            run_with_novelty((&hmm, &ev), &prepared, Method::Optimal, &budget, &none, 1, Some(&n));
        assert!(e.unwrap_err().to_string().contains("--novelty-budget"));
    }
}
