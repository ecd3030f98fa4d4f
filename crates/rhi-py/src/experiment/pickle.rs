//! Pickling a `Lab` (Dask ships it to workers): its configuration and g_v's training set,
//! from which g_v is refitted, deterministically, without sampling the world again.

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_experiment::Lab;
use rhi_experiment::presets::DEFAULT_PRESET;
use rhi_sim::learn::TrainingSet;

use super::PyLab;
use super::config::experiment_config_of;
use crate::conv;
use crate::errors::{self, RhiResult};

/// Rebuilds a pickled `Lab` (see `Lab.__reduce__`): the configuration and g_v's training
/// set; g_v is refitted to the same data (deterministic), the world is not sampled again.
#[pyfunction]
#[pyo3(name = "_lab_from_state")]
pub fn lab_from_state(py: Python<'_>, state: &Bound<'_, PyDict>) -> RhiResult<PyLab> {
    let item = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        state
            .get_item(key)?
            .ok_or_else(|| errors::type_error(format!("Lab state: missing `{key}`")))
    };
    let config = experiment_config_of(Some(&item("config")?), DEFAULT_PRESET)?;
    let n = config.estimator.n_joints;
    let rows = |m: conv::Matrix| (0..m.rows).map(|r| m.row(r).to_vec()).collect::<Vec<_>>();
    let pairs = |m: conv::Matrix| {
        (0..m.rows)
            .map(|r| [m.row(r)[0], m.row(r)[1]])
            .collect::<Vec<_>>()
    };
    let data = TrainingSet {
        x_true: rows(conv::matrix(&item("x_true")?, "x_true", None, Some(n))?),
        x_measured: rows(conv::matrix(
            &item("x_measured")?,
            "x_measured",
            None,
            Some(n),
        )?),
        y_true: pairs(conv::matrix(&item("y_true")?, "y_true", None, Some(2))?),
        y_observed: pairs(conv::matrix(
            &item("y_observed")?,
            "y_observed",
            None,
            Some(2),
        )?),
        time_s: conv::vector(&item("time_s")?, "time_s", None)?,
    };
    let inner = errors::interruptible_owned(py, "Lab unpickling", move |cancel| {
        Lab::with_training_set_with(config, data, cancel)
    })?;
    Ok(PyLab { inner })
}

/// The state `Lab.__reduce__` returns: the configuration and g_v's training set.
pub(crate) fn state<'py>(py: Python<'py>, lab: &Lab) -> PyResult<Bound<'py, PyDict>> {
    let data = &lab.gv().data;
    let n = lab.config().estimator.n_joints;
    let flat = |rows: &[Vec<f64>]| rows.concat();
    let state = PyDict::new(py);
    state.set_item("config", conv::to_py(py, lab.config())?)?;
    let m = data.x_true.len();
    state.set_item("x_true", conv::array2(py, &flat(&data.x_true), m, n)?)?;
    state.set_item(
        "x_measured",
        conv::array2(py, &flat(&data.x_measured), m, n)?,
    )?;
    state.set_item("y_true", conv::array2(py, &data.y_true.concat(), m, 2)?)?;
    state.set_item(
        "y_observed",
        conv::array2(py, &data.y_observed.concat(), m, 2)?,
    )?;
    state.set_item("time_s", conv::array1(py, &data.time_s))?;
    Ok(state)
}
