//! `downlink evaluate`: the expected residual entropy of a given subset.

use crate::args::{load, ModelArgs};
use crate::output::{emit, Output};
use anyhow::Result;
use clap::Args;
use downlink::select::expected_residual_entropy;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Score a given subset: its expected residual entropy ER(S) in bits")]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The returned images (comma-separated 0-based indices; leave out for none)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub subset: Vec<usize>,
    /// Print JSON instead of text
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

/// What `evaluate` prints.
#[derive(Serialize)]
struct Evaluated {
    subset: Vec<usize>,
    images: usize,
    expected_residual_entropy_bits: f64,
    prior_residual_entropy_bits: f64,
    information_gain_bits: f64,
}

impl Output for Evaluated {
    fn text(&self) -> String {
        format!(
            "subset        {:?}\nER(subset)    {:.6} bits\nER(nothing)   {:.6} bits\ngain          {:.6} bits\n",
            self.subset,
            self.expected_residual_entropy_bits,
            self.prior_residual_entropy_bits,
            self.information_gain_bits
        )
    }
}

pub fn run(a: EvaluateArgs) -> Result<()> {
    let loaded = load(&a.model, &a.traverse)?;
    let mut subset = a.subset.clone();
    let er = expected_residual_entropy(&loaded.chain, &subset)?;
    subset.sort_unstable();
    let prior: f64 = loaded.chain.marginal_entropies().iter().sum();
    let out = Evaluated {
        subset,
        images: loaded.traverse.len(),
        expected_residual_entropy_bits: er,
        prior_residual_entropy_bits: prior,
        information_gain_bits: prior - er,
    };
    emit(&out, a.json)
}
