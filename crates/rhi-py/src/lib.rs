//! Python bindings of rhi: the private native module `rhi._rhi`, re-exported by the
//! Python package `rhi` (python/rhi/__init__.py).
//!
//! Bindings only (STYLE.md): every numpy, shape and dtype check is in [`conv`], every
//! mapping of a Rust error to a Python exception in [`errors`], and one file wraps each
//! area: [`action`], [`gp`], [`estimator`], [`world`], [`experiment`], [`bci`], [`compare`], [`models`], [`profile`], [`studies`], and
//! [`tables`] (Rust's tables for Python). Long
//! calls release the GIL (`py.detach`); every wrapped value that a method can change is
//! shared between threads through [`sync`] (no pyo3 borrow flag, so no `PanicException`
//! when a thread calls a method while another thread's call runs without the GIL).

mod action;
mod bci;
mod compare;
mod conv;
mod design;
mod errors;
mod estimator;
mod experiment;
mod gp;
mod models;
mod profile;
mod studies;
mod sync;
mod tables;
mod world;

use pyo3::prelude::*;

#[pymodule]
fn _rhi(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_PRESET", rhi_experiment::presets::DEFAULT_PRESET)?;
    errors::register(m)?;
    m.add_class::<gp::PyGaussianProcess>()?;
    m.add_class::<estimator::PyBodyEstimator>()?;
    m.add_function(wrap_pyfunction!(estimator::presets, m)?)?;
    m.add_function(wrap_pyfunction!(estimator::preset_config, m)?)?;
    m.add_class::<world::PyWorld>()?;
    m.add_class::<experiment::PyLab>()?;
    m.add_function(wrap_pyfunction!(experiment::config::experiment_config, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::config::load_study, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::pickle::lab_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(tables::summarise, m)?)?;
    m.add_function(wrap_pyfunction!(tables::plan_chunks, m)?)?;
    m.add_function(wrap_pyfunction!(tables::parameters, m)?)?;
    m.add_function(wrap_pyfunction!(tables::table1_csv, m)?)?;
    m.add_class::<bci::PyCausalInference>()?;
    m.add_function(wrap_pyfunction!(bci::readouts, m)?)?;
    m.add_function(wrap_pyfunction!(compare::compare, m)?)?;
    m.add_function(wrap_pyfunction!(compare::bimodality, m)?)?;
    m.add_function(wrap_pyfunction!(compare::intermediate, m)?)?;
    m.add_function(wrap_pyfunction!(profile::profile, m)?)?;
    m.add_function(wrap_pyfunction!(models::model_comparison, m)?)?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(models::summary_log_likelihood, m)?)?;
    m.add_function(wrap_pyfunction!(studies::bootstrap, m)?)?;
    m.add_function(wrap_pyfunction!(studies::region, m)?)?;
    m.add_function(wrap_pyfunction!(studies::timecourse, m)?)?;
    m.add_function(wrap_pyfunction!(action::run_closed_loop, m)?)?;
    m.add_function(wrap_pyfunction!(action::run_reaching, m)?)?;
    Ok(())
}
