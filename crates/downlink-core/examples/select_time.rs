//! The library's time for one `select` call, to set beside the Python package's
//! (`bench/python_select.py` runs this and `downlink.select` on the same traverse).
//!
//! Usage: `cargo run --release -p downlink-core --example select_time -- [T] [K] [D] [RUNS]`
//! (default `2000 200 3 7`). The traverse is the one of the benchmark harness (`crates/downlink/examples/bench.rs`): the symmetric model
//! with `stay = 0.95` and `accuracy = 0.8`, sampled from a ChaCha8 generator seeded with 1. One
//! timed run is what `downlink.select(hmm, obs=obs, budget=K)` asks of the library: the posterior
//! chain, the segment costs, the exact optimum and the prior residual entropy. Prints one line of
//! JSON: the median and every time in seconds, and the optimum's ER (bits), which the Python
//! script checks against its own to confirm that both solved the same problem.

use downlink_core::hmm::{posterior_chain, sample, Evidence, Hmm};
use downlink_core::select::{Budget, Constraints, Method, Prepared};
use rand::SeedableRng;
use std::error::Error;
use std::time::Instant;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("arguments are T K D RUNS (integers): {e}"))?;
    let arg = |i: usize, default: usize| args.get(i).copied().unwrap_or(default);
    let (t_len, k, d, runs) = (arg(0, 2000), arg(1, 200), arg(2, 3), arg(3, 7).max(1));
    let hmm = Hmm::symmetric(d, 0.95, 0.8)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let obs = sample(&hmm, t_len, &mut rng)?.symbols;
    let mut times = Vec::with_capacity(runs);
    let mut er = f64::NAN;
    for _ in 0..runs {
        let start = Instant::now();
        let ev = Evidence::from_symbols(&hmm, &obs)?;
        let chain = posterior_chain(&hmm, &ev)?;
        let prepared = Prepared::new(&chain);
        let sel = prepared.run(Method::Optimal, &Budget::Count(k), &Constraints::default(), 0)?;
        let prior = prepared.prior_residual_entropy_bits();
        times.push(start.elapsed().as_secs_f64());
        er = sel.expected_residual_entropy_bits;
        assert!(er <= prior + 1e-9, "the optimum never leaves more entropy than no return");
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let list: Vec<String> = times.iter().map(|t| format!("{t}")).collect();
    println!(
        "{{\"T\": {t_len}, \"k\": {k}, \"d\": {d}, \"runs\": {runs}, \"median_seconds\": {}, \
         \"seconds\": [{}], \"expected_residual_entropy_bits\": {er}, \"threads\": {}}}",
        sorted[sorted.len() / 2],
        list.join(", "),
        rayon::current_num_threads()
    );
    Ok(())
}
