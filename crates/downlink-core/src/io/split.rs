//! Train/test splits of a manifest by whole groups (e.g. sites), never at random by row:
//! neighbouring frames of one site are near duplicates, so a row-wise split would score a
//! classifier on near copies of its training images.
//!
//! [`split_table`] is `O(n log n)` in the rows; every draw comes from a ChaCha8 generator seeded
//! with [`SplitParams::seed`], so the same seed gives the same split.
//!
//! ```
//! use downlink_core::io::{split_table, SplitParams, SplitRule, Table};
//! let table = Table {
//!     file: "m.csv".into(),
//!     header_line: 1,
//!     header: vec!["file".into(), "site".into(), "label".into()],
//!     lines: (2..8).collect(),
//!     records: [("a", "1"), ("b", "1"), ("c", "2"), ("d", "2"), ("e", "3"), ("f", "3")]
//!         .iter()
//!         .map(|(f, s)| vec![f.to_string(), s.to_string(), "soil".into()])
//!         .collect(),
//! };
//! let rule = SplitRule::Groups(vec!["2".into()]);
//! let split = split_table(&table, &SplitParams { rule, ..SplitParams::default() }).unwrap();
//! assert_eq!((split.train, split.test), (vec![0, 1, 4, 5], vec![2, 3]));
//! assert_eq!(split.train_groups, Some(2));
//! ```

use super::{IoError, Table};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use std::collections::BTreeMap;

/// How the test rows are chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum SplitRule {
    /// Whole groups drawn at random until this fraction of the rows (in `(0, 1)`) is reached;
    /// at least one group stays for training.
    Fraction(f64),
    /// These groups (each must occur).
    Groups(Vec<String>),
    /// `n` random rows of every label for training, the rest for testing (the KTH-TIPS
    /// protocol); groups are not used.
    PerClass(usize),
}

/// Parameters of [`split_table`]; the defaults are those of `downlink texture split`.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitParams {
    /// Column whose values are kept together (default `site`).
    pub group_column: String,
    /// Column with the class label (default `label`), for `exclude_labels` and
    /// [`SplitRule::PerClass`].
    pub label_column: String,
    /// Rows with these labels are dropped first; each must occur (default none).
    pub exclude_labels: Vec<String>,
    /// How the test rows are chosen (default a quarter of the rows, by whole groups).
    pub rule: SplitRule,
    /// Seed of the draw (default 0).
    pub seed: u64,
}

impl Default for SplitParams {
    fn default() -> Self {
        Self {
            group_column: "site".into(),
            label_column: "label".into(),
            exclude_labels: Vec::new(),
            rule: SplitRule::Fraction(0.25),
            seed: 0,
        }
    }
}

/// A split: 0-based rows of the table, ascending.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DatasetSplit {
    /// Training rows.
    pub train: Vec<usize>,
    /// Test rows.
    pub test: Vec<usize>,
    /// Number of training groups (`None` for [`SplitRule::PerClass`]).
    pub train_groups: Option<usize>,
    /// The test groups, in numeric order when they are numbers, else in text order (empty for
    /// [`SplitRule::PerClass`]).
    pub test_groups: Vec<String>,
}

/// Splits the rows of `table` by `params`.
///
/// # Errors
/// [`IoError::Parse`] naming the file and the column: a missing column, an excluded label or a
/// test group that does not occur, fewer than two groups, a fraction outside `(0, 1)`, or a
/// label with too few rows for [`SplitRule::PerClass`].
pub fn split_table(table: &Table, params: &SplitParams) -> Result<DatasetSplit, IoError> {
    let rows = kept_rows(table, params)?;
    if let SplitRule::PerClass(n) = params.rule {
        let (train, test) = per_class(table, params, &rows, n)?;
        return Ok(DatasetSplit { train, test, train_groups: None, test_groups: Vec::new() });
    }
    let column = &params.group_column;
    let (order, map) = groups(table, column, &rows)?;
    let test = test_groups(table, params, &order, &map, rows.len())?;
    let keys = table.values(column)?;
    let (test_rows, train): (Vec<usize>, Vec<usize>) =
        rows.iter().partition(|&&i| test.iter().any(|g| g == keys[i]));
    Ok(DatasetSplit {
        train,
        test: test_rows,
        train_groups: Some(map.len() - test.len()),
        test_groups: test,
    })
}

impl Table {
    /// The header and the given rows as CSV bytes.
    ///
    /// # Errors
    /// [`IoError::Parse`] for a row index out of range.
    pub fn rows_csv(&self, rows: &[usize]) -> Result<Vec<u8>, IoError> {
        let bad = |m: String| IoError::parse(&self.file, None, None::<&str>, m);
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(&self.header).map_err(|e| bad(e.to_string()))?;
        for &i in rows {
            let r = self.records.get(i).ok_or_else(|| bad(format!("no row {i}")))?;
            w.write_record(r).map_err(|e| bad(e.to_string()))?;
        }
        w.into_inner().map_err(|e| bad(e.to_string()))
    }
}

/// An error of the split of `table` at `column`.
fn split_error(table: &Table, column: &str, message: String) -> IoError {
    IoError::parse(&table.file, None, Some(column), message)
}

/// The rows kept after `exclude_labels`; every excluded label must occur (a typo is an error,
/// not a silently different split).
fn kept_rows(table: &Table, params: &SplitParams) -> Result<Vec<usize>, IoError> {
    if params.exclude_labels.is_empty() {
        return Ok((0..table.len()).collect());
    }
    let labels = table.values(&params.label_column)?;
    if let Some(x) = params.exclude_labels.iter().find(|x| !labels.contains(&x.as_str())) {
        let m = format!("no row has the excluded label {x:?}");
        return Err(split_error(table, &params.label_column, m));
    }
    Ok((0..table.len())
        .filter(|&i| !params.exclude_labels.iter().any(|x| x == labels[i]))
        .collect())
}

/// The rows of each group.
type Groups = BTreeMap<String, Vec<usize>>;

/// Groups in order of first appearance, with their rows.
fn groups(table: &Table, column: &str, rows: &[usize]) -> Result<(Vec<String>, Groups), IoError> {
    let keys = table.values(column)?;
    let mut map: Groups = BTreeMap::new();
    let mut order = Vec::new();
    for &i in rows {
        if !map.contains_key(keys[i]) {
            order.push(keys[i].to_owned());
        }
        map.entry(keys[i].to_owned()).or_default().push(i);
    }
    if map.len() < 2 {
        let m = format!("{} group(s); a split needs at least 2", map.len());
        return Err(split_error(table, column, m));
    }
    Ok((order, map))
}

/// The test groups: the given ones, or whole groups drawn at random until the test fraction of
/// the rows is reached (at least one group stays for training).
fn test_groups(
    table: &Table,
    params: &SplitParams,
    order: &[String],
    map: &Groups,
    rows: usize,
) -> Result<Vec<String>, IoError> {
    let column = &params.group_column;
    let fraction = match &params.rule {
        SplitRule::Groups(given) => {
            if let Some(w) = given.iter().find(|w| !map.contains_key(*w)) {
                return Err(split_error(table, column, format!("no test group {w:?}")));
            }
            return Ok(given.clone());
        }
        SplitRule::Fraction(f) => *f,
        SplitRule::PerClass(_) => unreachable!("per-class splits use no groups"),
    };
    if !(fraction > 0.0 && fraction < 1.0) {
        let m = format!("the test fraction must be strictly between 0 and 1, got {fraction}");
        return Err(split_error(table, column, m));
    }
    let mut shuffled = order.to_vec();
    shuffled.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(params.seed));
    let target = (fraction * rows as f64).round() as usize;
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

/// `n` random rows of every label for training, the rest for testing.
fn per_class(
    table: &Table,
    params: &SplitParams,
    rows: &[usize],
    n: usize,
) -> Result<(Vec<usize>, Vec<usize>), IoError> {
    let labels = table.values(&params.label_column)?;
    let mut by_label: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for &i in rows {
        by_label.entry(labels[i]).or_default().push(i);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(params.seed);
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (label, mut idx) in by_label {
        if idx.len() <= n {
            let m = format!(
                "label {label:?} has {} rows; {n} for training per class leaves none to test",
                idx.len()
            );
            return Err(split_error(table, &params.label_column, m));
        }
        idx.shuffle(&mut rng);
        train.extend_from_slice(&idx[..n]);
        test.extend_from_slice(&idx[n..]);
    }
    train.sort_unstable();
    test.sort_unstable();
    Ok((train, test))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(sites: &[&str], labels: &[&str]) -> Table {
        Table {
            file: "m.csv".into(),
            header_line: 1,
            header: vec!["file".into(), "site".into(), "label".into()],
            lines: (2..2 + sites.len()).collect(),
            records: sites
                .iter()
                .zip(labels)
                .enumerate()
                .map(|(i, (s, l))| vec![format!("{i}.png"), s.to_string(), l.to_string()])
                .collect(),
        }
    }

    #[test]
    fn groups_are_never_split_and_the_draw_is_seeded() {
        let sites: Vec<String> = (0..40).map(|i| (i / 4).to_string()).collect();
        let s: Vec<&str> = sites.iter().map(String::as_str).collect();
        let t = table(&s, &["soil"; 40]);
        let a = split_table(&t, &SplitParams { seed: 3, ..SplitParams::default() }).unwrap();
        let b = split_table(&t, &SplitParams { seed: 3, ..SplitParams::default() }).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.test.len(), 12); // ceil to whole groups of 4: 0.25 x 40 = 10 -> 12
        for &i in &a.test {
            assert!(a.test_groups.contains(&sites[i]));
            assert!(a.train.iter().all(|&j| sites[j] != sites[i]));
        }
        assert_eq!(a.train.len() + a.test.len(), 40);
    }

    #[test]
    fn mistakes_name_the_column() {
        let t = table(&["1", "1", "2"], &["soil", "sand", "soil"]);
        let p = SplitParams { exclude_labels: vec!["rock".into()], ..SplitParams::default() };
        let e = split_table(&t, &p).unwrap_err().to_string();
        assert!(e.contains("m.csv") && e.contains("label") && e.contains("\"rock\""), "{e}");
        let p = SplitParams { rule: SplitRule::Fraction(1.0), ..SplitParams::default() };
        assert!(split_table(&t, &p).unwrap_err().to_string().contains("strictly between"));
        let p = SplitParams { rule: SplitRule::PerClass(1), ..SplitParams::default() };
        assert!(split_table(&t, &p).unwrap_err().to_string().contains("leaves none to test"));
        let one = table(&["1", "1"], &["soil", "sand"]);
        let e = split_table(&one, &SplitParams::default()).unwrap_err().to_string();
        assert!(e.contains("1 group(s)"), "{e}");
    }

    #[test]
    fn per_class_takes_n_of_every_label() {
        let t = table(&["1"; 6], &["a", "b", "a", "b", "a", "b"]);
        let p = SplitParams { rule: SplitRule::PerClass(2), ..SplitParams::default() };
        let s = split_table(&t, &p).unwrap();
        assert_eq!((s.train.len(), s.test.len()), (4, 2));
        assert_eq!(t.rows_csv(&s.test).unwrap().iter().filter(|&&b| b == b'\n').count(), 3);
    }
}
