//! `downlink simulate`: one simulated traverse, its downlink, and a Fig. 3-style figure.

use crate::figures::{draw_simulation, SimulationRecord};
use crate::render::Picture;
use anyhow::{Context, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, viterbi, Evidence};
use downlink::io::write_atomic;
use downlink::select::Method;
use downlink::sim::sweep::run_trial;
use downlink::sim::{simulate, SimParams};
use rand::SeedableRng;
use std::fmt::Write;
use std::path::PathBuf;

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
    /// True probability that the unit changes between images
    #[arg(long, default_value_t = 0.1)]
    pub switch: f64,
    /// True probability that the classifier errs
    #[arg(long, default_value_t = 0.1)]
    pub error: f64,
    /// Switch probability the rover assumes (default: the true one)
    #[arg(long)]
    pub assume_switch: Option<f64>,
    /// Error probability the rover assumes (default: the true one)
    #[arg(long)]
    pub assume_error: Option<f64>,
    /// Images to return
    #[arg(long, default_value_t = 6)]
    pub budget: usize,
    /// Seed of the traverse (and of the random baseline)
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Method whose selection is written and drawn
    #[arg(long, default_value = "optimal", value_parser = ["optimal", "periodic", "random", "uncertainty", "greedy"])]
    pub method: String,
    /// Method drawn for comparison in the figure
    #[arg(long, default_value = "periodic", value_parser = ["optimal", "periodic", "random", "uncertainty", "greedy"])]
    pub compare: String,
    /// Output folder for traverse.csv, selection.json, figure.svg and figure.png
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print selection.json to stdout instead of the picture
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: SimulateArgs) -> Result<()> {
    let world = SimParams { states: a.states, length: a.length, switch: a.switch, error: a.error };
    world.validate()?;
    let assumed_p = SimParams {
        switch: a.assume_switch.unwrap_or(a.switch),
        error: a.assume_error.unwrap_or(a.error),
        ..world
    };
    let assumed = assumed_p.model().context("assumed model")?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let traverse = simulate(&world, &mut rng)?;
    let outcomes = run_trial(&assumed, &traverse, a.budget, &Method::ALL, a.seed)?;
    let ev = Evidence::from_symbols(&assumed, &traverse.obs)?;
    let chain = posterior_chain(&assumed, &ev)?;
    let vit = viterbi(&assumed, &ev)?;
    let main = outcomes.iter().find(|o| o.method == a.method).expect("all methods ran").clone();
    let record = SimulationRecord {
        method: a.method.clone(),
        budget: a.budget,
        selected: main.selected.clone(),
        expected_residual_entropy_bits: main.expected_residual_entropy_bits,
        prior_residual_entropy_bits: chain.marginal_entropies().iter().sum(),
        seed: a.seed,
        states: a.states,
        length: a.length,
        switch: a.switch,
        error: a.error,
        assumed_switch: assumed_p.switch,
        assumed_error: assumed_p.error,
        state_names: assumed.states().to_vec(),
        truth: traverse.truth.clone(),
        obs: traverse.obs.clone(),
        posterior: chain.marginals().to_rows(),
        viterbi: vit.states.clone(),
        comparison: (a.compare != a.method).then(|| a.compare.clone()),
        outcomes: outcomes.clone(),
    };
    let json = serde_json::to_string_pretty(&record)?;
    let mut written = Vec::new();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create", dir.display()))?;
        let mut csv = String::from("id,obs,truth\n");
        for t in 0..a.length {
            let _ = writeln!(csv, "{t},{},{}", traverse.obs[t], traverse.truth[t]);
        }
        let tpath = dir.join("traverse.csv");
        write_atomic(&tpath, csv.as_bytes())?;
        let jpath = dir.join("selection.json");
        write_atomic(&jpath, json.as_bytes())?;
        written.push(tpath);
        written.push(jpath);
        written.extend(draw_simulation(&record, dir)?);
    }
    if a.json {
        println!("{json}");
        return Ok(());
    }
    let rows: Vec<(&str, &[usize])> =
        outcomes.iter().map(|o| (o.method.as_str(), o.selected.as_slice())).collect();
    let picture = Picture {
        truth: Some(&traverse.truth),
        obs: &traverse.obs,
        viterbi: &vit.states,
        marginals: chain.marginals(),
        rows,
    };
    println!(
        "simulated traverse: {} images, {} units, switch {}, error {} (rover assumes {} and {}), seed {}",
        a.length, a.states, a.switch, a.error, assumed_p.switch, assumed_p.error, a.seed
    );
    println!();
    if a.length <= 200 {
        print!("{}", picture.render());
        println!();
    }
    println!(
        "{:<12} {:>10} {:>10} {:>11} {:>9} {:>9}",
        "method", "ER bits", "realised", "label err", "gap var", "bdry dist"
    );
    for o in &outcomes {
        println!(
            "{:<12} {:>10.4} {:>10.4} {:>11.4} {:>9.3} {:>9}",
            o.method,
            o.expected_residual_entropy_bits,
            o.realised_residual_entropy_bits,
            o.label_error,
            o.gap_variance,
            o.boundary_distance.map_or("-".into(), |d| format!("{d:.3}"))
        );
    }
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
