//! The certified banded route against the exact `O(T^2)` route (design note
//! `large-traverses.md`, "Checks").

mod common;

use common::*;
use downlink_core::hmm::{posterior_chain, sample, Evidence, Hmm, PosteriorChain};
use downlink_core::select::{
    expected_residual_entropy, greedy, greedy_banded, optimal, optimal_banded, BandedBounds,
    Budget, Certified, Constraints, Prepared, Route, RouteOptions, SegmentCosts, SelectError,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

/// A chain of one of three kinds: a random model with random evidence (`kind 0`), a sparse one
/// (`1`), or a near-deterministic symmetric model with a sampled traverse (`2`).
fn chain_of(seed: u64, kind: u8, d: usize, t_len: usize) -> (Hmm, Evidence) {
    let mut r = rng(seed);
    match kind {
        0 | 1 => {
            let m = r.gen_range(2..=4);
            let hmm = random_hmm(&mut r, d, m, kind == 1);
            let ev = random_evidence(&mut r, &hmm, t_len);
            (hmm, ev)
        }
        _ => {
            let stay = [0.8, 0.95, 0.99, 0.999][r.gen_range(0..4)];
            let acc = [0.7, 0.9, 0.99][r.gen_range(0..3)];
            let hmm = Hmm::symmetric(d, stay, acc).unwrap();
            let s = sample(&hmm, t_len, &mut r).unwrap();
            let ev = Evidence::from_symbols(&hmm, &s.symbols).unwrap();
            (hmm, ev)
        }
    }
}

fn opts(band: usize, tol: Option<f64>) -> RouteOptions {
    RouteOptions {
        route: Route::Banded,
        initial_band: band,
        tolerance_bits: tol,
        ..RouteOptions::default()
    }
}

/// Checks a banded result against the exact optimum `opt` of the same problem.
fn check_certificate(chain: &PosteriorChain, got: &Certified, opt: f64, budget: &Budget) {
    let er = got.selection.expected_residual_entropy_bits;
    let eval = expected_residual_entropy(chain, &got.selection.selected).unwrap();
    assert!((er - eval).abs() <= 1e-9, "reported {er}, evaluate {eval}");
    assert!(got.lower_bound_bits <= opt + 1e-9, "LB {} above OPT {opt}", got.lower_bound_bits);
    assert!(er >= opt - 1e-9, "ER {er} below OPT {opt}");
    assert!((got.gap_bits - (er - got.lower_bound_bits)).abs() <= 1e-12);
    assert!(!got.exact && got.band.is_some());
    if got.gap_bits < 1e-9 {
        assert!((er - opt).abs() <= 2e-9, "gap {} but ER {er} vs OPT {opt}", got.gap_bits);
    }
    if let Budget::Count(k) = budget {
        assert_eq!(got.selection.selected.len(), *k);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    /// Every bound is at most the exact cost, and equal to it for `b - a <= 2w`.
    #[test]
    fn bounds_never_exceed_costs(seed in any::<u64>(), kind in 0u8..3, d in 2usize..=4,
                                 t_len in 1usize..=40, w in 1usize..=5) {
        let (hmm, ev) = chain_of(seed, kind, d, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let exact = SegmentCosts::compute(&chain);
        let band = BandedBounds::compute(&chain, w);
        let nodes: Vec<Option<usize>> = std::iter::once(None).chain((0..t_len).map(Some)).collect();
        for (i, &a) in nodes.iter().enumerate() {
            for (j, b) in nodes[i + 1..].iter().copied().chain(std::iter::once(None)).enumerate() {
                let span = j + 1; // b - a in nodes
                let (l, c) = (band.bound(a, b), exact.cost(a, b));
                prop_assert!(l <= c + 1e-9, "L({a:?},{b:?}) = {l} > c = {c} (w {w})");
                if span <= 2 * w {
                    prop_assert!((l - c).abs() <= 1e-9, "short L({a:?},{b:?}) = {l} != c = {c}");
                }
            }
        }
    }

    /// Count budgets with required, excluded and known images: the certificate holds.
    #[test]
    fn banded_count_budget_is_certified(seed in any::<u64>(), kind in 0u8..3, d in 2usize..=3,
                                        t_len in 1usize..=70, band in 1usize..=4,
                                        frac in 0.0f64..=1.0, tight in any::<bool>()) {
        let (hmm, mut ev) = chain_of(seed, kind, d, t_len);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 7);
        if t_len > 4 && r.gen_bool(0.5) {
            let t = r.gen_range(0..t_len);
            let s = sample(&hmm, t_len, &mut r).unwrap().states[t];
            if ev.clone().with_known(t, s).is_ok() {
                ev = ev.with_known(t, s).unwrap();
            }
        }
        let Ok(chain) = posterior_chain(&hmm, &ev) else { return Ok(()) };
        let known = chain.known().iter().filter(|k| **k).count();
        let mut cons = Constraints::default();
        let free: Vec<usize> = (0..t_len).filter(|&t| !chain.known()[t]).collect();
        if free.len() > 3 && r.gen_bool(0.5) {
            cons.must.push(free[0]);
            cons.must_not.push(free[free.len() - 1]);
        }
        let n_cands = t_len - known - cons.must_not.len();
        let k = ((n_cands as f64 * frac) as usize).max(cons.must.len()).min(n_cands);
        let budget = Budget::Count(k);
        let opt = optimal(&SegmentCosts::compute(&chain), &budget, &cons).unwrap();
        let tol = if tight { Some(0.0) } else { None };
        let got = optimal_banded(&chain, &budget, &cons, &opts(band, tol)).unwrap();
        check_certificate(&chain, &got, opt.expected_residual_entropy_bits, &budget);
        for m in &cons.must {
            prop_assert!(got.selection.selected.contains(m));
        }
        for m in &cons.must_not {
            prop_assert!(!got.selection.selected.contains(m));
        }
    }

    /// Cost budgets: the subset fits, and the lower bound stays below the exact optimum.
    #[test]
    fn banded_cost_budget_is_certified(seed in any::<u64>(), kind in 0u8..3, t_len in 1usize..=40,
                                       band in 1usize..=4, frac in 0.0f64..=1.0) {
        let (hmm, ev) = chain_of(seed, kind, 2, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 11);
        let costs: Vec<u64> = (0..t_len).map(|_| r.gen_range(1..=4)).collect();
        let total: u64 = costs.iter().sum();
        let budget = Budget::Cost { costs: costs.clone(), budget: (total as f64 * frac) as u64 };
        let none = Constraints::default();
        let opt = optimal(&SegmentCosts::compute(&chain), &budget, &none).unwrap();
        let got = optimal_banded(&chain, &budget, &none, &opts(band, Some(0.0))).unwrap();
        check_certificate(&chain, &got, opt.expected_residual_entropy_bits, &budget);
        let Budget::Cost { budget: b, .. } = budget else { unreachable!() };
        prop_assert!(got.selection.selected.iter().map(|&t| costs[t]).sum::<u64>() <= b);
    }

    /// With a band covering the whole traverse, banded greedy is greedy.
    #[test]
    fn full_band_greedy_is_greedy(seed in any::<u64>(), kind in 0u8..3, t_len in 1usize..=40,
                                  frac in 0.0f64..=1.0) {
        let (hmm, ev) = chain_of(seed, kind, 3, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let budget = Budget::Count((t_len as f64 * frac) as usize);
        let none = Constraints::default();
        let table = greedy(&SegmentCosts::compute(&chain), &budget, &none).unwrap();
        let band = BandedBounds::compute(&chain, t_len.div_ceil(2) + 1);
        let got = greedy_banded(&chain, &band, &budget, &none).unwrap();
        prop_assert!((got.expected_residual_entropy_bits - table.expected_residual_entropy_bits).abs() < 1e-9);
    }
}

/// One long chain of each kind, `T` up to 5,000, against the exact route.
#[test]
fn long_chains_match_the_exact_route() {
    for (seed, kind, d, t_len, k) in
        [(1u64, 0u8, 3usize, 5_000usize, 500usize), (2, 1, 2, 2_000, 300), (3, 2, 3, 3_000, 100)]
    {
        let (hmm, ev) = chain_of(seed, kind, d, t_len);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let budget = Budget::Count(k);
        let none = Constraints::default();
        let opt = optimal(&SegmentCosts::compute(&chain), &budget, &none).unwrap();
        let got = optimal_banded(&chain, &budget, &none, &opts(4, Some(1e-10))).unwrap();
        check_certificate(&chain, &got, opt.expected_residual_entropy_bits, &budget);
    }
}

/// The route chooser: a forced exact route that does not fit is an error naming the estimate;
/// `auto` falls back to the band.
#[test]
fn route_chooser_respects_the_memory_limit() {
    let (hmm, ev) = chain_of(5, 2, 2, 300);
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let small = RouteOptions { max_memory: 100_000, ..RouteOptions::default() };
    let none = Constraints::default();
    let forced = RouteOptions { route: Route::Exact, ..small.clone() };
    let err = Prepared::with_options(&chain, forced).optimal(&Budget::Count(30), &none);
    assert!(matches!(err, Err(SelectError::ExactTooLarge { images: 300, .. })), "{err:?}");
    let auto = Prepared::with_options(&chain, small).optimal(&Budget::Count(30), &none).unwrap();
    assert!(auto.band.is_some() && !auto.exact);
    let exact = Prepared::new(&chain).optimal(&Budget::Count(30), &none).unwrap();
    assert!(exact.exact && exact.band.is_none());
    assert_eq!(exact.lower_bound_bits, exact.selection.expected_residual_entropy_bits);
    assert!(auto.lower_bound_bits <= exact.lower_bound_bits + 1e-9);
    let bad = RouteOptions { tolerance_bits: Some(-1.0), ..RouteOptions::default() };
    assert!(matches!(
        optimal_banded(&chain, &Budget::Count(3), &none, &bad),
        Err(SelectError::BadOption(_))
    ));
}

/// A cost budget in fine units (bytes) over a few thousand images needs a cost DP table above
/// the exact route's cell limit: `auto` takes the certified banded route instead of refusing,
/// a forced `exact` still refuses, and greedy keeps the exact segment table it only reads.
#[test]
fn fine_cost_budgets_take_the_banded_route_under_auto() {
    let (hmm, ev) = chain_of(9, 2, 2, 2_000);
    let chain = posterior_chain(&hmm, &ev).unwrap();
    let mut r = rng(9);
    let sizes: Vec<u64> = (0..2_000).map(|_| r.gen_range(50_000..200_000)).collect();
    // (B + 1)(T + 1) = 2.5e11 cells, far above the limit of 6e7.
    let budget = Budget::Cost { costs: sizes.clone(), budget: 125_000_000 };
    let none = Constraints::default();
    let auto = Prepared::new(&chain);
    assert!(!auto.uses_exact(&budget).unwrap());
    let got = auto.optimal(&budget, &none).unwrap();
    assert!(!got.exact && got.band.is_some() && got.band_stop.is_some());
    let spent: u64 = got.selection.selected.iter().map(|&t| sizes[t]).sum();
    assert!(spent <= 125_000_000);
    let eval = expected_residual_entropy(&chain, &got.selection.selected).unwrap();
    assert!((eval - got.selection.expected_residual_entropy_bits).abs() <= 1e-9);
    assert!(got.lower_bound_bits <= eval);
    let forced = RouteOptions { route: Route::Exact, ..RouteOptions::default() };
    let err = Prepared::with_options(&chain, forced).optimal(&budget, &none);
    assert!(matches!(err, Err(SelectError::CostBudgetTooLarge { .. })), "{err:?}");
    // The same costs rounded to 10 kB (gcd 10,000): 12,501 x 2,001 cells, within the limit, so
    // auto answers exactly.
    let coarse: Vec<u64> = sizes.iter().map(|c| c / 10_000 * 10_000).collect();
    let coarse = Budget::Cost { costs: coarse, budget: 125_000_000 };
    assert!(auto.uses_exact(&coarse).unwrap());
    let g = auto.run(downlink_core::select::Method::Greedy, &budget, &none, 0).unwrap();
    assert!(g.selected.iter().map(|&t| sizes[t]).sum::<u64>() <= 125_000_000);
    assert!(auto.costs_built(), "greedy read the exact segment table");
}

/// `band_stop` says why the band stopped widening, consistently with the gap and the band.
#[test]
fn band_stop_explains_the_certificate() {
    use downlink_core::select::BandStop;
    for seed in 0..12u64 {
        let (hmm, ev) = chain_of(seed, (seed % 3) as u8, 2 + (seed % 3) as usize, 400);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let none = Constraints::default();
        let prior: f64 = chain.marginal_entropies().iter().sum();
        for (o, budget) in [
            (opts(2, None), Budget::Count(40)),
            (opts(1, Some(0.0)), Budget::Count(40)),
            (RouteOptions { max_memory: 40_000, ..opts(1, Some(0.0)) }, Budget::Count(40)),
        ] {
            let tol = o.tolerance_for(prior);
            let got = optimal_banded(&chain, &budget, &none, &o).unwrap();
            let w = got.band.unwrap();
            match got.band_stop.unwrap() {
                BandStop::WithinTolerance => assert!(got.gap_bits <= tol),
                BandStop::MemoryLimit => {
                    assert!(got.gap_bits > tol);
                    assert!(BandedBounds::memory_bytes(400, 2 * w) > o.max_memory);
                }
                BandStop::Stalled => assert!(got.gap_bits > tol),
            }
        }
        let exact = Prepared::new(&chain).optimal(&Budget::Count(40), &none).unwrap();
        assert_eq!(exact.band_stop, None);
    }
}

/// Byte budgets at `T = 3,000` where the exact route can still answer (sizes 10-60 kB in
/// multiples of 10 kB, so `g = 10^4`): over seeded models with discrete and soft evidence the
/// banded route certifies its subset with a gap below `1e-9` (the label setting closes the price
/// gap), and that subset is the exact route's optimum.
#[test]
fn byte_budgets_match_the_exact_route() {
    use downlink_core::Matrix;
    let mut certified = 0;
    for seed in 0..4u64 {
        let mut r = rng(100 + seed);
        let t_len = 3_000;
        let hmm = Hmm::symmetric(3, [0.97, 0.95][seed as usize % 2], 0.8).unwrap();
        let s = sample(&hmm, t_len, &mut r).unwrap();
        let ev = if seed < 2 {
            Evidence::from_symbols(&hmm, &s.symbols).unwrap()
        } else {
            // Soft evidence: the emission column of the observed symbol, each entry times noise.
            let e = hmm.emission().unwrap();
            let mut lik = Matrix::zeros(t_len, 3);
            for (t, &o) in s.symbols.iter().enumerate() {
                for (x, v) in lik.row_mut(t).iter_mut().enumerate() {
                    *v = e.get(x, o) * r.gen_range(0.5..1.5);
                }
            }
            Evidence::from_likelihoods(&hmm, lik).unwrap()
        };
        let chain = posterior_chain(&hmm, &ev).unwrap();
        let sizes: Vec<u64> = (0..t_len).map(|_| 10_000 * r.gen_range(1..=6)).collect();
        let budget = Budget::Cost { costs: sizes.clone(), budget: 3_000_000 + 10_000 * seed };
        let none = Constraints::default();
        let opt = optimal(&SegmentCosts::compute(&chain), &budget, &none).unwrap();
        let got = optimal_banded(&chain, &budget, &none, &opts(16, Some(0.0))).unwrap();
        check_certificate(&chain, &got, opt.expected_residual_entropy_bits, &budget);
        assert!(
            got.selection.selected.iter().map(|&t| sizes[t]).sum::<u64>()
                <= 3_000_000 + 10_000 * seed
        );
        certified += usize::from(got.gap_bits < 1e-9);
    }
    assert_eq!(certified, 4, "the label setting left a price gap open");
}
