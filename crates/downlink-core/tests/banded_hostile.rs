//! The certified banded route on hostile cost budgets: image sizes near `2^62` and near
//! `u64::MAX / T`, budgets up to `u64::MAX`, required images. Brute-force enumeration of every
//! subset (`T <= 12`) is the oracle.

use downlink_core::hmm::{posterior_chain, Evidence, Hmm, PosteriorChain};
use downlink_core::select::{
    expected_residual_entropy, optimal_banded, Budget, Certified, Constraints, Route, RouteOptions,
};
use rand::{Rng, SeedableRng};

/// A random chain of `t_len` images, `d` states, from a symmetric model.
fn chain(rng: &mut impl Rng, t_len: usize) -> PosteriorChain {
    let d = rng.gen_range(2..=3);
    let stay = [0.7, 0.9, 0.97][rng.gen_range(0..3)];
    let acc = [0.6, 0.8, 0.95][rng.gen_range(0..3)];
    let hmm = Hmm::symmetric(d, stay, acc).unwrap();
    let obs: Vec<usize> = (0..t_len).map(|_| rng.gen_range(0..d)).collect();
    posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &obs).unwrap()).unwrap()
}

/// The best subset by enumeration: every subset that holds `must`, avoids `must_not` and
/// whose total size (in `u128`) is within `budget`. `(ER, subset)`.
fn brute_force(
    chain: &PosteriorChain,
    costs: &[u64],
    budget: u64,
    cons: &Constraints,
) -> (f64, Vec<usize>) {
    let t_len = chain.len();
    let mut best: Option<(f64, Vec<usize>)> = None;
    for mask in 0u32..1 << t_len {
        let subset: Vec<usize> = (0..t_len).filter(|&t| mask >> t & 1 == 1).collect();
        if cons.must.iter().any(|m| !subset.contains(m))
            || cons.must_not.iter().any(|m| subset.contains(m))
        {
            continue;
        }
        let size: u128 = subset.iter().map(|&t| u128::from(costs[t])).sum();
        if size > u128::from(budget) {
            continue;
        }
        let er = expected_residual_entropy(chain, &subset).unwrap();
        if best.as_ref().is_none_or(|(b, _)| er < *b) {
            best = Some((er, subset));
        }
    }
    best.expect("the required images fit")
}

fn banded(chain: &PosteriorChain, costs: &[u64], budget: u64, cons: &Constraints) -> Certified {
    let opts = RouteOptions {
        route: Route::Banded,
        tolerance_bits: Some(1e-12),
        initial_band: 1,
        ..RouteOptions::default()
    };
    let b = Budget::Cost { costs: costs.to_vec(), budget };
    optimal_banded(chain, &b, cons, &opts).unwrap()
}

/// Checks a banded result against the brute-force optimum: feasible, the required images in
/// and the excluded out, its ER exact, the lower bound at most the optimum, and the optimum
/// itself whenever the certificate closes.
fn check(chain: &PosteriorChain, costs: &[u64], budget: u64, cons: &Constraints, case: &str) {
    let got = banded(chain, costs, budget, cons);
    let (opt, opt_set) = brute_force(chain, costs, budget, cons);
    let sel = &got.selection.selected;
    assert!(sel.windows(2).all(|w| w[0] < w[1]), "{case}: {sel:?} not ascending");
    let size: u128 = sel.iter().map(|&t| u128::from(costs[t])).sum();
    assert!(size <= u128::from(budget), "{case}: {sel:?} over the budget");
    for m in &cons.must {
        assert!(sel.contains(m), "{case}: required image {m} missing from {sel:?}");
    }
    for m in &cons.must_not {
        assert!(!sel.contains(m), "{case}: excluded image {m} in {sel:?}");
    }
    let er = got.selection.expected_residual_entropy_bits;
    let eval = expected_residual_entropy(chain, sel).unwrap();
    assert!((er - eval).abs() <= 1e-9, "{case}: reported {er}, evaluated {eval}");
    assert!(er >= opt - 1e-9, "{case}: ER {er} below the optimum {opt}");
    assert!(
        got.lower_bound_bits <= opt + 1e-9,
        "{case}: bound {} above {opt}",
        got.lower_bound_bits
    );
    if got.gap_bits <= 1e-9 {
        assert!(
            (er - opt).abs() <= 1e-9,
            "{case}: gap {} but {sel:?} (ER {er}) vs {opt_set:?} (ER {opt})",
            got.gap_bits
        );
    }
}

/// `--cost-budget 18446744073709551615` with sizes near `2^62`: only three images fit (four
/// add up past `2^64`); this panicked when the sizes were summed in `u64`.
#[test]
fn sizes_near_2_pow_62_with_the_largest_budget() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for case in 0..40 {
        let t_len = rng.gen_range(1..=12);
        let chain = chain(&mut rng, t_len);
        let costs: Vec<u64> = (0..t_len).map(|_| (1 << 62) + rng.gen_range(0..1000)).collect();
        let cons = Constraints::default();
        check(&chain, &costs, u64::MAX, &cons, &format!("case {case}"));
        let got = banded(&chain, &costs, u64::MAX, &cons);
        assert_eq!(got.selection.selected.len(), t_len.min(3), "case {case}");
    }
}

/// A budget at or above the total size takes every image, however large the sizes.
#[test]
fn a_budget_over_the_total_takes_every_image() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for case in 0..40 {
        let t_len = rng.gen_range(1..=12);
        let chain = chain(&mut rng, t_len);
        let top = u64::MAX / t_len as u64;
        let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(top - top / 8..=top)).collect();
        let total: u64 = costs.iter().sum();
        for budget in [total, u64::MAX] {
            let got = banded(&chain, &costs, budget, &Constraints::default());
            assert_eq!(got.selection.selected, (0..t_len).collect::<Vec<_>>(), "case {case}");
            assert!(got.selection.expected_residual_entropy_bits.abs() < 1e-12, "case {case}");
        }
    }
}

/// Sizes near `u64::MAX / T`, a large budget and required images: the required images are
/// always returned, and the result is the brute-force optimum whenever its certificate
/// closes.
#[test]
fn required_images_survive_sizes_near_u64_max_over_t() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    for case in 0..3000 {
        let t_len = rng.gen_range(2..=8);
        let chain = chain(&mut rng, t_len);
        let top = u64::MAX / t_len as u64;
        let costs: Vec<u64> =
            (0..t_len).map(|_| rng.gen_range(top / 2..=top.saturating_mul(2))).collect();
        let total: u128 = costs.iter().map(|&c| u128::from(c)).sum();
        let must = vec![rng.gen_range(0..t_len)];
        let budget = match case % 3 {
            0 => (rng.gen_range(costs[must[0]]..=u64::MAX) as u128).min(total) as u64,
            1 => rng.gen_range(costs[must[0]]..=u64::MAX),
            _ => (total - rng.gen_range(0..=total.min(u128::from(top)) / 4))
                .min(u128::from(u64::MAX)) as u64,
        };
        let budget = budget.max(costs[must[0]]);
        let cons = Constraints { must, must_not: vec![] };
        check(&chain, &costs, budget, &cons, &format!("case {case}"));
    }
}

/// Random sizes from 1 to `2^63`, random budgets, required and excluded images: the banded
/// route against enumeration.
#[test]
fn random_huge_sizes_match_brute_force() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    for case in 0..200 {
        let t_len = rng.gen_range(1..=12);
        let chain = chain(&mut rng, t_len);
        let scale = [1u64, 1000, 1 << 40, 1 << 62, 1 << 63][rng.gen_range(0..5)];
        let costs: Vec<u64> = (0..t_len).map(|_| rng.gen_range(1..=scale.max(2))).collect();
        let mut must = vec![];
        let mut must_not = vec![];
        for t in 0..t_len {
            match rng.gen_range(0..8) {
                0 => must.push(t),
                1 => must_not.push(t),
                _ => {}
            }
        }
        let must_cost: u128 = must.iter().map(|&t| u128::from(costs[t])).sum();
        if must_cost > u128::from(u64::MAX) {
            continue;
        }
        let budget = rng.gen_range(must_cost as u64..=u64::MAX);
        let budget = if rng.gen_bool(0.5) {
            budget
        } else {
            (must_cost as u64).saturating_add(budget % scale)
        };
        let cons = Constraints { must, must_not };
        check(&chain, &costs, budget, &cons, &format!("case {case}"));
    }
}
