//! `downlink evaluate`: the expected residual entropy of a given subset.

use crate::args::{load, parse_indices, ModelArgs};
use anyhow::Result;
use clap::Args;
use downlink::select::expected_residual_entropy;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Score a given subset: its expected residual entropy ER(S) in bits")]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The returned images (comma-separated 0-based indices; empty for none)
    #[arg(long, value_name = "LIST", allow_hyphen_values = false)]
    pub subset: String,
    /// Print JSON instead of text
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

pub fn run(args: EvaluateArgs) -> Result<()> {
    let loaded = load(&args.model, &args.traverse)?;
    let mut subset = parse_indices(&args.subset, "--subset")?;
    let er = expected_residual_entropy(&loaded.chain, &subset)?;
    subset.sort_unstable();
    let prior: f64 = loaded.chain.marginal_entropies().iter().sum();
    if args.json {
        let out = json!({
            "subset": subset,
            "images": loaded.traverse.len(),
            "expected_residual_entropy_bits": er,
            "prior_residual_entropy_bits": prior,
            "information_gain_bits": prior - er,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("subset        {:?}", subset);
        println!("ER(subset)    {er:.6} bits");
        println!("ER(nothing)   {prior:.6} bits");
        println!("gain          {:.6} bits", prior - er);
    }
    Ok(())
}
