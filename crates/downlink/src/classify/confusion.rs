//! The confusion matrix `counts[true][predicted]` and its row-normalised form
//! `P(predicted | true)`, the seed paper's emission matrix.

use super::ClassifyError;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Counts of (true class, predicted class) pairs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ConfusionMatrix {
    /// Class names, in label order.
    pub classes: Vec<String>,
    /// `counts[t][p]` = number of samples of true class `t` predicted as `p`; `k x k`.
    pub counts: Vec<Vec<usize>>,
}

impl ConfusionMatrix {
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
    /// use downlink::classify::ConfusionMatrix;
    /// use approx::assert_abs_diff_eq;
    /// let names = vec!["rock".to_string(), "sand".to_string()];
    /// let cm = ConfusionMatrix::from_predictions(names, &[0, 0, 0, 1], &[0, 0, 1, 1]).unwrap();
    /// assert_eq!(cm.counts, vec![vec![2, 1], vec![0, 1]]);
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
    /// [`ClassifyError::LengthMismatch`] when `counts` is not `k x k`.
    ///
    /// # Complexity
    /// `O(k^2)`.
    ///
    /// ```
    /// use downlink::classify::ConfusionMatrix;
    /// use approx::assert_abs_diff_eq;
    /// let cm = ConfusionMatrix {
    ///     classes: vec!["rock".into(), "sand".into()],
    ///     counts: vec![vec![8, 2], vec![0, 10]],
    /// };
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
        if self.counts.len() != k {
            return Err(ClassifyError::LengthMismatch {
                what: "confusion matrix rows",
                expected: k,
                got: self.counts.len(),
            });
        }
        if let Some(r) = self.counts.iter().find(|r| r.len() != k) {
            return Err(ClassifyError::LengthMismatch {
                what: "confusion matrix columns",
                expected: k,
                got: r.len(),
            });
        }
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
/// use downlink::classify::ConfusionMatrix;
/// let cm = ConfusionMatrix {
///     classes: vec!["rock".into(), "sand".into()],
///     counts: vec![vec![8, 2], vec![0, 10]],
/// };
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
