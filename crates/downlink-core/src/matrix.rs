//! A small dense row-major matrix of `f64`, enough for stochastic matrices and per-image
//! likelihood tables. No linear-algebra crate is pulled in for this: every operation the HMM
//! needs is a row access or a `d x d` product with `d` in the single digits.

use crate::field::{all_finite, FieldError};
use serde::{Deserialize, Serialize};

/// Dense row-major matrix.
///
/// Deserialisation (`{"rows": R, "cols": C, "data": [...]}`) goes through [`Matrix::new`], so a
/// matrix read from a file is rectangular and finite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MatrixRaw")]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

/// The serialised form of a [`Matrix`], checked by [`Matrix::new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MatrixRaw {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

impl TryFrom<MatrixRaw> for Matrix {
    type Error = FieldError;

    fn try_from(m: MatrixRaw) -> Result<Self, FieldError> {
        Matrix::new(m.rows, m.cols, m.data)
    }
}

impl Matrix {
    /// A checked `rows x cols` matrix from row-major `data`: `data` must hold exactly
    /// `rows * cols` entries, all finite.
    ///
    /// ```
    /// use downlink_core::Matrix;
    /// let m = Matrix::new(2, 1, vec![0.5, 2.0]).unwrap();
    /// approx::assert_abs_diff_eq!(m.get(1, 0), 2.0, epsilon = 0.0);
    /// let e = Matrix::new(2, 2, vec![0.5, 2.0]).unwrap_err();
    /// assert_eq!(e.to_string(), "data: expected 4 entries (2 x 2), got 2");
    /// let e = Matrix::new(1, 2, vec![0.5, f64::NAN]).unwrap_err();
    /// assert_eq!(e.to_string(), "data[1]: expected a finite number, got NaN");
    /// ```
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, FieldError> {
        let expected = rows.checked_mul(cols).ok_or_else(|| {
            FieldError::expected(
                "rows",
                format!("a size whose product with cols = {cols} fits in memory"),
                rows,
            )
        })?;
        if data.len() != expected {
            return Err(FieldError::expected(
                "data",
                format!("{expected} entries ({rows} x {cols})"),
                data.len(),
            ));
        }
        all_finite("data", &data)?;
        Ok(Self { rows, cols, data })
    }

    /// A `rows x cols` matrix of zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    /// The `d x d` symmetric stochastic matrix with `diag` on the diagonal and
    /// `(1 - diag) / (d - 1)` elsewhere (the seed paper's symmetric transition and emission
    /// models). `d` must be at least 2.
    ///
    /// ```
    /// let m = downlink_core::Matrix::symmetric_stochastic(3, 0.8);
    /// approx::assert_abs_diff_eq!(m.get(0, 2), 0.1, epsilon = 1e-15);
    /// approx::assert_abs_diff_eq!(m.row(1).iter().sum::<f64>(), 1.0, epsilon = 1e-15);
    /// ```
    pub fn symmetric_stochastic(d: usize, diag: f64) -> Self {
        let off = (1.0 - diag) / (d.max(2) - 1) as f64;
        let mut m = Self::zeros(d, d);
        for i in 0..d {
            for j in 0..d {
                m.set(i, j, if i == j { diag } else { off });
            }
        }
        m
    }

    /// Builds a matrix from row-major data. Returns `None` when `data.len() != rows * cols`.
    pub fn from_vec(rows: usize, cols: usize, data: Vec<f64>) -> Option<Self> {
        (data.len() == rows * cols).then_some(Self { rows, cols, data })
    }

    /// Builds a matrix from a slice of rows. Returns `None` for ragged rows or no rows.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Option<Self> {
        let cols = rows.first()?.as_ref().len();
        let mut data = Vec::with_capacity(rows.len() * cols);
        for r in rows {
            let r = r.as_ref();
            if r.len() != cols {
                return None;
            }
            data.extend_from_slice(r);
        }
        Some(Self { rows: rows.len(), cols, data })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// Sets entry `(i, j)`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i * self.cols + j] = v;
    }

    /// Row `i` as a slice.
    #[inline]
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Row `i` as a mutable slice.
    #[inline]
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// All entries, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// All entries, row-major, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// Rows as owned vectors (for serialisation).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.rows).map(|i| self.row(i).to_vec()).collect()
    }
}
