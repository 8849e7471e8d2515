//! `downlink._downlink`: the Python bindings of the `downlink` library.
//!
//! Everything here converts Python values into the library's types, calls the library in a
//! worker thread with the interpreter released (so other Python threads run during long calls,
//! and Ctrl-C ends them at once: [`interrupt`]), and converts the answer back into NumPy arrays
//! and Python objects. Every error, the library's and a bad argument's
//! alike, is raised as `downlink.DownlinkError` (a `ValueError`) with one line of text: the
//! library's own message where the library found the fault.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

mod archive;
mod args;
mod convert;
mod estimator;
mod fit;
mod interrupt;
mod map;
mod model;
mod plan;
mod selection;
mod sweep;
mod texture;
mod train;

create_exception!(
    downlink,
    DownlinkError,
    PyValueError,
    "Raised for every invalid argument and every error of the library, with one line of text \
     (the same message as the command line gives)."
);

/// Information-optimal selective downlink on a hidden Markov chain (compiled part).
#[pymodule]
fn _downlink(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DownlinkError", m.py().get_type::<DownlinkError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<model::Hmm>()?;
    m.add_class::<model::Posterior>()?;
    m.add_class::<selection::Selection>()?;
    m.add_class::<texture::TextureClassifier>()?;
    m.add_class::<map::UnitMap>()?;
    m.add_class::<map::MapLabels>()?;
    m.add_class::<fit::BaumWelchResult>()?;
    m.add_class::<texture::ClassifyIter>()?;
    m.add_class::<plan::Plan>()?;
    m.add_function(wrap_pyfunction!(selection::select, m)?)?;
    m.add_function(wrap_pyfunction!(selection::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(selection::_residual_entropies, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit_supervised, m)?)?;
    m.add_function(wrap_pyfunction!(fit::baum_welch, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(plan::plan_images, m)?)?;
    m.add_function(wrap_pyfunction!(archive::_plan_classified, m)?)?;
    m.add_function(wrap_pyfunction!(archive::_stage_folder, m)?)?;
    m.add_function(wrap_pyfunction!(archive::_commit_folder, m)?)?;
    m.add_function(wrap_pyfunction!(train::train_texture, m)?)?;
    m.add_function(wrap_pyfunction!(map::label_from_map, m)?)?;
    m.add_function(wrap_pyfunction!(map::map_probabilities, m)?)?;
    m.add_function(wrap_pyfunction!(map::map_state_probabilities, m)?)?;
    m.add_function(wrap_pyfunction!(model::default_model, m)?)?;
    m.add_function(wrap_pyfunction!(model::soft_evidence, m)?)?;
    m.add_function(wrap_pyfunction!(estimator::_categorical_score, m)?)?;
    m.add_function(wrap_pyfunction!(estimator::_categorical_viterbi, m)?)?;
    m.add_function(wrap_pyfunction!(estimator::_categorical_estep, m)?)?;
    m.add_function(wrap_pyfunction!(estimator::_check_model_size, m)?)?;
    Ok(())
}
