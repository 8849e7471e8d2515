//! `downlink texture split`: a train/test split of a manifest by group (e.g. `site`), never at
//! random by row: neighbouring frames of one site are near duplicates.

use crate::output::{emit, Output};
use anyhow::{bail, Result};
use clap::Args;
use downlink::io::{read_table, write_atomic, Table};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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

fn write_rows(path: &Path, table: &Table, rows: &[usize]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&table.header)?;
    for &i in rows {
        w.write_record(&table.records[i])?;
    }
    write_atomic(path, &w.into_inner()?)?;
    Ok(())
}

/// The rows kept after --exclude-label; every excluded label must occur (a typo is an error,
/// not a silently different split).
fn kept_rows(a: &SplitArgs, table: &Table) -> Result<Vec<usize>> {
    if a.exclude_label.is_empty() {
        return Ok((0..table.len()).collect());
    }
    let labels = table.values(&a.label_column)?;
    if let Some(x) = a.exclude_label.iter().find(|x| !labels.contains(&x.as_str())) {
        bail!("--exclude-label: no row of {} has {} {x:?}", table.file, a.label_column);
    }
    Ok((0..table.len()).filter(|&i| !a.exclude_label.iter().any(|x| x == labels[i])).collect())
}

/// The rows of each group.
type Groups = BTreeMap<String, Vec<usize>>;

/// Groups in order of first appearance, with their rows.
fn groups(table: &Table, column: &str, rows: &[usize]) -> Result<(Vec<String>, Groups)> {
    let keys = table.values(column)?;
    let mut map: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut order = Vec::new();
    for &i in rows {
        if !map.contains_key(keys[i]) {
            order.push(keys[i].to_owned());
        }
        map.entry(keys[i].to_owned()).or_default().push(i);
    }
    if map.len() < 2 {
        bail!(
            "{}: column '{column}' has {} group(s); a split needs at least 2",
            table.file,
            map.len()
        );
    }
    Ok((order, map))
}

/// The test groups: the given ones (each must exist), or whole groups drawn at random until
/// the test fraction of the rows is reached (at least one group stays for training).
fn test_groups(
    a: &SplitArgs,
    order: &[String],
    map: &BTreeMap<String, Vec<usize>>,
    rows: usize,
) -> Result<Vec<String>> {
    if !a.test_groups.is_empty() {
        if let Some(w) = a.test_groups.iter().find(|w| !map.contains_key(*w)) {
            bail!("--test-groups: no group {w:?} in column '{}'", a.segment_column);
        }
        return Ok(a.test_groups.clone());
    }
    if !(a.test_fraction > 0.0 && a.test_fraction < 1.0) {
        bail!("--test-fraction must be strictly between 0 and 1, got {}", a.test_fraction);
    }
    let mut shuffled = order.to_vec();
    shuffled.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(a.seed));
    let target = (a.test_fraction * rows as f64).round() as usize;
    let (mut taken, mut n) = (Vec::new(), 0);
    for key in shuffled {
        if n >= target || taken.len() + 1 == map.len() {
            break;
        }
        n += map[&key].len();
        taken.push(key);
    }
    taken.sort_by(|x, y| {
        x.parse::<f64>().ok().zip(y.parse::<f64>().ok()).map_or(x.cmp(y), |(p, q)| p.total_cmp(&q))
    });
    Ok(taken)
}

/// N random rows of every label for training, the rest for testing.
fn per_class(
    a: &SplitArgs,
    table: &Table,
    rows: &[usize],
    n: usize,
) -> Result<(Vec<usize>, Vec<usize>)> {
    let labels = table.values(&a.label_column)?;
    let mut by_label: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for &i in rows {
        by_label.entry(labels[i]).or_default().push(i);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (label, mut idx) in by_label {
        if idx.len() <= n {
            bail!(
                "{}: label {label:?} has {} rows; --train-per-class {n} leaves none to test",
                table.file,
                idx.len()
            );
        }
        idx.shuffle(&mut rng);
        train.extend_from_slice(&idx[..n]);
        test.extend_from_slice(&idx[n..]);
    }
    train.sort_unstable();
    test.sort_unstable();
    Ok((train, test))
}

pub fn run(a: SplitArgs) -> Result<()> {
    if a.train_out == a.test_out || a.train_out == a.manifest || a.test_out == a.manifest {
        bail!("--train-out, --test-out and --manifest must be three different files");
    }
    let table = read_table(&a.manifest)?;
    let rows = kept_rows(&a, &table)?;
    let (train, test, groups_out) = match a.train_per_class {
        Some(n) => {
            let (train, test) = per_class(&a, &table, &rows, n)?;
            (train, test, None)
        }
        None => {
            let (order, map) = groups(&table, &a.segment_column, &rows)?;
            let test = test_groups(&a, &order, &map, rows.len())?;
            let keys = table.values(&a.segment_column)?;
            let (te, tr): (Vec<usize>, Vec<usize>) =
                rows.iter().partition(|&&i| test.iter().any(|g| g == keys[i]));
            (tr, te, Some((map.len() - test.len(), test)))
        }
    };
    write_rows(&a.train_out, &table, &train)?;
    write_rows(&a.test_out, &table, &test)?;
    let out = Split {
        train_rows: train.len(),
        test_rows: test.len(),
        train_groups: groups_out.as_ref().map(|g| g.0),
        test_groups: groups_out.map(|g| g.1).unwrap_or_default(),
        per_class: a.train_per_class,
        train_out: a.train_out.display().to_string(),
        test_out: a.test_out.display().to_string(),
        group_column: a.segment_column.clone(),
    };
    emit(&out, a.json)
}
