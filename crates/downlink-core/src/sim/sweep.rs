//! Parameter sweeps: many simulated traverses per `(switch, error)` cell, every method scored
//! on the same traverses.
//!
//! # Reproducibility
//! Trial `i` of the cell `(P, Q)` draws its traverse from a ChaCha8 generator seeded by a hash
//! of `(seed, bits(P), bits(Q), i)`, so a cell gives the same numbers whatever the grid around
//! it, the order of evaluation or the number of threads. Cells run in parallel (rayon); results
//! are collected in grid order.

use super::{simulate, SimParams, SimTraverse};
use crate::eval::{score_methods, EvalError, MethodOutcome};
use crate::hmm::{posterior_chain, Evidence, Hmm, HmmError};
use crate::select::{Budget, Constraints, Method, Prepared, SelectError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors of simulation runs.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// Invalid world or assumed model.
    #[error(transparent)]
    Model(#[from] HmmError),
    /// Invalid budget.
    #[error(transparent)]
    Select(#[from] SelectError),
    /// Scoring against the truth.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// Invalid sweep parameters.
    #[error("invalid sweep parameter {name}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// What was wrong.
        reason: String,
    },
}

/// Runs every method on one simulated traverse with the rover's `assumed` model and scores
/// each against the truth ([`score_methods`]). `seed` feeds the random baseline. The segment
/// costs are built once and shared.
///
/// # Complexity
/// `O(T^2 d^3)` for the costs plus, per method, its selection and one forward-backward pass.
pub fn run_trial(
    assumed: &Hmm,
    traverse: &SimTraverse,
    budget: usize,
    methods: &[Method],
    seed: u64,
) -> Result<Vec<MethodOutcome>, SimError> {
    let ev = Evidence::from_symbols(assumed, &traverse.obs)?;
    let chain = posterior_chain(assumed, &ev)?;
    let prepared = Prepared::new(&chain);
    let b = Budget::Count(budget);
    score_methods(
        assumed,
        &ev,
        &prepared,
        Some(&traverse.truth),
        &b,
        &Constraints::default(),
        methods,
        seed,
    )
    .map_err(SimError::from)
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepParams {
    /// Number of units (default 2).
    pub states: usize,
    /// Images per traverse (default 30).
    pub length: usize,
    /// Images returned per traverse (default 6).
    pub budget: usize,
    /// Switch probabilities, the grid's x axis.
    pub switch: Vec<f64>,
    /// Error probabilities, the grid's y axis.
    pub error: Vec<f64>,
    /// Traverses per cell (default 200).
    pub trials: usize,
    /// Base seed.
    pub seed: u64,
    /// Methods to compare (default optimal, periodic, random, greedy).
    pub methods: Vec<Method>,
    /// If set, the rover assumes this switch probability instead of the true one.
    pub assume_switch: Option<f64>,
    /// If set, the rover assumes this error probability instead of the true one.
    pub assume_error: Option<f64>,
}

impl Default for SweepParams {
    fn default() -> Self {
        let grid: Vec<f64> = (1..=25).map(|i| i as f64 * 0.02).collect();
        Self {
            states: 2,
            length: 30,
            budget: 6,
            switch: grid.clone(),
            error: grid,
            trials: 200,
            seed: 0,
            methods: vec![Method::Optimal, Method::Periodic, Method::Random, Method::Greedy],
            assume_switch: None,
            assume_error: None,
        }
    }
}

/// Most cells (switch values times error values) of a sweep: 100,000, e.g. a 316 x 316 grid.
pub const MAX_SWEEP_CELLS: usize = 100_000;

/// Most simulated traverses per cell of a sweep.
pub const MAX_SWEEP_TRIALS: usize = 100_000;

/// Largest total work of a sweep, cells x trials x `T^2 d^3`: about 100 times the seed
/// paper's Fig. 5 sweep (625 cells x 200 trials x `30^2 x 2^3` = `9e8`, 6.5 s on two cores).
pub const MAX_SWEEP_WORK: u64 = 100_000_000_000;

impl SweepParams {
    /// Checks the grid (at most [`MAX_SWEEP_CELLS`] cells), the trials (at most
    /// [`MAX_SWEEP_TRIALS`] per cell), the total work (at most [`MAX_SWEEP_WORK`]), every
    /// cell's [`SimParams`], the budget and the methods.
    ///
    /// ```
    /// use downlink_core::sim::sweep::SweepParams;
    /// assert!(SweepParams::default().validate().is_ok());
    /// let huge = SweepParams { trials: 10_000_000, ..SweepParams::default() };
    /// assert!(huge.validate().unwrap_err().to_string().contains("trials"));
    /// ```
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name, reason: String| Err(SimError::InvalidParameter { name, reason });
        if self.switch.is_empty() || self.error.is_empty() {
            return bad("grid", "the switch and error grids need at least one value each".into());
        }
        if self.trials == 0 {
            return bad("trials", "need at least one trial per cell".into());
        }
        if self.trials > MAX_SWEEP_TRIALS {
            return bad(
                "trials",
                format!("at most {MAX_SWEEP_TRIALS} traverses per cell, got {}", self.trials),
            );
        }
        let cells = self.switch.len().saturating_mul(self.error.len());
        if cells > MAX_SWEEP_CELLS {
            return bad(
                "grid",
                format!(
                    "{} switch x {} error values = {cells} cells; at most {MAX_SWEEP_CELLS}",
                    self.switch.len(),
                    self.error.len()
                ),
            );
        }
        if self.methods.is_empty() {
            return bad("methods", "need at least one method".into());
        }
        if self.budget > self.length {
            return bad(
                "budget",
                format!("{} images cannot be returned from {}", self.budget, self.length),
            );
        }
        for &p in self
            .switch
            .iter()
            .chain(&self.error)
            .chain(&self.assume_switch)
            .chain(&self.assume_error)
        {
            SimParams { states: self.states, length: self.length, switch: p, error: p }
                .validate_planned()?;
        }
        let work = super::sim_work(self.length, self.states)
            .saturating_mul(cells as u64)
            .saturating_mul(self.trials as u64);
        if work > MAX_SWEEP_WORK {
            return bad(
                "trials",
                format!(
                    "{cells} cells x {} trials x length^2 x states^3 = {:.3e} exceeds the bound \
                     {:.0e} (about 100 times the seed paper's sweep); use fewer cells, trials \
                     or images",
                    self.trials, work as f64, MAX_SWEEP_WORK as f64
                ),
            );
        }
        Ok(())
    }
}

/// One row of `sweep.csv`: a cell of the grid and a method, aggregated over the trials.
/// `*_sd` are sample standard deviations (0 for a single trial).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// True switch probability of the cell.
    pub switch: f64,
    /// True error probability of the cell.
    pub error: f64,
    /// Method name.
    pub method: String,
    /// Traverses in the cell.
    pub trials: usize,
    /// Base seed of the sweep.
    pub seed: u64,
    /// Images per traverse.
    pub length: usize,
    /// Images returned.
    pub budget: usize,
    /// Switch probability the rover assumed.
    pub assumed_switch: f64,
    /// Error probability the rover assumed.
    pub assumed_error: f64,
    /// Mean variance of the gaps between returned images (images^2).
    pub gap_variance_mean: f64,
    /// Its standard deviation over trials.
    pub gap_variance_sd: f64,
    /// Mean ER under the assumed model (bits).
    pub expected_residual_entropy_bits_mean: f64,
    /// Its standard deviation.
    pub expected_residual_entropy_bits_sd: f64,
    /// Mean residual entropy given the true returned labels (bits).
    pub realised_residual_entropy_bits_mean: f64,
    /// Its standard deviation.
    pub realised_residual_entropy_bits_sd: f64,
    /// Mean posterior label error after the return.
    pub label_error_mean: f64,
    /// Its standard deviation.
    pub label_error_sd: f64,
    /// Mean distance from a true boundary to the nearest returned image (images), over the
    /// trials that had a boundary (NaN if none had).
    pub boundary_distance_mean: f64,
    /// Its standard deviation.
    pub boundary_distance_sd: f64,
    /// Trials with at least one true boundary.
    pub boundary_trials: usize,
}

/// A deterministic 64-bit mix (SplitMix64 finaliser, Steele, Lea and Flood 2014).
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of trial `i` in cell `(switch, error)`.
pub fn trial_seed(seed: u64, switch: f64, error: f64, trial: usize) -> u64 {
    mix(mix(mix(mix(seed) ^ switch.to_bits()) ^ error.to_bits()) ^ trial as u64)
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (mean, sd)
}

/// Runs one cell: `trials` traverses, every method on each.
pub fn sweep_cell(p: &SweepParams, switch: f64, error: f64) -> Result<Vec<SweepRow>, SimError> {
    let world = SimParams { states: p.states, length: p.length, switch, error };
    let assumed_switch = p.assume_switch.unwrap_or(switch);
    let assumed_error = p.assume_error.unwrap_or(error);
    let assumed = SimParams { switch: assumed_switch, error: assumed_error, ..world }.model()?;
    let mut per_method: Vec<Vec<MethodOutcome>> =
        vec![Vec::with_capacity(p.trials); p.methods.len()];
    for i in 0..p.trials {
        let s = trial_seed(p.seed, switch, error, i);
        let mut rng = ChaCha8Rng::seed_from_u64(s);
        let traverse = simulate(&world, &mut rng)?;
        for (j, o) in
            run_trial(&assumed, &traverse, p.budget, &p.methods, mix(s))?.into_iter().enumerate()
        {
            per_method[j].push(o);
        }
    }
    Ok(p.methods
        .iter()
        .zip(per_method)
        .map(|(m, outs)| {
            // Every trial has the truth, so the realised figures are all present.
            let col = |f: fn(&MethodOutcome) -> Option<f64>| {
                outs.iter().filter_map(f).collect::<Vec<_>>()
            };
            let (gv, gv_sd) = mean_sd(&col(|o| Some(o.gap_variance)));
            let (er, er_sd) = mean_sd(&col(|o| Some(o.expected_residual_entropy_bits)));
            let (rh, rh_sd) = mean_sd(&col(|o| o.realised_residual_entropy_bits));
            let (le, le_sd) = mean_sd(&col(|o| o.label_error));
            let bd: Vec<f64> = outs.iter().filter_map(|o| o.boundary_distance).collect();
            let (bdm, bd_sd) = mean_sd(&bd);
            SweepRow {
                switch,
                error,
                method: m.name().to_owned(),
                trials: p.trials,
                seed: p.seed,
                length: p.length,
                budget: p.budget,
                assumed_switch,
                assumed_error,
                gap_variance_mean: gv,
                gap_variance_sd: gv_sd,
                expected_residual_entropy_bits_mean: er,
                expected_residual_entropy_bits_sd: er_sd,
                realised_residual_entropy_bits_mean: rh,
                realised_residual_entropy_bits_sd: rh_sd,
                label_error_mean: le,
                label_error_sd: le_sd,
                boundary_distance_mean: bdm,
                boundary_distance_sd: bd_sd,
                boundary_trials: bd.len(),
            }
        })
        .collect())
}

/// Runs the whole grid (error-major: all switch values for the first error, then the next),
/// cells in parallel; `progress` is called with the number of traverses finished in each cell
/// as it completes. Rows come back in grid order, then method order.
///
/// # Complexity
/// `cells x trials x (O(T^2 d^3) + methods x O(T^2 + k T))`; a 25 x 25 x 200 sweep of
/// `T = 30, k = 6` is 125,000 traverses.
pub fn sweep(p: &SweepParams, progress: &(dyn Fn(u64) + Sync)) -> Result<Vec<SweepRow>, SimError> {
    p.validate()?;
    let cells: Vec<(f64, f64)> =
        p.error.iter().flat_map(|&e| p.switch.iter().map(move |&s| (s, e))).collect();
    let rows: Vec<Vec<SweepRow>> = cells
        .par_iter()
        .map(|&(s, e)| {
            let r = sweep_cell(p, s, e);
            progress(p.trials as u64);
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(rows.into_iter().flatten().collect())
}

/// `sweep.csv` text: a header and one row per cell and method (the [`SweepRow`] fields).
pub fn sweep_to_csv(rows: &[SweepRow]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).expect("serialising plain numbers to memory cannot fail");
    }
    String::from_utf8(w.into_inner().expect("in-memory writer")).expect("CSV of numbers is UTF-8")
}

/// Reads `sweep.csv` text back (for redrawing figures from files).
pub fn sweep_from_csv(text: &str, file: &str) -> Result<Vec<SweepRow>, crate::io::IoError> {
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let mut rows = Vec::new();
    for (i, r) in rdr.deserialize::<SweepRow>().enumerate() {
        rows.push(r.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize).unwrap_or(i + 2);
            crate::io::IoError::parse(
                file,
                Some(line),
                None::<&str>,
                format!("not a sweep row: {e}"),
            )
        })?);
    }
    if rows.is_empty() {
        return Err(crate::io::IoError::parse(file, Some(2), None::<&str>, "no sweep rows"));
    }
    Ok(rows)
}
