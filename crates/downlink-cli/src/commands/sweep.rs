//! `downlink sweep`: the seed paper's Fig. 5 experiment over a grid of switch and error
//! probabilities.

use crate::figures::draw_sweep;
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::io::write_atomic;
use downlink::select::Method;
use downlink::sim::sweep::{sweep, sweep_to_csv, SweepParams};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
#[command(about = "Simulate many traverses per (switch, error) cell and map where adaptive \
                   return beats periodic sampling (the seed paper's Fig. 5)")]
pub struct SweepArgs {
    /// Number of units
    #[arg(long, default_value_t = 2)]
    pub states: usize,
    /// Images per traverse
    #[arg(long, default_value_t = 30)]
    pub length: usize,
    /// Images returned per traverse
    #[arg(long, default_value_t = 6)]
    pub budget: usize,
    /// Switch probabilities: START:STOP:STEP (inclusive) or a comma-separated list
    #[arg(long, default_value = "0.02:0.5:0.02")]
    pub switch: String,
    /// Error probabilities: START:STOP:STEP (inclusive) or a comma-separated list
    #[arg(long, default_value = "0.02:0.5:0.02")]
    pub error: String,
    /// Simulated traverses per cell
    #[arg(long, default_value_t = 200)]
    pub trials: usize,
    /// Base seed (each cell and trial derives its own)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Methods to compare (comma-separated)
    #[arg(long, default_value = "optimal,periodic,random,greedy")]
    pub methods: String,
    /// Switch probability the rover assumes in every cell (default: the cell's true one)
    #[arg(long)]
    pub assume_switch: Option<f64>,
    /// Error probability the rover assumes in every cell (default: the cell's true one)
    #[arg(long)]
    pub assume_error: Option<f64>,
    /// Output folder for sweep.csv and the figures
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Write sweep.csv only
    #[arg(long)]
    pub no_figures: bool,
}

/// Parses `START:STOP:STEP` (inclusive of STOP up to rounding) or `a,b,c`.
pub fn parse_grid(text: &str, name: &str) -> Result<Vec<f64>> {
    let num = |s: &str| -> Result<f64> {
        let v: f64 =
            s.trim().parse().with_context(|| format!("--{name}: {s:?} is not a number"))?;
        if !v.is_finite() {
            bail!("--{name}: {s:?} is not a finite number");
        }
        Ok(v)
    };
    let parts: Vec<&str> = text.split(':').collect();
    let values = match parts.as_slice() {
        [start, stop, step] => {
            let (a, b, h) = (num(start)?, num(stop)?, num(step)?);
            if h <= 0.0 || b < a {
                bail!("--{name}: expected START:STOP:STEP with STEP > 0 and STOP >= START, got {text:?}");
            }
            let n = ((b - a) / h + 1e-9).floor() as usize;
            if n > 10_000 {
                bail!("--{name}: {text:?} has more than 10,000 values");
            }
            // Rounded to 12 decimals so that 0.02 * 3 is written as 0.06.
            (0..=n).map(|i| ((a + i as f64 * h) * 1e12).round() / 1e12).collect()
        }
        [_] => text.split(',').map(num).collect::<Result<Vec<_>>>()?,
        _ => bail!("--{name}: expected START:STOP:STEP or a comma-separated list, got {text:?}"),
    };
    Ok(values)
}

pub fn run(a: SweepArgs) -> Result<()> {
    let methods = a
        .methods
        .split(',')
        .map(|m| {
            Method::from_name(m.trim()).with_context(|| {
                format!("--methods: unknown method {m:?}; expected optimal, periodic, random, uncertainty or greedy")
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let params = SweepParams {
        states: a.states,
        length: a.length,
        budget: a.budget,
        switch: parse_grid(&a.switch, "switch")?,
        error: parse_grid(&a.error, "error")?,
        trials: a.trials,
        seed: a.seed,
        methods,
        assume_switch: a.assume_switch,
        assume_error: a.assume_error,
    };
    params.validate()?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let total = (params.switch.len() * params.error.len() * params.trials) as u64;
    // Drawn on stderr, and hidden when stderr is not a terminal.
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} traverses ({eta} left)",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let start = Instant::now();
    let rows = sweep(&params, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let csv_path = a.out.join("sweep.csv");
    write_atomic(&csv_path, sweep_to_csv(&rows).as_bytes())?;
    println!(
        "{} cells x {} traverses x {} methods in {:.2} s on {} threads",
        params.switch.len() * params.error.len(),
        params.trials,
        params.methods.len(),
        seconds,
        rayon::current_num_threads()
    );
    println!("wrote {}", csv_path.display());
    print!("{}", summary(&rows));
    if !a.no_figures {
        let figs = draw_sweep(&rows, &a.out)?;
        println!("wrote {} figures in {}", figs.len(), a.out.display());
    }
    Ok(())
}

/// Means over all cells per method, the paper's two reference cells, and how often `optimal`
/// beats each baseline cell by cell.
pub fn summary(rows: &[downlink::sim::sweep::SweepRow]) -> String {
    use std::fmt::Write;
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n{:<26} {:>10} {:>12} {:>12} {:>11} {:>10}",
        "cells / method", "gap var", "ER bits", "realised", "label err", "bdry dist"
    );
    let mut line = |label: String, sel: &dyn Fn(&downlink::sim::sweep::SweepRow) -> bool| {
        for m in &methods {
            let v: Vec<_> = rows.iter().filter(|r| r.method == *m && sel(r)).collect();
            if v.is_empty() {
                continue;
            }
            let mean = |f: fn(&downlink::sim::sweep::SweepRow) -> f64| {
                let xs: Vec<f64> = v.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
                xs.iter().sum::<f64>() / xs.len().max(1) as f64
            };
            let _ = writeln!(
                s,
                "{:<26} {:>10.3} {:>12.4} {:>12.4} {:>11.4} {:>10.3}",
                format!("{label} {m}"),
                mean(|r| r.gap_variance_mean),
                mean(|r| r.expected_residual_entropy_bits_mean),
                mean(|r| r.realised_residual_entropy_bits_mean),
                mean(|r| r.label_error_mean),
                mean(|r| r.boundary_distance_mean),
            );
        }
    };
    line("all cells".into(), &|_| true);
    for (sw, er) in [(0.1, 0.1), (0.33, 0.33)] {
        let near = |x: f64, y: f64| (x - y).abs() < 0.011;
        let found = rows.iter().find(|r| near(r.switch, sw) && near(r.error, er));
        if let Some(c) = found {
            let (cs, ce) = (c.switch, c.error);
            line(format!("{cs}/{ce}"), &move |r| r.switch == cs && r.error == ce);
        }
    }
    if methods.contains(&"optimal") {
        for b in methods.iter().filter(|m| **m != "optimal") {
            let mut cells = 0;
            let (mut h, mut e) = (0, 0);
            for o in rows.iter().filter(|r| r.method == "optimal") {
                if let Some(r) = rows
                    .iter()
                    .find(|r| r.method == *b && r.switch == o.switch && r.error == o.error)
                {
                    cells += 1;
                    h += usize::from(
                        o.realised_residual_entropy_bits_mean
                            < r.realised_residual_entropy_bits_mean,
                    );
                    e += usize::from(o.label_error_mean <= r.label_error_mean);
                }
            }
            let _ = writeln!(
                s,
                "optimal vs {b}: lower realised entropy in {h} of {cells} cells, label error no higher in {e} of {cells}"
            );
        }
    }
    s
}
