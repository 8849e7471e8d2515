//! Criterion benchmarks of the core algorithms, parametrised by size; inputs are drawn from
//! seeded symmetric models outside the timed loop. Run: `cargo bench -p downlink`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use downlink_core::hmm::{posterior, posterior_chain, sample, Evidence, Hmm};
use downlink_core::select::{
    greedy, optimal, optimal_reference, Budget, Constraints, SegmentCosts,
};
use rand::SeedableRng;
use std::hint::black_box;

fn evidence(t_len: usize, d: usize) -> (Hmm, Evidence) {
    let hmm = Hmm::symmetric(d, 0.95, 0.8).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let s = sample(&hmm, t_len, &mut rng).unwrap();
    let ev = Evidence::from_symbols(&hmm, &s.symbols).unwrap();
    (hmm, ev)
}

fn bench_posterior(c: &mut Criterion) {
    let mut g = c.benchmark_group("posterior");
    g.sample_size(10);
    for t_len in [10_000, 100_000, 1_000_000] {
        let (hmm, ev) = evidence(t_len, 3);
        g.bench_with_input(BenchmarkId::from_parameter(t_len), &t_len, |b, _| {
            b.iter(|| black_box(posterior(&hmm, &ev).unwrap().log_likelihood))
        });
    }
    g.finish();
}

fn bench_segment_costs(c: &mut Criterion) {
    let mut g = c.benchmark_group("segment_costs_d3");
    g.sample_size(10);
    for t_len in [250, 500, 1_000, 2_000] {
        let (hmm, ev) = evidence(t_len, 3);
        let chain = posterior_chain(&hmm, &ev).unwrap();
        g.bench_with_input(BenchmarkId::from_parameter(t_len), &t_len, |b, _| {
            b.iter(|| black_box(SegmentCosts::compute(&chain).prior_residual_entropy_bits()))
        });
    }
    g.finish();
}

fn bench_dp(c: &mut Criterion) {
    let mut g = c.benchmark_group("dp_T2000_d3");
    g.sample_size(10);
    let (hmm, ev) = evidence(2_000, 3);
    let costs = SegmentCosts::compute(&posterior_chain(&hmm, &ev).unwrap());
    let none = Constraints::default();
    for k in [20, 200] {
        let b = Budget::Count(k);
        g.bench_with_input(BenchmarkId::new("optimal", k), &k, |bch, _| {
            bch.iter(|| {
                black_box(optimal(&costs, &b, &none).unwrap().expected_residual_entropy_bits)
            })
        });
        g.bench_with_input(BenchmarkId::new("greedy", k), &k, |bch, _| {
            bch.iter(|| {
                black_box(greedy(&costs, &b, &none).unwrap().expected_residual_entropy_bits)
            })
        });
    }
    // The plain O(k T^2) oracle, for comparison.
    let b = Budget::Count(20);
    g.bench_function("plain/20", |bch| {
        bch.iter(|| {
            black_box(optimal_reference(&costs, &b, &none).unwrap().expected_residual_entropy_bits)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_posterior, bench_segment_costs, bench_dp);
criterion_main!(benches);
