//! The figures of the files a run writes, so that any of them can be redrawn from its file: the
//! traverse figure of a `selection.json` ([`draw_simulation`]) and the heat maps of a
//! `sweep.csv` ([`draw_sweep`], the seed paper's Fig. 5 and 6 analogues).

use super::TraverseFigure;
use super::{heatmap_png, heatmap_svg, traverse_png, traverse_svg, Heatmap, PlotError};
use crate::chart::ChartError;
use crate::plan::SimulationRecord;
use downlink_core::sim::sweep::SweepRow;
use downlink_core::Matrix;

/// Files of an output set, by name, in memory until they are written together.
pub type Files = Vec<(String, Vec<u8>)>;

/// `stem.svg` and `stem.png`.
pub fn pair(stem: &str, svg: String, png: Vec<u8>) -> Files {
    vec![(format!("{stem}.svg"), svg.into_bytes()), (format!("{stem}.png"), png)]
}

/// The Fig. 3-style figure of a simulation record.
///
/// # Errors
/// [`PlotError::Chart`] for a posterior whose rows differ in length.
// The assumed and true probabilities are compared as written: the title says whether they differ.
#[allow(clippy::float_cmp)]
pub fn traverse_figure(r: &SimulationRecord) -> Result<TraverseFigure, PlotError> {
    let d = r.posterior.first().map_or(0, Vec::len);
    if let Some(t) = r.posterior.iter().position(|row| row.len() != d) {
        let got = r.posterior[t].len();
        let field = format!("posterior[{t}]");
        return Err(ChartError::LengthMismatch { field, expected: d, got, per: "state" }.into());
    }
    let posterior = Matrix::from_rows(&r.posterior)
        .ok_or_else(|| ChartError::Empty { field: "posterior".into() })?;
    let comparison = r.comparison.and_then(|m| {
        r.outcomes.iter().find(|o| o.method == m).map(|o| (m.name().to_owned(), o.selected.clone()))
    });
    let assumed = if r.assumed_switch != r.switch || r.assumed_error != r.error {
        format!(" (rover assumes {} and {})", r.assumed_switch, r.assumed_error)
    } else {
        String::new()
    };
    Ok(TraverseFigure {
        title: format!(
            "Simulated traverse: {} images, switch {}, error {}{}; {} returned by {} (seed {})",
            r.length,
            r.switch,
            r.error,
            assumed,
            r.budget,
            r.method.name(),
            r.seed
        ),
        state_names: r.state_names.clone(),
        truth: Some(r.truth.clone()),
        classification: r.obs.iter().map(|&o| Some(o)).collect(),
        posterior,
        selected: r.selected.clone(),
        selected_label: r.method.name().to_owned(),
        comparison,
    })
}

/// `figure.svg` and `figure.png` of a record.
///
/// # Errors
/// [`PlotError`] for inconsistent data or a failed drawing.
pub fn draw_simulation(r: &SimulationRecord) -> Result<Files, PlotError> {
    let fig = traverse_figure(r)?;
    Ok(pair("figure", traverse_svg(&fig)?, traverse_png(&fig)?))
}

/// A figure of merit of `sweep.csv`.
struct Merit {
    key: &'static str,
    title: &'static str,
    what: &'static str,
    unit: &'static str,
    get: fn(&SweepRow) -> f64,
    /// Whether a ratio to periodic means anything (periodic's gap variance is 0).
    ratio: bool,
}

const MERITS: [Merit; 5] = [
    Merit {
        key: "gap_variance",
        title: "Gap variance",
        what: "variance of gaps between returned images",
        unit: "images²",
        get: |r| r.gap_variance_mean,
        ratio: false,
    },
    Merit {
        key: "expected_residual_entropy",
        title: "Expected residual entropy",
        what: "expected residual entropy ER",
        unit: "bits",
        get: |r| r.expected_residual_entropy_bits_mean,
        ratio: true,
    },
    Merit {
        key: "realised_residual_entropy",
        title: "Realised residual entropy",
        what: "residual entropy given true labels",
        unit: "bits",
        get: |r| r.realised_residual_entropy_bits_mean,
        ratio: true,
    },
    Merit {
        key: "label_error",
        title: "Posterior label error",
        what: "label error after the return",
        unit: "fraction of images",
        get: |r| r.label_error_mean,
        ratio: true,
    },
    Merit {
        key: "boundary_distance",
        title: "Boundary distance",
        what: "boundary to nearest returned image",
        unit: "images",
        get: |r| r.boundary_distance_mean,
        ratio: true,
    },
];

/// The grid of a sweep: its switch (x) and error (y) values, the methods, and a lookup.
struct Grid<'a> {
    rows: &'a [SweepRow],
    xs: Vec<f64>,
    ys: Vec<f64>,
    methods: Vec<String>,
}

impl<'a> Grid<'a> {
    fn new(rows: &'a [SweepRow]) -> Self {
        let mut xs: Vec<f64> = rows.iter().map(|r| r.switch).collect();
        let mut ys: Vec<f64> = rows.iter().map(|r| r.error).collect();
        for v in [&mut xs, &mut ys] {
            v.sort_by(f64::total_cmp);
            v.dedup();
        }
        let mut methods: Vec<String> = Vec::new();
        for r in rows {
            if !methods.contains(&r.method) {
                methods.push(r.method.clone());
            }
        }
        Self { rows, xs, ys, methods }
    }

    /// `get` of `method` over the grid, rows = error values; NaN where a cell is missing.
    // Grid values are looked up exactly: they are the rows' own values, sorted and deduplicated.
    #[allow(clippy::float_cmp)]
    fn values(&self, method: &str, get: fn(&SweepRow) -> f64) -> Vec<Vec<f64>> {
        let cell = |s: f64, e: f64| {
            self.rows
                .iter()
                .find(|r| r.method == method && r.switch == s && r.error == e)
                .map_or(f64::NAN, get)
        };
        self.ys.iter().map(|&e| self.xs.iter().map(|&s| cell(s, e)).collect()).collect()
    }

    fn heatmap(
        &self,
        title: String,
        colour_label: String,
        values: Vec<Vec<f64>>,
        diverging_at: Option<f64>,
    ) -> Heatmap {
        Heatmap {
            title,
            x_label: "switch probability P(X_t ≠ X_t-1) (per image)".into(),
            y_label: "classifier error probability P(Y_t ≠ X_t)".into(),
            colour_label,
            xs: self.xs.clone(),
            ys: self.ys.clone(),
            values,
            diverging_at,
        }
    }
}

/// Whether no cell of a grid has a value.
fn no_data(values: &[Vec<f64>]) -> bool {
    values.iter().flatten().all(|v| v.is_nan())
}

/// log2 of the ratio, so that "half" and "double" sit symmetrically about 0; NaN unless both
/// are positive.
fn log2_ratio(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let ratio = |x: &f64, y: &f64| if *x > 0.0 && *y > 0.0 { (x / y).log2() } else { f64::NAN };
    a.iter().zip(b).map(|(p, q)| p.iter().zip(q).map(|(x, y)| ratio(x, y)).collect()).collect()
}

/// Heat maps of every figure of merit for every method, and the ratio optimal / periodic. A
/// map with no value in any cell (the boundary distance when no cell has a boundary, switch
/// probability 0; gap variances and ratios at budget 0) is left out, not drawn empty.
///
/// # Errors
/// [`PlotError::Chart`] for no rows or a grid that cannot be drawn.
pub fn draw_sweep(rows: &[SweepRow]) -> Result<Files, PlotError> {
    let Some(first) = rows.first() else {
        return Err(ChartError::Empty { field: "sweep rows".into() }.into());
    };
    let grid = Grid::new(rows);
    let setting = format!("T = {}, k = {}, {} per cell", first.length, first.budget, first.trials);
    let has = |name: &str| grid.methods.iter().any(|x| x == name);
    let mut written = Vec::new();
    for m in &MERITS {
        for method in &grid.methods {
            let title = format!("{} · {method} · {setting}", m.title);
            let unit = format!("{} ({})", m.what, m.unit);
            let values = grid.values(method, m.get);
            if no_data(&values) {
                continue;
            }
            let map = grid.heatmap(title, unit, values, None);
            let stem = format!("{}_{method}", m.key);
            written.extend(pair(&stem, heatmap_svg(&map)?, heatmap_png(&map)?));
        }
        if m.ratio && has("optimal") && has("periodic") {
            let values =
                log2_ratio(&grid.values("optimal", m.get), &grid.values("periodic", m.get));
            if no_data(&values) {
                continue;
            }
            let title = format!("{} · optimal / periodic · {setting}", m.title);
            let label = "log2(optimal / periodic): 0 = equal, -1 = optimal halves it".to_owned();
            let map = grid.heatmap(title, label, values, Some(0.0));
            let stem = format!("{}_ratio_optimal_periodic", m.key);
            written.extend(pair(&stem, heatmap_svg(&map)?, heatmap_png(&map)?));
        }
    }
    Ok(written)
}
