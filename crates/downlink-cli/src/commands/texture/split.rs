//! `downlink texture split`: a train/test split of a manifest by group (e.g. `site`), never at
//! random by row: neighbouring frames of one site are near duplicates.

use anyhow::{bail, Result};
use clap::Args;
use downlink::io::{read_table, write_atomic, Table};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(about = "Split a manifest into train and test sets by whole groups (e.g. sites)")]
pub struct SplitArgs {
    /// The manifest (CSV with a header)
    #[arg(long)]
    pub manifest: PathBuf,
    /// Column whose values are kept together
    #[arg(long, default_value = "site")]
    pub group_column: String,
    /// Fraction of the rows to put in the test set (whole groups, drawn at random until reached)
    #[arg(long, default_value_t = 0.25)]
    pub test_fraction: f64,
    /// Explicit test groups (comma-separated), instead of --test-fraction
    #[arg(long, value_name = "LIST")]
    pub test_groups: Option<String>,
    /// Column with the class label (for --exclude-label)
    #[arg(long, default_value = "label")]
    pub label_column: String,
    /// Drop rows with these labels (comma-separated), e.g. classes too rare to learn
    #[arg(long, value_name = "LIST", default_value = "")]
    pub exclude_label: String,
    /// Instead of groups: N random rows of every label for training, the rest for testing
    /// (the KTH-TIPS protocol; needs --label-column)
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
}

fn write_rows(path: &Path, table: &Table, rows: &[usize]) -> Result<()> {
    let mut w = downlink_csv_writer();
    w.write_record(&table.header)?;
    for &i in rows {
        w.write_record(&table.records[i])?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
    write_atomic(path, &bytes)?;
    Ok(())
}

fn downlink_csv_writer() -> csv::Writer<Vec<u8>> {
    csv::Writer::from_writer(Vec::new())
}

pub fn run(a: SplitArgs) -> Result<()> {
    let table = read_table(&a.manifest)?;
    let excluded: Vec<&str> =
        a.exclude_label.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
    let l = if excluded.is_empty() { None } else { Some(table.require(&a.label_column)?) };
    let rows: Vec<usize> = (0..table.len())
        .filter(|&i| l.is_none_or(|l| !excluded.contains(&table.records[i][l].as_str())))
        .collect();
    if let Some(n) = a.train_per_class {
        return per_class(&a, &table, &rows, n);
    }
    let g = table.require(&a.group_column)?;
    // Groups in order of first appearance, with their rows.
    let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut order: Vec<String> = Vec::new();
    for &i in &rows {
        let key = table.records[i][g].clone();
        if !groups.contains_key(&key) {
            order.push(key.clone());
        }
        groups.entry(key).or_default().push(i);
    }
    if groups.len() < 2 {
        bail!(
            "{}: column '{}' has {} group(s); a split needs at least 2",
            table.file,
            a.group_column,
            groups.len()
        );
    }
    let test: Vec<String> = match &a.test_groups {
        Some(list) => {
            let wanted: Vec<String> = list.split(',').map(|s| s.trim().to_owned()).collect();
            for w in &wanted {
                if !groups.contains_key(w) {
                    bail!(
                        "--test-groups: no group {w:?} in column '{}' of {}",
                        a.group_column,
                        table.file
                    );
                }
            }
            wanted
        }
        None => {
            if !(a.test_fraction > 0.0 && a.test_fraction < 1.0) {
                bail!("--test-fraction must be strictly between 0 and 1, got {}", a.test_fraction);
            }
            let mut shuffled = order.clone();
            shuffled.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(a.seed));
            let target = (a.test_fraction * rows.len() as f64).round() as usize;
            let mut taken = Vec::new();
            let mut n = 0;
            for key in shuffled {
                if n >= target || taken.len() + 1 == groups.len() {
                    break;
                }
                n += groups[&key].len();
                taken.push(key);
            }
            taken
        }
    };
    let (mut train_rows, mut test_rows) = (Vec::new(), Vec::new());
    for &i in &rows {
        if test.contains(&table.records[i][g]) {
            test_rows.push(i);
        } else {
            train_rows.push(i);
        }
    }
    write_rows(&a.train_out, &table, &train_rows)?;
    write_rows(&a.test_out, &table, &test_rows)?;
    let mut test_sorted = test.clone();
    test_sorted.sort_by(|x, y| {
        x.parse::<f64>().ok().zip(y.parse::<f64>().ok()).map_or(x.cmp(y), |(p, q)| p.total_cmp(&q))
    });
    println!(
        "train: {} rows in {} groups -> {}",
        train_rows.len(),
        groups.len() - test.len(),
        a.train_out.display()
    );
    println!(
        "test:  {} rows in {} groups -> {}",
        test_rows.len(),
        test.len(),
        a.test_out.display()
    );
    println!("test {}: {}", a.group_column, test_sorted.join(","));
    Ok(())
}

fn per_class(a: &SplitArgs, table: &Table, rows: &[usize], n: usize) -> Result<()> {
    let l = table.require(&a.label_column)?;
    let mut by_label: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for &i in rows {
        by_label.entry(table.records[i][l].clone()).or_default().push(i);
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
    write_rows(&a.train_out, table, &train)?;
    write_rows(&a.test_out, table, &test)?;
    println!("train: {} rows ({n} per label) -> {}", train.len(), a.train_out.display());
    println!("test:  {} rows -> {}", test.len(), a.test_out.display());
    Ok(())
}
