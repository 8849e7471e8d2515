//! Simulation, metrics and sweeps.

mod common;

use approx::assert_abs_diff_eq;
use common::*;
use downlink_core::eval::metrics::{boundary_distance, gap_variance, realised_outcome};
use downlink_core::hmm::Evidence;
use downlink_core::select::Method;
use downlink_core::sim::sweep::{
    run_trial, sweep, sweep_cell, sweep_from_csv, sweep_to_csv, SweepParams,
};
use downlink_core::sim::{simulate, SimParams};

#[test]
fn simulated_rates_match_the_parameters() {
    let p = SimParams { states: 3, length: 200_000, switch: 0.1, error: 0.25 };
    let s = simulate(&p, &mut rng(5)).unwrap();
    let switches = s.truth.windows(2).filter(|w| w[0] != w[1]).count() as f64 / 199_999.0;
    let errors = s.truth.iter().zip(&s.obs).filter(|(x, y)| x != y).count() as f64 / 200_000.0;
    // Binomial standard errors are below 0.001 at this length.
    assert_abs_diff_eq!(switches, 0.1, epsilon = 0.004);
    assert_abs_diff_eq!(errors, 0.25, epsilon = 0.004);
    // Every unit is visited about equally often.
    for x in 0..3 {
        let f = s.truth.iter().filter(|&&v| v == x).count() as f64 / 200_000.0;
        assert_abs_diff_eq!(f, 1.0 / 3.0, epsilon = 0.03);
    }
    assert!(simulate(&SimParams { error: 1.5, ..p }, &mut rng(1)).is_err());
    assert!(simulate(&SimParams { states: 1, ..p }, &mut rng(1)).is_err());
}

/// The realised residual entropy and label error equal direct enumeration of the joint with the
/// returned labels fixed to the truth.
#[test]
fn realised_outcome_matches_enumeration() {
    for seed in 0..30u64 {
        let p = SimParams { states: 2 + (seed % 2) as usize, length: 7, switch: 0.2, error: 0.15 };
        let hmm = p.model().unwrap();
        let s = simulate(&p, &mut rng(seed)).unwrap();
        let ev = Evidence::from_symbols(&hmm, &s.obs).unwrap();
        let selected = [1usize, 4];
        let (h, err) = realised_outcome(&hmm, &ev, &s.truth, &selected).unwrap();
        let d = p.states;
        let table = joint_table(&hmm, &ev);
        let keep: Vec<_> =
            table.iter().filter(|(x, _)| selected.iter().all(|&t| x[t] == s.truth[t])).collect();
        let z: f64 = keep.iter().map(|(_, p)| p).sum();
        let mut want_h = 0.0;
        let mut wrong = 0;
        for t in 0..7 {
            let m: Vec<f64> = (0..d)
                .map(|v| keep.iter().filter(|(x, _)| x[t] == v).map(|(_, p)| p).sum::<f64>() / z)
                .collect();
            if !selected.contains(&t) {
                want_h += downlink_core::entropy::entropy_bits(&m);
            }
            let best = (0..d).fold(0, |b, v| if m[v] > m[b] { v } else { b });
            wrong += usize::from(best != s.truth[t]);
        }
        assert_abs_diff_eq!(h, want_h, epsilon = 1e-10);
        assert_abs_diff_eq!(err, wrong as f64 / 7.0, epsilon = 1e-12);
    }
}

#[test]
fn metrics_on_hand_cases() {
    // Gaps 5, 5, 5: periodic.
    assert_eq!(gap_variance(&[17, 2, 12, 7]), 0.0);
    assert_eq!(gap_variance(&[3]), 0.0);
    // Truth 0 0 1 1 1 0: boundaries before images 2 and 5. Returned 0 and 5: distances 1, 0.
    assert_eq!(boundary_distance(&[0, 0, 1, 1, 1, 0], &[5, 0]), Some(0.5));
    assert_eq!(boundary_distance(&[0, 0, 1], &[]), None);
}

#[test]
fn every_method_scored_on_the_same_traverse() {
    let p = SimParams::default();
    let hmm = p.model().unwrap();
    for seed in 0..20 {
        let s = simulate(&p, &mut rng(seed)).unwrap();
        let out = run_trial(&hmm, &s, 6, &Method::ALL, seed).unwrap();
        let opt = out[0].expected_residual_entropy_bits;
        for o in &out {
            assert_eq!(o.selected.len(), 6);
            assert!(o.expected_residual_entropy_bits >= opt - 1e-9, "{} beat optimal", o.method);
            assert!(o.label_error.is_some_and(|e| (0.0..=1.0).contains(&e)));
        }
    }
}

fn small_sweep() -> SweepParams {
    SweepParams {
        switch: vec![0.1, 0.33],
        error: vec![0.1, 0.33],
        trials: 40,
        seed: 9,
        ..Default::default()
    }
}

#[test]
fn sweeps_are_reproducible_whatever_the_threads() {
    let p = small_sweep();
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| sweep(&p, &|_| {}).unwrap());
    let b = two.install(|| sweep(&p, &|_| {}).unwrap());
    assert_eq!(a, b);
    assert_eq!(a.len(), 4 * 4);
    // A cell's numbers do not depend on the grid around it.
    let alone = sweep_cell(&p, 0.33, 0.1).unwrap();
    let in_grid: Vec<_> =
        a.iter().filter(|r| r.switch == 0.33 && r.error == 0.1).cloned().collect();
    assert_eq!(alone, in_grid);
    // CSV round trip.
    let csv = sweep_to_csv(&a);
    assert!(csv.starts_with("switch,error,method,trials,seed,"));
    assert_eq!(sweep_from_csv(&csv, "sweep.csv").unwrap(), a);
    assert!(sweep_from_csv("switch,error\n0.1,x\n", "bad.csv")
        .unwrap_err()
        .to_string()
        .contains("bad.csv:2"));
    // A different seed gives different traverses.
    let c = sweep(&SweepParams { seed: 10, ..p }, &|_| {}).unwrap();
    assert_ne!(a, c);
}

/// The seed paper's qualitative claims (Figs. 3 to 5), on 200 traverses per cell.
#[test]
fn seed_paper_claims_hold() {
    let p = SweepParams {
        switch: vec![0.1, 0.33],
        error: vec![0.1, 0.33],
        trials: 200,
        seed: 1,
        ..Default::default()
    };
    let rows = sweep(&p, &|_| {}).unwrap();
    let get = |s: f64, e: f64, m: &str| {
        rows.iter().find(|r| r.switch == s && r.error == e && r.method == m).unwrap().clone()
    };
    let low = get(0.1, 0.1, "optimal");
    let high = get(0.33, 0.33, "optimal");
    let per = get(0.1, 0.1, "periodic");
    assert!(low.gap_variance_mean > 2.0 * high.gap_variance_mean, "{low:?} {high:?}");
    assert!(per.gap_variance_mean < 0.1);
    assert!(low.gap_variance_mean > 1.0);
    for (s, e) in [(0.1, 0.1), (0.33, 0.33), (0.1, 0.33)] {
        let o = get(s, e, "optimal");
        for m in ["periodic", "random"] {
            let b = get(s, e, m);
            assert!(o.expected_residual_entropy_bits_mean < b.expected_residual_entropy_bits_mean);
            assert!(
                o.realised_residual_entropy_bits_mean < b.realised_residual_entropy_bits_mean,
                "{s} {e} {m}"
            );
        }
    }
    let o = get(0.1, 0.1, "optimal");
    for m in ["periodic", "random"] {
        assert!(o.label_error_mean < get(0.1, 0.1, m).label_error_mean, "{m}");
    }
}

/// With images one metre apart, the field protocol's boundary distances in metres are those in
/// images; stretching the track stretches them.
#[test]
fn field_boundary_distance_in_metres_follows_the_track() {
    use downlink_core::eval::{evaluate_field_data, FieldData, FieldParams, Segment};
    use downlink_core::hmm::{Evidence, Hmm};
    use downlink_core::select::Method;
    let hmm = Hmm::symmetric(2, 0.9, 0.8).unwrap();
    let truth: Vec<usize> = (0..60).map(|t| usize::from((t / 7) % 2 == 1)).collect();
    let obs: Vec<usize> =
        truth.iter().enumerate().map(|(t, &x)| if t % 9 == 4 { 1 - x } else { x }).collect();
    let ev = Evidence::from_symbols(&hmm, &obs).unwrap();
    let segments = [Segment { name: "a".into(), rows: 0..60 }];
    let params = FieldParams {
        window: 20,
        budget: 3,
        methods: vec![Method::Optimal, Method::Periodic],
        ..Default::default()
    };
    let unit: Vec<f64> = (0..60).map(f64::from).collect();
    let data = FieldData {
        evidence: &ev,
        classification: &obs,
        truth: &truth,
        segments: &segments,
        along_track_m: Some(&unit),
        novelty: None,
    };
    let report = evaluate_field_data(&hmm, &data, &params).unwrap();
    assert!(report.along_track);
    for w in &report.windows {
        for o in &w.outcomes {
            assert_eq!(o.boundary_distance_m, o.boundary_distance);
        }
    }
    let stretched: Vec<f64> = unit.iter().map(|v| 2.5 * v).collect();
    let data = FieldData { along_track_m: Some(&stretched), ..data };
    let report2 = evaluate_field_data(&hmm, &data, &params).unwrap();
    for (w, w2) in report.windows.iter().zip(&report2.windows) {
        for (o, o2) in w.outcomes.iter().zip(&w2.outcomes) {
            match (o.boundary_distance, o2.boundary_distance_m) {
                (Some(a), Some(b)) => assert!((2.5 * a - b).abs() < 1e-9),
                (None, None) => {}
                other => panic!("{other:?}"),
            }
        }
    }
    let csv = String::from_utf8(report2.windows_csv()).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",boundary_distance_m"));
    // A track that runs backwards is refused.
    let mut back = unit.clone();
    back[30] = 0.0;
    let data = FieldData { along_track_m: Some(&back), ..data };
    assert!(evaluate_field_data(&hmm, &data, &params).is_err());
}
