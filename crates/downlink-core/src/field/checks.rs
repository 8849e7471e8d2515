//! The checks shared by the types that are read from files, each an `Err` naming the field at
//! fault ([`FieldError`]).

use super::FieldError;

/// `Err` at `path` unless `v` is finite.
pub fn finite(path: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(FieldError::expected(path, "a finite number", number(v)))
    }
}

/// `Err` at `path[i]` for the first entry of `v` that is not finite.
pub fn all_finite(path: &str, v: &[f64]) -> Result<(), FieldError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(FieldError::expected("", "a finite number", number(v[i]))
            .within_index(i)
            .within(path)),
        None => Ok(()),
    }
}

/// `Err` at `path` unless `v` is finite and `> 0`.
pub fn positive(path: &str, v: f64) -> Result<(), FieldError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(FieldError::expected(path, "a finite number > 0", number(v)))
    }
}

/// `Err` at `path` unless `v` is in `[0, 1]`.
pub fn unit_interval(path: &str, v: f64) -> Result<(), FieldError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(FieldError::expected(path, "a number in [0, 1]", number(v)))
    }
}

/// `Err` at `path` unless `got == expected`; `what` names the unit (`entries`, `rows`).
pub fn count(path: &str, expected: usize, got: usize, what: &str) -> Result<(), FieldError> {
    if expected == got {
        Ok(())
    } else {
        Err(FieldError::expected(path, format!("{expected} {what}"), got))
    }
}

/// `Err` unless `names` holds at least `min` names, all different.
pub fn unique_names(path: &str, names: &[String], min: usize) -> Result<(), FieldError> {
    if names.len() < min {
        return Err(FieldError::expected(path, format!("at least {min} names"), names.len()));
    }
    for (i, n) in names.iter().enumerate() {
        if let Some(j) = names[..i].iter().position(|m| m == n) {
            return Err(FieldError::expected(
                "",
                format!("a name different from entry {j}"),
                format!("{n:?}"),
            )
            .within_index(i)
            .within(path));
        }
    }
    Ok(())
}

/// `Err` unless `p` is a probability distribution: every entry finite and `>= 0`, the sum within
/// `tolerance` of 1. The sum is printed with its distance from 1, so that a sum that looks like
/// 1 to six digits still shows why it failed.
pub fn distribution(path: &str, p: &[f64], tolerance: f64) -> Result<(), FieldError> {
    if let Some(i) = p.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        return Err(FieldError::expected("", "a probability (finite, >= 0)", number(p[i]))
            .within_index(i)
            .within(path));
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > tolerance {
        return Err(FieldError::expected(
            path,
            format!("entries summing to 1 (within {tolerance:e})"),
            format!("a sum of {}", sum_text(sum)),
        ));
    }
    Ok(())
}

/// A row sum for a message: the shortest decimal that reads back as `sum`, followed by its
/// distance from 1 when that is small (`0.999999 (off by 1.000e-6)`), so that a sum which
/// looks like 1 still shows why it failed a tolerance.
///
/// ```
/// use downlink_core::field::sum_text;
/// assert_eq!(sum_text(0.95), "0.95");
/// assert_eq!(sum_text(0.999999), "0.999999 (off by 1.000e-6)");
/// ```
pub fn sum_text(sum: f64) -> String {
    let off = (sum - 1.0).abs();
    if off < 1e-3 {
        format!("{sum} (off by {off:.3e})")
    } else {
        number(sum)
    }
}

/// A number for a message: the shortest decimal that reads back as `v`, in scientific notation
/// when it is very large or very small (`1e308`, not 309 digits).
///
/// ```
/// use downlink_core::field::number;
/// assert_eq!(number(0.25), "0.25");
/// assert_eq!(number(-1e308), "-1e308");
/// assert_eq!(number(5e-324), "5e-324");
/// assert_eq!(number(f64::NAN), "NaN");
/// ```
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Each row of `rows` is a distribution over `cols` entries, and there are `n` rows.
pub fn stochastic_rows(
    path: &str,
    rows: &[Vec<f64>],
    n: usize,
    cols: usize,
    tolerance: f64,
) -> Result<(), FieldError> {
    count(path, n, rows.len(), "rows")?;
    for (i, r) in rows.iter().enumerate() {
        let at = |e: FieldError| e.within_index(i).within(path);
        count("", cols, r.len(), "entries").map_err(at)?;
        distribution("", r, tolerance).map_err(at)?;
    }
    Ok(())
}
