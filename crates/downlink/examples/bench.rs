//! The benchmark harness: wall-clock time and peak memory of the core algorithms (posterior,
//! exact and banded selection, MR8, the Fig. 5 sweep) at the sizes `docs/benchmarks.md` quotes.
//! Inputs are drawn from seeded symmetric models outside the timed region.
//!
//! ```sh
//! cargo run --release -p downlink --example bench -- --runs 3          # a table
//! cargo run --release -p downlink --example bench -- --quick --json    # a smoke test, JSON
//! ```

use anyhow::Result;
use clap::Parser;
use downlink::hmm::{posterior, posterior_chain, sample, Evidence, Hmm};
use downlink::select::{optimal, optimal_banded, Budget, Constraints, RouteOptions, SegmentCosts};
use downlink::sim::sweep::{sweep, SweepParams};
use downlink::texture::{GreyImage, Mr8};
use rand::Rng;
use rand::SeedableRng;
use serde::Serialize;
use std::fmt::Write;
use std::time::Instant;

#[derive(Parser, Debug)]
#[command(about = "Time the core algorithms (posterior, exact and banded selection, MR8, the \
                   Fig. 5 sweep) at the README's sizes and report peak memory")]
struct BenchArgs {
    /// Small sizes (a smoke test of the benchmark itself)
    #[arg(long)]
    quick: bool,
    /// Timed repetitions per case (the median is reported)
    #[arg(long, default_value_t = 3)]
    runs: usize,
    /// Print JSON instead of a table
    #[arg(long)]
    json: bool,
    /// Only these cases (posterior, optimal, optimal-banded, mr8, sweep; repeatable)
    #[arg(long = "case", value_name = "NAME")]
    cases: Vec<String>,
}

/// What a case runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// Forward-backward with marginals.
    Posterior,
    /// The exact route: posterior chain, cost table, DP.
    Optimal,
    /// The certified banded route: posterior chain, bounds, priced DP, exact score.
    Banded,
}

struct Case {
    name: String,
    kind: Kind,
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

/// One timed case.
#[derive(Serialize)]
struct BenchRow {
    case: String,
    #[serde(rename = "T")]
    t_len: usize,
    d: usize,
    k: Option<usize>,
    /// Sweep only: cells and traverses per cell.
    #[serde(skip_serializing_if = "Option::is_none")]
    cells: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    trials: Option<usize>,
    runs: usize,
    median_seconds: f64,
    min_seconds: f64,
    peak_mib: Option<f64>,
    peak_rss_bytes: Option<u64>,
    threads: usize,
    /// ln P(Y) (nats) for posterior, ER of the optimum (bits) for optimal and optimal-banded,
    /// the first response for mr8, rows for sweep.
    result: f64,
    /// optimal-banded only: the certified gap, its tolerance (1e-6 x ER(nothing)), the band.
    #[serde(skip_serializing_if = "Option::is_none")]
    gap_bits: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tolerance_bits: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    band: Option<usize>,
    /// mr8 only: the image size.
    #[serde(skip_serializing_if = "Option::is_none")]
    width: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    height: Option<usize>,
}

/// What the harness prints.
#[derive(Serialize)]
#[serde(transparent)]
struct Bench(Vec<BenchRow>);

impl Bench {
    fn text(&self) -> String {
        let mut s = format!(
            "{:<15} {:>9} {:>3} {:>6} {:>12} {:>12}  result\n",
            "case", "T", "d", "k", "median s", "peak MiB"
        );
        for r in &self.0 {
            let _ = writeln!(
                s,
                "{:<15} {:>9} {:>3} {:>6} {:>12.4} {:>12.1}  {:.6}{}",
                r.case,
                r.t_len,
                r.d,
                r.k.map_or("-".into(), |k| k.to_string()),
                r.median_seconds,
                r.peak_mib.unwrap_or(f64::NAN),
                r.result,
                r.gap_bits.map_or(String::new(), |g| format!(
                    "  gap {g:.2e} bits (tolerance {:.2e}, w = {})",
                    r.tolerance_bits.unwrap_or(f64::NAN),
                    r.band.unwrap_or(0)
                ))
            );
        }
        s + "(result: ln P(Y) in nats for posterior, ER of the optimum in bits for optimal and \
             optimal-banded, the first response for mr8 (one 256x128 image, one thread), rows \
             for sweep: cells x 4 methods, each cell 200 traverses)\n"
    }
}

/// Times `f` `runs` times (at least once) and returns the sorted times and its last result.
fn timed(runs: usize, mut f: impl FnMut() -> Result<f64>) -> Result<(Vec<f64>, f64)> {
    let mut times = Vec::with_capacity(runs);
    let mut result = 0.0;
    reset_peak_rss();
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        result = f()?;
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok((times, result))
}

fn row(case: &Case, runs: usize, times: &[f64], result: f64) -> BenchRow {
    let peak = peak_rss();
    BenchRow {
        case: case.name.clone(),
        t_len: case.t_len,
        d: case.d,
        k: case.k,
        cells: None,
        trials: None,
        gap_bits: None,
        tolerance_bits: None,
        band: None,
        width: None,
        height: None,
        runs,
        median_seconds: times[times.len() / 2],
        min_seconds: times[0],
        peak_mib: peak.map(|b| b as f64 / 1048576.0),
        peak_rss_bytes: peak,
        threads: rayon::current_num_threads(),
        result,
    }
}

fn main() -> Result<()> {
    let a = BenchArgs::parse();
    let scale = |n: usize| if a.quick { (n / 50).max(20) } else { n };
    let case = |name: &str, kind, t_len, d, k| Case { name: name.into(), kind, t_len, d, k };
    let cases = [
        case("posterior", Kind::Posterior, scale(1_000_000), 3, None),
        case("optimal", Kind::Optimal, scale(2_000), 3, Some(scale(200))),
        case("optimal", Kind::Optimal, scale(10_000), 2, Some(scale(1_000))),
        case("optimal-banded", Kind::Banded, scale(100_000), 3, Some(scale(10_000))),
        case("optimal-banded", Kind::Banded, scale(1_000_000), 3, Some(scale(100_000))),
    ];
    const NAMES: [&str; 5] = ["posterior", "optimal", "optimal-banded", "mr8", "sweep"];
    if let Some(bad) = a.cases.iter().find(|c| !NAMES.contains(&c.as_str())) {
        anyhow::bail!("--case: unknown case {bad:?}; expected one of {}", NAMES.join(", "));
    }
    let wanted = |name: &str| a.cases.is_empty() || a.cases.iter().any(|c| c == name);
    let runs = a.runs.max(1);
    let mut rows = Vec::new();
    for case in cases.iter().filter(|c| wanted(&c.name)) {
        let (hmm, ev) = evidence(case.t_len, case.d, 1)?;
        let mut cert = None;
        let (times, result) = timed(runs, || match (case.kind, case.k) {
            (Kind::Posterior, _) | (_, None) => Ok(posterior(&hmm, &ev)?.log_likelihood),
            (Kind::Optimal, Some(k)) => {
                let chain = posterior_chain(&hmm, &ev)?;
                let costs = SegmentCosts::compute(&chain);
                Ok(optimal(&costs, &Budget::Count(k), &Constraints::default())?
                    .expected_residual_entropy_bits)
            }
            (Kind::Banded, Some(k)) => {
                let chain = posterior_chain(&hmm, &ev)?;
                let opts = RouteOptions::default();
                let c = optimal_banded(&chain, &Budget::Count(k), &Constraints::default(), &opts)?;
                let prior: f64 = chain.marginal_entropies().iter().sum();
                let er = c.selection.expected_residual_entropy_bits;
                cert = Some((c.gap_bits, 1e-6 * prior, c.band));
                Ok(er)
            }
        })?;
        let mut r = row(case, runs, &times, result);
        if let Some((gap, tol, band)) = cert {
            r.gap_bits = Some(gap);
            r.tolerance_bits = Some(tol);
            r.band = band;
        }
        rows.push(r);
    }
    if wanted("mr8") {
        rows.push(mr8_row(&a, runs)?);
    }
    if wanted("sweep") {
        rows.push(sweep_row(&a, runs)?);
    }
    let out = Bench(rows);
    let text = if a.json { serde_json::to_string_pretty(&out)? } else { out.text() };
    println!("{}", text.trim_end());
    Ok(())
}

/// MR8 responses of one 256x128 image (seeded noise) on one thread; plans built and ten
/// warm-up calls first.
fn mr8_row(a: &BenchArgs, runs: usize) -> Result<BenchRow> {
    let (w, h) = (256, 128);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let img = GreyImage::new(w, h, (0..w * h).map(|_| rng.gen::<f64>()).collect())?;
    let mr8 = Mr8::rfs();
    // `Mr8::responses` is sequential: it runs on this thread alone (no rayon pool involved).
    // The first call builds the plans and filter spectra; a few more bring the buffers, the
    // allocator and the caches to the steady state of an image stream (as criterion's warm-up).
    for _ in 0..if a.quick { 1 } else { 10 } {
        mr8.responses(&img)?;
    }
    let mr8_runs = if a.quick { runs } else { runs.max(21) };
    let (times, result) = timed(mr8_runs, || Ok(mr8.responses(&img)?.data[0]))?;
    let case = Case { name: "mr8".into(), kind: Kind::Posterior, t_len: 1, d: 8, k: None };
    let mut mr8_row = row(&case, mr8_runs, &times, result);
    mr8_row.threads = 1;
    mr8_row.width = Some(w);
    mr8_row.height = Some(h);
    Ok(mr8_row)
}

fn sweep_row(a: &BenchArgs, runs: usize) -> Result<BenchRow> {
    // The seed paper's Fig. 5 sweep: 25 x 25 cells of (switch, error) in 0.02..0.5, 200
    // traverses per cell (T = 30, k = 6), four methods.
    let grid: Vec<f64> = (1..=if a.quick { 3 } else { 25 }).map(|i| i as f64 * 0.02).collect();
    let sp = SweepParams {
        switch: grid.clone(),
        error: grid,
        trials: if a.quick { 5 } else { 200 },
        ..SweepParams::default()
    };
    let (times, result) = timed(runs, || Ok(sweep(&sp, &|_| {})?.len() as f64))?;
    let case = Case {
        name: "sweep".into(),
        kind: Kind::Posterior,
        t_len: sp.length,
        d: sp.states,
        k: Some(sp.budget),
    };
    let mut sweep_row = row(&case, runs, &times, result);
    sweep_row.cells = Some(sp.switch.len() * sp.error.len());
    sweep_row.trials = Some(sp.trials);
    Ok(sweep_row)
}
