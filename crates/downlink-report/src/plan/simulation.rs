//! `selection.json`, the record `downlink simulate` writes beside its figure: the selection, the
//! simulated traverse (truth, classifications, posterior, Viterbi path) and the methods scored
//! on it, enough to redraw the seed paper's Fig. 3 (`downlink plot selection.json`).

use downlink_core::eval::MethodOutcome;
use downlink_core::select::Method;
use serde::{Deserialize, Serialize};

/// The contents of `selection.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationRecord {
    /// The method whose subset is drawn.
    pub method: Method,
    /// Images returned.
    pub budget: usize,
    /// Returned images, 0-based, ascending.
    pub selected: Vec<usize>,
    /// `ER(selected)` in bits.
    pub expected_residual_entropy_bits: f64,
    /// `ER({})` in bits.
    pub prior_residual_entropy_bits: f64,
    /// Seed of the simulation.
    pub seed: u64,
    /// Number of states `d`.
    pub states: usize,
    /// Traverse length `T`.
    pub length: usize,
    /// Probability that the unit changes between neighbours, in the world.
    pub switch: f64,
    /// Probability that the classifier is wrong, in the world.
    pub error: f64,
    /// The switch probability the rover's model assumes.
    pub assumed_switch: f64,
    /// The error probability the rover's model assumes.
    pub assumed_error: f64,
    /// Names of the states.
    pub state_names: Vec<String>,
    /// True state per image.
    pub truth: Vec<usize>,
    /// Classification per image.
    pub obs: Vec<usize>,
    /// `P(X_t = x | Y)` per image.
    pub posterior: Vec<Vec<f64>>,
    /// Most probable state sequence.
    pub viterbi: Vec<usize>,
    /// A second method drawn for comparison, if any.
    pub comparison: Option<Method>,
    /// Every method scored at the same budget.
    pub outcomes: Vec<MethodOutcome>,
}
