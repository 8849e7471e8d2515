//! The priority order of a returned set (`select::priority_order`): every prefix's `ER` against
//! exhaustive enumeration of the hidden labels, every greedy step against the gains of every
//! remaining image, and the optimum of every prefix size against all subsets of that size.

mod common;

use common::{combinations, er_by_clamping, er_by_joint, random_evidence, random_hmm, rng};
use downlink_core::hmm::{posterior_chain, Evidence, Hmm};
use downlink_core::select::{
    expected_residual_entropy, optimal, priority_order, priority_order_chain, Budget, Constraints,
    Prepared, PriorityOrder, SegmentCosts, SelectError,
};
use rand::seq::SliceRandom;
use rand::Rng;

const EPS: f64 = 1e-9;

/// The images of `order` sent first, `j` of them, ascending.
fn first(order: &PriorityOrder, j: usize) -> Vec<usize> {
    let mut p = order.order[..j].to_vec();
    p.sort_unstable();
    p
}

/// The least `ER` over the `j`-subsets of `0..t_len` that contain `must`, by enumeration.
fn best_of_size(hmm: &Hmm, ev: &Evidence, t_len: usize, j: usize, must: &[usize]) -> f64 {
    combinations(t_len, j)
        .into_iter()
        .filter(|a| must.iter().all(|m| a.contains(m)))
        .map(|a| er_by_joint(hmm, ev, &a))
        .fold(f64::INFINITY, f64::min)
}

/// Checks that step `j` of `order` (after the first `skip`) added an image of the largest drop
/// in `ER` per unit of size among those left, the drops from `er` (an oracle of ER).
fn assert_greedy(
    order: &PriorityOrder,
    selected: &[usize],
    size: impl Fn(usize) -> f64,
    skip: usize,
    er: impl Fn(&[usize]) -> f64,
) {
    for j in skip..order.order.len() {
        let before = er(&first(order, j));
        let score = |s: usize| {
            let mut with = first(order, j);
            with.push(s);
            with.sort_unstable();
            (before - er(&with)) / size(s)
        };
        let best = selected
            .iter()
            .filter(|s| !order.order[..j].contains(s))
            .map(|&s| score(s))
            .fold(f64::NEG_INFINITY, f64::max);
        let got = score(order.order[j]);
        assert!(got >= best - EPS, "step {j}: added a drop of {got}, the best is {best}");
    }
}

/// Small random traverses: every prefix value is ER by enumeration, the greedy steps are the
/// best ones, `OPT(j)` is the best `j`-subset, both routes agree, and nested optima inside an
/// optimal set are met at every prefix.
#[test]
fn prefixes_steps_and_optima_match_enumeration() {
    let mut r = rng(41);
    for case in 0..40 {
        let d = r.gen_range(2..=3);
        let hmm = random_hmm(&mut r, d, d, case % 4 == 0);
        let t_len = r.gen_range(3..=7);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let none = Constraints::default();
        let k = r.gen_range(1..=t_len);
        // Half the time the optimum of k, otherwise any k images.
        let selected = if case % 2 == 0 {
            optimal(&costs, &Budget::Count(k), &none).unwrap().selected
        } else {
            let mut all: Vec<usize> = (0..t_len).collect();
            all.shuffle(&mut r);
            all[..k].to_vec()
        };
        let budget = Budget::Count(k);
        let table = priority_order(&costs, &selected, &budget, &none).unwrap();
        let plain = priority_order_chain(&chain, &selected, &budget, &none).unwrap();
        for order in [&table, &plain] {
            assert_eq!(first(order, k), {
                (0..t_len).filter(|t| selected.contains(t)).collect::<Vec<_>>()
            });
            assert_eq!(order.prefix.len(), k + 1);
            for (j, p) in order.prefix.iter().enumerate() {
                assert_eq!(p.images, j);
                assert_eq!(p.cost, None);
                let oracle = er_by_joint(&hmm, &ev, &first(order, j));
                assert!(
                    (p.er_bits - oracle).abs() < EPS,
                    "case {case} j {j}: {} vs {oracle}",
                    p.er_bits
                );
            }
            let er_s = expected_residual_entropy(&chain, &selected).unwrap();
            assert!((order.prefix[k].er_bits - er_s).abs() < EPS);
            assert!((order.prefix[0].er_bits - costs.prior_residual_entropy_bits()).abs() < EPS);
            // The first image sent is the best single image of the set.
            let one = selected
                .iter()
                .map(|&s| er_by_joint(&hmm, &ev, &[s]))
                .fold(f64::INFINITY, f64::min);
            assert!((order.prefix[1].er_bits - one).abs() < EPS);
        }
        // Without optima the order is the plain greedy one, step by step.
        assert!(plain.prefix.iter().all(|p| p.optimal_er_bits.is_none()));
        assert_eq!(plain.optima_nested, None);
        assert_greedy(&plain, &selected, |_| 1.0, 0, |a| er_by_joint(&hmm, &ev, a));
        // The optimum of every size, and never better than it nor than the best j images of
        // the set (both by enumeration of all subsets).
        for (j, p) in table.prefix.iter().enumerate() {
            let opt = p.optimal_er_bits.expect("optima on a small table");
            let oracle = best_of_size(&hmm, &ev, t_len, j, &[]);
            assert!((opt - oracle).abs() < EPS, "case {case} j {j}: OPT {opt} vs {oracle}");
            let of_set = combinations(k, j)
                .into_iter()
                .map(|c| c.iter().map(|&i| selected[i]).collect::<Vec<_>>())
                .map(|mut a| {
                    a.sort_unstable();
                    er_by_joint(&hmm, &ev, &a)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(of_set >= opt - EPS && p.er_bits >= of_set - EPS, "case {case} j {j}");
        }
        // Both routes take the same steps (to rounding).
        for (a, b) in table.prefix.iter().zip(&plain.prefix) {
            assert!((a.er_bits - b.er_bits).abs() < EPS, "case {case}");
        }
        // Nested optima and an optimal set: every prefix is optimal.
        if table.optima_nested == Some(true) && case % 2 == 0 {
            for p in &table.prefix {
                assert!((p.er_bits - p.optimal_er_bits.unwrap()).abs() < EPS, "case {case}");
            }
        }
    }
}

/// Required images are sent first; `OPT(j)` exists from their number on and is the best
/// `j`-subset that holds them all.
#[test]
fn required_images_come_first() {
    let mut r = rng(7);
    for case in 0..25 {
        let hmm = random_hmm(&mut r, 2, 2, false);
        let t_len = r.gen_range(4..=7);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let k = r.gen_range(2..=t_len);
        let mut all: Vec<usize> = (0..t_len).collect();
        all.shuffle(&mut r);
        let m = r.gen_range(1..k);
        let cons = Constraints { must: all[..m].to_vec(), must_not: vec![] };
        let selected = optimal(&costs, &Budget::Count(k), &cons).unwrap().selected;
        let order = priority_order(&costs, &selected, &Budget::Count(k), &cons).unwrap();
        let mut head = order.order[..m].to_vec();
        head.sort_unstable();
        let mut must = cons.must.clone();
        must.sort_unstable();
        assert_eq!(head, must, "case {case}");
        for (j, p) in order.prefix.iter().enumerate() {
            if j < m {
                assert_eq!(p.optimal_er_bits, None);
            } else {
                let oracle = best_of_size(&hmm, &ev, t_len, j, &must);
                let opt = p.optimal_er_bits.unwrap();
                assert!((opt - oracle).abs() < EPS, "case {case} j {j}");
                assert!(p.er_bits >= opt - EPS);
            }
        }
        // Among the required images, and then among the rest, the steps are greedy.
        let er = |a: &[usize]| er_by_joint(&hmm, &ev, a);
        let chain_order =
            priority_order_chain(&chain, &selected, &Budget::Count(k), &cons).unwrap();
        assert_greedy(&chain_order, &selected, |_| 1.0, m, er);
        assert_eq!(&chain_order.order[..m], &order.order[..m]);
    }
}

/// A cost budget: the order is by drop in ER per unit of size, the cumulative size is
/// recorded, and there are no optima.
#[test]
fn cost_budgets_order_by_drop_per_unit_of_size() {
    let mut r = rng(3);
    for case in 0..25 {
        let hmm = random_hmm(&mut r, 2, 2, false);
        let t_len = r.gen_range(3..=7);
        let ev = random_evidence(&mut r, &hmm, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let sizes: Vec<u64> = (0..t_len).map(|_| r.gen_range(1..=5)).collect();
        let budget = Budget::Cost { costs: sizes.clone(), budget: 9 };
        let none = Constraints::default();
        let selected = optimal(&costs, &budget, &none).unwrap().selected;
        let order = priority_order(&costs, &selected, &budget, &none).unwrap();
        let mut spent = 0;
        for (j, p) in order.prefix.iter().enumerate() {
            if j > 0 {
                spent += sizes[order.order[j - 1]];
            }
            assert_eq!(p.cost, Some(spent), "case {case}");
            assert_eq!(p.optimal_er_bits, None);
        }
        assert_eq!(order.optima_nested, None);
        assert_greedy(&order, &selected, |s| sizes[s] as f64, 0, |a| er_by_joint(&hmm, &ev, a));
    }
}

/// Several traverses in one sequence: the prefix values are ER of independent chains (the
/// oracle clamps and runs forward-backward with the same segment starts), on both routes.
#[test]
fn segments_are_independent_chains() {
    let mut r = rng(23);
    for case in 0..20 {
        let hmm = random_hmm(&mut r, 2, 2, false);
        let t_len = r.gen_range(4..=8);
        let mut ev = random_evidence(&mut r, &hmm, t_len);
        ev.set_segment_starts(&[r.gen_range(1..t_len)]).unwrap();
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let costs = SegmentCosts::compute(&chain);
        let k = r.gen_range(1..=t_len.min(5));
        let none = Constraints::default();
        let selected = optimal(&costs, &Budget::Count(k), &none).unwrap().selected;
        for order in [
            priority_order(&costs, &selected, &Budget::Count(k), &none).unwrap(),
            priority_order_chain(&chain, &selected, &Budget::Count(k), &none).unwrap(),
        ] {
            for (j, p) in order.prefix.iter().enumerate() {
                let oracle = er_by_clamping(&hmm, &ev, &first(&order, j));
                assert!((p.er_bits - oracle).abs() < 1e-8, "case {case} j {j}");
            }
        }
    }
}

/// On a longer traverse the two routes give the same order and values (sizes all 1, so neither
/// has optima to use), and `Prepared` takes the chain route without building the table.
#[test]
fn table_and_chain_routes_agree() {
    let mut r = rng(5);
    for case in 0..4 {
        let d = 2 + case % 3;
        let hmm = random_hmm(&mut r, d, d, case == 1);
        let t_len = 300;
        let ev = random_evidence(&mut r, &hmm, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let mut all: Vec<usize> = (0..t_len).collect();
        all.shuffle(&mut r);
        let selected = all[..25].to_vec();
        let ones = Budget::Cost { costs: vec![1; t_len], budget: 25 };
        let cons = Constraints { must: vec![selected[3]], must_not: vec![all[40]] };
        let prepared = Prepared::new(&chain);
        let by_chain = prepared.priority_order(&selected, &ones, &cons).unwrap();
        assert!(!prepared.costs_built());
        let by_table = priority_order(prepared.costs(), &selected, &ones, &cons).unwrap();
        assert_eq!(by_chain.order, by_table.order, "case {case}");
        assert_eq!(by_chain.order[0], selected[3]);
        for (a, b) in by_chain.prefix.iter().zip(&by_table.prefix) {
            assert!((a.er_bits - b.er_bits).abs() < EPS, "case {case}");
        }
        let er_s = expected_residual_entropy(&chain, &selected).unwrap();
        assert!((by_chain.prefix[25].er_bits - er_s).abs() < EPS);
        assert!(by_chain.prefix.windows(2).all(|w| w[1].er_bits <= w[0].er_bits + EPS));
        // Once the table exists, Prepared uses it and adds the optima.
        let with = prepared.priority_order(&selected, &Budget::Count(25), &cons).unwrap();
        assert!(with.prefix[1..].iter().all(|p| p.optimal_er_bits.is_some()));
        assert_eq!(with.prefix[0].optimal_er_bits, None); // one image is required
        let ranks = with.ranks(t_len);
        assert_eq!(ranks.iter().flatten().count(), 25);
        assert_eq!(ranks[with.order[0]], Some(1));
    }
}

/// The optima are left out when they would cost too much, and the order stands on its own.
#[test]
fn optima_are_skipped_above_the_work_limit() {
    let hmm = Hmm::symmetric(2, 0.9, 0.85).unwrap();
    let mut r = rng(11);
    let obs: Vec<usize> = (0..3000).map(|_| usize::from(r.gen_bool(0.3))).collect();
    let chain = posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &obs).unwrap()).unwrap();
    let costs = SegmentCosts::compute(&chain);
    let selected: Vec<usize> = (0..3000).step_by(2).collect();
    let order =
        priority_order(&costs, &selected, &Budget::Count(1500), &Constraints::default()).unwrap();
    assert!(order.prefix.iter().all(|p| p.optimal_er_bits.is_none()));
    assert_eq!(order.optima_nested, None);
    let er_s = expected_residual_entropy(&chain, &selected).unwrap();
    assert!((order.prefix[1500].er_bits - er_s).abs() < EPS);
}

/// Inputs that cannot be ordered are errors; an empty set has its one point.
#[test]
fn bad_inputs_are_errors() {
    let hmm = Hmm::symmetric(2, 0.9, 0.9).unwrap();
    let chain =
        posterior_chain(&hmm, &Evidence::from_symbols(&hmm, &[0, 1, 1, 0]).unwrap()).unwrap();
    let costs = SegmentCosts::compute(&chain);
    let none = Constraints::default();
    let count = Budget::Count(2);
    let err = |sel: &[usize], b: &Budget, c: &Constraints| {
        let a = priority_order(&costs, sel, b, c).unwrap_err();
        let z = priority_order_chain(&chain, sel, b, c).unwrap_err();
        assert_eq!(a, z);
        a
    };
    assert!(matches!(err(&[4], &count, &none), SelectError::IndexOutOfRange { index: 4, len: 4 }));
    assert_eq!(err(&[1, 1], &count, &none), SelectError::Duplicate(1));
    let must = Constraints { must: vec![2], must_not: vec![] };
    assert!(matches!(err(&[1], &count, &must), SelectError::Conflict { index: 2, .. }));
    let not = Constraints { must: vec![], must_not: vec![1] };
    assert!(matches!(err(&[1], &count, &not), SelectError::Conflict { index: 1, .. }));
    let short = Budget::Cost { costs: vec![1; 3], budget: 5 };
    assert!(matches!(err(&[1], &short, &none), SelectError::BadCosts(_)));
    let zero = Budget::Cost { costs: vec![1, 0, 1, 1], budget: 5 };
    assert!(matches!(err(&[1], &zero, &none), SelectError::BadCosts(_)));
    let empty = priority_order(&costs, &[], &count, &none).unwrap();
    assert!(empty.order.is_empty());
    assert_eq!(empty.prefix.len(), 1);
    assert_eq!(empty.prefix[0].optimal_er_bits, Some(empty.prefix[0].er_bits));
    assert!(empty.prefix[0].er_bits.is_finite());
}
