//! `downlink texture split`: a train/test split of a manifest by group (e.g. `site`), never at
//! random by row: neighbouring frames of one site are near duplicates.

use crate::output::{emit, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::io::{read_table, split_table, write_atomic, SplitParams, SplitRule};
use serde::Serialize;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(about = "Split a manifest into train and test sets by whole groups (e.g. sites)")]
pub struct SplitArgs {
    /// The manifest (CSV with a header)
    #[arg(long)]
    pub manifest: PathBuf,
    /// Column whose values are kept together (e.g. `site`)
    #[arg(long, alias = "group-column", default_value = "site")]
    pub segment_column: String,
    /// Fraction of the rows to put in the test set (whole groups, drawn at random until reached)
    #[arg(long, default_value_t = 0.25, allow_negative_numbers = true)]
    pub test_fraction: f64,
    /// Explicit test groups (comma-separated), instead of --test-fraction
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub test_groups: Vec<String>,
    /// Column with the class label (for --exclude-label and --train-per-class)
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Drop rows with these labels (comma-separated), e.g. classes too rare to learn
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub exclude_label: Vec<String>,
    /// Instead of groups: N random rows of every label for training, the rest for testing
    /// (the KTH-TIPS protocol)
    #[arg(long, value_name = "N", conflicts_with_all = ["test_groups"])]
    pub train_per_class: Option<usize>,
    /// Seed of the group draw
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the training rows
    #[arg(long)]
    pub train_out: PathBuf,
    /// Where to write the test rows
    #[arg(long)]
    pub test_out: PathBuf,
    /// Print a JSON summary instead of text
    #[arg(long)]
    pub json: bool,
}

/// What `texture split` prints.
#[derive(Serialize)]
struct Split {
    train_rows: usize,
    test_rows: usize,
    train_groups: Option<usize>,
    test_groups: Vec<String>,
    per_class: Option<usize>,
    train_out: String,
    test_out: String,
    group_column: String,
}

impl Output for Split {
    fn text(&self) -> String {
        match self.per_class {
            Some(n) => format!(
                "train: {} rows ({n} per label) -> {}\ntest:  {} rows -> {}\n",
                self.train_rows, self.train_out, self.test_rows, self.test_out
            ),
            None => format!(
                "train: {} rows in {} groups -> {}\ntest:  {} rows in {} groups -> {}\ntest {}: {}\n",
                self.train_rows,
                self.train_groups.unwrap_or(0),
                self.train_out,
                self.test_rows,
                self.test_groups.len(),
                self.test_out,
                self.group_column,
                self.test_groups.join(",")
            ),
        }
    }
}

impl SplitArgs {
    /// The library's parameters.
    fn params(&self) -> SplitParams {
        let rule = match (self.train_per_class, self.test_groups.is_empty()) {
            (Some(n), _) => SplitRule::PerClass(n),
            (None, false) => SplitRule::Groups(self.test_groups.clone()),
            (None, true) => SplitRule::Fraction(self.test_fraction),
        };
        SplitParams {
            group_column: self.segment_column.clone(),
            label_column: self.label_column.clone(),
            exclude_labels: self.exclude_label.clone(),
            rule,
            seed: self.seed,
        }
    }
}

pub fn run(a: SplitArgs) -> Result<()> {
    if a.train_out == a.test_out || a.train_out == a.manifest || a.test_out == a.manifest {
        bail!("--train-out, --test-out and --manifest must be three different files");
    }
    let table = read_table(&a.manifest)?;
    let split = split_table(&table, &a.params())?;
    write_atomic(&a.train_out, &table.rows_csv(&split.train)?)?;
    write_atomic(&a.test_out, &table.rows_csv(&split.test)?)?;
    let out = Split {
        train_rows: split.train.len(),
        test_rows: split.test.len(),
        train_groups: split.train_groups,
        test_groups: split.test_groups,
        per_class: a.train_per_class,
        train_out: a.train_out.display().to_string(),
        test_out: a.test_out.display().to_string(),
        group_column: a.segment_column.clone(),
    };
    emit(&out, a.json)
}
