//! `rhi.profile` (python/rhi/profile.py): profile likelihoods of the calibration against
//! Table I (rhi_experiment::profile).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_experiment::human;
use rhi_experiment::profile::{ProfileOptions, profile as run_profile};

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;
use crate::experiment::columns::columns;

/// Profiles the χ² of the calibration of `lab`'s estimator against the human drift
/// (Table I, or the Table-I-shaped CSV `human`), in parallel without the GIL. `options`:
/// a dict over `ProfileOptions` ("params", "points", "span", "max_iterations",
/// "calibration": {"params", "seeds", "first_seed", "b1_scan", "max_iterations",
/// "tolerance"}). Returns (points, intervals, fit): the first two as dicts of columns, the
/// fit as a dict ("params": [[name, value], …], "chi2", "points", "evaluations").
#[pyfunction]
#[pyo3(signature = (lab, options = None, *, human = None))]
#[allow(clippy::type_complexity)]
pub fn profile<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
    human: Option<PathBuf>,
) -> errors::RhiResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    let lab = lab.lab();
    let options: ProfileOptions = conv::dict_over(
        options,
        "options",
        &ProfileOptions::default(),
        "options",
        "profile",
    )?;
    options.validate()?;
    let human = human::table_or_table1(human.as_deref())?;
    let result = errors::interruptible(py, "rhi.profile", |cancel| {
        run_profile(lab, &human, &options, &|| {}, cancel)
    })?;
    Ok((
        columns(py, &result.points)?,
        columns(py, &result.intervals)?,
        conv::to_py(py, &result.fit)?,
    ))
}
