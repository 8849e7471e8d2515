//! `downlink sweep`: the seed paper's Fig. 5 experiment over a grid of switch and error
//! probabilities.

use crate::args::{methods, MethodName};
use crate::figures::{draw_sweep, write_all};
use crate::output::{emit, progress_bar, shown, Output};
use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::select::Method;
use downlink::sim::summary::{summarise, SweepSummary};
use downlink::sim::sweep::{sweep, sweep_to_csv, SweepParams};
use serde::Serialize;
use std::fmt::Write;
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
    #[arg(long, default_value = "0.02:0.5:0.02", allow_hyphen_values = true)]
    pub switch: String,
    /// Error probabilities: START:STOP:STEP (inclusive) or a comma-separated list
    #[arg(long, default_value = "0.02:0.5:0.02", allow_hyphen_values = true)]
    pub error: String,
    /// Simulated traverses per cell
    #[arg(long, default_value_t = 200)]
    pub trials: usize,
    /// Base seed (each cell and trial derives its own)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Methods to compare (comma-separated)
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "optimal,periodic,random,greedy"
    )]
    pub methods: Vec<MethodName>,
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
    /// Print the summary as JSON instead of a table
    #[arg(long)]
    pub json: bool,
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

/// What `sweep` prints.
#[derive(Serialize)]
struct Swept {
    cells: usize,
    trials: usize,
    methods: Vec<Method>,
    seconds: f64,
    threads: usize,
    summary: SweepSummary,
    written: Vec<String>,
}

impl Output for Swept {
    fn text(&self) -> String {
        let mut s = format!(
            "{} cells x {} traverses x {} methods in {:.2} s on {} threads\n",
            self.cells,
            self.trials,
            self.methods.len(),
            self.seconds,
            self.threads
        );
        let _ = writeln!(
            s,
            "\n{:<26} {:>10} {:>12} {:>12} {:>11} {:>10}",
            "cells / method", "gap var", "ER bits", "realised", "label err", "bdry dist"
        );
        for l in &self.summary.lines {
            let _ = writeln!(
                s,
                "{:<26} {:>10.3} {:>12.4} {:>12.4} {:>11.4} {:>10.3}",
                format!("{} {}", l.cells, l.method),
                l.gap_variance,
                l.expected_residual_entropy_bits,
                l.realised_residual_entropy_bits,
                l.label_error,
                l.boundary_distance
            );
        }
        for v in &self.summary.versus {
            let _ = writeln!(
                s,
                "optimal vs {}: lower realised entropy in {} of {} cells, label error no higher in {} of {}",
                v.baseline, v.lower_realised_entropy, v.cells, v.label_error_no_higher, v.cells
            );
        }
        let figures = self.written.len().saturating_sub(1);
        s + &format!(
            "wrote {} and {figures} figures\n",
            self.written.first().map_or("", |p| p.as_str())
        )
    }
}

pub fn run(a: SweepArgs) -> Result<()> {
    let params = SweepParams {
        states: a.states,
        length: a.length,
        budget: a.budget,
        switch: parse_grid(&a.switch, "switch")?,
        error: parse_grid(&a.error, "error")?,
        trials: a.trials,
        seed: a.seed,
        methods: methods(&a.methods),
        assume_switch: a.assume_switch,
        assume_error: a.assume_error,
    };
    params.validate()?;
    let total = (params.switch.len() * params.error.len() * params.trials) as u64;
    let bar = progress_bar(total, "traverses");
    let start = Instant::now();
    let rows = sweep(&params, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let mut files = vec![("sweep.csv".to_owned(), sweep_to_csv(&rows).into_bytes())];
    if !a.no_figures {
        files.extend(draw_sweep(&rows)?);
    }
    // sweep.csv and its figures as one set: never a new sweep.csv beside old figures.
    let written = write_all(&a.out, &files)?;
    let out = Swept {
        cells: params.switch.len() * params.error.len(),
        trials: params.trials,
        methods: params.methods.clone(),
        seconds,
        threads: rayon::current_num_threads(),
        summary: summarise(&rows),
        written: shown(&written),
    };
    emit(&out, a.json)
}
