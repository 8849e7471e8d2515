//! `downlink fit`: estimate a model and write MODEL.toml.

use anyhow::{bail, Result};
use clap::{ArgGroup, Args};
use downlink::hmm::estimate::{
    baum_welch, fit_supervised, select_n_states, BaumWelchParams, Criterion, LabelledSequence,
    SupervisedParams,
};
use downlink::io::{read_table, write_model_with_comment, Table};
use rand::SeedableRng;
use serde_json::json;
use std::collections::BTreeSet;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Estimate a model (supervised counts or Baum-Welch) and write MODEL.toml",
    group(ArgGroup::new("how").required(true).args(["supervised", "baum_welch", "from_classifier"])),
    after_help = "Input: one or more CSV files in traverse order with an `obs` column (the \
                  classification) and, for --supervised, a label column with the true state. \
                  Each file, and each run of equal values of --segment-column, is a separate \
                  sequence: no transition is counted across them."
)]
pub struct FitArgs {
    /// Maximum likelihood from labelled sequences (the seed paper's empirical counts)
    #[arg(long)]
    pub supervised: bool,
    /// Unsupervised: expectation-maximisation over the classifications only
    #[arg(long)]
    pub baum_welch: bool,
    /// The HMM for real data: emission matrix from this classifier's cross-validated confusion
    /// matrix, transitions from the label sequences of --labels
    #[arg(long, value_name = "classifier.json")]
    pub from_classifier: Option<PathBuf>,
    /// With --from-classifier: the training manifest whose label sequence gives the transitions
    #[arg(long, value_name = "TRAIN.csv", requires = "from_classifier")]
    pub labels: Option<PathBuf>,
    /// With --from-classifier: sort the rows by this numeric column first (e.g. `sclk`)
    #[arg(long, requires = "from_classifier")]
    pub order_column: Option<String>,
    /// With --from-classifier: the seed paper's conservative symmetric transitions instead of
    /// counts (probability of staying in a unit)
    #[arg(long, value_name = "P", requires = "from_classifier")]
    pub stay: Option<f64>,
    /// With --from-classifier: symmetric emissions with this accuracy instead of the confusion
    /// matrix
    #[arg(long, value_name = "P", requires = "from_classifier")]
    pub accuracy: Option<f64>,
    /// Baum-Welch: number of hidden states
    #[arg(long, value_name = "N", conflicts_with = "max_states")]
    pub states: Option<usize>,
    /// Baum-Welch: try 1..=N states and keep the best by --criterion
    #[arg(long, value_name = "N")]
    pub max_states: Option<usize>,
    /// Model-order criterion for --max-states
    #[arg(long, default_value = "bic", value_parser = ["aic", "bic"])]
    pub criterion: String,
    /// Baum-Welch: random restarts (the best log-likelihood wins)
    #[arg(long, default_value_t = 5)]
    pub restarts: usize,
    /// Baum-Welch: iteration cap per restart
    #[arg(long, default_value_t = 500)]
    pub max_iter: usize,
    /// Baum-Welch: stop when the log-likelihood gains less than this (nats per iteration)
    #[arg(long, default_value_t = 1e-8)]
    pub tolerance: f64,
    /// Pseudocount added to every count (default: 1 for --supervised, 0 for --baum-welch)
    #[arg(long)]
    pub pseudocount: Option<f64>,
    /// Seed of the Baum-Welch starting points
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Column with the classification
    #[arg(long, default_value = "obs")]
    pub obs_column: String,
    /// Column with the true state (--supervised)
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Column whose changes start a new sequence (e.g. `site`)
    #[arg(long)]
    pub segment_column: Option<String>,
    /// Where to write the model
    #[arg(long, value_name = "MODEL.toml")]
    pub out: PathBuf,
    /// Print a JSON summary instead of text
    #[arg(long)]
    pub json: bool,
    /// Input CSV files
    #[arg(value_name = "TRAVERSE.csv", required_unless_present = "from_classifier")]
    pub inputs: Vec<PathBuf>,
}

/// Row ranges of the sequences of one table.
fn segments(table: &Table, column: Option<&str>) -> Result<Vec<std::ops::Range<usize>>> {
    let Some(name) = column else {
        return Ok(std::iter::once(0..table.len()).collect());
    };
    let j = table.require(name)?;
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=table.len() {
        if i == table.len() || table.records[i][j] != table.records[start][j] {
            out.push(start..i);
            start = i;
        }
    }
    Ok(out)
}

/// Column values as indices into `names`.
fn indices(table: &Table, col: usize, names: &[String], field: &str) -> Result<Vec<usize>> {
    table
        .records
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let v = &r[col];
            if v.is_empty() {
                return Err(table.error_at(i, field, "empty value: expected a name").into());
            }
            Ok(names.iter().position(|n| n == v).expect("names collected from the same column"))
        })
        .collect()
}

fn distinct(tables: &[Table], column: &str) -> Result<Vec<String>> {
    let mut set = BTreeSet::new();
    for t in tables {
        let j = t.require(column)?;
        set.extend(t.records.iter().map(|r| r[j].clone()).filter(|v| !v.is_empty()));
    }
    Ok(set.into_iter().collect())
}

pub fn run(a: FitArgs) -> Result<()> {
    if a.from_classifier.is_some() {
        return super::fit_classifier::run(&a);
    }
    let tables = a.inputs.iter().map(|p| read_table(p)).collect::<Result<Vec<_>, _>>()?;
    let symbols = distinct(&tables, &a.obs_column)?;
    let command: Vec<String> = std::env::args().collect();
    let mut summary = json!({ "out": a.out.display().to_string(), "symbols": symbols });
    let (hmm, comment) = if a.supervised {
        let states = distinct(&tables, &a.label_column)?;
        if states.len() < 2 {
            bail!(
                "{}: column '{}' has {} distinct label(s); a model needs at least 2",
                a.inputs[0].display(),
                a.label_column,
                states.len()
            );
        }
        let mut seqs = Vec::new();
        for t in &tables {
            let lab = indices(t, t.require(&a.label_column)?, &states, &a.label_column)?;
            let obs = indices(t, t.require(&a.obs_column)?, &symbols, &a.obs_column)?;
            for r in segments(t, a.segment_column.as_deref())? {
                seqs.push(LabelledSequence {
                    states: lab[r.clone()].to_vec(),
                    symbols: Some(obs[r].to_vec()),
                });
            }
        }
        let params = SupervisedParams { pseudocount: a.pseudocount.unwrap_or(1.0) };
        let hmm = fit_supervised(states, Some(symbols.clone()), &seqs, &params)?;
        summary["method"] = json!("supervised");
        summary["sequences"] = json!(seqs.len());
        summary["pseudocount"] = json!(params.pseudocount);
        let c = format!(
            "Supervised counts (pseudocount {}) over {} sequences.",
            params.pseudocount,
            seqs.len()
        );
        (hmm, c)
    } else {
        let mut seqs = Vec::new();
        for t in &tables {
            let obs = indices(t, t.require(&a.obs_column)?, &symbols, &a.obs_column)?;
            for r in segments(t, a.segment_column.as_deref())? {
                seqs.push(obs[r].to_vec());
            }
        }
        let params = BaumWelchParams {
            n_states: a.states.unwrap_or(2),
            restarts: a.restarts,
            max_iter: a.max_iter,
            tolerance: a.tolerance,
            pseudocount: a.pseudocount.unwrap_or(0.0),
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
        let (fit, scores) = match (a.states, a.max_states) {
            (_, Some(max)) => {
                let crit = if a.criterion == "aic" { Criterion::Aic } else { Criterion::Bic };
                let (fit, scores) =
                    select_n_states(symbols.clone(), &seqs, 1..=max, crit, &params, &mut rng)?;
                (fit, Some(scores))
            }
            (Some(_), None) => (baum_welch(symbols.clone(), &seqs, &params, &mut rng)?, None),
            (None, None) => bail!("--baum-welch needs --states N or --max-states N"),
        };
        summary["method"] = json!("baum-welch");
        summary["sequences"] = json!(seqs.len());
        summary["log_likelihood"] = json!(fit.log_likelihood);
        summary["iterations"] = json!(fit.iterations);
        summary["converged"] = json!(fit.converged);
        summary["restart_log_likelihoods"] = json!(fit.restart_log_likelihoods);
        summary["seed"] = json!(a.seed);
        if let Some(s) = &scores {
            summary["scores"] = serde_json::to_value(s)?;
            summary["criterion"] = json!(a.criterion);
        }
        let c = format!(
            "Baum-Welch: {} states, ln L = {:.6} nats after {} iterations (converged: {}), \
             {} restarts, seed {}.",
            fit.hmm.n_states(),
            fit.log_likelihood,
            fit.iterations,
            fit.converged,
            params.restarts,
            a.seed
        );
        (fit.hmm, c)
    };
    let comment = format!("Written by: {}\n{comment}", command.join(" "));
    write_model_with_comment(&a.out, &hmm, &comment)?;
    summary["states"] = json!(hmm.states());
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{}", comment.lines().last().unwrap_or(""));
        println!("states     {}", hmm.states().join(", "));
        println!("symbols    {}", hmm.symbols().join(", "));
        println!("wrote      {}", a.out.display());
        if let Some(scores) = summary.get("scores").and_then(|s| s.as_array()) {
            println!(
                "\n{:>6} {:>16} {:>6} {:>14} {:>14}",
                "states", "ln L", "params", "AIC", "BIC"
            );
            for s in scores {
                println!(
                    "{:>6} {:>16.4} {:>6} {:>14.4} {:>14.4}",
                    s["n_states"],
                    s["log_likelihood"].as_f64().unwrap_or(f64::NAN),
                    s["n_parameters"],
                    s["aic"].as_f64().unwrap_or(f64::NAN),
                    s["bic"].as_f64().unwrap_or(f64::NAN)
                );
            }
        }
    }
    Ok(())
}
