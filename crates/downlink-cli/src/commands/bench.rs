//! `downlink bench`: wall-clock time and peak memory of the core algorithms at the sizes the
//! README quotes. Inputs are drawn from seeded symmetric models outside the timed region.

use anyhow::Result;
use clap::Args;
use downlink::hmm::{posterior, posterior_chain, sample, Evidence, Hmm};
use downlink::select::{optimal, Budget, Constraints, SegmentCosts};
use downlink::sim::sweep::{sweep, SweepParams};
use rand::SeedableRng;
use serde_json::json;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(about = "Time the core algorithms (posterior, exact selection, the Fig. 5 sweep) at \
                   the README's sizes and report peak memory")]
pub struct BenchArgs {
    /// Small sizes (a smoke test of the benchmark itself)
    #[arg(long)]
    pub quick: bool,
    /// Timed repetitions per case (the median is reported)
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Print JSON instead of a table
    #[arg(long)]
    pub json: bool,
}

struct Case {
    name: String,
    t_len: usize,
    d: usize,
    k: Option<usize>,
}

/// Peak resident set size of this process in bytes since the last reset (Linux), if known.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resets the peak-RSS counter so each case reports its own peak (Linux `clear_refs` 5).
fn reset_peak_rss() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn evidence(t_len: usize, d: usize, seed: u64) -> Result<(Hmm, Evidence)> {
    let hmm = Hmm::symmetric(d, 0.95, 0.8)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let s = sample(&hmm, t_len, &mut rng)?;
    let ev = Evidence::from_symbols(&hmm, &s.symbols)?;
    Ok((hmm, ev))
}

pub fn run(a: BenchArgs) -> Result<()> {
    let scale = |n: usize| if a.quick { (n / 50).max(20) } else { n };
    let cases = [
        Case { name: "posterior".into(), t_len: scale(1_000_000), d: 3, k: None },
        Case { name: "optimal".into(), t_len: scale(2_000), d: 3, k: Some(scale(200)) },
        Case { name: "optimal".into(), t_len: scale(10_000), d: 2, k: Some(scale(1_000)) },
    ];
    let runs = a.runs.max(1);
    let mut rows = Vec::new();
    for case in &cases {
        let (hmm, ev) = evidence(case.t_len, case.d, 1)?;
        let mut times = Vec::with_capacity(runs);
        let mut check = 0.0;
        reset_peak_rss();
        let base = peak_rss();
        for _ in 0..runs {
            let start = Instant::now();
            check = match case.k {
                None => posterior(&hmm, &ev)?.log_likelihood,
                Some(k) => {
                    let chain = posterior_chain(&hmm, &ev)?;
                    let costs = SegmentCosts::compute(&chain);
                    optimal(&costs, &Budget::Count(k), &Constraints::default())?
                        .expected_residual_entropy_bits
                }
            };
            times.push(start.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let peak = peak_rss();
        rows.push(json!({
            "case": case.name,
            "T": case.t_len,
            "d": case.d,
            "k": case.k,
            "runs": runs,
            "median_seconds": median,
            "min_seconds": times[0],
            "peak_rss_bytes": peak,
            "rss_before_bytes": base,
            "threads": rayon::current_num_threads(),
            "result": check,
        }));
    }
    // The seed paper's Fig. 5 sweep: 25 x 25 cells of (switch, error) in 0.02..0.5, 200
    // traverses per cell (T = 30, k = 6), four methods.
    let grid: Vec<f64> = (1..=if a.quick { 3 } else { 25 }).map(|i| i as f64 * 0.02).collect();
    let sp = SweepParams {
        switch: grid.clone(),
        error: grid,
        trials: if a.quick { 5 } else { 200 },
        ..SweepParams::default()
    };
    let mut times = Vec::with_capacity(runs);
    reset_peak_rss();
    let mut n_rows = 0;
    for _ in 0..runs {
        let start = Instant::now();
        n_rows = sweep(&sp, &|_| {})?.len();
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    rows.push(json!({
        "case": "sweep",
        "T": sp.length,
        "d": sp.states,
        "k": sp.budget,
        "cells": sp.switch.len() * sp.error.len(),
        "trials": sp.trials,
        "runs": runs,
        "median_seconds": times[times.len() / 2],
        "min_seconds": times[0],
        "peak_rss_bytes": peak_rss(),
        "threads": rayon::current_num_threads(),
        "result": n_rows,
    }));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:<10} {:>9} {:>3} {:>6} {:>12} {:>12}  result",
        "case", "T", "d", "k", "median s", "peak MiB"
    );
    for r in &rows {
        println!(
            "{:<10} {:>9} {:>3} {:>6} {:>12.4} {:>12.1}  {:.6}",
            r["case"].as_str().unwrap_or(""),
            r["T"].as_u64().unwrap_or(0),
            r["d"].as_u64().unwrap_or(0),
            r["k"].as_u64().map_or("-".into(), |k| k.to_string()),
            r["median_seconds"].as_f64().unwrap_or(f64::NAN),
            r["peak_rss_bytes"].as_f64().map_or(f64::NAN, |b| b / 1048576.0),
            r["result"].as_f64().unwrap_or(f64::NAN),
        );
    }
    println!(
        "(result: ln P(Y) in nats for posterior, ER of the optimum in bits for optimal, rows \
         for sweep: cells x 4 methods, each cell 200 traverses)"
    );
    Ok(())
}
