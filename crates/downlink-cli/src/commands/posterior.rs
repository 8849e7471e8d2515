//! `downlink posterior`: marginals, Viterbi path, log-likelihood.

use crate::args::{load, ModelArgs};
use crate::output::{emit, Output};
use crate::render;
use anyhow::Result;
use clap::Args;
use downlink::hmm::viterbi;
use downlink::io::locate_hmm_error;
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Posterior marginals P(X_t | all Y), Viterbi path and log-likelihood")]
pub struct PosteriorArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub map: crate::commands::map::MapEvidenceArgs,
    #[command(flatten)]
    pub fit: crate::commands::model_fit::FitArgs,
    /// Print JSON instead of a table
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

/// What `posterior` prints.
#[derive(Serialize)]
struct Posterior {
    states: Vec<String>,
    images: usize,
    ids: Vec<String>,
    observations: Vec<String>,
    log_likelihood: f64,
    marginals: Vec<Vec<f64>>,
    entropy_bits: Vec<f64>,
    viterbi: Vec<String>,
    viterbi_log_joint: f64,
    prior_residual_entropy_bits: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    map: Option<crate::args::MapUsed>,
    /// The model-fit check of the classifications (none for soft evidence).
    model_fit: Option<downlink::eval::ModelFit>,
}

impl Output for Posterior {
    fn text(&self) -> String {
        let map = self.map.as_ref().map_or(String::new(), |m| m.line() + "\n");
        let fit = self
            .model_fit
            .as_ref()
            .map_or(String::new(), |f| crate::commands::model_fit::summary(f) + "\n");
        format!(
            "{map}{fit}log-likelihood  {:.6} nats\nsum of H(X_t)   {:.6} bits\n\n{}",
            self.log_likelihood,
            self.prior_residual_entropy_bits,
            render::posterior_table(
                &self.states,
                &self.ids,
                &self.observations,
                &self.marginals,
                &self.entropy_bits,
                &self.viterbi
            )
        )
    }
}

pub fn run(a: PosteriorArgs) -> Result<()> {
    let loaded = load(&a.model, &a.traverse, &a.map)?;
    let tr = &loaded.traverse;
    let path = viterbi(&loaded.hmm, &tr.evidence).map_err(|e| locate_hmm_error(tr, &e))?;
    let names = loaded.hmm.states();
    let entropy_bits = loaded.chain.marginal_entropies();
    let obs = tr.obs.as_deref().filter(|_| tr.missing.is_empty());
    let model_fit = a.fit.check(&loaded.hmm, loaded.envelope.as_ref(), obs)?;
    let out = Posterior {
        states: names.to_vec(),
        images: tr.len(),
        ids: tr.ids.clone(),
        observations: (0..tr.len()).map(|t| render::observation(&loaded, t)).collect(),
        log_likelihood: loaded.chain.log_likelihood(),
        marginals: loaded.chain.marginals().to_rows(),
        prior_residual_entropy_bits: entropy_bits.iter().sum(),
        entropy_bits,
        viterbi: path.states.iter().map(|&s| names[s].clone()).collect(),
        viterbi_log_joint: path.log_joint,
        map: loaded.map.clone(),
        model_fit,
    };
    a.fit.warn(out.model_fit.as_ref());
    emit(&out, a.json)
}
