//! Defaults of the Python signatures and renamed keywords.
//!
//! A parameter whose signature shows a value (`seed=0`, `crs="planar"`) takes that value when it
//! is left out: the default is built here as a Python object ([`int`], [`float`], [`text`],
//! [`texts`]) and then converted like a value the caller gave, with the same one-line messages.
//! `None` is then refused like any other value of the wrong type, so the signature says what
//! the function does.

use crate::convert::error;
use pyo3::exceptions::{PyDeprecationWarning, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString, PyTuple};
use std::ffi::CString;

/// An integer default.
pub fn int(v: i64) -> Py<PyAny> {
    Python::attach(|py| v.into_pyobject(py).map_or_else(|_| py.None(), |o| o.into_any().unbind()))
}

/// A float default.
pub fn float(v: f64) -> Py<PyAny> {
    Python::attach(|py| v.into_pyobject(py).map_or_else(|_| py.None(), |o| o.into_any().unbind()))
}

/// A bool default.
pub fn boolean(v: bool) -> Py<PyAny> {
    Python::attach(|py| PyBool::new(py, v).to_owned().into_any().unbind())
}

/// A str default.
pub fn text(v: &str) -> Py<PyAny> {
    Python::attach(|py| PyString::new(py, v).into_any().unbind())
}

/// A tuple-of-str default.
pub fn texts(v: &[&str]) -> Py<PyAny> {
    Python::attach(|py| {
        PyTuple::new(py, v.iter().map(|s| PyString::new(py, s)))
            .map_or_else(|_| py.None(), |t| t.into_any().unbind())
    })
}

/// Issues a `DeprecationWarning` pointing at the caller's line.
pub fn deprecated(py: Python<'_>, message: &str) -> PyResult<()> {
    let msg = CString::new(message).map_err(|_| error("internal: NUL in a warning"))?;
    PyErr::warn(py, &py.get_type::<PyDeprecationWarning>(), &msg, 1)
}

/// The values given under former keyword names, in the order of `renames` (`(old, new)`
/// pairs): each one given warns that `old` is now `new`. Any other keyword in `kwargs` is a
/// `TypeError`, as Python raises for an unexpected keyword argument.
pub fn renamed<'py>(
    py: Python<'py>,
    function: &str,
    kwargs: Option<&Bound<'py, PyDict>>,
    renames: &[(&str, &str)],
) -> PyResult<Vec<Option<Bound<'py, PyAny>>>> {
    let mut out = vec![None; renames.len()];
    let Some(kwargs) = kwargs else { return Ok(out) };
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let Some(i) = renames.iter().position(|(old, _)| *old == key) else {
            return Err(PyTypeError::new_err(format!(
                "{function}() got an unexpected keyword argument '{key}'"
            )));
        };
        let new = renames[i].1;
        deprecated(
            py,
            &format!("{function}: the keyword {key}= is now {new}= ({key}= will be removed)"),
        )?;
        out[i] = Some(value);
    }
    Ok(out)
}

/// One of a renamed pair: the value under the new name or under the old one, not both; None
/// when neither is given (or the new one is `None`).
pub fn either<'a, 'py>(
    new: Option<&'a Bound<'py, PyAny>>,
    old: Option<&'a Bound<'py, PyAny>>,
    new_name: &str,
    old_name: &str,
) -> PyResult<Option<&'a Bound<'py, PyAny>>> {
    match (new.filter(|v| !v.is_none()), old) {
        (Some(_), Some(_)) => Err(error(format!(
            "give {new_name}, not both {new_name} and {old_name} (its former name)"
        ))),
        (Some(v), None) => Ok(Some(v)),
        (None, Some(v)) => Ok(Some(v)),
        (None, None) => Ok(None),
    }
}

/// `Some(obj)` unless it is `None`.
pub fn given<'a, 'py>(obj: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    obj.filter(|o| !o.is_none())
}

/// A required argument that a renamed keyword may stand for (so the signature cannot demand
/// it): missing, the `TypeError` Python raises.
pub fn required<'a, 'py>(
    obj: Option<&'a Bound<'py, PyAny>>,
    function: &str,
    name: &str,
) -> PyResult<&'a Bound<'py, PyAny>> {
    given(obj).ok_or_else(|| {
        PyTypeError::new_err(format!("{function}() missing required argument: '{name}'"))
    })
}

/// Checks `value <= limit` for argument `name`.
pub fn at_most(value: usize, limit: usize, name: &str, what: &str) -> PyResult<()> {
    if value > limit {
        return Err(error(format!("{name}: at most {limit} {what}, got {value}")));
    }
    Ok(())
}
