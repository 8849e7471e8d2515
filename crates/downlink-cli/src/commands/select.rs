//! `downlink select`: choose the images to return.

use crate::args::{load, BudgetArgs, ConstraintArgs, MethodName, ModelArgs};
use crate::output::{emit, Output};
use crate::render::{self, ImageRow};
use anyhow::Result;
use clap::Args;
use downlink::select::{Method, Prepared};
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

#[derive(Args, Debug)]
#[command(
    about = "Choose the images to return within a budget",
    after_help = "TRAVERSE.csv: header row, one row per image in traverse order (row i is image i, \
                  0-based). Column `obs` (a symbol name) or `lik_<state>` columns; optional `id`, \
                  a cost column (positive integers; --cost-column), `known` (true state name, \
                  else empty)."
)]
pub struct SelectArgs {
    #[command(flatten)]
    pub model: ModelArgs,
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
    model: String,
    traverse: String,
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
        let _ = match self.total_cost {
            Some(c) if self.budget_unit != "images" => {
                writeln!(s, "budget        {} {} ({c} used)", self.budget, self.budget_unit)
            }
            _ => writeln!(s, "budget        {} {}", self.budget, self.budget_unit),
        };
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

pub fn run(a: SelectArgs) -> Result<()> {
    let loaded = load(&a.model, &a.traverse)?;
    let tr = &loaded.traverse;
    let budget = a.budget.budget(|col| Ok(tr.costs_in(col)?))?;
    let prepared = Prepared::new(&loaded.chain);
    let sel = prepared.run(a.method.0, &budget, &a.constraints.constraints(), a.seed)?;
    let prior = prepared.prior_residual_entropy_bits();
    let costs = match &budget {
        downlink::select::Budget::Cost { costs, .. } => Some(costs),
        _ => None,
    };
    let out = Selected {
        method: a.method.0,
        budget: a.budget.budget.map_or(a.budget.cost_budget.unwrap_or(0), |k| k as u64),
        budget_unit: a.budget.cost_column().unwrap_or_else(|| "images".into()),
        seed: a.seed,
        images: tr.len(),
        known: tr.evidence.known().iter().filter(|k| k.is_some()).count(),
        selected_ids: sel.selected.iter().map(|&t| tr.ids[t].clone()).collect(),
        total_cost: costs.map(|c| sel.selected.iter().map(|&t| c[t]).sum()),
        expected_residual_entropy_bits: sel.expected_residual_entropy_bits,
        prior_residual_entropy_bits: prior,
        information_gain_bits: prior - sel.expected_residual_entropy_bits,
        model: a.model.describe(),
        traverse: tr.file.clone(),
        returned: render::image_rows(&loaded, &sel.selected),
        selected: sel.selected,
    };
    emit(&out, a.json)
}
