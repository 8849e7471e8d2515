//! `downlink fit`: estimate a model and write MODEL.toml.

use super::fit_classifier::{self, FromClassifier};
use super::fitted::Fitted;
use crate::args::CriterionName;
use crate::output::emit;
use anyhow::{bail, Result};
use clap::{ArgGroup, Args};
use downlink::hmm::estimate::{
    baum_welch, fit_supervised, select_n_states, BaumWelchParams, LabelledSequence,
    SupervisedParams,
};
use downlink::io::{labelled_runs, read_table, Table};
use rand::SeedableRng;
use std::collections::BTreeSet;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Estimate a model (supervised counts, Baum-Welch, or from a classifier) and write MODEL.toml",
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
    #[arg(long, value_name = "P", requires = "from_classifier", allow_negative_numbers = true)]
    pub stay: Option<f64>,
    /// With --from-classifier: symmetric emissions with this accuracy instead of the confusion
    /// matrix
    #[arg(long, value_name = "P", requires = "from_classifier", allow_negative_numbers = true)]
    pub accuracy: Option<f64>,
    /// Baum-Welch: number of hidden states
    #[arg(long, value_name = "N", conflicts_with = "max_states")]
    pub states: Option<usize>,
    /// Baum-Welch: try 1..=N states and keep the best by --criterion
    #[arg(long, value_name = "N")]
    pub max_states: Option<usize>,
    /// Model-order criterion for --max-states
    #[arg(long, value_enum, default_value = "bic")]
    pub criterion: CriterionName,
    /// Baum-Welch: random restarts (the best log-likelihood wins)
    #[arg(long, default_value_t = 5)]
    pub restarts: usize,
    /// Baum-Welch: iteration cap per restart
    #[arg(long, default_value_t = 500)]
    pub max_iter: usize,
    /// Baum-Welch: stop when the log-likelihood gains less than this (nats per iteration)
    #[arg(long, default_value_t = 1e-8)]
    pub tolerance: f64,
    /// Pseudocount added to every count (default: 1 for --supervised and --from-classifier, 0
    /// for --baum-welch)
    #[arg(long)]
    pub pseudocount: Option<f64>,
    /// Seed of the Baum-Welch starting points
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Column with the classification
    #[arg(long, default_value = "obs")]
    pub obs_column: String,
    /// Column with the true state (--supervised, --from-classifier)
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Column whose runs of equal values are separate sequences (e.g. `site`)
    #[arg(long, alias = "group-column")]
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

/// Column values as indices into the sorted distinct values of every table.
fn coded(tables: &[Table], column: &str) -> Result<(Vec<String>, Vec<Vec<usize>>)> {
    let mut names = BTreeSet::new();
    for t in tables {
        names.extend(t.values(column)?.into_iter().filter(|v| !v.is_empty()).map(str::to_owned));
    }
    let names: Vec<String> = names.into_iter().collect();
    let codes = tables.iter().map(|t| t.indices_of(column, &names)).collect::<Result<_, _>>()?;
    Ok((names, codes))
}

/// Per table, a label index per row, `None` for an unlabelled row.
type OptionalCodes = Vec<Vec<Option<usize>>>;

/// As [`coded`], with empty cells (unlabelled rows) as `None`.
fn coded_optional(tables: &[Table], column: &str) -> Result<(Vec<String>, OptionalCodes)> {
    let mut names = BTreeSet::new();
    for t in tables {
        names.extend(t.values(column)?.into_iter().filter(|v| !v.is_empty()).map(str::to_owned));
    }
    let names: Vec<String> = names.into_iter().collect();
    let codes =
        tables.iter().map(|t| t.optional_indices_of(column, &names)).collect::<Result<_, _>>()?;
    Ok((names, codes))
}

/// Per table, its segments (runs of --segment-column, or the whole table).
fn segments(tables: &[Table], column: Option<&str>) -> Result<Vec<Vec<std::ops::Range<usize>>>> {
    tables.iter().map(|t| Ok(t.segments(column)?.into_iter().map(|(_, r)| r).collect())).collect()
}

fn supervised(a: &FitArgs, tables: &[Table]) -> Result<Fitted> {
    let (symbols, obs) = coded(tables, &a.obs_column)?;
    let (states, labels) = coded_optional(tables, &a.label_column)?;
    if states.len() < 2 {
        bail!(
            "{}: column '{}' has {} distinct label(s); a model needs at least 2",
            tables[0].file,
            a.label_column,
            states.len()
        );
    }
    let mut seqs = Vec::new();
    for (i, segs) in segments(tables, a.segment_column.as_deref())?.into_iter().enumerate() {
        // An unlabelled row (empty label) cuts its segment: no transition is counted across it.
        for r in segs {
            for run in labelled_runs(&labels[i][r.clone()]) {
                let run = r.start + run.start..r.start + run.end;
                let states = labels[i][run.clone()].iter().flatten().copied().collect();
                seqs.push(LabelledSequence { states, symbols: Some(obs[i][run].to_vec()) });
            }
        }
        if seqs.is_empty() {
            bail!("{}: column '{}' labels no row", tables[0].file, a.label_column);
        }
    }
    let params = SupervisedParams { pseudocount: a.pseudocount.unwrap_or(1.0) };
    let hmm = fit_supervised(states, Some(symbols), &seqs, &params)?;
    let description = format!(
        "Supervised counts (pseudocount {}) over {} sequences.",
        params.pseudocount,
        seqs.len()
    );
    let fitted = Fitted {
        method: "supervised",
        description,
        sequences: Some(seqs.len()),
        pseudocount: Some(params.pseudocount),
        ..Fitted::default()
    };
    fitted.write(&hmm, &a.out)
}

fn unsupervised(a: &FitArgs, tables: &[Table]) -> Result<Fitted> {
    let (symbols, obs) = coded(tables, &a.obs_column)?;
    let mut seqs = Vec::new();
    for (i, segs) in segments(tables, a.segment_column.as_deref())?.into_iter().enumerate() {
        seqs.extend(segs.into_iter().map(|r| obs[i][r].to_vec()));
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
            let crit = a.criterion.into();
            let (fit, s) = select_n_states(symbols, &seqs, 1..=max, crit, &params, &mut rng)?;
            (fit, Some(s))
        }
        (Some(_), None) => (baum_welch(symbols, &seqs, &params, &mut rng)?, None),
        (None, None) => bail!("--baum-welch needs --states N or --max-states N"),
    };
    let description = format!(
        "Baum-Welch: {} states, ln L = {:.6} nats after {} iterations (converged: {}), \
         {} restarts, seed {}.",
        fit.hmm.n_states(),
        fit.log_likelihood,
        fit.iterations,
        fit.converged,
        params.restarts,
        a.seed
    );
    let fitted = Fitted {
        method: "baum-welch",
        description,
        sequences: Some(seqs.len()),
        log_likelihood: Some(fit.log_likelihood),
        iterations: Some(fit.iterations),
        converged: Some(fit.converged),
        restart_log_likelihoods: Some(fit.restart_log_likelihoods.clone()),
        seed: Some(a.seed),
        criterion: scores.as_ref().map(|_| match a.criterion {
            CriterionName::Aic => "aic",
            CriterionName::Bic => "bic",
        }),
        scores,
        ..Fitted::default()
    };
    fitted.write(&fit.hmm, &a.out)
}

pub fn run(a: FitArgs) -> Result<()> {
    let mut inputs: Vec<&std::path::Path> = a.inputs.iter().map(PathBuf::as_path).collect();
    inputs.extend(a.labels.as_deref());
    inputs.extend(a.from_classifier.as_deref());
    crate::output::refuse_input_as_output(&a.out, &inputs)?;
    let fitted = match &a.from_classifier {
        Some(path) => fit_classifier::run(&FromClassifier {
            classifier: path,
            labels: a.labels.as_deref(),
            label_column: &a.label_column,
            order_column: a.order_column.as_deref(),
            segment_column: a.segment_column.as_deref(),
            stay: a.stay,
            accuracy: a.accuracy,
            pseudocount: a.pseudocount.unwrap_or(1.0),
            out: &a.out,
        })?,
        None => {
            let tables = a.inputs.iter().map(|p| read_table(p)).collect::<Result<Vec<_>, _>>()?;
            if a.supervised {
                supervised(&a, &tables)?
            } else {
                unsupervised(&a, &tables)?
            }
        }
    };
    emit(&fitted, a.json)
}
