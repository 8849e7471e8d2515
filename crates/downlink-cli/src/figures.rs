//! Figures, always drawn from the data files a run writes (`selection.json`, `sweep.csv`), so
//! that `downlink plot FILE` redraws any of them.

use anyhow::{Context, Result};
use downlink::eval::MethodOutcome;
use downlink::io::{write_atomic, write_set};
use downlink::plot::{
    heatmap_png, heatmap_svg, traverse_png, traverse_svg, Heatmap, TraverseFigure,
};
use downlink::select::Method;
use downlink::sim::sweep::SweepRow;
use downlink::Matrix;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `selection.json` of `downlink simulate`: the core's selection fields, plus everything the
/// figure needs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SimulationRecord {
    pub method: Method,
    pub budget: usize,
    pub selected: Vec<usize>,
    pub expected_residual_entropy_bits: f64,
    pub prior_residual_entropy_bits: f64,
    pub seed: u64,
    pub states: usize,
    pub length: usize,
    pub switch: f64,
    pub error: f64,
    pub assumed_switch: f64,
    pub assumed_error: f64,
    pub state_names: Vec<String>,
    pub truth: Vec<usize>,
    pub obs: Vec<usize>,
    pub posterior: Vec<Vec<f64>>,
    pub viterbi: Vec<usize>,
    pub comparison: Option<Method>,
    pub outcomes: Vec<MethodOutcome>,
}

/// Files of an output set, by name, in memory until they are written together.
pub type Files = Vec<(String, Vec<u8>)>;

/// `stem.svg` and `stem.png`.
pub fn pair(stem: &str, svg: String, png: Vec<u8>) -> Files {
    vec![(format!("{stem}.svg"), svg.into_bytes()), (format!("{stem}.png"), png)]
}

/// Writes `files` into `dir` each atomically, one after another (`plot`, which may write into
/// the folder of its own input).
pub fn write_each(dir: &Path, files: &Files) -> Result<Vec<PathBuf>> {
    files
        .iter()
        .map(|(name, bytes)| {
            let path = dir.join(name);
            write_atomic(&path, bytes)?;
            Ok(path)
        })
        .collect()
}

/// Writes `files` into `dir` as one set ([`write_set`]): a reader sees the old set or the new
/// one, never a mixture.
pub fn write_all(dir: &Path, files: &Files) -> Result<Vec<PathBuf>> {
    let refs: Vec<(&str, &[u8])> = files.iter().map(|(n, b)| (n.as_str(), b.as_slice())).collect();
    write_set(dir, &refs)?;
    Ok(files.iter().map(|(n, _)| dir.join(n)).collect())
}

/// The Fig. 3-style figure of a simulation record.
pub fn traverse_figure(r: &SimulationRecord) -> Result<TraverseFigure> {
    let posterior = Matrix::from_rows(&r.posterior).context("selection.json: ragged posterior")?;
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

/// Draws `figure.svg` / `figure.png` from a record.
pub fn draw_simulation(r: &SimulationRecord) -> Result<Files> {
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

/// log2 of the ratio, so that "half" and "double" sit symmetrically about 0; NaN unless both
/// are positive.
fn log2_ratio(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let ratio = |x: &f64, y: &f64| if *x > 0.0 && *y > 0.0 { (x / y).log2() } else { f64::NAN };
    a.iter().zip(b).map(|(p, q)| p.iter().zip(q).map(|(x, y)| ratio(x, y)).collect()).collect()
}

/// Heat maps of every figure of merit for every method, and the ratio optimal / periodic.
pub fn draw_sweep(rows: &[SweepRow]) -> Result<Files> {
    let Some(first) = rows.first() else {
        anyhow::bail!("no sweep rows to draw");
    };
    let grid = Grid::new(rows);
    let setting = format!("T = {}, k = {}, {} per cell", first.length, first.budget, first.trials);
    let has = |name: &str| grid.methods.iter().any(|x| x == name);
    let mut written = Vec::new();
    for m in &MERITS {
        for method in &grid.methods {
            let title = format!("{} · {method} · {setting}", m.title);
            let map = grid.heatmap(
                title,
                format!("{} ({})", m.what, m.unit),
                grid.values(method, m.get),
                None,
            );
            let stem = format!("{}_{method}", m.key);
            written.extend(pair(&stem, heatmap_svg(&map)?, heatmap_png(&map)?));
        }
        if m.ratio && has("optimal") && has("periodic") {
            let values =
                log2_ratio(&grid.values("optimal", m.get), &grid.values("periodic", m.get));
            let title = format!("{} · optimal / periodic · {setting}", m.title);
            let label = "log2(optimal / periodic): 0 = equal, -1 = optimal halves it".to_owned();
            let map = grid.heatmap(title, label, values, Some(0.0));
            let stem = format!("{}_ratio_optimal_periodic", m.key);
            written.extend(pair(&stem, heatmap_svg(&map)?, heatmap_png(&map)?));
        }
    }
    Ok(written)
}
