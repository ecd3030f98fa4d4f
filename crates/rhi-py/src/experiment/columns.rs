//! Rust's tables as Python columns (dicts of numpy arrays and lists), from which
//! python/rhi builds DataFrames without recomputing anything.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rhi_core::fe::Param;
use rhi_experiment::{EstimatorParams, StepWorld, TrialRecord, TrialRow};
use serde::Serialize;
use serde_json::Value;

use crate::conv;

/// Rows of a table as columns: the union of the rows' keys in the order first met (a
/// row lacking a key, e.g. a parameter it does not override, holds null there); a column
/// of numbers (JSON null = NaN, as serde writes a NaN) becomes a float64 array (int64
/// when every value is an integer), any other column a list of its values.
pub(crate) fn columns<'py, T: Serialize>(
    py: Python<'py>,
    rows: &[T],
) -> PyResult<Bound<'py, PyDict>> {
    let values: Vec<Value> = rows.iter().map(conv::json_of).collect::<PyResult<_>>()?;
    let d = PyDict::new(py);
    let mut keys: Vec<&String> = Vec::new();
    for v in &values {
        if let Value::Object(row) = v {
            for key in row.keys() {
                if !keys.contains(&key) {
                    keys.push(key);
                }
            }
        }
    }
    for key in keys {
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

/// The trial table as columns, in the order of TrialRow's columns (what serde writes of
/// it: [`columns`]), a column for each parameter any row overrides (NaN where a row does
/// not) after `seed`, in the order of `Param::ALL`.
pub(crate) fn rows_dict<'py>(py: Python<'py>, rows: &[TrialRow]) -> PyResult<Bound<'py, PyDict>> {
    rows_dict_with(py, rows, &[])
}

/// [`rows_dict`] with a column for each parameter of `always` even where no row overrides
/// it (all NaN), so that every chunk of the same condition table has the same columns: the
/// parameter columns follow `seed`, in the order of `Param::ALL`.
pub(crate) fn rows_dict_with<'py>(
    py: Python<'py>,
    rows: &[TrialRow],
    always: &[Param],
) -> PyResult<Bound<'py, PyDict>> {
    let d = columns(py, rows)?;
    let out = PyDict::new(py);
    let nan = conv::array1(py, &vec![f64::NAN; rows.len()]);
    for (key, value) in d.iter() {
        let name: String = key.extract()?;
        if Param::from_name(&name).is_some() {
            continue;
        }
        out.set_item(&key, value)?;
        if name == "seed" {
            for param in Param::ALL {
                match d.get_item(param.name())? {
                    Some(column) => out.set_item(param.name(), column)?,
                    None if always.contains(&param) => out.set_item(param.name(), &nan)?,
                    None => {}
                }
            }
        }
    }
    Ok(out)
}

/// One float column per estimator parameter that any row overrides (NaN where a row does
/// not), in the order of `Param::ALL`.
pub(crate) fn set_param_columns<'py>(
    d: &Bound<'py, PyDict>,
    py: Python<'py>,
    params: &[EstimatorParams],
    always: &[Param],
) -> PyResult<()> {
    for param in Param::ALL {
        if always.contains(&param) || params.iter().any(|p| p.get(param).is_some()) {
            let column: Vec<f64> = params
                .iter()
                .map(|p| p.get(param).unwrap_or(f64::NAN))
                .collect();
            d.set_item(param.name(), conv::array1(py, &column))?;
        }
    }
    Ok(())
}

/// The recorded steps as columns: 1-D arrays, or (T, k) arrays for vector fields
/// ("seen_touch" has NaN rows where no fake arm was seen). The estimator's columns come
/// from the record's trace, the world's from its steps.
pub(crate) fn steps_dict<'py>(
    py: Python<'py>,
    record: &TrialRecord,
) -> PyResult<Bound<'py, PyDict>> {
    let trace = record.trace();
    let world = record.world();
    let t = record.len();
    let n = trace.n_joints();
    let mut time = Vec::with_capacity(t);
    let mut x_true = Vec::with_capacity(t * n);
    let mut touch = Vec::with_capacity(t);
    let mut seen = Vec::with_capacity(2 * t);
    let mut drift = Vec::with_capacity(t);
    let mut visual_drift = Vec::with_capacity(t);
    for s in world {
        // Exhaustive on purpose: a new field of StepWorld fails to compile here.
        let StepWorld {
            time_s,
            x_true_rad,
            touch: s_t,
            seen_touch,
            synchrony_s: _,
            drift_cm,
            visual_drift_cm,
        } = s;
        time.push(*time_s);
        x_true.extend_from_slice(x_true_rad);
        touch.push(*s_t);
        seen.extend_from_slice(&seen_touch.unwrap_or([f64::NAN; 2]));
        drift.push(*drift_cm);
        visual_drift.push(*visual_drift_cm);
    }
    let series = |s: rhi_core::fe::TraceSeries<'_>| conv::array2(py, s.as_slice(), t, s.width());
    let d = PyDict::new(py);
    d.set_item("time_s", conv::array1(py, &time))?;
    d.set_item("x_true_rad", conv::array2(py, &x_true, t, n)?)?;
    d.set_item("belief_rad", series(trace.belief())?)?;
    d.set_item("prior_rad", series(trace.prior())?)?;
    d.set_item("e_x", series(trace.e_x())?)?;
    d.set_item("e_p", series(trace.e_p())?)?;
    d.set_item("e_vt", series(trace.e_vt())?)?;
    d.set_item("g_v", series(trace.g_v())?)?;
    d.set_item("g_t", conv::array1(py, trace.g_t()))?;
    d.set_item("touch", conv::array1(py, &touch))?;
    d.set_item("seen_touch", conv::array2(py, &seen, t, 2)?)?;
    d.set_item("free_energy", conv::array1(py, trace.free_energy()))?;
    d.set_item("drift_cm", conv::array1(py, &drift))?;
    // With the rubber hand's latent (SPEC.md §1): r̂ and the visual drift of every step.
    let rubber = trace.rubber_hand();
    if rubber.len() == t && t > 0 {
        d.set_item("rubber_hand", series(rubber)?)?;
        d.set_item("visual_drift_cm", conv::array1(py, &visual_drift))?;
    }
    Ok(d)
}

/// One row's columns (each of one entry) as a dict of plain values: numpy scalars become
/// Python ints and floats.
pub(crate) fn single_row<'py>(
    py: Python<'py>,
    columns: &Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let flat = PyDict::new(py);
    for (k, v) in columns.iter() {
        let item = v.get_item(0)?;
        let item = if item.hasattr("item")? {
            item.call_method0("item")?
        } else {
            item
        };
        flat.set_item(k, item)?;
    }
    Ok(flat)
}
