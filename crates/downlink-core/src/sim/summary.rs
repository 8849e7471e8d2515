//! The summary of a sweep: means over cells per method, the seed paper's two reference cells,
//! and how often `optimal` beats each baseline cell by cell.

use super::sweep::SweepRow;
use serde::Serialize;

/// Means over a set of cells of one method's figures (cells whose value is NaN, e.g. no
/// boundary, are left out of that mean).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryLine {
    /// Which cells: `"all cells"` or `"switch/error"`.
    pub cells: String,
    /// Method name.
    pub method: String,
    /// Mean gap variance (images^2).
    pub gap_variance: f64,
    /// Mean ER (bits).
    pub expected_residual_entropy_bits: f64,
    /// Mean realised residual entropy (bits).
    pub realised_residual_entropy_bits: f64,
    /// Mean label error.
    pub label_error: f64,
    /// Mean boundary distance (images).
    pub boundary_distance: f64,
}

/// `optimal` against one baseline, cell by cell.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Versus {
    /// The baseline.
    pub baseline: String,
    /// Cells where both ran.
    pub cells: usize,
    /// Cells where optimal's mean realised residual entropy is lower.
    pub lower_realised_entropy: usize,
    /// Cells where optimal's mean label error is no higher.
    pub label_error_no_higher: usize,
}

/// The whole summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepSummary {
    /// All cells, then the cells nearest 0.1/0.1 and 0.33/0.33 (within 0.011) when present.
    pub lines: Vec<SummaryLine>,
    /// Optimal against every other method, when optimal ran.
    pub versus: Vec<Versus>,
}

/// Summarises `rows` of a sweep.
///
/// # Complexity
/// `O(rows^2)` for the cell-by-cell comparison (a 25 x 25 x 4 sweep has 2,500 rows).
pub fn summarise(rows: &[SweepRow]) -> SweepSummary {
    let mut methods: Vec<&str> = Vec::new();
    for r in rows {
        if !methods.contains(&r.method.as_str()) {
            methods.push(&r.method);
        }
    }
    let mut lines = Vec::new();
    let mut add = |label: String, keep: &dyn Fn(&SweepRow) -> bool| {
        for m in &methods {
            let v: Vec<&SweepRow> = rows.iter().filter(|r| r.method == *m && keep(r)).collect();
            if v.is_empty() {
                continue;
            }
            let mean = |f: fn(&SweepRow) -> f64| {
                let xs: Vec<f64> = v.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
                xs.iter().sum::<f64>() / xs.len().max(1) as f64
            };
            lines.push(SummaryLine {
                cells: label.clone(),
                method: (*m).to_owned(),
                gap_variance: mean(|r| r.gap_variance_mean),
                expected_residual_entropy_bits: mean(|r| r.expected_residual_entropy_bits_mean),
                realised_residual_entropy_bits: mean(|r| r.realised_residual_entropy_bits_mean),
                label_error: mean(|r| r.label_error_mean),
                boundary_distance: mean(|r| r.boundary_distance_mean),
            });
        }
    };
    add("all cells".into(), &|_| true);
    let near = |x: f64, y: f64| (x - y).abs() < 0.011;
    for (sw, er) in [(0.1, 0.1), (0.33, 0.33)] {
        if let Some(c) = rows.iter().find(|r| near(r.switch, sw) && near(r.error, er)) {
            let (cs, ce) = (c.switch, c.error);
            add(format!("{cs}/{ce}"), &move |r| same(r.switch, cs) && same(r.error, ce));
        }
    }
    let versus = if methods.contains(&"optimal") {
        methods.iter().filter(|m| **m != "optimal").map(|b| versus(rows, b)).collect()
    } else {
        Vec::new()
    };
    SweepSummary { lines, versus }
}

fn versus(rows: &[SweepRow], baseline: &str) -> Versus {
    let mut out = Versus {
        baseline: baseline.to_owned(),
        cells: 0,
        lower_realised_entropy: 0,
        label_error_no_higher: 0,
    };
    for o in rows.iter().filter(|r| r.method == "optimal") {
        let same = |r: &&SweepRow| {
            r.method == baseline && same(r.switch, o.switch) && same(r.error, o.error)
        };
        if let Some(r) = rows.iter().find(same) {
            out.cells += 1;
            out.lower_realised_entropy += usize::from(
                o.realised_residual_entropy_bits_mean < r.realised_residual_entropy_bits_mean,
            );
            out.label_error_no_higher += usize::from(o.label_error_mean <= r.label_error_mean);
        }
    }
    out
}

/// The same grid value: cells are keyed by the exact numbers the sweep ran.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}
