//! `downlink select`: choose the images to return.

use crate::args::{load, select_error, BudgetArgs, ConstraintArgs, MethodName, ModelArgs};
use crate::output::{emit, Output};
use crate::render::{self, ImageRow};
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use downlink::limits::human_bytes;
use downlink::select::RouteOptions;
use downlink::select::{BandStop, BandedReason, Budget, Certificate, Method, Prepared, Route};
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

/// The route of the optimal method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RouteName {
    /// The exact table when its memory estimate fits --max-memory, the banded route otherwise
    Auto,
    /// The exact O(T^2) table (an error when it does not fit --max-memory)
    Exact,
    /// The certified banded route in O(T w) memory
    Banded,
}

impl From<RouteName> for Route {
    fn from(r: RouteName) -> Self {
        match r {
            RouteName::Auto => Route::Auto,
            RouteName::Exact => Route::Exact,
            RouteName::Banded => Route::Banded,
        }
    }
}

/// A size in bytes: a non-negative integer with an optional suffix B, KB, MB, GB, TB (powers of
/// 1000) or KiB, MiB, GiB, TiB (powers of 1024), case-insensitive; a decimal is allowed before a
/// suffix ("1.5GiB").
pub fn parse_bytes(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let mult: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "kb" | "k" => 1e3,
        "mb" | "m" => 1e6,
        "gb" | "g" => 1e9,
        "tb" | "t" => 1e12,
        "kib" => 1024.0,
        "mib" => 1048576.0,
        "gib" => 1073741824.0,
        "tib" => 1099511627776.0,
        other => {
            return Err(format!(
                "unknown size unit {other:?} in {s:?}; use B, KB, MB, GB, KiB, MiB or GiB"
            ))
        }
    };
    let v: f64 = num.parse().map_err(|_| format!("expected a size such as 2GiB, got {s:?}"))?;
    let bytes = v * mult;
    if !bytes.is_finite() || bytes > u64::MAX as f64 {
        return Err(format!("size {s:?} is too large"));
    }
    Ok(bytes.round() as u64)
}

#[derive(Args, Debug)]
#[command(
    about = "Choose the images to return within a budget",
    after_help = "TRAVERSE.csv: header row, one row per image in traverse order (row i is image i, \
                  0-based). Column `obs` (a symbol name) or `lik_<state>` columns; optional `id`, \
                  a cost column (positive integers; --cost-column), `known` (true state name, \
                  else empty).\n\nThe optimal method uses the exact O(T^2) table when it fits \
                  --max-memory and otherwise the certified banded route, whose answer comes with \
                  a proven lower bound on the optimum (`lower_bound_bits`, `gap_bits`)."
)]
pub struct SelectArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub map: crate::commands::map::MapEvidenceArgs,
    #[command(flatten)]
    pub budget: BudgetArgs,
    /// Selection method
    #[arg(long, value_enum, default_value = "optimal")]
    pub method: MethodName,
    /// Seed of the random method
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub constraints: ConstraintArgs,
    #[command(flatten)]
    pub fit: crate::commands::model_fit::FitArgs,
    /// Memory the exact route may use: bytes, or a size such as 512MiB or 2GiB
    #[arg(long, value_name = "SIZE", default_value = "2GiB", value_parser = parse_bytes)]
    pub max_memory: u64,
    /// Route of the optimal method: auto (exact when it fits --max-memory), exact, or banded
    #[arg(long, value_enum, default_value = "auto")]
    pub route: RouteName,
    /// Largest accepted gap of the banded route, in bits [default: 1e-6 x ER(nothing)]
    #[arg(long, value_name = "BITS")]
    pub tolerance: Option<f64>,
    /// Print JSON instead of a table
    #[arg(long)]
    pub json: bool,
    /// The traverse
    #[arg(value_name = "TRAVERSE.csv")]
    pub traverse: PathBuf,
}

/// What `select` prints.
#[derive(Serialize)]
struct Selected {
    method: Method,
    budget: u64,
    budget_unit: String,
    seed: u64,
    images: usize,
    known: usize,
    selected: Vec<usize>,
    selected_ids: Vec<String>,
    total_cost: Option<u64>,
    expected_residual_entropy_bits: f64,
    prior_residual_entropy_bits: f64,
    information_gain_bits: f64,
    /// Optimal method: whether the exact route answered.
    exact: bool,
    /// Optimal method: a proven lower bound on the optimum (null for the other methods).
    lower_bound_bits: Option<f64>,
    /// Optimal method: ER(selected) - lower_bound_bits.
    gap_bits: Option<f64>,
    /// Banded route: the final band half-width w (null on the exact route).
    band: Option<usize>,
    /// Banded route: why the band stopped widening, `tolerance`, `memory` or `stalled` (null on
    /// the exact route).
    band_stop: Option<&'static str>,
    /// Optimal method: the exact route's memory estimate in bytes (segment-cost table plus DP),
    /// whichever route answered (null for the other methods).
    exact_memory_bytes: Option<u64>,
    /// Text output only: why `auto` did not take the exact route.
    #[serde(skip)]
    route_reason: Option<String>,
    /// The model-fit check of the classifications (none for soft evidence).
    model_fit: Option<downlink::eval::ModelFit>,
    /// With `--when-misfit flatten`: the image ranges whose evidence was tempered.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    flattened: Vec<std::ops::Range<usize>>,
    model: String,
    traverse: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    map: Option<crate::args::MapUsed>,
    returned: Vec<ImageRow>,
}

impl Output for Selected {
    fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "method        {}", self.method.name());
        let _ = writeln!(
            s,
            "traverse      {} ({} images, {} with known labels)",
            self.traverse, self.images, self.known
        );
        if let Some(m) = &self.map {
            let _ = writeln!(s, "{}", m.line());
        }
        if let Some(f) = &self.model_fit {
            let _ = writeln!(s, "model fit     {}", crate::commands::model_fit::summary(f));
        }
        let _ = match self.total_cost {
            Some(c) if self.budget_unit != "images" => {
                writeln!(s, "budget        {} {} ({c} used)", self.budget, self.budget_unit)
            }
            _ => writeln!(s, "budget        {} {}", self.budget, self.budget_unit),
        };
        if let (Some(lb), Some(gap)) = (self.lower_bound_bits, self.gap_bits) {
            let _ = match self.band {
                Some(w) => {
                    if let Some(why) = &self.route_reason {
                        let _ = writeln!(s, "route         banded ({why})");
                    }
                    writeln!(
                        s,
                        "certificate   band w = {w}: optimum >= {lb:.6} bits, gap {gap:.3e} bits"
                    )
                }
                None => writeln!(s, "route         exact"),
            };
        }
        let _ = writeln!(
            s,
            "ER(selected)  {:.6} bits  (nothing returned: {:.6} bits; gain {:.6} bits)\n",
            self.expected_residual_entropy_bits,
            self.prior_residual_entropy_bits,
            self.information_gain_bits
        );
        s + &render::image_table(&self.returned)
    }
}

/// The model-fit check of the traverse's classifications, and with `--when-misfit flatten` the
/// evidence of the windows outside tempered (the posterior recomputed): the check and the
/// tempered image ranges.
fn checked(
    fit: &crate::commands::model_fit::FitArgs,
    loaded: &mut crate::args::Loaded,
) -> Result<(Option<downlink::eval::ModelFit>, Vec<std::ops::Range<usize>>)> {
    let model_fit = fit.check(
        &loaded.hmm,
        loaded.envelope.as_ref(),
        loaded.traverse.obs.as_deref().filter(|_| loaded.traverse.missing.is_empty()),
    )?;
    let flattened = fit.flatten(model_fit.as_ref(), &mut loaded.traverse.evidence)?;
    if !flattened.is_empty() {
        loaded.chain = downlink::hmm::posterior_chain(&loaded.hmm, &loaded.traverse.evidence)?;
    }
    Ok((model_fit, flattened))
}

/// The flags `clap` cannot check alone.
fn check_flags(a: &SelectArgs) -> Result<()> {
    if a.method.0 == Method::Demud {
        bail!(
            "--method demud: a traverse file has no feature vectors to rank by novelty; run it \
             on the images with `downlink run` or `downlink evaluate-traverses` and a classifier \
             from `downlink texture train`"
        );
    }
    if let Some(tol) = a.tolerance {
        if !tol.is_finite() || tol < 0.0 {
            bail!("--tolerance: expected a number of bits >= 0, got {tol}");
        }
    }
    Ok(())
}

pub fn run(a: SelectArgs) -> Result<()> {
    check_flags(&a)?;
    let mut loaded = load(&a.model, &a.traverse, &a.map)?;
    let (model_fit, flattened) = checked(&a.fit, &mut loaded)?;
    let tr = &loaded.traverse;
    let budget = a.budget.budget(|col| Ok(tr.costs_in(col)?))?;
    let options = RouteOptions {
        route: a.route.into(),
        max_memory: a.max_memory,
        tolerance_bits: a.tolerance,
        ..RouteOptions::default()
    };
    let prepared = Prepared::with_options(&loaded.chain, options);
    let cons = a.constraints.constraints();
    let outcome = prepared
        .select(a.method.0, &budget, &cons, a.seed)
        .map_err(|e| select_error(e, &tr.file))?;
    if let Some(c) = outcome.certificate.as_ref().filter(|c| c.gap_above_tolerance()) {
        eprintln!("downlink: warning: {}", gap_warning(c));
    }
    a.fit.warn(model_fit.as_ref());
    let costs = match &budget {
        Budget::Cost { costs, .. } => Some(costs),
        _ => None,
    };
    let sel = &outcome.selection;
    let cert = outcome.certificate.as_ref();
    let out = Selected {
        method: outcome.method,
        budget: a.budget.budget.map_or(a.budget.cost_budget.unwrap_or(0), |k| k as u64),
        budget_unit: a.budget.cost_column().unwrap_or_else(|| "images".into()),
        seed: a.seed,
        images: tr.len(),
        known: tr.evidence.known().iter().filter(|k| k.is_some()).count(),
        selected_ids: sel.selected.iter().map(|&t| tr.ids[t].clone()).collect(),
        total_cost: costs.map(|c| sel.selected.iter().map(|&t| c[t]).sum()),
        expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
        prior_residual_entropy_bits: outcome.prior_residual_entropy_bits,
        information_gain_bits: outcome.information_gain_bits(),
        exact: cert.is_some_and(|c| c.exact),
        lower_bound_bits: cert.map(|c| c.lower_bound_bits),
        gap_bits: cert.map(|c| c.gap_bits),
        band: cert.and_then(|c| c.band),
        band_stop: cert.and_then(|c| c.band_stop).map(BandStop::name),
        exact_memory_bytes: cert.map(|c| c.exact_memory_bytes),
        route_reason: cert.and_then(|c| c.banded_reason).map(route_reason),
        model: a.model.describe(),
        traverse: tr.file.clone(),
        map: loaded.map.clone(),
        returned: render::image_rows(&loaded, &sel.selected),
        selected: sel.selected.clone(),
        model_fit,
        flattened,
    };
    emit(&out, a.json)
}

/// Why `auto` (or the user) left the exact route, for the text output.
fn route_reason(r: BandedReason) -> String {
    match r {
        BandedReason::ExactMemory { needed, limit } => format!(
            "the exact table would need about {}, above --max-memory {}",
            human_bytes(needed),
            human_bytes(limit)
        ),
        BandedReason::CostTable => {
            "the exact cost-budget DP would exceed its table limit (sizes in a fine unit)".into()
        }
        BandedReason::Requested => "--route banded".into(),
    }
}

/// The warning printed when the banded route's gap stays above the tolerance.
fn gap_warning(c: &Certificate) -> String {
    let why = match c.band_stop {
        Some(BandStop::MemoryLimit) => {
            "the widest --max-memory allows (raise --max-memory to narrow it)"
        }
        _ => {
            "where widening stopped shrinking it: the rest is the gap of the price relaxation, \
             which a wider band does not close (common with cost budgets); the subset is still \
             within the gap of the optimum"
        }
    };
    format!(
        "the banded route's gap {:.3e} bits is above the tolerance {:.3e} bits at band w = {}, \
         {why}",
        c.gap_bits,
        c.tolerance_bits,
        c.band.unwrap_or(0),
    )
}

#[cfg(test)]
mod tests {
    use super::parse_bytes;

    #[test]
    fn sizes_parse_with_suffixes() {
        assert_eq!(parse_bytes("2GiB"), Ok(2 << 30));
        assert_eq!(parse_bytes("512MiB"), Ok(512 << 20));
        assert_eq!(parse_bytes("1.5 GB"), Ok(1_500_000_000));
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert_eq!(parse_bytes("4kib"), Ok(4096));
        assert!(parse_bytes("2 parsecs").is_err());
        assert!(parse_bytes("GiB").is_err());
    }
}
