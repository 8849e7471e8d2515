//! Arguments shared by several subcommands, typed by clap, and their validation into library
//! values. The same concept has the same flag everywhere.

use crate::commands::map::MapEvidenceArgs;
use anyhow::{bail, Context, Result};
use clap::builder::PossibleValue;
use clap::{Args, ValueEnum};
use downlink::hmm::estimate::Criterion;
use downlink::hmm::{posterior_chain, Hmm, PosteriorChain};
use downlink::io::{
    locate_hmm_error, read_model_file, read_traverse_with, ModelFile, Table, Traverse,
};
use downlink::limits::human_bytes;
use downlink::select::{Budget, Constraints, Method, SelectError};
use std::path::{Path, PathBuf};

/// A selection method on the command line: the library's [`Method`], spelt as its
/// [`Method::name`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodName(pub Method);

/// Every method, in [`Method::EVERY`] order.
static METHODS: [MethodName; 6] = [
    MethodName(Method::EVERY[0]),
    MethodName(Method::EVERY[1]),
    MethodName(Method::EVERY[2]),
    MethodName(Method::EVERY[3]),
    MethodName(Method::EVERY[4]),
    MethodName(Method::EVERY[5]),
];

impl ValueEnum for MethodName {
    fn value_variants<'a>() -> &'a [Self] {
        &METHODS
    }

    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.0.name()))
    }
}

/// The library methods of a list of names.
pub fn methods(names: &[MethodName]) -> Vec<Method> {
    names.iter().map(|m| m.0).collect()
}

/// A model-order criterion on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CriterionName {
    /// Akaike's information criterion
    Aic,
    /// The Bayesian (Schwarz) information criterion
    Bic,
}

impl From<CriterionName> for Criterion {
    fn from(c: CriterionName) -> Self {
        match c {
            CriterionName::Aic => Criterion::Aic,
            CriterionName::Bic => Criterion::Bic,
        }
    }
}

/// How a classification becomes evidence for the HMM.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EvidenceKind {
    /// The classifier's probabilities divided by the training class frequencies (likelihoods)
    Soft,
    /// The predicted class through the confusion matrix (the seed paper's route)
    Hard,
}

impl From<EvidenceKind> for downlink::plan::EvidenceKind {
    fn from(k: EvidenceKind) -> Self {
        match k {
            EvidenceKind::Soft => Self::Soft,
            EvidenceKind::Hard => Self::Hard,
        }
    }
}

/// Off or on. (The variants have no doc comments, so that `--help` lists `[possible values:
/// off, on]` instead of a line per value repeating its name.)
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Switch {
    Off,
    On,
}

/// Where the model comes from: a MODEL.toml, or the seed paper's symmetric shorthand.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Model file (TOML: states, symbols, initial, transition, emission)
    #[arg(long, value_name = "MODEL.toml", conflicts_with_all = ["states", "stay", "accuracy"])]
    pub model: Option<PathBuf>,
    /// Symmetric model: number of states (named 0..D-1, symbols likewise)
    #[arg(long, value_name = "D", requires_all = ["stay", "accuracy"])]
    pub states: Option<usize>,
    /// Symmetric model: probability that the next image stays in the same unit
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub stay: Option<f64>,
    /// Symmetric model: probability that the classifier is right
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    pub accuracy: Option<f64>,
    /// The traverse's `obs` value of a missing observation (uniform evidence; an empty cell
    /// stays an error)
    #[arg(long, value_name = "TOKEN", default_value = downlink::io::MISSING_TOKEN)]
    pub missing_token: String,
}

impl ModelArgs {
    /// The validated model, with the training envelope of its file if it has one.
    pub fn load_file(&self) -> Result<ModelFile> {
        if let Some(path) = &self.model {
            return Ok(read_model_file(path)?);
        }
        match (self.states, self.stay, self.accuracy) {
            (Some(d), Some(stay), Some(acc)) => Ok(ModelFile {
                hmm: Hmm::symmetric(d, stay, acc)
                    .with_context(|| format!("--states {d} --stay {stay} --accuracy {acc}"))?,
                envelope: None,
            }),
            _ => bail!("give a model: --model MODEL.toml, or --states D --stay P --accuracy P"),
        }
    }

    /// A short description for outputs.
    pub fn describe(&self) -> String {
        match (&self.model, self.states, self.stay, self.accuracy) {
            (Some(p), ..) => p.display().to_string(),
            (None, Some(d), Some(s), Some(a)) => {
                format!("symmetric: {d} states, stay {s}, accuracy {a}")
            }
            _ => String::new(),
        }
    }
}

/// How much may be returned: a number of images, or a total size from a cost column.
#[derive(Args, Debug, Clone)]
pub struct BudgetArgs {
    /// Number of images to return
    #[arg(
        long,
        value_name = "K",
        required_unless_present = "cost_budget",
        conflicts_with = "cost_budget",
        display_order = 3
    )]
    pub budget: Option<usize>,
    /// Total size allowed, in the unit of --cost-column
    #[arg(long, value_name = "B")]
    pub cost_budget: Option<u64>,
    /// Column with each image's size (positive integers), for --cost-budget
    #[arg(long, value_name = "COLUMN", default_value = "cost")]
    pub cost_column: String,
}

impl BudgetArgs {
    /// The budget, reading the costs with `costs` (from the cost column) only for a cost budget.
    pub fn budget(&self, costs: impl FnOnce(&str) -> Result<Vec<u64>>) -> Result<Budget> {
        match (self.budget, self.cost_budget) {
            (Some(k), _) => Ok(Budget::Count(k)),
            (None, Some(b)) => Ok(Budget::Cost { costs: costs(&self.cost_column)?, budget: b }),
            (None, None) => bail!("give --budget K or --cost-budget B"),
        }
    }

    /// The budget before the costs are read, for [`downlink::plan::from_images`].
    pub fn spec(&self) -> Result<downlink::plan::BudgetSpec> {
        use downlink::plan::BudgetSpec;
        match (self.budget, self.cost_budget) {
            (Some(k), _) => Ok(BudgetSpec::Count(k)),
            (None, Some(budget)) => {
                Ok(BudgetSpec::Cost { column: self.cost_column.clone(), budget })
            }
            (None, None) => bail!("give --budget K or --cost-budget B"),
        }
    }

    /// The cost column, for a cost budget.
    pub fn cost_column(&self) -> Option<String> {
        self.cost_budget.map(|_| self.cost_column.clone())
    }
}

/// Images that must or must not be returned.
#[derive(Args, Debug, Clone, Default)]
pub struct ConstraintArgs {
    /// Images that must be returned (comma-separated 0-based indices)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub must: Vec<usize>,
    /// Images that must not be returned (comma-separated 0-based indices)
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub must_not: Vec<usize>,
}

impl ConstraintArgs {
    /// The library's constraints.
    pub fn constraints(&self) -> Constraints {
        Constraints { must: self.must.clone(), must_not: self.must_not.clone() }
    }
}

/// A traverse with its model and posterior chain.
pub struct Loaded {
    pub hmm: Hmm,
    pub traverse: Traverse,
    pub chain: PosteriorChain,
    /// The map's evidence, when `--map` was given (already in `traverse.evidence`).
    pub map: Option<MapUsed>,
    /// The training envelope of the model file, if it has one.
    pub envelope: Option<downlink::eval::Envelope>,
}

/// Reads the model and the traverse, multiplies in the map's evidence (with `--map`) and runs
/// forward-backward, placing an impossible-evidence error at its line of the traverse file.
pub fn load(model: &ModelArgs, traverse: &Path, map: &MapEvidenceArgs) -> Result<Loaded> {
    let ModelFile { hmm, envelope } = model.load_file()?;
    let mut traverse = read_traverse_with(traverse, &hmm, &model.missing_token)?;
    // The traverse's rows as a table for the positions, built only when there is a map.
    let placed = match &map.map {
        Some(_) => map.place(&Table {
            file: traverse.file.clone(),
            header_line: 1,
            header: traverse.header.clone(),
            lines: traverse.lines.clone(),
            records: traverse.records.clone(),
        })?,
        None => None,
    };
    let used = map.apply(placed.as_ref(), &mut traverse.evidence, hmm.states())?;
    let chain =
        posterior_chain(&hmm, &traverse.evidence).map_err(|e| locate_hmm_error(&traverse, &e))?;
    let map = used.zip(map.map.as_ref()).map(|(u, file)| MapUsed::new(file, &u));
    Ok(Loaded { hmm, traverse, chain, map, envelope })
}

/// What outputs say of the map's evidence.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MapUsed {
    /// The map file.
    pub file: String,
    /// The trust weight used.
    pub trust: f64,
    /// Whether the weight was fitted to the traverse (`--map-trust auto`).
    pub fitted: bool,
}

impl MapUsed {
    /// The summary of `used`, the evidence of the map at `file`.
    pub fn new(file: &Path, used: &downlink::map::MapEvidence) -> Self {
        Self { file: file.display().to_string(), trust: used.trust, fitted: used.fitted }
    }

    /// `FILE at trust W`, and whether the trust was fitted.
    pub fn describe(&self) -> String {
        let how = if self.fitted { " (fitted to the traverse)" } else { "" };
        format!("{} at trust {:.3}{how}", self.file, self.trust)
    }

    /// One line for text outputs.
    pub fn line(&self) -> String {
        format!("map           {}", self.describe())
    }
}

/// A selection error in the command line's words: the flags that change it, and the traverse
/// file for a refused size.
pub fn select_error(e: SelectError, file: &str) -> anyhow::Error {
    match e {
        SelectError::ExactTooLarge { needed, images, limit } => anyhow::anyhow!(
            "--route exact needs about {} for {images} images, above --max-memory {}; use \
             --route auto or --route banded, or raise --max-memory",
            human_bytes(needed),
            human_bytes(limit)
        ),
        SelectError::Limit(e) => anyhow::anyhow!("{file}: {e}"),
        e => e.into(),
    }
}

/// A probability given on the command line, in `[0, 1]`.
pub fn probability(name: &str, v: f64) -> Result<f64> {
    if !(0.0..=1.0).contains(&v) {
        bail!("{name}: expected a probability in [0, 1], got {v}");
    }
    Ok(v)
}

/// The seed paper's symmetric world, one value each: the switch and error probabilities, or
/// equivalently `--stay = 1 - switch` and `--accuracy = 1 - error`.
#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// Probability that the unit label changes between images
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub switch: f64,
    /// Probability that the classifier errs
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub error: f64,
    /// The same as 1 - --switch: probability that the next image stays in the unit
    #[arg(long, value_name = "P", conflicts_with = "switch", allow_negative_numbers = true)]
    pub stay: Option<f64>,
    /// The same as 1 - --error: probability that the classifier is right
    #[arg(long, value_name = "P", conflicts_with = "error", allow_negative_numbers = true)]
    pub accuracy: Option<f64>,
}

impl WorldArgs {
    /// `(switch, error)`, each checked to be a probability.
    pub fn probabilities(&self) -> Result<(f64, f64)> {
        let switch = match self.stay {
            Some(p) => 1.0 - probability("--stay", p)?,
            None => probability("--switch", self.switch)?,
        };
        let error = match self.accuracy {
            Some(q) => 1.0 - probability("--accuracy", q)?,
            None => probability("--error", self.error)?,
        };
        Ok((switch, error))
    }
}
