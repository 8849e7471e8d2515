//! `downlink simulate`: one simulated traverse, its downlink, and a Fig. 3-style figure.

use crate::args::{MethodName, WorldArgs};
use crate::figures::{draw_simulation, write_all, SimulationRecord};
use crate::output::{emit, shown, wrote, Output};
use crate::render::Picture;
use anyhow::{Context, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, viterbi, Evidence};
use downlink::select::Method;
use downlink::sim::sweep::run_trial;
use downlink::sim::{simulate, SimParams, SimTraverse};
use downlink::Matrix;
use rand::SeedableRng;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Draw a traverse from a symmetric model, choose its downlink, and write the \
                   traverse, the selection and a figure in the style of the seed paper's Fig. 3")]
pub struct SimulateArgs {
    /// Number of units
    #[arg(long, default_value_t = 2)]
    pub states: usize,
    /// Images in the traverse
    #[arg(long, default_value_t = 30)]
    pub length: usize,
    #[command(flatten)]
    pub world: WorldArgs,
    /// Switch probability the rover assumes (default: the true one)
    #[arg(long, allow_negative_numbers = true)]
    pub assume_switch: Option<f64>,
    /// Error probability the rover assumes (default: the true one)
    #[arg(long, allow_negative_numbers = true)]
    pub assume_error: Option<f64>,
    /// Images to return
    #[arg(long, default_value_t = 6)]
    pub budget: usize,
    /// Seed of the traverse (and of the random baseline)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Method whose selection is written and drawn
    #[arg(long, value_enum, default_value = "optimal")]
    pub method: MethodName,
    /// Method drawn for comparison in the figure
    #[arg(long, value_enum, default_value = "periodic")]
    pub compare: MethodName,
    /// Output folder for traverse.csv, selection.json, figure.svg and figure.png
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print selection.json (and the files written) to stdout instead of the picture
    #[arg(long)]
    pub json: bool,
}

/// What `simulate` prints: the record of `selection.json` and the files written.
#[derive(Serialize)]
struct Simulated {
    #[serde(flatten)]
    record: SimulationRecord,
    written: Vec<String>,
}

impl Output for Simulated {
    fn text(&self) -> String {
        let r = &self.record;
        let marginals = Matrix::from_rows(&r.posterior).unwrap_or_else(|| Matrix::zeros(0, 2));
        let rows = r.outcomes.iter().map(|o| (o.method.name(), o.selected.as_slice())).collect();
        let picture = Picture {
            truth: Some(&r.truth),
            obs: &r.obs,
            viterbi: &r.viterbi,
            marginals: &marginals,
            rows,
        };
        let mut s = format!(
            "simulated traverse: {} images, {} units, switch {}, error {} (rover assumes {} and {}), seed {}\n\n",
            r.length, r.states, r.switch, r.error, r.assumed_switch, r.assumed_error, r.seed
        );
        if r.length <= 200 {
            s += &picture.render();
            s.push('\n');
        }
        let _ = writeln!(
            s,
            "{:<12} {:>10} {:>10} {:>11} {:>9} {:>9}",
            "method", "ER bits", "realised", "label err", "gap var", "bdry dist"
        );
        let opt = |v: Option<f64>, p: usize| v.map_or("-".into(), |d| format!("{d:.p$}"));
        for o in &r.outcomes {
            let _ = writeln!(
                s,
                "{:<12} {:>10.4} {:>10} {:>11} {:>9.3} {:>9}",
                o.method.name(),
                o.expected_residual_entropy_bits,
                opt(o.realised_residual_entropy_bits, 4),
                opt(o.label_error, 4),
                o.gap_variance,
                opt(o.boundary_distance, 3)
            );
        }
        s + &wrote(&self.written)
    }
}

/// traverse.csv: `id, obs, truth`.
fn traverse_csv(t: &SimTraverse) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["id", "obs", "truth"])?;
    for (i, (o, x)) in t.obs.iter().zip(&t.truth).enumerate() {
        w.write_record([i.to_string(), o.to_string(), x.to_string()])?;
    }
    Ok(w.into_inner()?)
}

/// traverse.csv, selection.json and the figure, written as one set.
fn write_files(
    dir: &Path,
    traverse: &SimTraverse,
    record: &SimulationRecord,
) -> Result<Vec<PathBuf>> {
    let mut files = vec![
        ("traverse.csv".to_owned(), traverse_csv(traverse)?),
        ("selection.json".to_owned(), serde_json::to_string_pretty(record)?.into_bytes()),
    ];
    files.extend(draw_simulation(record)?);
    write_all(dir, &files)
}

pub fn run(a: SimulateArgs) -> Result<()> {
    let (switch, error) = a.world.probabilities()?;
    let world = SimParams { states: a.states, length: a.length, switch, error };
    world.validate_planned()?;
    let assumed_p = SimParams {
        switch: a.assume_switch.unwrap_or(switch),
        error: a.assume_error.unwrap_or(error),
        ..world
    };
    let assumed = assumed_p.model().context("assumed model")?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let traverse = simulate(&world, &mut rng)?;
    let outcomes = run_trial(&assumed, &traverse, a.budget, &Method::ALL, a.seed)?;
    let ev = Evidence::from_symbols(&assumed, &traverse.obs)?;
    let chain = posterior_chain(&assumed, &ev)?;
    let main = outcomes.iter().find(|o| o.method == a.method.0).context("the method ran")?;
    let record = SimulationRecord {
        method: a.method.0,
        budget: a.budget,
        selected: main.selected.clone(),
        expected_residual_entropy_bits: main.expected_residual_entropy_bits,
        prior_residual_entropy_bits: chain.marginal_entropies().iter().sum(),
        seed: a.seed,
        states: a.states,
        length: a.length,
        switch,
        error,
        assumed_switch: assumed_p.switch,
        assumed_error: assumed_p.error,
        state_names: assumed.states().to_vec(),
        truth: traverse.truth.clone(),
        obs: traverse.obs.clone(),
        posterior: chain.marginals().to_rows(),
        viterbi: viterbi(&assumed, &ev)?.states,
        comparison: (a.compare != a.method).then_some(a.compare.0),
        outcomes,
    };
    let written = match &a.out {
        Some(dir) => write_files(dir, &traverse, &record)?,
        None => Vec::new(),
    };
    emit(&Simulated { record, written: shown(&written) }, a.json)
}
