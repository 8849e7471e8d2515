//! The confusion matrix `counts[true][predicted]` and its row-normalised form
//! `P(predicted | true)`, the seed paper's emission matrix.

use super::ClassifyError;
use downlink_core::field::{count, unique_names, FieldError};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Counts of (true class, predicted class) pairs: `k` different class names and a `k x k` table
/// whose total fits in a `usize`. Built by [`ConfusionMatrix::new`] or
/// [`ConfusionMatrix::from_predictions`]; deserialisation goes through [`ConfusionMatrix::new`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "ConfusionRaw")]
pub struct ConfusionMatrix {
    classes: Vec<String>,
    counts: Vec<Vec<usize>>,
}

/// The serialised form of a [`ConfusionMatrix`], checked by [`ConfusionMatrix::new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ConfusionRaw {
    classes: Vec<String>,
    counts: Vec<Vec<usize>>,
}

impl TryFrom<ConfusionRaw> for ConfusionMatrix {
    type Error = FieldError;

    fn try_from(c: ConfusionRaw) -> Result<Self, FieldError> {
        ConfusionMatrix::new(c.classes, c.counts)
    }
}

impl ConfusionMatrix {
    /// A checked confusion matrix: at least one class, names all different, `counts` `k x k`
    /// (`counts[t][p]` = samples of true class `t` predicted as `p`) with a total that fits in a
    /// `usize`.
    ///
    /// ```
    /// use downlink_texture::classify::ConfusionMatrix;
    /// let names = vec!["rock".to_string(), "sand".to_string()];
    /// let cm = ConfusionMatrix::new(names.clone(), vec![vec![8, 2], vec![0, 10]]).unwrap();
    /// assert_eq!(cm.total(), 20);
    /// let e = ConfusionMatrix::new(names, vec![vec![8, 2]]).unwrap_err();
    /// assert_eq!(e.to_string(), "counts: expected 2 rows (one per class), got 1");
    /// ```
    pub fn new(classes: Vec<String>, counts: Vec<Vec<usize>>) -> Result<Self, FieldError> {
        unique_names("classes", &classes, 1)?;
        let k = classes.len();
        count("counts", k, counts.len(), "rows (one per class)")?;
        let mut total = 0usize;
        for (t, row) in counts.iter().enumerate() {
            count("", k, row.len(), "entries (one per class)")
                .map_err(|e| e.within_index(t).within("counts"))?;
            total = row.iter().try_fold(total, |a, &n| a.checked_add(n)).ok_or_else(|| {
                FieldError::expected("counts", "a total that fits in 64 bits", "more")
            })?;
        }
        Ok(Self { classes, counts })
    }

    /// Class names, in label order.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    /// `counts[t][p]` = number of samples of true class `t` predicted as `p`; `k x k`.
    pub fn counts(&self) -> &[Vec<usize>] {
        &self.counts
    }

    /// The frequency of each true class among the samples, `P(class)` (rows summed, divided by
    /// the total); a class without samples gets the smallest positive share `1 / (n + 1)` so
    /// that it can still be divided by. Uniform for an empty matrix.
    pub fn class_frequencies(&self) -> Vec<f64> {
        let rows: Vec<f64> = self.counts.iter().map(|r| r.iter().sum::<usize>() as f64).collect();
        let n: f64 = rows.iter().sum();
        if n == 0.0 {
            return vec![1.0 / rows.len().max(1) as f64; rows.len()];
        }
        rows.iter().map(|&r| if r > 0.0 { r / n } else { 1.0 / (n + 1.0) }).collect()
    }

    /// Tallies `truth[i]` against `predicted[i]`.
    ///
    /// # Errors
    /// [`ClassifyError::LengthMismatch`] when the two slices differ in length;
    /// [`ClassifyError::LabelOutOfRange`] for an index `>= classes.len()`.
    ///
    /// # Complexity
    /// `O(n + k^2)`.
    ///
    /// ```
    /// use downlink_texture::classify::ConfusionMatrix;
    /// use approx::assert_abs_diff_eq;
    /// let names = vec!["rock".to_string(), "sand".to_string()];
    /// let cm = ConfusionMatrix::from_predictions(names, &[0, 0, 0, 1], &[0, 0, 1, 1]).unwrap();
    /// assert_eq!(cm.counts(), [vec![2, 1], vec![0, 1]]);
    /// assert_abs_diff_eq!(cm.accuracy(), 0.75, epsilon = 1e-15); // 3 of 4 on the diagonal
    /// ```
    pub fn from_predictions(
        classes: Vec<String>,
        truth: &[usize],
        predicted: &[usize],
    ) -> Result<Self, ClassifyError> {
        if predicted.len() != truth.len() {
            return Err(ClassifyError::LengthMismatch {
                what: "predictions (one per true label)",
                expected: truth.len(),
                got: predicted.len(),
            });
        }
        let k = classes.len();
        let mut counts = vec![vec![0; k]; k];
        for (i, (&t, &p)) in truth.iter().zip(predicted).enumerate() {
            for l in [t, p] {
                if l >= k {
                    return Err(ClassifyError::LabelOutOfRange { sample: i, label: l, classes: k });
                }
            }
            counts[t][p] += 1;
        }
        Ok(Self { classes, counts })
    }

    /// Number of samples counted.
    pub fn total(&self) -> usize {
        self.counts.iter().flatten().sum()
    }

    /// Fraction on the diagonal, `sum_t counts[t][t] / sum counts`; `0.0` when empty.
    pub fn accuracy(&self) -> f64 {
        let total = self.total();
        if total == 0 {
            return 0.0;
        }
        let diag: usize = self.counts.iter().enumerate().filter_map(|(t, r)| r.get(t)).sum();
        diag as f64 / total as f64
    }

    /// `P(predicted = p | true = t) = (counts[t][p] + c) / (sum_q counts[t][q] + k c)` with
    /// pseudocount `c`: every row sums to 1, and with `c > 0` no entry is zero (an emission
    /// matrix with a zero would make a classifier output "impossible" under the HMM). A row with
    /// no samples and `c = 0` is uniform.
    ///
    /// # Errors
    /// [`ClassifyError::InvalidParameter`] for a pseudocount that is negative or not finite;
    ///
    /// # Complexity
    /// `O(k^2)`.
    ///
    /// ```
    /// use downlink_texture::classify::ConfusionMatrix;
    /// use approx::assert_abs_diff_eq;
    /// let cm =
    ///     ConfusionMatrix::new(vec!["rock".into(), "sand".into()], vec![vec![8, 2], vec![0, 10]])
    ///         .unwrap();
    /// let b = cm.row_normalised(1.0).unwrap();
    /// // Row 0: (8 + 1, 2 + 1) / (10 + 2); row 1: (0 + 1, 10 + 1) / (10 + 2).
    /// assert_abs_diff_eq!(b[0][0], 0.75, epsilon = 1e-15);
    /// assert_abs_diff_eq!(b[1][0], 1.0 / 12.0, epsilon = 1e-15);
    /// ```
    pub fn row_normalised(&self, pseudocount: f64) -> Result<Vec<Vec<f64>>, ClassifyError> {
        if !(pseudocount.is_finite() && pseudocount >= 0.0) {
            return Err(ClassifyError::InvalidParameter {
                name: "pseudocount",
                reason: format!("must be finite and >= 0, got {pseudocount}"),
            });
        }
        let k = self.classes.len();
        Ok(self
            .counts
            .iter()
            .map(|row| {
                let total = row.iter().sum::<usize>() as f64 + k as f64 * pseudocount;
                if total > 0.0 {
                    row.iter().map(|&n| (n as f64 + pseudocount) / total).collect()
                } else {
                    vec![1.0 / k as f64; k]
                }
            })
            .collect())
    }
}

/// An aligned text table: one row per true class, one column per predicted class, and the row
/// totals.
///
/// ```
/// use downlink_texture::classify::ConfusionMatrix;
/// let cm =
///     ConfusionMatrix::new(vec!["rock".into(), "sand".into()], vec![vec![8, 2], vec![0, 10]])
///         .unwrap();
/// let expected = "\
/// true \\ predicted  rock  sand  total
/// rock                 8     2     10
/// sand                 0    10     10
/// ";
/// assert_eq!(cm.to_string(), expected);
/// ```
impl fmt::Display for ConfusionMatrix {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        const CORNER: &str = "true \\ predicted";
        let first = self.classes.iter().map(|c| c.chars().count()).max().unwrap_or(0);
        let first = first.max(CORNER.len());
        let totals: Vec<usize> = self.counts.iter().map(|r| r.iter().sum()).collect();
        let widths: Vec<usize> = self
            .classes
            .iter()
            .enumerate()
            .map(|(p, name)| {
                let numbers = self
                    .counts
                    .iter()
                    .filter_map(|r| r.get(p))
                    .map(|n| n.to_string().len())
                    .max()
                    .unwrap_or(1);
                name.chars().count().max(numbers)
            })
            .collect();
        let total_width =
            totals.iter().map(|n| n.to_string().len()).max().unwrap_or(1).max("total".len());
        write!(f, "{CORNER:<first$}")?;
        for (name, w) in self.classes.iter().zip(&widths) {
            write!(f, "  {name:>w$}")?;
        }
        writeln!(f, "  {:>total_width$}", "total")?;
        for (t, row) in self.counts.iter().enumerate() {
            let name = self.classes.get(t).map_or("?", |s| s.as_str());
            write!(f, "{name:<first$}")?;
            for (p, w) in widths.iter().enumerate() {
                match row.get(p) {
                    Some(n) => write!(f, "  {n:>w$}")?,
                    None => write!(f, "  {:>w$}", "-")?,
                }
            }
            writeln!(f, "  {:>total_width$}", totals[t])?;
        }
        Ok(())
    }
}
