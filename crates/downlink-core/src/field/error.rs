//! [`FieldError`]: a value that breaks an invariant of its type, with the path of the field at
//! fault.

use std::fmt::Display;

/// A value that breaks an invariant of its type: the path of the field at fault (`a.b[3].c`,
/// empty for the value itself) and what was expected and found, e.g.
/// `textons.dim: expected at least 1, got 0`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}{message}", if path.is_empty() { String::new() } else { format!("{path}: ") })]
#[non_exhaustive]
pub struct FieldError {
    path: String,
    message: String,
}

impl FieldError {
    /// `path: message`.
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self { path: path.into(), message: message.into() }
    }

    /// `path: expected EXPECTED, got GOT`.
    pub fn expected(path: impl Into<String>, expected: impl Display, got: impl Display) -> Self {
        Self::new(path, format!("expected {expected}, got {got}"))
    }

    /// The same error one level up: `field` is prefixed to the path (`textons` + `dim` gives
    /// `textons.dim`).
    #[must_use]
    pub fn within(mut self, field: &str) -> Self {
        self.path = match (self.path.is_empty(), self.path.starts_with('[')) {
            (true, _) => field.to_owned(),
            (false, true) => format!("{field}{}", self.path),
            (false, false) => format!("{field}.{}", self.path),
        };
        self
    }

    /// The same error inside entry `index` of a list: `[index]` is prefixed to the path.
    #[must_use]
    pub fn within_index(mut self, index: usize) -> Self {
        self.path = if self.path.is_empty() || self.path.starts_with('[') {
            format!("[{index}]{}", self.path)
        } else {
            format!("[{index}].{}", self.path)
        };
        self
    }

    /// The path of the field at fault (empty for the whole value).
    pub fn path(&self) -> &str {
        &self.path
    }

    /// What was wrong and what was expected.
    pub fn message(&self) -> &str {
        &self.message
    }
}
