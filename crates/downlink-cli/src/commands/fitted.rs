//! What `downlink fit` prints, and the model file it writes, for every way of fitting.

use crate::output::Output;
use anyhow::Result;
use downlink::hmm::estimate::ModelScore;
use downlink::hmm::Hmm;
use downlink::io::{model_to_toml_with_comment, write_atomic};
use serde::Serialize;
use std::fmt::Write;

/// What `fit` prints: the estimate's provenance and the model written.
#[derive(Serialize, Default)]
pub struct Fitted {
    pub method: &'static str,
    pub out: String,
    pub states: Vec<String>,
    pub symbols: Vec<String>,
    pub description: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequences: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pseudocount: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub classifier: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_likelihood: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iterations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub converged: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restart_log_likelihoods: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub criterion: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scores: Option<Vec<ModelScore>>,
    pub transition: Vec<Vec<f64>>,
    pub emission: Option<Vec<Vec<f64>>>,
}

impl Output for Fitted {
    fn text(&self) -> String {
        let mut s = format!("{}\n", self.description);
        let _ = writeln!(s, "states     {}", self.states.join(", "));
        let _ = writeln!(s, "symbols    {}", self.symbols.join(", "));
        let _ = writeln!(s, "wrote      {}", self.out);
        if let Some(scores) = &self.scores {
            let _ = writeln!(
                s,
                "\n{:>6} {:>16} {:>6} {:>14} {:>14}",
                "states", "ln L", "params", "AIC", "BIC"
            );
            for r in scores {
                let _ = writeln!(
                    s,
                    "{:>6} {:>16.4} {:>6} {:>14.4} {:>14.4}",
                    r.n_states, r.log_likelihood, r.n_parameters, r.aic, r.bic
                );
            }
        }
        s
    }
}

impl Fitted {
    /// Writes the model with the command line and the description as its header comment, and
    /// fills in the model's names and matrices.
    pub fn write(self, hmm: &Hmm, out: &std::path::Path) -> Result<Self> {
        self.write_with(hmm, out, "")
    }

    /// [`Self::write`] with `extra` TOML (the envelope table) after the model.
    pub fn write_with(mut self, hmm: &Hmm, out: &std::path::Path, extra: &str) -> Result<Self> {
        let command: Vec<String> = std::env::args().collect();
        let comment = format!("Written by: {}\n{}", command.join(" "), self.description);
        let text = model_to_toml_with_comment(hmm, &comment) + extra;
        write_atomic(out, text.as_bytes())?;
        self.out = out.display().to_string();
        self.states = hmm.states().to_vec();
        self.symbols = hmm.symbols().to_vec();
        self.transition = hmm.transition().to_rows();
        self.emission = hmm.emission().map(|e| e.to_rows());
        Ok(self)
    }
}
