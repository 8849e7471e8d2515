//! `downlink.sweep`.

use crate::convert::{error, f64_arg, str_arg, u64_arg, usize_arg, vector};
use downlink::select::Method;
use downlink::sim::sweep::{sweep as run_sweep, sweep_to_csv, SweepParams};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyFloat, PyInt, PyList};

/// A grid axis: one number or a sequence of numbers.
fn axis(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return Ok(vec![f64_arg(obj, name)?]);
    }
    vector(obj, name)
}

/// The seed paper's Fig. 5 experiment: for every cell (switch, error) of the grid, `trials`
/// simulated traverses of `length` images over `states` units, each method returning `budget`
/// images, scored against the simulated truth. Returns a dict of columns, the columns of the
/// command line's sweep.csv in its order: NumPy arrays (int64 or float64), and the method column
/// as a list of str. `switch` and `error` default to the command line's grid 0.02, 0.04, ...,
/// 0.5 (625 cells: give smaller grids for a quick run). Reproducible for a seed whatever the
/// number of threads.
#[pyfunction]
#[pyo3(
    signature = (length=None, budget=None, switch=None, error=None, trials=None, seed=None,
                 methods=None, states=None, assume_switch=None, assume_error=None),
    text_signature = "(length=30, budget=6, switch=None, error=None, trials=200, seed=1, \
                      methods=(\"optimal\", \"periodic\"), states=2, assume_switch=None, \
                      assume_error=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    length: Option<&Bound<'py, PyAny>>,
    budget: Option<&Bound<'py, PyAny>>,
    switch: Option<&Bound<'py, PyAny>>,
    error: Option<&Bound<'py, PyAny>>,
    trials: Option<&Bound<'py, PyAny>>,
    seed: Option<&Bound<'py, PyAny>>,
    methods: Option<&Bound<'py, PyAny>>,
    states: Option<&Bound<'py, PyAny>>,
    assume_switch: Option<&Bound<'py, PyAny>>,
    assume_error: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = SweepParams::default();
    let methods = match methods {
        Some(m) => {
            if m.is_instance_of::<pyo3::types::PyString>() {
                vec![str_arg(m, "methods")?]
            } else {
                let it = m.try_iter().map_err(|_| {
                    crate::convert::error("methods: expected a list of method names")
                })?;
                it.map(|x| str_arg(&x?, "methods")).collect::<PyResult<Vec<_>>>()?
            }
        }
        None => vec!["optimal".into(), "periodic".into()],
    };
    let methods = methods
        .iter()
        .map(|m| m.parse::<Method>().map_err(crate::convert::error))
        .collect::<PyResult<Vec<_>>>()?;
    let opt_f64 = |o: Option<&Bound<'py, PyAny>>, name| o.map(|v| f64_arg(v, name)).transpose();
    let p = SweepParams {
        states: states.map_or(Ok(d.states), |v| usize_arg(v, "states"))?,
        length: length.map_or(Ok(d.length), |v| usize_arg(v, "length"))?,
        budget: budget.map_or(Ok(d.budget), |v| usize_arg(v, "budget"))?,
        switch: switch.map_or(Ok(d.switch.clone()), |v| axis(v, "switch"))?,
        error: error.map_or(Ok(d.error.clone()), |v| axis(v, "error"))?,
        trials: trials.map_or(Ok(d.trials), |v| usize_arg(v, "trials"))?,
        seed: seed.map_or(Ok(1), |v| u64_arg(v, "seed"))?,
        methods,
        assume_switch: opt_f64(assume_switch, "assume_switch")?,
        assume_error: opt_f64(assume_error, "assume_error")?,
    };
    let csv = py
        .detach(|| run_sweep(&p, &|_| {}).map(|rows| sweep_to_csv(&rows)))
        .map_err(crate::convert::error)?;
    columns(py, &csv)
}

/// The columns of sweep.csv text: `method` as a list of str, integer columns as int64 arrays,
/// the others as float64 arrays (numbers are written by the library in shortest round-trip form,
/// so they read back exactly).
fn columns<'py>(py: Python<'py>, csv: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let rows: Vec<Vec<&str>> =
        lines.filter(|l| !l.is_empty()).map(|l| l.split(',').collect()).collect();
    let out = PyDict::new(py);
    for (j, name) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r.get(j).copied().unwrap_or("")).collect();
        if *name == "method" {
            out.set_item(name, PyList::new(py, cells)?)?;
        } else if let Ok(ints) =
            cells.iter().map(|c| c.parse::<i64>()).collect::<Result<Vec<_>, _>>()
        {
            out.set_item(name, PyArray1::from_vec(py, ints))?;
        } else {
            let floats = cells
                .iter()
                .map(|c| c.parse::<f64>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| error(format!("sweep.csv column {name}: {e}")))?;
            out.set_item(name, PyArray1::from_vec(py, floats))?;
        }
    }
    Ok(out)
}
