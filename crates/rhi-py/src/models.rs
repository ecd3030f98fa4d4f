//! `rhi.model_comparison` (python/rhi/models.py): the fitted rivals on one likelihood of
//! the human data (rhi_experiment::models), and the summary likelihood itself
//! (rhi_core::stats::likelihood) for checks against scipy.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_core::stats::{SampleSummary, summary_ln_likelihood};
use rhi_experiment::human;
use rhi_experiment::models::{
    CheckOptions, ModelOptions, ModelSet, Observations, RecoveryDesign, RecoveryOptions,
    compare_models, predictive_checks, read_participants, recovery as run_recovery,
};

use crate::conv;
use crate::errors;
use crate::experiment::PyLab;
use crate::experiment::columns::columns;

/// Fits the rivals of `options` (a dict over `ModelOptions`: "rivals", "surface",
/// "quadrature_nodes", "repeats", "bci_trials", "bci_seed", "bci", "fit",
/// "cross_validate") to the human data (Table I, the Table-I-shaped CSV `human` or the
/// per-participant CSV `participants`) on `lab`, in parallel without the GIL. With
/// `recovery` (a dict over `RecoveryOptions`: "datasets", "seed", "fit") a recovery study
/// follows, of the data's own design or, with `recovery_participants`, of that many
/// participants each at every distance; with `checks` > 0 predictive checks of that many
/// cohorts.
/// Returns a dict: "rows", "cv", "checks" (dicts of columns), "fits" (a list), "verdict"
/// (a dict or None), "recovery" (a dict or None).
#[pyfunction]
#[allow(clippy::too_many_arguments)] // a Python signature of keyword arguments
#[pyo3(signature = (lab, options = None, *, human = None, participants = None, recovery = None, recovery_participants = None, checks = None))]
pub fn model_comparison<'py>(
    py: Python<'py>,
    lab: &PyLab,
    options: Option<&Bound<'py, PyAny>>,
    human: Option<PathBuf>,
    participants: Option<PathBuf>,
    recovery: Option<&Bound<'py, PyAny>>,
    recovery_participants: Option<&Bound<'py, PyAny>>,
    checks: Option<&Bound<'py, PyAny>>,
) -> errors::RhiResult<Bound<'py, PyDict>> {
    let lab = lab.lab();
    // Counts named in a ConfigError (pyo3's own conversion raises a bare OverflowError for
    // −1); their ranges are the studies' own, checked again there.
    let checks = match checks {
        Some(c) => conv::bounded(c, "checks", 100_000)? as usize,
        None => 0,
    };
    let recovery_participants = recovery_participants
        .map(|n| conv::bounded(n, "recovery_participants", 100_000).map(|v| v as usize))
        .transpose()?;
    let options: ModelOptions = conv::dict_over(
        options,
        "options",
        &ModelOptions::default(),
        "options",
        "model_comparison",
    )?;
    options.validate()?;
    if recovery.is_none() && recovery_participants.is_some() {
        return Err(rhi_experiment::ExperimentError::config(
            "models.recovery.participants",
            format!("{recovery_participants:?}"),
            "a recovery design needs a recovery study (recovery = its data sets)",
        )
        .into());
    }
    let mut recovery_options: Option<RecoveryOptions> = recovery
        .map(|r| {
            conv::dict_over(
                Some(r),
                "recovery",
                &RecoveryOptions::default(),
                "recovery",
                "model_comparison",
            )
        })
        .transpose()?;
    if let (Some(r), Some(n)) = (recovery_options.as_mut(), recovery_participants) {
        r.design = RecoveryDesign::Participants { n };
    }
    if let Some(r) = &recovery_options {
        r.validate()?;
    }
    let observations = match (human, participants) {
        (Some(_), Some(_)) => {
            return Err(rhi_experiment::ExperimentError::config(
                "human, participants",
                "",
                "give one of them, not both",
            )
            .into());
        }
        (Some(path), None) => Observations::from_table(&human::read_table(&path)?)?,
        (None, Some(path)) => Observations::from_participants(&read_participants(&path)?)?,
        (None, None) => Observations::from_table(&human::table1())?,
    };
    let (comparison, check_rows, recovered) =
        errors::interruptible(py, "rhi.model_comparison", |cancel| {
            let set = ModelSet::build(lab, &observations.distances_cm, &options, &|| {}, cancel)?;
            let mut comparison = compare_models(&set, &observations, &options, &|| {}, cancel)?;
            let check_rows = if checks > 0 {
                predictive_checks(
                    &set,
                    &comparison,
                    &observations,
                    &CheckOptions {
                        cohorts: checks,
                        ..CheckOptions::default()
                    },
                    cancel,
                )?
            } else {
                Vec::new()
            };
            let recovered = match &recovery_options {
                Some(r) => {
                    let result = run_recovery(&set, &comparison, &observations, r, &|| {}, cancel)?;
                    if let Some(v) = comparison.verdict.as_mut() {
                        v.recovery_rate = result.family_rate;
                        v.recovery_se = result.family_se;
                        v.recovery_datasets = result.family_datasets;
                    }
                    Some(result)
                }
                None => None,
            };
            Ok::<_, rhi_experiment::ExperimentError>((comparison, check_rows, recovered))
        })?;
    let out = PyDict::new(py);
    out.set_item("rows", columns(py, &comparison.rows)?)?;
    out.set_item("cv", columns(py, &comparison.cv)?)?;
    out.set_item("checks", columns(py, &check_rows)?)?;
    out.set_item("fits", conv::to_py(py, &comparison.fits)?)?;
    out.set_item("verdict", conv::to_py(py, &comparison.verdict)?)?;
    match &recovered {
        Some(r) => {
            let d = PyDict::new(py);
            d.set_item("confusion", columns(py, &r.confusion)?)?;
            d.set_item("parameters", columns(py, &r.parameters)?)?;
            d.set_item("family_rate", r.family_rate)?;
            d.set_item("family_se", r.family_se)?;
            d.set_item("family_datasets", r.family_datasets)?;
            d.set_item("datasets", r.datasets)?;
            out.set_item("recovery", d)?;
        }
        None => out.set_item("recovery", py.None())?,
    }
    Ok(out)
}

/// The log-likelihood of a condition's sample mean and SD (`mean`, `sd`, `n`) under a
/// normal population of mean `m` and SD `s` (rhi_core::stats::likelihood).
#[pyfunction]
pub fn summary_log_likelihood(m: f64, s: f64, mean: f64, sd: f64, n: u32) -> f64 {
    summary_ln_likelihood(m, s, &SampleSummary { mean, sd, n })
}
