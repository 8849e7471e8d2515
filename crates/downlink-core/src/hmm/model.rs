use super::{HmmError, STOCHASTIC_TOLERANCE};
use crate::Matrix;
use serde::{Deserialize, Serialize};

/// A discrete-state hidden Markov model: initial distribution `pi`, transition matrix `A`
/// (rows = from state, each summing to 1) and, optionally, an emission matrix `B`
/// (rows = state, columns = symbol, each row summing to 1).
///
/// Every constructor validates the model in one place ([`Hmm::validate`]), and so does
/// deserialisation (serde goes through [`Hmm::new`]); a value of this type is always a proper
/// model. Model files are read by [`crate::io::read_model`].
///
/// ```
/// use downlink_core::hmm::Hmm;
/// let hmm = Hmm::symmetric(3, 0.9, 0.8).unwrap();
/// approx::assert_abs_diff_eq!(hmm.transition().get(0, 1), 0.05, epsilon = 1e-15);
/// assert!(Hmm::symmetric(2, 1.2, 0.8).is_err());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "HmmRaw")]
pub struct Hmm {
    states: Vec<String>,
    symbols: Vec<String>,
    initial: Vec<f64>,
    transition: Matrix,
    emission: Option<Matrix>,
}

/// The serialised form of an [`Hmm`], checked by [`Hmm::new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HmmRaw {
    states: Vec<String>,
    symbols: Vec<String>,
    initial: Vec<f64>,
    transition: Matrix,
    emission: Option<Matrix>,
}

impl TryFrom<HmmRaw> for Hmm {
    type Error = HmmError;

    fn try_from(m: HmmRaw) -> Result<Self, HmmError> {
        let emission = match m.emission {
            Some(b) => Some((m.symbols, b)),
            None if m.symbols.is_empty() => None,
            None => {
                return Err(HmmError::Shape {
                    what: "emission",
                    expected: format!("a matrix for the {} symbols", m.symbols.len()),
                    got: "none".into(),
                })
            }
        };
        Hmm::new(m.states, m.initial, m.transition, emission)
    }
}

/// Most states [`Hmm::symmetric`] and Baum-Welch build: two `d x d` matrices then take 32 MiB.
pub const MAX_SYMMETRIC_STATES: usize = 1024;

impl Hmm {
    /// Builds and validates a model. `emission`, when given, is `(symbol names, B)` with
    /// `B` of shape `d x m`.
    pub fn new(
        states: Vec<String>,
        initial: Vec<f64>,
        transition: Matrix,
        emission: Option<(Vec<String>, Matrix)>,
    ) -> Result<Self, HmmError> {
        let (symbols, emission) = match emission {
            Some((s, b)) => (s, Some(b)),
            None => (Vec::new(), None),
        };
        let hmm = Self { states, symbols, initial, transition, emission };
        hmm.validate()?;
        Ok(hmm)
    }

    /// The seed paper's symmetric model over `d` states named `"0".."d-1"` (and the same symbols):
    /// uniform `pi`; `A(u,u) = stay`, `A(u,v) = (1 - stay)/(d - 1)`; `B(x,x) = accuracy`,
    /// `B(x,y) = (1 - accuracy)/(d - 1)`. The paper's Fig. 3 uses `d = 2`, `stay = accuracy = 0.9`.
    pub fn symmetric(d: usize, stay: f64, accuracy: f64) -> Result<Self, HmmError> {
        if d < 2 {
            return Err(HmmError::TooFewStates(d));
        }
        if d > MAX_SYMMETRIC_STATES {
            return Err(HmmError::InvalidParameter {
                name: "states",
                reason: format!(
                    "at most {MAX_SYMMETRIC_STATES} states (two {d} x {d} matrices would need {} GiB), got {d}",
                    (d as u128 * d as u128 * 16) >> 30
                ),
            });
        }
        for (name, v) in [("stay", stay), ("accuracy", accuracy)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(HmmError::InvalidParameter {
                    name,
                    reason: format!("must be a probability in [0, 1], got {v}"),
                });
            }
        }
        let names: Vec<String> = (0..d).map(|i| i.to_string()).collect();
        let sym = |diag: f64| Matrix::symmetric_stochastic(d, diag);
        Self::new(names.clone(), vec![1.0 / d as f64; d], sym(stay), Some((names, sym(accuracy))))
    }

    /// Checks shapes, that every probability is finite and `>= 0`, that `pi` and every row of
    /// `A` and `B` sum to 1 within [`STOCHASTIC_TOLERANCE`], and that names are unique.
    pub fn validate(&self) -> Result<(), HmmError> {
        let d = self.states.len();
        if d < 2 {
            return Err(HmmError::TooFewStates(d));
        }
        unique(&self.states, "state")?;
        if self.initial.len() != d {
            return Err(shape("initial", format!("{d} entries"), self.initial.len()));
        }
        check_row("initial", 0, &self.initial)?;
        if self.transition.rows() != d || self.transition.cols() != d {
            return Err(HmmError::Shape {
                what: "transition",
                expected: format!("{d} x {d}"),
                got: format!("{} x {}", self.transition.rows(), self.transition.cols()),
            });
        }
        for i in 0..d {
            check_row("transition", i, self.transition.row(i))?;
        }
        if let Some(b) = &self.emission {
            unique(&self.symbols, "symbol")?;
            if self.symbols.is_empty() {
                return Err(HmmError::InvalidParameter {
                    name: "symbols",
                    reason: "an emission matrix needs at least one symbol, got none".into(),
                });
            }
            if b.rows() != d || b.cols() != self.symbols.len() {
                return Err(HmmError::Shape {
                    what: "emission",
                    expected: format!("{d} x {} (states x symbols)", self.symbols.len()),
                    got: format!("{} x {}", b.rows(), b.cols()),
                });
            }
            for i in 0..d {
                check_row("emission", i, b.row(i))?;
            }
        }
        Ok(())
    }

    /// The transition into an image that starts a new traverse: every row is the initial
    /// distribution `pi` (see [`super::Evidence::set_segment_starts`]).
    pub fn reset_transition(&self) -> Matrix {
        let d = self.n_states();
        let data = (0..d).flat_map(|_| self.initial().iter().copied()).collect();
        Matrix::from_vec(d, d, data).unwrap_or_else(|| self.transition().clone())
    }

    /// Number of states `d`.
    pub fn n_states(&self) -> usize {
        self.states.len()
    }

    /// State names.
    pub fn states(&self) -> &[String] {
        &self.states
    }

    /// Symbol names (empty when the model has no emission matrix).
    pub fn symbols(&self) -> &[String] {
        &self.symbols
    }

    /// Initial distribution `pi`.
    pub fn initial(&self) -> &[f64] {
        &self.initial
    }

    /// Transition matrix `A` (rows = from).
    pub fn transition(&self) -> &Matrix {
        &self.transition
    }

    /// Emission matrix `B` (rows = state, columns = symbol), if any.
    pub fn emission(&self) -> Option<&Matrix> {
        self.emission.as_ref()
    }

    /// Index of a state by name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s == name)
    }

    /// Index of a symbol by name.
    pub fn symbol_index(&self, name: &str) -> Option<usize> {
        self.symbols.iter().position(|s| s == name)
    }

    /// Number of free parameters (for AIC/BIC): `(d-1) + d(d-1) + d(m-1)`.
    pub fn n_free_parameters(&self) -> usize {
        let d = self.n_states();
        let m = self.symbols.len();
        let emis = if self.emission.is_some() { d * (m - 1) } else { 0 };
        (d - 1) + d * (d - 1) + emis
    }
}

fn shape(what: &'static str, expected: String, got: usize) -> HmmError {
    HmmError::Shape { what, expected, got: got.to_string() }
}

/// The first name that occurs twice is the error; `O(n)` expected time (a hash set), so that
/// large alphabets are checked in linear time.
fn unique(names: &[String], what: &'static str) -> Result<(), HmmError> {
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    match names.iter().find(|n| !seen.insert(n.as_str())) {
        Some(n) => Err(HmmError::DuplicateName { what, name: n.clone() }),
        None => Ok(()),
    }
}

fn check_row(matrix: &'static str, row: usize, p: &[f64]) -> Result<(), HmmError> {
    for (col, &value) in p.iter().enumerate() {
        if !value.is_finite() || value < 0.0 {
            return Err(HmmError::BadProbability { matrix, row, col, value });
        }
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > STOCHASTIC_TOLERANCE {
        return Err(HmmError::RowNotStochastic { matrix, row, sum });
    }
    Ok(())
}
