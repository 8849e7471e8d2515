//! `downlink.sweep`.

use crate::args;
use crate::convert::{bool_arg, f64_arg, str_arg, u64_arg, usize_arg, vector};
use crate::interrupt::interruptible;
use downlink::select::Method;
use downlink::sim::sweep::{sweep as run_sweep, SweepParams, SweepRow};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyString};

/// A grid axis: one number or a sequence of numbers.
fn axis(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(vec![f64_arg(obj, name)?]);
    }
    vector(obj, name)
}

/// The seed paper's Fig. 5 experiment: for every cell (switch, error) of the grid, `trials`
/// simulated traverses of `length` images over `n_states` units, each method returning
/// `budget` images, scored against the simulated truth. Returns a dict of NumPy arrays, one per
/// column of the command line's sweep.csv, in its order, typed from the rows (int64 counts,
/// uint64 seed, float64 measures, a str array of methods); with `as_frame=True`, a pandas
/// DataFrame of the same columns (pandas must be installed). `switch` and `error` default to
/// the command line's grid 0.02, 0.04, ..., 0.5 (625 cells: give smaller grids for a quick
/// run). Reproducible for a seed whatever the number of threads. (The former keyword `states=`
/// for `n_states` still works, with a DeprecationWarning.)
#[pyfunction]
#[pyo3(
    signature = (length=args::int(30), budget=args::int(6), switch=None, error=None,
                 trials=args::int(200), seed=args::int(1),
                 methods=args::texts(&["optimal", "periodic"]), n_states=args::int(2),
                 assume_switch=None, assume_error=None, as_frame=args::boolean(false), **renamed),
    text_signature = "(length=30, budget=6, switch=None, error=None, trials=200, seed=1, \
                      methods=(\"optimal\", \"periodic\"), n_states=2, assume_switch=None, \
                      assume_error=None, as_frame=False)"
)]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    length: Py<PyAny>,
    budget: Py<PyAny>,
    switch: Option<&Bound<'py, PyAny>>,
    error: Option<&Bound<'py, PyAny>>,
    trials: Py<PyAny>,
    seed: Py<PyAny>,
    methods: Py<PyAny>,
    n_states: Py<PyAny>,
    assume_switch: Option<&Bound<'py, PyAny>>,
    assume_error: Option<&Bound<'py, PyAny>>,
    as_frame: Py<PyAny>,
    renamed: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = SweepParams::default();
    let old = args::renamed(py, "sweep", renamed, &[("states", "n_states")])?;
    let n_states = match old[0].clone() {
        // A value other than the default under the new name as well is a conflict.
        Some(_) if n_states.bind(py).ne(2)? => {
            return Err(crate::convert::error(
                "give n_states, not both n_states and states (its former name)",
            ))
        }
        Some(v) => v,
        None => n_states.bind(py).clone(),
    };
    let methods = methods.bind(py);
    let methods = if methods.is_instance_of::<PyString>() {
        vec![str_arg(methods, "methods")?]
    } else {
        let it = methods
            .try_iter()
            .map_err(|_| crate::convert::error("methods: expected a list of method names"))?;
        it.map(|x| str_arg(&x?, "methods")).collect::<PyResult<Vec<_>>>()?
    };
    let methods = methods
        .iter()
        .map(|m| m.parse::<Method>().map_err(crate::convert::error))
        .collect::<PyResult<Vec<_>>>()?;
    let opt_f64 = |o: Option<&Bound<'py, PyAny>>, name| {
        o.filter(|v| !v.is_none()).map(|v| f64_arg(v, name)).transpose()
    };
    let given = args::given;
    let p = SweepParams {
        states: usize_arg(&n_states, "n_states")?,
        length: usize_arg(length.bind(py), "length")?,
        budget: usize_arg(budget.bind(py), "budget")?,
        switch: given(switch).map_or(Ok(d.switch.clone()), |v| axis(v, "switch"))?,
        error: given(error).map_or(Ok(d.error.clone()), |v| axis(v, "error"))?,
        trials: usize_arg(trials.bind(py), "trials")?,
        seed: u64_arg(seed.bind(py), "seed")?,
        methods,
        assume_switch: opt_f64(assume_switch, "assume_switch")?,
        assume_error: opt_f64(assume_error, "assume_error")?,
    };
    let rows = interruptible(py, move || run_sweep(&p, &|_| {}))?.map_err(crate::convert::error)?;
    let cols = columns(py, &rows)?;
    if !bool_arg(as_frame.bind(py), "as_frame")? {
        return Ok(cols.into_any());
    }
    let pandas = py.import("pandas").map_err(|_| {
        crate::convert::error("as_frame=True needs pandas (pip install pandas), which is absent")
    })?;
    pandas.call_method1("DataFrame", (cols,))
}

/// A float64 column of the rows.
fn floats<'py>(
    py: Python<'py>,
    rows: &[SweepRow],
    f: impl Fn(&SweepRow) -> f64,
) -> Bound<'py, PyAny> {
    PyArray1::from_iter(py, rows.iter().map(f)).into_any()
}

/// An int64 column of the rows.
fn ints<'py>(
    py: Python<'py>,
    rows: &[SweepRow],
    f: impl Fn(&SweepRow) -> usize,
) -> Bound<'py, PyAny> {
    PyArray1::from_iter(py, rows.iter().map(|r| f(r) as i64)).into_any()
}

/// The columns of sweep.csv, in its order, typed from the rows (`SweepRow`'s fields; the CLI
/// writes the same fields in the same order).
fn columns<'py>(py: Python<'py>, rows: &[SweepRow]) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let methods: Vec<&str> = rows.iter().map(|r| r.method.as_str()).collect();
    let method = py.import("numpy")?.call_method1("array", (methods, "U"))?;
    let seed = PyArray1::from_iter(py, rows.iter().map(|r| r.seed)).into_any();
    let cols: Vec<(&str, Bound<'py, PyAny>)> = vec![
        ("switch", floats(py, rows, |r| r.switch)),
        ("error", floats(py, rows, |r| r.error)),
        ("method", method),
        ("trials", ints(py, rows, |r| r.trials)),
        ("seed", seed),
        ("length", ints(py, rows, |r| r.length)),
        ("budget", ints(py, rows, |r| r.budget)),
        ("assumed_switch", floats(py, rows, |r| r.assumed_switch)),
        ("assumed_error", floats(py, rows, |r| r.assumed_error)),
        ("gap_variance_mean", floats(py, rows, |r| r.gap_variance_mean)),
        ("gap_variance_sd", floats(py, rows, |r| r.gap_variance_sd)),
        (
            "expected_residual_entropy_bits_mean",
            floats(py, rows, |r| r.expected_residual_entropy_bits_mean),
        ),
        (
            "expected_residual_entropy_bits_sd",
            floats(py, rows, |r| r.expected_residual_entropy_bits_sd),
        ),
        (
            "realised_residual_entropy_bits_mean",
            floats(py, rows, |r| r.realised_residual_entropy_bits_mean),
        ),
        (
            "realised_residual_entropy_bits_sd",
            floats(py, rows, |r| r.realised_residual_entropy_bits_sd),
        ),
        ("label_error_mean", floats(py, rows, |r| r.label_error_mean)),
        ("label_error_sd", floats(py, rows, |r| r.label_error_sd)),
        ("boundary_distance_mean", floats(py, rows, |r| r.boundary_distance_mean)),
        ("boundary_distance_sd", floats(py, rows, |r| r.boundary_distance_sd)),
        ("boundary_trials", ints(py, rows, |r| r.boundary_trials)),
    ];
    for (name, col) in cols {
        out.set_item(name, col)?;
    }
    Ok(out)
}
