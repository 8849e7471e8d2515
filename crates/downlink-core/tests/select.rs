//! Selection against brute-force oracles (design note `selection.md`, "Checks that any
//! implementation should pass").

mod common;

use approx::assert_abs_diff_eq;
use common::*;
use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
use downlink_core::select::{
    self, expected_residual_entropy, greedy, optimal, optimal_reference, periodic, random,
    segment_cost, uncertainty, Budget, Constraints, Method, SegmentCosts, SelectError,
};
use proptest::prelude::*;
use rand::Rng;

fn setup(seed: u64, d: usize, t_len: usize, sparse: bool) -> (Hmm, Evidence) {
    let mut r = rng(seed);
    let m = r.gen_range(2..=4);
    let hmm = random_hmm(&mut r, d, m, sparse);
    let ev = random_evidence(&mut r, &hmm, t_len);
    (hmm, ev)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// `evaluate` equals ER by exhaustive enumeration of the joint distribution.
    #[test]
    fn evaluate_matches_joint_enumeration(seed in any::<u64>(), d in 2usize..=3, t_len in 1usize..=6,
                                          sparse in any::<bool>(), mask in any::<u32>()) {
        let (hmm, ev) = setup(seed, d, t_len, sparse);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let subset: Vec<usize> = (0..t_len).filter(|t| mask >> t & 1 == 1).collect();
        let got = expected_residual_entropy(&chain, &subset).unwrap();
        let want = er_by_joint(&hmm, &ev, &subset);
        prop_assert!((got - want).abs() < 1e-9, "got {got}, want {want}, subset {subset:?}");
    }

    /// The packed table agrees with the direct per-segment computation for every pair.
    #[test]
    fn table_matches_direct_segments(seed in any::<u64>(), d in 2usize..=5, t_len in 1usize..=14,
                                     sparse in any::<bool>()) {
        let (hmm, ev) = setup(seed, d, t_len, sparse);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let nodes: Vec<Option<usize>> =
            std::iter::once(None).chain((0..t_len).map(Some)).collect();
        for (i, &a) in nodes.iter().enumerate() {
            let ends = nodes[i + 1..].iter().copied().chain(std::iter::once(None));
            for b in ends {
                if a.is_none() && b.is_none() && i > 0 { continue; }
                let direct = segment_cost(&chain, a, b);
                let table = costs.cost(a, b);
                prop_assert!((direct - table).abs() < 1e-9, "c({a:?},{b:?}): {direct} vs {table}");
            }
        }
    }

    /// The DP's value equals the best ER over all C(T, k) subsets (ER by clamping, which does
    /// not use the segment costs), and equals ER of the subset it returns.
    #[test]
    fn optimal_matches_brute_force(seed in any::<u64>(), d in 2usize..=4, t_len in 1usize..=8,
                                   sparse in any::<bool>(), kf in 0.0f64..1.0) {
        let (hmm, ev) = setup(seed, d, t_len, sparse);
        let k = ((t_len + 1) as f64 * kf) as usize;
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let plan = optimal(&costs, &Budget::Count(k), &Constraints::default()).unwrap();
        prop_assert_eq!(plan.selected.len(), k);
        let best = combinations(t_len, k)
            .iter()
            .map(|s| er_by_clamping(&hmm, &ev, s))
            .fold(f64::INFINITY, f64::min);
        prop_assert!((plan.expected_residual_entropy_bits - best).abs() < 1e-9,
            "dp {} brute {}", plan.expected_residual_entropy_bits, best);
        let again = expected_residual_entropy(&chain, &plan.selected).unwrap();
        prop_assert!((again - plan.expected_residual_entropy_bits).abs() < 1e-9);
    }

    /// The fast (Knuth-window) DP equals the plain O(k T^2) DP on longer chains, with required
    /// and excluded images (up to 12 required: many cells of the DP are then infeasible).
    #[test]
    fn fast_dp_matches_plain_dp(seed in any::<u64>(), d in 2usize..=4, t_len in 2usize..=120,
                                sparse in any::<bool>(), kf in 0.0f64..1.0, n_must in 0usize..12,
                                n_not in 0usize..6, n_known in 0usize..6) {
        let (hmm, mut ev) = setup(seed, d, t_len, sparse);
        let mut r = rng(seed ^ 0x5eed);
        let mut must: Vec<usize> = (0..n_must).map(|_| r.gen_range(0..t_len)).collect();
        must.sort_unstable();
        must.dedup();
        // Known labels (never candidates): a few images outside `must`, in a state the
        // posterior allows.
        for _ in 0..n_known {
            let t = r.gen_range(0..t_len);
            if !must.contains(&t) {
                let gamma = posterior_chain(&hmm, &ev).unwrap().marginals().row(t).to_vec();
                let state = (0..d).max_by(|&a, &b| gamma[a].total_cmp(&gamma[b])).unwrap();
                ev.set_known(t, state).unwrap();
            }
        }
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let known = chain.known().to_vec();
        let must_not: Vec<usize> = (0..n_not).map(|_| r.gen_range(0..t_len))
            .filter(|t| !must.contains(t) && !known[*t])
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter().collect();
        let cands = t_len - must_not.len() - known.iter().filter(|k| **k).count();
        let k = must.len() + ((cands - must.len()) as f64 * kf) as usize;
        let cons = Constraints { must: must.clone(), must_not: must_not.clone() };
        let fast = optimal(&costs, &Budget::Count(k), &cons).unwrap();
        let plain = optimal_reference(&costs, &Budget::Count(k), &cons).unwrap();
        prop_assert!((fast.expected_residual_entropy_bits - plain.expected_residual_entropy_bits).abs() < 1e-9);
        prop_assert_eq!(fast.selected.len(), k);
        for m in &must { prop_assert!(fast.selected.contains(m)); }
        for m in &must_not { prop_assert!(!fast.selected.contains(m)); }
        for &s in &fast.selected { prop_assert!(!known[s]); }
        let again = expected_residual_entropy(&chain, &fast.selected).unwrap();
        prop_assert!((again - fast.expected_residual_entropy_bits).abs() < 1e-9);
    }

    /// Cost budgets: the DP equals the best over every subset whose total cost fits.
    #[test]
    fn cost_budget_matches_brute_force(seed in any::<u64>(), d in 2usize..=3, t_len in 1usize..=9,
                                       budget in 0u64..12) {
        let (hmm, ev) = setup(seed, d, t_len, false);
        let mut r = rng(seed ^ 0xc057);
        let sizes: Vec<u64> = (0..t_len).map(|_| r.gen_range(1..=4)).collect();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let b = Budget::Cost { costs: sizes.clone(), budget };
        let plan = optimal(&costs, &b, &Constraints::default()).unwrap();
        prop_assert!(plan.selected.iter().map(|&t| sizes[t]).sum::<u64>() <= budget);
        let mut best = f64::INFINITY;
        for mask in 0u32..(1 << t_len) {
            let s: Vec<usize> = (0..t_len).filter(|t| mask >> t & 1 == 1).collect();
            if s.iter().map(|&t| sizes[t]).sum::<u64>() <= budget {
                best = best.min(expected_residual_entropy(&chain, &s).unwrap());
            }
        }
        prop_assert!((plan.expected_residual_entropy_bits - best).abs() < 1e-9);
        // Baselines respect the budget and are never better.
        for sel in [greedy(&costs, &b, &Constraints::default()).unwrap(),
                    periodic(&chain, &b, &Constraints::default()).unwrap(),
                    uncertainty(&chain, &b, &Constraints::default()).unwrap(),
                    random(&chain, &b, &Constraints::default(), &mut r).unwrap()] {
            prop_assert!(sel.selected.iter().map(|&t| sizes[t]).sum::<u64>() <= budget);
            prop_assert!(sel.expected_residual_entropy_bits >= plan.expected_residual_entropy_bits - 1e-9);
        }
    }

    /// Every baseline is never better than the optimum; greedy reaches (1 - 1/e) of the optimal
    /// information gain; all are scored exactly.
    #[test]
    fn baselines_never_beat_optimal(seed in any::<u64>(), d in 2usize..=4, t_len in 1usize..=60,
                                    sparse in any::<bool>(), kf in 0.0f64..1.0) {
        let (hmm, ev) = setup(seed, d, t_len, sparse);
        let k = ((t_len + 1) as f64 * kf) as usize;
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let b = Budget::Count(k);
        let c = Constraints::default();
        let opt = optimal(&costs, &b, &c).unwrap();
        let prior = costs.prior_residual_entropy_bits();
        let mut r = rng(seed);
        let g = greedy(&costs, &b, &c).unwrap();
        for sel in [g.clone(), periodic(&chain, &b, &c).unwrap(), uncertainty(&chain, &b, &c).unwrap(),
                    random(&chain, &b, &c, &mut r).unwrap()] {
            prop_assert_eq!(sel.selected.len(), k);
            prop_assert!(sel.expected_residual_entropy_bits >= opt.expected_residual_entropy_bits - 1e-9);
            let again = expected_residual_entropy(&chain, &sel.selected).unwrap();
            prop_assert!((again - sel.expected_residual_entropy_bits).abs() < 1e-9);
        }
        let opt_gain = prior - opt.expected_residual_entropy_bits;
        let greedy_gain = prior - g.expected_residual_entropy_bits;
        prop_assert!(greedy_gain >= (1.0 - (-1.0f64).exp()) * opt_gain - 1e-9);
    }

    /// ER({}) = sum_t H(X_t | C); ER(all) = 0; ER never rises as images are added.
    #[test]
    fn er_invariants(seed in any::<u64>(), d in 2usize..=4, t_len in 1usize..=40, sparse in any::<bool>()) {
        let (hmm, ev) = setup(seed, d, t_len, sparse);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let sum_h: f64 = chain.marginal_entropies().iter().sum();
        prop_assert!((expected_residual_entropy(&chain, &[]).unwrap() - sum_h).abs() < 1e-9);
        let all: Vec<usize> = (0..t_len).collect();
        prop_assert!(expected_residual_entropy(&chain, &all).unwrap().abs() < 1e-9);
        let mut r = rng(seed);
        let mut s = Vec::new();
        let mut last = sum_h;
        let mut order = all.clone();
        for i in (1..order.len()).rev() { let j = r.gen_range(0..=i); order.swap(i, j); }
        for t in order {
            s.push(t);
            let v = expected_residual_entropy(&chain, &s).unwrap();
            prop_assert!(v <= last + 1e-9, "{v} > {last}");
            last = v;
        }
    }

    /// Known labels are evidence: the optimum over the remaining images equals brute force with
    /// the known labels clamped, and known images are never returned.
    #[test]
    fn known_labels_are_evidence(seed in any::<u64>(), d in 2usize..=3, t_len in 2usize..=8) {
        let (hmm, ev) = setup(seed, d, t_len, false);
        let mut r = rng(seed ^ 0x4b);
        let t_known = r.gen_range(0..t_len);
        let post = downlink_core::hmm::posterior(&hmm, &ev).unwrap();
        // A label with positive posterior, so the evidence stays possible.
        let x = (0..d).max_by(|&a, &b| post.marginals.get(t_known, a)
            .total_cmp(&post.marginals.get(t_known, b))).unwrap();
        let ev = ev.with_known(t_known, x).unwrap();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let k = r.gen_range(0..t_len);
        let plan = optimal(&costs, &Budget::Count(k), &Constraints::default()).unwrap();
        prop_assert!(!plan.selected.contains(&t_known));
        let others: Vec<usize> = (0..t_len).filter(|&t| t != t_known).collect();
        let best = combinations(others.len(), k).iter()
            .map(|c| c.iter().map(|&i| others[i]).collect::<Vec<_>>())
            .map(|s| er_by_clamping(&hmm, &ev, &s))
            .fold(f64::INFINITY, f64::min);
        prop_assert!((plan.expected_residual_entropy_bits - best).abs() < 1e-9);
    }
}

/// The seed paper's Fig. 3 situation: one boundary, transition and error 0.1 — the optimal
/// subset clusters around the likely boundary, unlike periodic sampling.
#[test]
fn optimal_clusters_at_a_boundary() {
    let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    let mut obs = vec![0; 15];
    obs.extend(vec![1; 15]);
    let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let costs = SegmentCosts::compute(&chain);
    let plan = optimal(&costs, &Budget::Count(2), &Constraints::default()).unwrap();
    assert_eq!(plan.selected, vec![14, 15]);
    let per = periodic(&chain, &Budget::Count(2), &Constraints::default()).unwrap();
    assert_eq!(per.selected, vec![7, 22]);
    assert!(per.expected_residual_entropy_bits > plan.expected_residual_entropy_bits + 0.1);
}

#[test]
fn bad_budgets_are_errors() {
    let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    let ev = Evidence::from_symbols(&hmm, &[0, 1, 0]).unwrap().with_known(1, 1).unwrap();
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let costs = SegmentCosts::compute(&chain);
    let none = Constraints::default();
    assert!(optimal(&costs, &Budget::Count(3), &none).is_err()); // only 2 unknown images
    assert!(optimal(&costs, &Budget::Count(4), &none).is_err());
    let must_known = Constraints { must: vec![1], must_not: vec![] };
    assert!(optimal(&costs, &Budget::Count(1), &must_known).is_err());
    let both = Constraints { must: vec![0], must_not: vec![0] };
    assert!(optimal(&costs, &Budget::Count(1), &both).is_err());
    let too_many = Constraints { must: vec![0, 2], must_not: vec![] };
    assert!(optimal(&costs, &Budget::Count(1), &too_many).is_err());
    let zero_cost = Budget::Cost { costs: vec![1, 0, 1], budget: 2 };
    assert!(optimal(&costs, &zero_cost, &none).is_err());
    let short = Budget::Cost { costs: vec![1, 1], budget: 2 };
    assert!(optimal(&costs, &short, &none).is_err());
    assert!(expected_residual_entropy(&chain, &[0, 0]).is_err());
    assert!(expected_residual_entropy(&chain, &[5]).is_err());
    let huge = Budget::Cost { costs: vec![1, 1, 1], budget: u64::MAX / 2 };
    assert!(optimal(&costs, &huge, &none).is_err());
}

#[test]
fn run_dispatches_every_method() {
    let hmm = Hmm::symmetric(3, 0.8, 0.7).unwrap();
    let mut r = rng(7);
    let ev = random_evidence(&mut r, &hmm, 25);
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let b = Budget::Count(5);
    let opt = select::run(select::Method::Optimal, &chain, &b, &Constraints::default(), 1).unwrap();
    for m in select::Method::ALL {
        let s = select::run(m, &chain, &b, &Constraints::default(), 1).unwrap();
        assert_eq!(s.selected.len(), 5, "{}", m.name());
        assert!(s.expected_residual_entropy_bits >= opt.expected_residual_entropy_bits - 1e-9);
        assert_eq!(select::Method::from_name(m.name()), Some(m));
    }
    // Same seed, same random subset.
    let a = select::run(select::Method::Random, &chain, &b, &Constraints::default(), 9).unwrap();
    let c = select::run(select::Method::Random, &chain, &b, &Constraints::default(), 9).unwrap();
    assert_eq!(a, c);
    assert_abs_diff_eq!(
        a.expected_residual_entropy_bits,
        expected_residual_entropy(&chain, &a.selected).unwrap(),
        epsilon = 1e-12
    );
}

/// Costs near 2^64 never wrap around to an affordable total, and required images that do not
/// fit are an error for every method (regression: four images of cost 2^63 under a budget of
/// 2^63 came back all four with total cost 0; `--must` over the budget returned [] or
/// everything).
#[test]
fn huge_costs_never_wrap_around() {
    let hmm = downlink_core::hmm::Hmm::symmetric(2, 0.9, 0.9).unwrap();
    let ev = downlink_core::hmm::Evidence::from_symbols(&hmm, &[0, 1, 0, 1]).unwrap();
    let chain = downlink_core::hmm::posterior_chain(&hmm, &ev).unwrap();
    let prepared = downlink_core::select::Prepared::new(&chain);
    let big = 1u64 << 63;
    let budget = Budget::Cost { costs: vec![big; 4], budget: big };
    for m in Method::ALL {
        let sel = prepared.run(m, &budget, &Constraints::default(), 1).unwrap();
        assert_eq!(sel.selected.len(), 1, "{m}: {:?}", sel.selected);
        assert!(sel.expected_residual_entropy_bits.is_finite());
    }
    let must = Constraints { must: vec![0, 1], must_not: vec![] };
    for b in [1u64, big] {
        let budget = Budget::Cost { costs: vec![big; 4], budget: b };
        for m in Method::ALL {
            let err = prepared.run(m, &budget, &must, 1).unwrap_err();
            assert!(matches!(err, SelectError::MustExceedsBudget { .. }), "{m}: {err}");
        }
    }
}
