//! Arguments shared by several subcommands, and their validation into library values.

use anyhow::{bail, Context, Result};
use clap::Args;
use downlink::hmm::{posterior_chain, Hmm, PosteriorChain};
use downlink::io::{locate_hmm_error, read_model, read_traverse, Traverse};
use std::path::{Path, PathBuf};

/// Where the model comes from: a MODEL.toml, or the seed paper's symmetric shorthand.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Model file (TOML: states, symbols, initial, transition, emission)
    #[arg(long, value_name = "MODEL.toml", conflicts_with_all = ["states", "stay", "accuracy"])]
    pub model: Option<PathBuf>,
    /// Symmetric model: number of states (named 0..D-1, symbols likewise)
    #[arg(long, value_name = "D", requires_all = ["stay", "accuracy"])]
    pub states: Option<usize>,
    /// Symmetric model: probability that the next image stays in the same unit
    #[arg(long, value_name = "P")]
    pub stay: Option<f64>,
    /// Symmetric model: probability that the classifier is right
    #[arg(long, value_name = "P")]
    pub accuracy: Option<f64>,
}

impl ModelArgs {
    /// The validated model.
    pub fn load(&self) -> Result<Hmm> {
        if let Some(path) = &self.model {
            return Ok(read_model(path)?);
        }
        match (self.states, self.stay, self.accuracy) {
            (Some(d), Some(stay), Some(acc)) => Hmm::symmetric(d, stay, acc)
                .with_context(|| format!("--states {d} --stay {stay} --accuracy {acc}")),
            _ => bail!("give a model: --model MODEL.toml, or --states D --stay P --accuracy P"),
        }
    }

    /// A short description for reports.
    pub fn describe(&self) -> String {
        match (&self.model, self.states, self.stay, self.accuracy) {
            (Some(p), ..) => p.display().to_string(),
            (None, Some(d), Some(s), Some(a)) => {
                format!("symmetric: {d} states, stay {s}, accuracy {a}")
            }
            _ => String::new(),
        }
    }
}

/// A traverse with its model and posterior chain.
pub struct Loaded {
    pub hmm: Hmm,
    pub traverse: Traverse,
    pub chain: PosteriorChain,
}

/// Reads the model and the traverse and runs forward-backward, placing an impossible-evidence
/// error at its line of the traverse file.
pub fn load(model: &ModelArgs, traverse: &Path) -> Result<Loaded> {
    let hmm = model.load()?;
    let traverse = read_traverse(traverse, &hmm)?;
    let chain =
        posterior_chain(&hmm, &traverse.evidence).map_err(|e| locate_hmm_error(&traverse, &e))?;
    Ok(Loaded { hmm, traverse, chain })
}

/// Parses a comma-separated list of 0-based image indices.
pub fn parse_indices(text: &str, what: &str) -> Result<Vec<usize>> {
    let text = text.trim();
    if text.is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .map(|s| {
            let s = s.trim();
            s.parse::<usize>().with_context(|| {
                format!("{what}: expected comma-separated 0-based image indices, got {s:?}")
            })
        })
        .collect()
}
