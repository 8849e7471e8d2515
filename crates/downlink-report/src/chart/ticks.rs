//! Tick positions and number labels of every axis and colour bar.

/// A "nice" step (1, 2, 2.5 or 5 times a power of ten): the smallest one that puts at most
/// `max_ticks` steps in `span`. `1` for an empty, negative or non-finite span.
///
/// ```
/// use downlink_report::chart::ticks::nice_step;
/// assert_eq!(nice_step(60.0, 12), 5.0); // 60 / 12 = 5 exactly
/// assert_eq!(nice_step(1000.0, 12), 100.0); // 83.3 rounds up to 100
/// assert_eq!(nice_step(12.0, 5), 2.5); // 2.4 rounds up to 2.5
/// assert_eq!(nice_step(0.0, 5), 1.0);
/// ```
pub fn nice_step(span: f64, max_ticks: usize) -> f64 {
    step_from(span, max_ticks, &[1.0, 2.0, 2.5, 5.0])
}

/// The smallest of `multiples` times a power of ten (or ten times the largest power) with
/// `span / step <= max_ticks`.
fn step_from(span: f64, max_ticks: usize, multiples: &[f64]) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let max = max_ticks.max(1) as f64;
    let mag = 10f64.powf((span / max).log10().floor());
    multiples.iter().map(|m| m * mag).find(|s| span / s <= max * (1.0 + 1e-9)).unwrap_or(10.0 * mag)
}

/// Nice tick values ([`nice_step`] apart) inside `[lo, hi]`, at most about `max_ticks + 1` of
/// them; `[lo]` when the range is empty or not finite.
///
/// ```
/// use downlink_report::chart::ticks::nice_ticks;
/// assert_eq!(nice_ticks(0.0, 1.0, 5), vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
/// assert_eq!(nice_ticks(3.0, 3.0, 5), vec![3.0]);
/// ```
pub fn nice_ticks(lo: f64, hi: f64, max_ticks: usize) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return vec![lo];
    }
    let step = nice_step(span, max_ticks);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    // Snap values like 1e-17 back onto zero.
    (first..=last)
        .map(|i| i as f64 * step)
        .map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v })
        .collect()
}

/// Ticks for image indices `first..=last`: the multiples of a step of 1, 2 or 5 times a power
/// of ten in that range, at most about `max_ticks + 1` of them.
///
/// ```
/// use downlink_report::chart::ticks::index_ticks;
/// // 29 / 5 < 10 steps; 84 / 5 > 10, so the next step, 10.
/// assert_eq!(index_ticks(0, 29, 10), vec![0, 5, 10, 15, 20, 25]);
/// assert_eq!(index_ticks(103, 187, 10), vec![110, 120, 130, 140, 150, 160, 170, 180]);
/// assert_eq!(index_ticks(7, 7, 10), vec![7]);
/// ```
pub fn index_ticks(first: usize, last: usize, max_ticks: usize) -> Vec<usize> {
    if last <= first {
        return vec![first];
    }
    let step = step_from((last - first) as f64, max_ticks, &[1.0, 2.0, 5.0]).round().max(1.0);
    let step = step as usize;
    match first.div_ceil(step).checked_mul(step) {
        Some(start) => (start..=last).step_by(step).collect(),
        None => vec![first],
    }
}

/// The fewest decimals (at most 6) that write every value of `values` exactly, to within a
/// billionth of its magnitude; `None` if 6 are not enough.
///
/// ```
/// use downlink_report::chart::ticks::decimals;
/// assert_eq!(decimals(&[0.05, 0.1, 0.15]), Some(2));
/// assert_eq!(decimals(&[1.0 / 3.0]), None);
/// ```
pub fn decimals(values: &[f64]) -> Option<usize> {
    (0..=6).find(|&p| {
        values.iter().all(|v| {
            let r = format!("{v:.p$}").parse::<f64>().unwrap_or(f64::NAN);
            (r - v).abs() <= 1e-9 * v.abs() || (r - v).abs() < 1e-12
        })
    })
}

/// Labels for `values`: all with the same decimals when at most 4 write them exactly (a grid
/// like 0.05, 0.10, 0.15), otherwise each with three significant digits ([`short`]).
///
/// ```
/// use downlink_report::chart::ticks::labels;
/// assert_eq!(labels(&[0.0, 0.5]), vec!["0.0", "0.5"]);
/// assert_eq!(labels(&[0.01, 0.01 * 1.08f64.powi(7)]), vec!["0.0100", "0.0171"]);
/// ```
pub fn labels(values: &[f64]) -> Vec<String> {
    match decimals(values) {
        Some(p) if p <= 4 => values.iter().map(|&v| fixed(v, p)).collect(),
        _ => values.iter().map(|&v| short(v)).collect(),
    }
}

/// One number for a tick or a note: as few decimals as write it exactly (up to 4), else
/// [`short`].
///
/// ```
/// use downlink_report::chart::ticks::number;
/// assert_eq!(number(10.0), "10");
/// assert_eq!(number(2.5), "2.5");
/// assert_eq!(number(1.0 / 3.0), "0.333");
/// ```
pub fn number(v: f64) -> String {
    labels(&[v]).remove(0)
}

/// `v` with `p` decimals, without a negative zero.
///
/// ```
/// assert_eq!(downlink_report::chart::ticks::fixed(-0.0001, 2), "0.00");
/// ```
pub fn fixed(v: f64, p: usize) -> String {
    let s = format!("{v:.p$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s[1..].to_owned()
    } else {
        s
    }
}

/// `v` with three significant digits (scientific notation outside `[1e-3, 1e5)`).
///
/// ```
/// use downlink_report::chart::ticks::short;
/// assert_eq!(short(1234.6), "1235");
/// assert_eq!(short(0.012345), "0.0123");
/// assert_eq!(short(2.5e-5), "2.50e-5");
/// assert_eq!(short(9.99999), "10.0");
/// ```
pub fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let p = (2 - a.log10().floor() as i32).max(0) as usize;
    let s = fixed(v, p);
    // 9.9996 rounds up to 10.00: one decimal fewer keeps three significant digits.
    match s.parse::<f64>() {
        Ok(r) if p > 0 && r.abs() >= 10f64.powi(a.log10().floor() as i32 + 1) => fixed(v, p - 1),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_and_labels() {
        // Cases of the former plot/text.rs and report/svg.rs tests, worked out by hand.
        approx::assert_abs_diff_eq!(nice_step(30.0, 5), 10.0, epsilon = 1e-12);
        approx::assert_abs_diff_eq!(nice_step(f64::NAN, 5), 1.0, epsilon = 1e-12);
        assert_eq!(index_ticks(0, 2999, 10).len(), 6);
        assert_eq!(index_ticks(5, 1, 10), vec![5]);
        assert_eq!(decimals(&[1.0, 2.0]), Some(0));
        assert_eq!(decimals(&[0.2, 0.4, 0.6000000000000001]), Some(1));
        assert_eq!(decimals(&[0.1, 0.1 * 1.08]), Some(3));
        assert_eq!(decimals(&[0.4 + 2.0 * 0.15 + 1.5 * 0.05, 0.775, 1.0]), Some(3));
        assert_eq!(short(-0.99999), "-1.00");
        assert_eq!(number(0.0), "0");
    }
}
