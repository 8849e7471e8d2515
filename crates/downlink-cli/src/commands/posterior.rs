//! `downlink posterior`: marginals, Viterbi path, log-likelihood.

use crate::args::{load, ModelArgs};
use crate::render;
use anyhow::Result;
use clap::Args;
use downlink::hmm::viterbi;
use downlink::io::locate_hmm_error;
use serde_json::json;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Posterior marginals P(X_t | all Y), Viterbi path and log-likelihood")]
pub struct PosteriorArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print JSON instead of a table
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

pub fn run(args: PosteriorArgs) -> Result<()> {
    let loaded = load(&args.model, &args.traverse)?;
    let tr = &loaded.traverse;
    let path = viterbi(&loaded.hmm, &tr.evidence).map_err(|e| locate_hmm_error(tr, &e))?;
    let names = loaded.hmm.states();
    let entropies = loaded.chain.marginal_entropies();
    if args.json {
        let m = loaded.chain.marginals();
        let out = json!({
            "states": names,
            "images": tr.len(),
            "ids": tr.ids,
            "log_likelihood": loaded.chain.log_likelihood(),
            "marginals": m.to_rows(),
            "entropy_bits": entropies,
            "viterbi": path.states.iter().map(|&s| &names[s]).collect::<Vec<_>>(),
            "viterbi_log_joint": path.log_joint,
            "prior_residual_entropy_bits": entropies.iter().sum::<f64>(),
        });
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!("log-likelihood  {:.6} nats", loaded.chain.log_likelihood());
    println!("sum of H(X_t)   {:.6} bits", entropies.iter().sum::<f64>());
    println!();
    print!("{}", render::posterior_table(&loaded, &path.states));
    Ok(())
}
