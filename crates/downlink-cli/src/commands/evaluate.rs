//! `downlink evaluate`: the expected residual entropy of a given subset.

use crate::args::{load, select_error, ModelArgs};
use crate::output::{emit, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::select::expected_residual_entropy;
use serde::Serialize;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Score a given subset: its expected residual entropy ER(S) in bits")]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub map: crate::commands::map::MapEvidenceArgs,
    /// The returned images (comma-separated 0-based indices; '' or left out for none)
    #[arg(long, value_name = "LIST", value_parser = parse_indices, conflicts_with = "subset_file")]
    pub subset: Option<Indices>,
    /// The returned images from a file: one 0-based index per line (blank lines are skipped)
    #[arg(long, value_name = "FILE")]
    pub subset_file: Option<PathBuf>,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    map: Option<crate::args::MapUsed>,
}

impl Output for Evaluated {
    fn text(&self) -> String {
        let map = self.map.as_ref().map_or(String::new(), |m| m.line() + "\n");
        format!(
            "{map}subset        {:?}\nER(subset)    {:.6} bits\nER(nothing)   {:.6} bits\ngain          {:.6} bits\n",
            self.subset,
            self.expected_residual_entropy_bits,
            self.prior_residual_entropy_bits,
            self.information_gain_bits
        )
    }
}

/// A list of 0-based image indices given on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Indices(pub Vec<usize>);

/// `3,8,15` (spaces allowed), or an empty string for the empty set.
fn parse_indices(s: &str) -> std::result::Result<Indices, String> {
    if s.trim().is_empty() {
        return Ok(Indices(Vec::new()));
    }
    s.split(',')
        .map(|v| {
            v.trim()
                .parse::<usize>()
                .map_err(|_| format!("expected comma-separated 0-based image indices, got {v:?}"))
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map(Indices)
}

/// Reads a subset file: one 0-based index below `len` per line, no repeats; blank lines are
/// skipped. Errors name the file and line.
fn read_subset_file(path: &Path, len: usize) -> Result<Vec<usize>> {
    let text = downlink::io::read_text_file(path)?;
    let mut seen = vec![false; len];
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let field = line.trim();
        if field.is_empty() {
            continue;
        }
        let at = format!("{}:{}", path.display(), i + 1);
        let Ok(t) = field.parse::<usize>() else {
            bail!("{at}: expected one 0-based image index, got {field:?}");
        };
        if t >= len {
            bail!("{at}: image index {t} is out of range (the traverse has {len} images)");
        }
        if seen[t] {
            bail!("{at}: image {t} is listed more than once");
        }
        seen[t] = true;
        out.push(t);
    }
    Ok(out)
}

pub fn run(a: EvaluateArgs) -> Result<()> {
    let loaded = load(&a.model, &a.traverse, &a.map)?;
    let mut subset = match &a.subset_file {
        Some(path) => read_subset_file(path, loaded.traverse.len())?,
        None => a.subset.clone().map(|s| s.0).unwrap_or_default(),
    };
    let er = expected_residual_entropy(&loaded.chain, &subset)
        .map_err(|e| select_error(e, &loaded.traverse.file))?;
    subset.sort_unstable();
    let prior: f64 = loaded.chain.marginal_entropies().iter().sum();
    let out = Evaluated {
        subset,
        images: loaded.traverse.len(),
        expected_residual_entropy_bits: er,
        prior_residual_entropy_bits: prior,
        information_gain_bits: prior - er,
        map: loaded.map.clone(),
    };
    emit(&out, a.json)
}
