//! `downlink select`: choose the images to return.

use crate::args::{load, parse_indices, ModelArgs};
use crate::render;
use anyhow::{bail, Result};
use clap::Args;
use downlink::select::{self, Budget, Constraints, Method};
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Choose the images to return within a budget",
    after_help = "TRAVERSE.csv: header row, one row per image in traverse order (row i is image i, \
                  0-based). Column `obs` (a symbol name) or `lik_<state>` columns; optional `id`, \
                  `cost` (positive integer), `known` (true state name, else empty)."
)]
pub struct SelectArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Number of images to return
    #[arg(
        long,
        value_name = "K",
        required_unless_present = "cost_budget",
        conflicts_with = "cost_budget"
    )]
    pub budget: Option<usize>,
    /// Total cost allowed, in the unit of the traverse's `cost` column
    #[arg(long, value_name = "B")]
    pub cost_budget: Option<u64>,
    /// Selection method
    #[arg(long, default_value = "optimal", value_parser = ["optimal", "periodic", "random", "uncertainty", "greedy"])]
    pub method: String,
    /// Seed of the random method
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Images that must be returned (comma-separated 0-based indices)
    #[arg(long, value_name = "LIST", default_value = "")]
    pub must: String,
    /// Images that must not be returned (comma-separated 0-based indices)
    #[arg(long, value_name = "LIST", default_value = "")]
    pub must_not: String,
    /// Print JSON instead of a table
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

pub fn run(args: SelectArgs) -> Result<()> {
    let loaded = load(&args.model, &args.traverse)?;
    let tr = &loaded.traverse;
    let method = Method::from_name(&args.method).expect("clap checked the name");
    let budget = match (args.budget, args.cost_budget) {
        (Some(k), _) => Budget::Count(k),
        (None, Some(b)) => match &tr.costs {
            Some(costs) => Budget::Cost { costs: costs.clone(), budget: b },
            None => bail!("{}: --cost-budget needs a `cost` column in the traverse", tr.file),
        },
        (None, None) => bail!("give --budget K or --cost-budget B"),
    };
    let constraints = Constraints {
        must: parse_indices(&args.must, "--must")?,
        must_not: parse_indices(&args.must_not, "--must-not")?,
    };
    let sel = select::run(method, &loaded.chain, &budget, &constraints, args.seed)?;
    let prior: f64 = loaded.chain.marginal_entropies().iter().sum();
    let (budget_value, unit) = match &budget {
        Budget::Count(k) => (*k as u64, "images"),
        Budget::Cost { budget, .. } => (*budget, "cost"),
    };
    let total_cost: Option<u64> =
        tr.costs.as_ref().map(|c| sel.selected.iter().map(|&t| c[t]).sum());
    if args.json {
        let out = json!({
            "method": method.name(),
            "budget": budget_value,
            "budget_unit": unit,
            "seed": args.seed,
            "images": tr.len(),
            "selected": sel.selected,
            "selected_ids": sel.selected.iter().map(|&t| &tr.ids[t]).collect::<Vec<_>>(),
            "total_cost": total_cost,
            "expected_residual_entropy_bits": sel.expected_residual_entropy_bits,
            "prior_residual_entropy_bits": prior,
            "information_gain_bits": prior - sel.expected_residual_entropy_bits,
            "model": args.model.describe(),
            "traverse": tr.file,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let known = tr.evidence.known().iter().filter(|k| k.is_some()).count();
    println!("method        {}", method.name());
    println!("traverse      {} ({} images, {} with known labels)", tr.file, tr.len(), known);
    match total_cost {
        Some(c) if unit == "cost" => println!("budget        {budget_value} cost units ({c} used)"),
        _ => println!("budget        {budget_value} {unit}"),
    }
    println!(
        "ER(selected)  {:.6} bits  (nothing returned: {:.6} bits; gain {:.6} bits)",
        sel.expected_residual_entropy_bits,
        prior,
        prior - sel.expected_residual_entropy_bits
    );
    println!();
    print!("{}", render::image_table(&loaded, &sel.selected));
    Ok(())
}
