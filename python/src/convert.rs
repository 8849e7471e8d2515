//! Python values to library types and back. Every failure is a `DownlinkError` of one line that
//! names the argument.

use crate::DownlinkError;
use downlink::hmm::{Evidence, Hmm};
use downlink::Matrix;
use numpy::ndarray::Array2;
use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyInt, PyList, PyString, PyTuple};
use std::fmt::Display;
use std::path::PathBuf;

/// The text on one line: lines joined by a space (library messages already are one line).
fn one_line(s: &str) -> String {
    let parts: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    parts.join(" ")
}

/// A `DownlinkError` carrying `msg` (for library errors: their `Display`, as the CLI prints it).
pub fn error(msg: impl Display) -> PyErr {
    DownlinkError::new_err(one_line(&msg.to_string()))
}

/// A Python error met while converting argument `name`, as a `DownlinkError`.
fn wrap(py: Python<'_>, name: &str, e: PyErr) -> PyErr {
    if e.is_instance_of::<DownlinkError>(py) {
        return e;
    }
    let detail = e.value(py).to_string();
    error(format!("{name}: {detail}"))
}

/// `type(obj).__name__`.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map_or_else(|_| "object".into(), |n| n.to_string())
}

/// A short `repr` for messages.
fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    let r = obj.repr().map_or_else(|_| type_name(obj), |r| r.to_string());
    if r.chars().count() > 60 {
        let head: String = r.chars().take(57).collect();
        format!("{head}...")
    } else {
        r
    }
}

/// A shape as NumPy prints it: `(3,)`, `(4, 2)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// `numpy.asarray(obj)`.
pub fn asarray<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyUntypedArray>> {
    let py = obj.py();
    let arr = py.import("numpy")?.call_method1("asarray", (obj,)).map_err(|e| wrap(py, name, e))?;
    arr.cast_into::<PyUntypedArray>()
        .map_err(|_| error(format!("{name}: cannot be read as an array")))
}

fn dtype_text(arr: &Bound<'_, PyUntypedArray>) -> String {
    arr.dtype().to_string()
}

/// A numeric array of `ndim` dimensions as row-major `f64` (Fortran-ordered and strided arrays
/// are copied into C order), with its shape.
fn float_array(
    obj: &Bound<'_, PyAny>,
    name: &str,
    ndim: usize,
    what: &str,
) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let arr = asarray(obj, name)?;
    if arr.ndim() != ndim {
        return Err(error(format!(
            "{name}: expected {what}, got an array of shape {}",
            shape_text(arr.shape())
        )));
    }
    if !matches!(arr.dtype().kind(), b'f' | b'i' | b'u') {
        return Err(error(format!(
            "{name}: expected real numbers, got an array of dtype {}",
            dtype_text(&arr)
        )));
    }
    let shape = arr.shape().to_vec();
    Ok((shape, contiguous(&arr, name, "float64")?))
}

/// The values of an array converted to `dtype` (the NumPy name of `T`), in C order: Fortran-
/// ordered and strided arrays are copied by `numpy.ascontiguousarray`.
pub fn contiguous<T: Element + Copy>(
    arr: &Bound<'_, PyUntypedArray>,
    name: &str,
    dtype: &str,
) -> PyResult<Vec<T>> {
    let py = arr.py();
    let c = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (arr, dtype))
        .map_err(|e| wrap(py, name, e))?;
    let c = c
        .cast_into::<PyArrayDyn<T>>()
        .map_err(|_| error(format!("{name}: cannot be read as {dtype}")))?;
    let ro = c.readonly();
    Ok(ro.as_slice().map_err(|e| error(format!("{name}: {e}")))?.to_vec())
}

/// A 2-D array of numbers as a [`Matrix`].
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Matrix> {
    let (shape, data) = float_array(obj, name, 2, "a 2-D array")?;
    Matrix::from_vec(shape[0], shape[1], data)
        .ok_or_else(|| error(format!("{name}: inconsistent array size")))
}

/// A 1-D array of numbers.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    Ok(float_array(obj, name, 1, "a 1-D array")?.1)
}

/// One entry of a sequence of indices or names.
pub enum Item {
    /// An integer.
    Index(i64),
    /// A name.
    Name(String),
    /// `None`.
    Missing,
}

/// A 1-D sequence of integers (any integer dtype), of names (str), or, in a list, a mix of
/// integers, names and `None`. A `T x 1` column is accepted when `column` is true (hmmlearn's
/// layout of observations).
pub fn items(obj: &Bound<'_, PyAny>, name: &str, column: bool) -> PyResult<Vec<Item>> {
    let py = obj.py();
    // NumPy reads [0, "1"] as the strings "0" and "1": a list or tuple is checked first.
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let kinds: Vec<Item> = obj
            .try_iter()?
            .enumerate()
            .map(|(i, x)| {
                let x = x?;
                Ok(if x.is_instance_of::<PyString>() {
                    Item::Name(String::new())
                } else if x.is_instance_of::<PyInt>() && !x.is_instance_of::<PyBool>() {
                    Item::Index(x.extract::<i64>().map_err(|_| {
                        error(format!(
                            "{name}[{i}]: {} is too large (at most {})",
                            short_repr(&x),
                            i64::MAX
                        ))
                    })?)
                } else {
                    Item::Missing
                })
            })
            .collect::<PyResult<_>>()?;
        refuse_mixed(&kinds, name)?;
    }
    let mut arr = asarray(obj, name)?;
    if column && arr.ndim() == 2 && arr.shape()[1] == 1 {
        let flat = arr.call_method1("reshape", (-1,)).map_err(|e| wrap(py, name, e))?;
        arr = flat.cast_into::<PyUntypedArray>().map_err(|_| error(format!("{name}: reshape")))?;
    }
    if arr.ndim() != 1 {
        return Err(error(format!(
            "{name}: expected a 1-D sequence, got {}",
            if arr.ndim() == 0 {
                format!("the single value {}", short_repr(obj))
            } else {
                format!("an array of shape {}", shape_text(arr.shape()))
            }
        )));
    }
    if arr.len() == 0 {
        return Ok(Vec::new());
    }
    match arr.dtype().kind() {
        b'u' if arr.dtype().itemsize() == 8 => {
            // uint64 above i64::MAX would wrap to negative numbers in int64.
            let v: Vec<u64> = contiguous(&arr, name, "uint64")?;
            v.into_iter()
                .enumerate()
                .map(|(i, x)| {
                    i64::try_from(x).map(Item::Index).map_err(|_| {
                        error(format!("{name}[{i}]: {x} is too large (at most {})", i64::MAX))
                    })
                })
                .collect()
        }
        b'i' | b'u' => {
            let v: Vec<i64> = contiguous(&arr, name, "int64")?;
            Ok(v.into_iter().map(Item::Index).collect())
        }
        b'U' | b'O' => {
            let list = arr.call_method0("tolist").map_err(|e| wrap(py, name, e))?;
            let mut out = Vec::with_capacity(arr.len());
            for (i, x) in list.try_iter()?.enumerate() {
                let x = x?;
                if x.is_none() {
                    out.push(Item::Missing);
                } else if let Ok(s) = x.cast::<PyString>() {
                    out.push(Item::Name(s.to_string()));
                } else if x.is_instance_of::<PyInt>() && !x.is_instance_of::<PyBool>() {
                    let v: i64 = x.extract().map_err(|_| {
                        error(format!("{name}[{i}]: {} does not fit in 64 bits", short_repr(&x)))
                    })?;
                    out.push(Item::Index(v));
                } else {
                    return Err(error(format!(
                        "{name}[{i}]: expected an integer or a name, got {} {}",
                        type_name(&x),
                        short_repr(&x)
                    )));
                }
            }
            refuse_mixed(&out, name)?;
            Ok(out)
        }
        _ => Err(error(format!(
            "{name}: expected integers or names, got an array of dtype {}",
            dtype_text(&arr)
        ))),
    }
}

/// Refuses a sequence that mixes integers and names (`[0, "sand"]`): one or the other, so
/// that `"1"` is never read as index 1 or the other way round.
fn refuse_mixed(items: &[Item], name: &str) -> PyResult<()> {
    // -1 is the "unknown" of known labels, not an index.
    let index = items.iter().position(|it| matches!(it, Item::Index(v) if *v >= 0));
    let text = items.iter().position(|it| matches!(it, Item::Name(_)));
    if let (Some(i), Some(j)) = (index, text) {
        return Err(error(format!(
            "{name}: mixes integers and names ({name}[{i}] is an integer, {name}[{j}] a name); \
             give all indices or all names"
        )));
    }
    Ok(())
}

/// Non-negative integers (image indices, costs, labels).
pub fn indices(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<usize>> {
    items(obj, name, false)?
        .into_iter()
        .enumerate()
        .map(|(i, it)| match it {
            Item::Index(v) if v >= 0 => Ok(v as usize),
            Item::Index(v) => {
                Err(error(format!("{name}[{i}]: expected a non-negative integer, got {v}")))
            }
            Item::Name(s) => Err(error(format!("{name}[{i}]: expected an integer, got {s:?}"))),
            Item::Missing => Err(error(format!("{name}[{i}]: expected an integer, got None"))),
        })
        .collect()
}

/// Observations: symbol indices or symbol names of `hmm`.
pub fn symbols(obj: &Bound<'_, PyAny>, hmm: &Hmm) -> PyResult<Vec<usize>> {
    if hmm.emission().is_none() {
        return Err(error(downlink::hmm::HmmError::NoEmission));
    }
    items(obj, "obs", true)?
        .into_iter()
        .enumerate()
        .map(|(t, it)| match it {
            Item::Index(v) if v >= 0 => Ok(v as usize),
            Item::Index(v) => Err(error(format!("obs: image {t}: symbol index {v} is negative"))),
            Item::Name(s) => hmm.symbol_index(&s).ok_or_else(|| {
                error(format!(
                    "obs: image {t}: unknown symbol {s:?} (the model's symbols: {})",
                    hmm.symbols().join(", ")
                ))
            }),
            Item::Missing => Err(error(format!("obs: image {t}: no observation (None)"))),
        })
        .collect()
}

/// Known labels: one entry per image, `-1` (or `None`) where unknown, else a state index or
/// state name of `hmm`.
pub fn known(obj: &Bound<'_, PyAny>, hmm: &Hmm, t_len: usize) -> PyResult<Vec<Option<usize>>> {
    let v = items(obj, "known", false)?;
    if v.len() != t_len {
        return Err(error(format!(
            "known: expected {t_len} entries (one per image, -1 where unknown), got {}",
            v.len()
        )));
    }
    v.into_iter()
        .enumerate()
        .map(|(t, it)| match it {
            Item::Index(-1) | Item::Missing => Ok(None),
            Item::Index(v) if v >= 0 => Ok(Some(v as usize)),
            Item::Index(v) => Err(error(format!(
                "known: image {t}: state index {v} is negative (use -1 for unknown)"
            ))),
            Item::Name(s) => hmm.state_index(&s).map(Some).ok_or_else(|| {
                error(format!(
                    "known: image {t}: unknown state {s:?} (the model's states: {})",
                    hmm.states().join(", ")
                ))
            }),
        })
        .collect()
}

/// The evidence of a traverse: discrete `obs` or soft `lik` (exactly one), and `known` labels.
pub fn evidence(
    hmm: &Hmm,
    obs: Option<&Bound<'_, PyAny>>,
    lik: Option<&Bound<'_, PyAny>>,
    known_labels: Option<&Bound<'_, PyAny>>,
) -> PyResult<Evidence> {
    let mut ev = match (obs, lik) {
        (Some(_), Some(_)) => {
            return Err(error("give obs (discrete observations) or lik (soft evidence), not both"))
        }
        (None, None) => {
            return Err(error(
                "no evidence: give obs (symbol indices or names, one per image) or lik (a T x d \
                 array of likelihoods)",
            ))
        }
        (Some(o), None) => Evidence::from_symbols(hmm, &symbols(o, hmm)?).map_err(error)?,
        (None, Some(l)) => Evidence::from_likelihoods(hmm, matrix(l, "lik")?).map_err(error)?,
    };
    if let Some(k) = known_labels {
        for (t, s) in known(k, hmm, ev.len())?.into_iter().enumerate() {
            if let Some(s) = s {
                ev.set_known(t, s).map_err(error)?;
            }
        }
    }
    Ok(ev)
}

/// A non-negative integer argument.
pub fn u64_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<u64> {
    if obj.is_instance_of::<PyBool>() {
        return Err(error(format!("{name}: expected a non-negative integer, got a bool")));
    }
    obj.extract::<u64>().map_err(|_| {
        error(format!("{name}: expected a non-negative integer, got {}", short_repr(obj)))
    })
}

/// A non-negative integer argument that indexes memory.
pub fn usize_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let v = u64_arg(obj, name)?;
    usize::try_from(v).map_err(|_| error(format!("{name}: {v} is too large")))
}

/// A bool argument (True or False; NumPy's bool too).
pub fn bool_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    let is_bool = obj.is_instance_of::<PyBool>()
        || obj.get_type().name().is_ok_and(|n| matches!(n.to_string().as_str(), "bool" | "bool_"));
    if !is_bool {
        return Err(error(format!("{name}: expected True or False, got {}", short_repr(obj))));
    }
    obj.is_truthy()
}

/// A real-number argument (any finiteness: the library checks ranges).
pub fn f64_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    if obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyString>() {
        return Err(error(format!("{name}: expected a number, got {}", short_repr(obj))));
    }
    obj.extract::<f64>()
        .map_err(|_| error(format!("{name}: expected a number, got {}", short_repr(obj))))
}

/// A string argument.
pub fn str_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    obj.extract::<String>()
        .map_err(|_| error(format!("{name}: expected a str, got {}", short_repr(obj))))
}

/// A file path (`str` or `os.PathLike`).
pub fn path_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<PathBuf> {
    obj.extract::<PathBuf>().map_err(|_| {
        error(format!("{name}: expected a path (str or os.PathLike), got {}", short_repr(obj)))
    })
}

/// Whether `obj` is a `str` or an `os.PathLike`.
pub fn is_path(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false)
}

/// Names for `n` entries: the given list of str, or `"0".."n-1"`.
pub fn names(obj: Option<&Bound<'_, PyAny>>, name: &str, n: usize) -> PyResult<Vec<String>> {
    let Some(obj) = obj else {
        return Ok((0..n).map(|i| i.to_string()).collect());
    };
    if obj.is_instance_of::<PyString>() {
        return Err(error(format!(
            "{name}: expected a list of str, got the str {}",
            short_repr(obj)
        )));
    }
    let iter = obj
        .try_iter()
        .map_err(|_| error(format!("{name}: expected a list of str, got {}", short_repr(obj))))?;
    iter.enumerate()
        .map(|(i, x)| {
            let x = x?;
            x.extract::<String>()
                .map_err(|_| error(format!("{name}[{i}]: expected a str, got {}", short_repr(&x))))
        })
        .collect()
}

/// A matrix as a new 2-D float64 array.
pub fn matrix_out<'py>(py: Python<'py>, m: &Matrix) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = Array2::from_shape_vec((m.rows(), m.cols()), m.as_slice().to_vec())
        .map_err(|e| error(format!("internal: {e}")))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// Indices as a new int64 array.
pub fn indices_out<'py>(py: Python<'py>, v: &[usize]) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_vec(py, v.iter().map(|&i| i as i64).collect())
}
