//! Studies built on the calibration and the protocol: `rhi.bootstrap`
//! (python/rhi/profile.py; rhi_experiment::bootstrap), `rhi.compare_region`
//! (python/rhi/compare.py; rhi_experiment::region) and `rhi.timecourse`
//! (python/rhi/experiment.py; rhi_experiment::timecourse).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_experiment::bootstrap::{
    BootstrapOptions, HumanData, bootstrap as run_bootstrap, read_participants,
};
use rhi_experiment::human;
use rhi_experiment::region::{RegionOptions, region as run_region};
use rhi_experiment::timecourse::{TimecourseOptions, timecourse as run_timecourse};

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;
use crate::experiment::columns::columns;

/// Refits the calibration of `lab`'s estimator to bootstrap resamples of the human data
/// (Table I, the Table-I-shaped CSV `human`, or the per-participant CSV `participants`),
/// in parallel without the GIL. `options`: a dict over `BootstrapOptions` ("replicates",
/// "seed", "max_iterations", "calibration": {…}). Returns (replicates, intervals, fit):
/// the replicates as a list of dicts ("replicate", "params": [[name, value], …], "chi2",
/// "drift_5cm", "drift_10cm"), the intervals as a dict of columns, the fit as a dict.
#[pyfunction]
#[pyo3(signature = (lab, options = None, *, human = None, participants = None))]
#[allow(clippy::type_complexity)]
pub fn bootstrap<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
    human: Option<PathBuf>,
    participants: Option<PathBuf>,
) -> errors::RhiResult<(Bound<'py, PyAny>, Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    let lab = lab.lab();
    let options: BootstrapOptions = conv::dict_over(
        options,
        "options",
        &BootstrapOptions::default(),
        "options",
        "bootstrap",
    )?;
    options.validate()?;
    let data = match (human, participants) {
        (Some(_), Some(_)) => {
            return Err(rhi_experiment::ExperimentError::Config {
                key: "human, participants".to_owned(),
                value: String::new(),
                reason: "give one of them, not both".to_owned(),
            }
            .into());
        }
        (Some(path), None) => HumanData::Table(human::read_table(&path)?),
        (None, Some(path)) => HumanData::Participants(read_participants(&path)?),
        (None, None) => HumanData::Table(human::table1()),
    };
    data.table()?;
    let result = errors::interruptible(py, "rhi.bootstrap", |cancel| {
        run_bootstrap(lab, &data, &options, &|| {}, cancel)
    })?;
    Ok((
        conv::to_py(py, &result.replicates)?,
        columns(py, &result.intervals)?,
        conv::to_py(py, &result.fit)?,
    ))
}

/// Reads the fusion-vs-selection verdict over the Δχ² region of the calibration of
/// `lab`'s estimator (rhi_experiment::region), in parallel without the GIL. `options`: a
/// dict over `RegionOptions` ("samples", "max_draws", "span", "delta_chi2", "seeds",
/// "first_seed", "distances_cm", "seed", "bci_samples", "sigma_felt_cm",
/// "sigma_seen_cm", "p_common", "bci", "bci_readouts", "calibration"). Returns (points,
/// summary, fit): the first two as dicts of columns, the fit as a dict.
#[pyfunction]
#[pyo3(signature = (lab, options = None, *, human = None))]
#[allow(clippy::type_complexity)]
pub fn region<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
    human: Option<PathBuf>,
) -> errors::RhiResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, Bound<'py, PyAny>)> {
    let lab = lab.lab();
    let options: RegionOptions = conv::dict_over(
        options,
        "options",
        &RegionOptions::default(),
        "options",
        "region",
    )?;
    options.validate()?;
    let human = human::table_or_table1(human.as_deref())?;
    let result = errors::interruptible(py, "rhi.compare_region", |cancel| {
        run_region(lab, &human, &options, &|| {}, cancel)
    })?;
    Ok((
        columns(py, &result.points)?,
        columns(py, &result.summary)?,
        conv::to_py(py, &result.fit)?,
    ))
}

/// Drift against stimulation length (rhi_experiment::timecourse) on `lab`, in parallel
/// without the GIL. `options`: a dict over `TimecourseOptions` ("stimulation_s",
/// "readouts", "synchrony", "seeds", "first_seed", "distance_cm"). Returns (trials,
/// summary) as dicts of columns.
#[pyfunction]
#[pyo3(signature = (lab, options = None))]
pub fn timecourse<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
) -> errors::RhiResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let lab = lab.lab();
    let options: TimecourseOptions = conv::dict_over(
        options,
        "options",
        &TimecourseOptions::default(),
        "options",
        "timecourse",
    )?;
    options.validate()?;
    let (rows, points) = errors::interruptible(py, "rhi.timecourse", |cancel| {
        run_timecourse(lab, &options, &|| {}, cancel)
    })?;
    Ok((columns(py, &rows)?, columns(py, &points)?))
}
