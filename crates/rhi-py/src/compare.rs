//! `rhi.compare` (python/rhi/compare.py): the free-energy estimator against Bayesian
//! causal inference on the same simulated trials (rhi_experiment::compare), and the
//! two shape measures of a drift distribution.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rhi_experiment::{
    CompareConfig, bimodality_coefficient, compare as run_compare, intermediate_fraction,
    summarise_compare,
};
use serde::Serialize;
use serde_json::Value;

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;

/// Rows of a table as columns: a column of numbers (JSON null = NaN, as serde writes a
/// NaN) becomes a float64 array (int64 when every value is an integer), any other
/// column a list of its values.
fn columns<'py, T: Serialize>(py: Python<'py>, rows: &[T]) -> PyResult<Bound<'py, PyDict>> {
    let values: Vec<Value> = rows.iter().map(conv::json_of).collect::<PyResult<_>>()?;
    let d = PyDict::new(py);
    let Some(Value::Object(first)) = values.first() else {
        return Ok(d);
    };
    for key in first.keys() {
        let col: Vec<&Value> = values
            .iter()
            .map(|v| v.get(key).unwrap_or(&Value::Null))
            .collect();
        let numeric = col.iter().all(|v| v.is_number() || v.is_null());
        if numeric && col.iter().all(|v| v.is_i64()) {
            let ints: Vec<i64> = col.iter().filter_map(|v| v.as_i64()).collect();
            d.set_item(key, numpy::PyArray1::from_vec(py, ints))?;
        } else if numeric {
            let floats: Vec<f64> = col.iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect();
            d.set_item(key, conv::array1(py, &floats))?;
        } else {
            let list = PyList::empty(py);
            for v in col {
                list.append(conv::from_json(py, v)?)?;
            }
            d.set_item(key, list)?;
        }
    }
    Ok(d)
}

/// Runs the comparison of `compare` (a dict over the configuration's `compare` table:
/// "distances_cm", "synchrony", "side", "seeds", "first_seed", "stimulation_s",
/// "fe_window_s", "variants", "readouts", "bci") on `lab`'s learned g_v, in parallel
/// without the GIL. Returns (trials, summary) as dicts of columns.
#[pyfunction]
#[pyo3(signature = (lab, compare = None))]
pub fn compare<'py>(
    py: Python<'py>,
    lab: &PyLab,
    compare: Option<&Bound<'py, PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let lab = lab.lab();
    let over = conv::optional_dict(compare, "compare")?;
    let config: CompareConfig = conv::deserialize_over(
        conv::json_of(&lab.config().compare)?,
        over,
        "config",
        "compare",
    )?;
    config.validate().map_err(errors::sim)?;
    let rows = errors::guard("rhi.compare", || {
        py.detach(|| run_compare(lab, &config, &|| {}))
            .map_err(errors::sim)
    })?;
    let summary = summarise_compare(&rows);
    Ok((columns(py, &rows)?, columns(py, &summary)?))
}

/// The bimodality coefficient of a 1-D array (NaN for fewer than 4 values, a non-finite
/// value or no spread): see `rhi_experiment::compare`.
#[pyfunction]
pub fn bimodality(values: &Bound<'_, PyAny>) -> PyResult<f64> {
    let v = conv::vector_allow_nan(values, "values", None)?;
    Ok(bimodality_coefficient(&v))
}

/// The fraction of values strictly inside the middle half between their 5th and 95th
/// percentiles (NaN for no values, a non-finite value or coinciding percentiles).
#[pyfunction]
pub fn intermediate(values: &Bound<'_, PyAny>) -> PyResult<f64> {
    let v = conv::vector_allow_nan(values, "values", None)?;
    Ok(intermediate_fraction(&v))
}
