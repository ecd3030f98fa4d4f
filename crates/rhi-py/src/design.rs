//! `rhi.design` (python/rhi/design.py): simulated power of candidate human studies to tell
//! fusion from selection (rhi_experiment::design).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_experiment::design::{DesignOptions, design_study};
use rhi_experiment::human;
use rhi_experiment::models::Observations;

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;
use crate::experiment::columns::columns;

/// Runs the design study of `options` (a dict over `DesignOptions`: "distance_sets_cm",
/// "stimulation_s", "delays_s", "synchrony", "repeats", "participants", "studies",
/// "check_studies", "seed", "alpha", "target_power", "bootstrap", "rivals", "surface",
/// "bci_trials", "fit", "cost") on `lab`, the rivals fitted to Table I or the
/// Table-I-shaped CSV `human`, in parallel without the GIL (interruptible).
/// Returns a dict: "rows" and "predictions" (dicts of columns), "check" (a dict or None),
/// "recommended" and "chosen" (design indices or None), "fusion_model",
/// "selection_model".
#[pyfunction]
#[pyo3(signature = (lab, options = None, *, human = None))]
pub fn design<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
    human: Option<PathBuf>,
) -> errors::RhiResult<Bound<'py, PyDict>> {
    let lab = lab.lab();
    let options: DesignOptions = conv::dict_over(
        options,
        "options",
        &DesignOptions::default(),
        "options",
        "design",
    )?;
    options.validate(lab.config())?;
    let observations = Observations::from_table(&human::table_or_table1(human.as_deref())?)?;
    let result = errors::interruptible(py, "rhi.design", |cancel| {
        design_study(lab, &observations, &options, &|_| {}, cancel)
    })?;
    let out = PyDict::new(py);
    out.set_item("rows", columns(py, &result.rows)?)?;
    out.set_item("predictions", columns(py, &result.predictions)?)?;
    out.set_item("check", conv::to_py(py, &result.check)?)?;
    out.set_item("recommended", result.recommended)?;
    out.set_item("chosen", result.chosen)?;
    out.set_item("fusion_model", &result.fusion_model)?;
    out.set_item("selection_model", &result.selection_model)?;
    Ok(out)
}
