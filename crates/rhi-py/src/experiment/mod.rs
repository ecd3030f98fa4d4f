//! `rhi.Lab`, `rhi.experiment_config()`, `rhi.load_study()`: trials and sweeps of SPEC.md
//! §4 (rhi_experiment). The Python functions `rhi.run_trial`, `rhi.sweep` and
//! `rhi.replicate` (python/rhi/experiment.py) build pandas DataFrames from the columns
//! returned here. Split by job: [`config`] (dicts and study files), [`columns`] (tables
//! as columns), [`pickle`] (shipping a lab), this file (the lab's methods).

pub(crate) mod columns;
pub(crate) mod config;
pub(crate) mod pickle;

use rhi_experiment::presets::DEFAULT_PRESET;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_core::fe::{Modality, Param, VisuoTactile};
use rhi_experiment::{Condition, EstimatorParams, Grid, Lab, ResultDir, TrialOptions, sweep_with};
use rhi_sim::fake_arm::Side;
use serde_json::Value;

use self::columns::{rows_dict, rows_dict_with, set_param_columns, steps_dict};
use self::config::{experiment_config_of, is_parameter_key, params_of};
use crate::conv;
use crate::errors::{self, RhiResult};
use crate::gp::PyGaussianProcess;

/// An experiment with its learned visual forward model g_v: runs trials of any condition
/// and sweeps of grids (rhi_experiment::Lab).
///
/// Immutable (`frozen`): every method only reads, so any number of threads may call it at
/// once (the long ones run without the GIL).
#[pyclass(module = "rhi._rhi", name = "Lab", frozen)]
pub struct PyLab {
    inner: Lab,
}

impl PyLab {
    /// The Rust lab, for the bindings of other areas (e.g. `compare`).
    pub(crate) fn lab(&self) -> &Lab {
        &self.inner
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn condition(
        &self,
        distance_cm: f64,
        side: &str,
        modality: &str,
        synchrony: &str,
        variant: Option<&str>,
        seed: u64,
    ) -> PyResult<Condition> {
        conv::check_finite("distance_cm", &[1], &[distance_cm])?;
        let side: Side = conv::enum_from_name(side, "side")?;
        let modality: Modality = conv::enum_from_name(modality, "modality")?;
        let variant: VisuoTactile = match variant {
            Some(v) => conv::enum_from_name(v, "variant")?,
            None => self.inner.config().estimator.visuo_tactile,
        };
        Ok(Condition {
            distance_cm,
            side,
            modality,
            synchrony: conv::enum_from_name(synchrony, "synchrony")?,
            variant,
            seed,
            params: EstimatorParams::default(),
        })
    }

    fn grid(&self, grid: Option<&Bound<'_, PyAny>>) -> RhiResult<Grid> {
        let mut over = conv::optional_dict(grid, "grid")?;
        // Model parameters: under "params", or as top-level keys ("b1", "estimator.b1").
        let mut params: Option<BTreeMap<String, Vec<f64>>> = None;
        if let Some(map) = over.as_object_mut() {
            let mut swept = match map.remove("params") {
                Some(p) => params_of(p, "grid.params")?,
                None => BTreeMap::new(),
            };
            let keys: Vec<String> = map
                .keys()
                .filter(|k| is_parameter_key(k))
                .cloned()
                .collect();
            for key in keys {
                if let Some(v) = map.remove(&key) {
                    let mut one = serde_json::Map::new();
                    one.insert(key.clone(), v);
                    swept.extend(params_of(Value::Object(one), "grid")?);
                }
            }
            if !swept.is_empty() {
                params = Some(swept);
            }
        }
        let mut g: Grid = conv::deserialize_over(
            conv::json_of(&self.inner.config().grid)?,
            over,
            "config",
            "grid",
        )?;
        if let Some(p) = params {
            g.params = p;
        }
        // The whole configuration's check: every parameter value on every reading.
        let mut config = self.inner.config().clone();
        config.grid = g;
        config.validate()?;
        Ok(config.grid)
    }

    /// Conditions from columns (a dict of equal-length lists; see `run_conditions`).
    fn conditions_of(
        &self,
        columns: &Bound<'_, PyDict>,
    ) -> RhiResult<(Vec<Condition>, Vec<Param>)> {
        let mut n: Option<usize> = None;
        let mut lists: BTreeMap<String, Bound<'_, PyAny>> = BTreeMap::new();
        for (k, v) in columns.iter() {
            let key: String = k.extract()?;
            let len = v.len()?;
            match n {
                Some(m) if m != len => {
                    return Err(errors::error(
                        errors::Kind::Shape,
                        format!("condition column `{key}` has {len} values, others {m}"),
                    )
                    .into());
                }
                _ => n = Some(len),
            }
            lists.insert(key, v);
        }
        let n = n.unwrap_or(0);
        rhi_experiment::config::check_trial_count("conditions", n as u64, n as u128)?;
        let Some(distance) = lists.remove("distance_cm") else {
            return Err(
                errors::type_error("conditions need a `distance_cm` column".to_owned()).into(),
            );
        };
        let distance = conv::vector(&distance, "distance_cm", Some(n))?;
        let strings = |lists: &mut BTreeMap<String, Bound<'_, PyAny>>,
                       key: &str|
         -> PyResult<Option<Vec<String>>> {
            lists
                .remove(key)
                .map(|v| v.extract::<Vec<String>>())
                .transpose()
        };
        let side = strings(&mut lists, "side")?;
        let modality = strings(&mut lists, "modality")?;
        let synchrony = strings(&mut lists, "synchrony")?;
        let variant = strings(&mut lists, "variant")?;
        let seed: Option<Vec<u64>> = lists
            .remove("seed")
            .map(|v| v.extract::<Vec<conv::Seed>>())
            .transpose()?
            .map(|s| s.into_iter().map(|s| s.0).collect());
        // Every other column is a model parameter (NaN = not overridden).
        let mut params: Vec<(String, Vec<f64>)> = Vec::new();
        let mut names: Vec<Param> = Vec::new();
        for (key, v) in lists {
            let name = rhi_experiment::parameter_name(&key).map_err(|e| {
                errors::error(
                    errors::Kind::Config,
                    format!(
                        "{e} (condition columns: distance_cm, side, modality, synchrony, \
                         variant, seed, and estimator parameters)"
                    ),
                )
            })?;
            names.push(name);
            params.push((key.clone(), conv::vector_allow_nan(&v, &key, Some(n))?));
        }
        let pick = |col: &Option<Vec<String>>, i: usize, default: &str| -> String {
            col.as_ref()
                .and_then(|c| c.get(i).cloned())
                .unwrap_or_else(|| default.to_owned())
        };
        let mut out = Vec::with_capacity(n);
        let mut validated = None;
        for i in 0..n {
            let v = variant.as_ref().and_then(|c| c.get(i).map(String::as_str));
            let mut c = self.condition(
                distance[i],
                &pick(&side, i, "medial"),
                &pick(&modality, i, "both"),
                &pick(&synchrony, i, "synchronous"),
                v,
                seed.as_ref().and_then(|s| s.get(i).copied()).unwrap_or(1),
            )?;
            for (key, values) in &params {
                if values[i].is_finite() {
                    c.params.set(key, values[i])?;
                } else if !values[i].is_nan() {
                    return Err(errors::error(
                        errors::Kind::NotFinite,
                        format!("condition column `{key}`[{i}] = {}", values[i]),
                    )
                    .into());
                }
            }
            // An estimator the previous condition had is not validated again: conditions
            // that differ only in their fake arm, seed or synchrony come in runs of one
            // (a fit's evaluation: all of them).
            if validated != Some((c.variant, c.params)) {
                self.inner
                    .config()
                    .estimator_with(c.variant, &c.params)
                    .map_err(|e| {
                        errors::error(errors::Kind::Config, format!("condition {i} ({}): {e}", c))
                    })?;
                validated = Some((c.variant, c.params));
            }
            out.push(c);
        }
        Ok((out, names))
    }
}

#[pymethods]
impl PyLab {
    /// Validates the configuration (`config` over preset `preset`, see
    /// `rhi.experiment_config`), builds the world and learns g_v in it (without the GIL).
    #[new]
    #[pyo3(signature = (config = None, *, preset = DEFAULT_PRESET))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>, preset: &str) -> PyResult<Self> {
        let config = experiment_config_of(config, preset)?;
        // Learning g_v with many `learn.samples` takes seconds per factorisation: Ctrl-C
        // raises at once, and the learning stops at its next poll.
        let inner =
            errors::interruptible_owned(py, "Lab()", move |cancel| Lab::new_with(config, cancel))?;
        Ok(Self { inner })
    }

    /// Runs one trial (SPEC.md §4) without the GIL; returns (row, steps): the trial's row
    /// (a dict of the trial table's columns) and, when `record`, its steps as columns
    /// (see `rhi.run_trial`), else None. `mcap`: write every time series to this MCAP
    /// file. `synchrony`: "synchronous"/"sync" or "asynchronous"/"async"; `variant`:
    /// the visuo-tactile reading (default: the configuration's). `live`: serve the log
    /// being written to `mcap` live as well (the Foxglove WebSocket protocol on
    /// 127.0.0.1:`port`, paced at `speed` trial seconds per second); a
    /// KeyboardInterrupt stops it (the log is closed). `image_rate_hz`: the rate of the
    /// log's rendered head camera and scene, Hz of trial time (default 10; 0: none).
    #[pyo3(signature = (distance_cm = 15.0, *, side = "medial", modality = "both", synchrony = "synchronous", variant = None, seed = 1, record = true, mcap = None, live = false, port = 8765, speed = 1.0, image_rate_hz = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_trial<'py>(
        &self,
        py: Python<'py>,
        distance_cm: f64,
        side: &str,
        modality: &str,
        synchrony: &str,
        variant: Option<&str>,
        #[pyo3(from_py_with = conv::seed)] seed: u64,
        record: bool,
        mcap: Option<PathBuf>,
        live: bool,
        #[pyo3(from_py_with = conv::port)] port: u16,
        speed: f64,
        image_rate_hz: Option<f64>,
    ) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
        let c = self.condition(distance_cm, side, modality, synchrony, variant, seed)?;
        if live && mcap.is_none() {
            return Err(errors::error(
                errors::Kind::Config,
                "Lab.run_trial: live=True serves the log being written: give mcap=PATH".to_owned(),
            ));
        }
        let live = live.then_some(rhi_view::log::LiveOptions {
            port,
            speed,
            ..Default::default()
        });
        let lab = &self.inner;
        let outcome = errors::interruptible(py, "Lab.run_trial", |cancel| {
            let options = TrialOptions {
                record,
                mcap,
                cancel: cancel.clone(),
                live,
                image_rate_hz,
                keep_live: None,
            };
            lab.run_trial(&c, &options)
        })?;
        // One row: the columns' single values.
        let flat = columns::single_row(py, &rows_dict(py, std::slice::from_ref(&outcome.row))?)?;
        if let Some(path) = &outcome.log {
            flat.set_item("log", path.clone())?;
        }
        let steps = if record {
            match &outcome.record {
                Some(record) => Some(steps_dict(py, record)?),
                None => None,
            }
        } else {
            None
        };
        Ok((flat, steps))
    }

    /// Runs every condition of `grid` (a dict over the configuration's grid:
    /// "distances_cm", "sides", "modalities", "synchrony", "variants", "seeds",
    /// "first_seed", and estimator parameters to sweep, each with a list of values: under
    /// "params" or as top-level keys "b1" / "estimator.b1"; see `rhi.sweep`) in parallel
    /// (rayon) without the GIL; returns the trial table as a dict of columns, one row per
    /// condition in the grid's order, with a column per swept parameter after "seed".
    #[pyo3(signature = (grid = None))]
    fn sweep<'py>(
        &self,
        py: Python<'py>,
        grid: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let conditions = self.grid(grid)?.conditions();
        let lab = &self.inner;
        let rows = errors::interruptible(py, "Lab.sweep", |cancel| {
            sweep_with(lab, &conditions, &|_, _| {}, cancel)
        })?;
        rows_dict(py, &rows)
    }

    /// Runs the conditions given as columns (a dict of equal-length lists: "distance_cm"
    /// (required), "side" (default "medial"), "modality" ("both"), "synchrony"
    /// ("synchronous"), "variant" (the configuration's), "seed" (1), and one column per
    /// overridden estimator parameter ("b1", …; NaN = the lab's value)) in parallel
    /// without the GIL, sharing one world stream per seed and synchrony; returns the trial
    /// table's columns in the order given.
    fn run_conditions<'py>(
        &self,
        py: Python<'py>,
        conditions: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (conditions, names) = self.conditions_of(conditions)?;
        let lab = &self.inner;
        let rows = errors::interruptible(py, "Lab.run_conditions", |cancel| {
            sweep_with(lab, &conditions, &|_, _| {}, cancel)
        })?;
        rows_dict_with(py, &rows, &names)
    }

    /// The paper's replication (what `rhi replicate` runs, `rhi_experiment::replicate`):
    /// every condition of the configuration's grid (`seeds` seeds per condition, default
    /// `grid.seeds`), in parallel without the GIL. Returns (trials, summary, comparison) as
    /// dicts of columns, all three computed in Rust; with `out` (a folder, created if
    /// needed), also writes them there as `rhi replicate` does (trials/summary/comparison
    /// .csv/.json, byte for byte the same files for the same configuration): locked while
    /// writing (a second writer gets `LogError`), each file renamed into place whole, and
    /// `rhi-manifest.json` saying `complete: true` last. With `figures` (and `out`) also
    /// the command's figures, drawn by the same Rust code: `drift`, `time_course` and
    /// `camera_view` (.svg and .png). Ctrl-C raises `KeyboardInterrupt` within a world
    /// tick and writes nothing.
    #[pyo3(signature = (*, seeds = None, out = None, figures = false))]
    #[allow(clippy::type_complexity)]
    fn replicate<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = conv::optional_seeds)] seeds: Option<u64>,
        out: Option<PathBuf>,
        figures: bool,
    ) -> RhiResult<(Bound<'py, PyDict>, Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        if figures && out.is_none() {
            return Err(errors::error(
                errors::Kind::Config,
                "Lab.replicate(figures=True) needs out= (the folder the figures go to)",
            )
            .into());
        }
        let lab = match seeds {
            Some(seeds) => {
                let mut config = self.inner.config().clone();
                config.grid.seeds = seeds;
                self.inner.with_config(config)?
            }
            None => self.inner.clone(),
        };
        let replication = errors::interruptible(py, "Lab.replicate", |cancel| {
            let r = rhi_experiment::replicate_with(&lab, &|_, _| {}, cancel)?;
            if let Some(dir) = &out {
                let hash = rhi_experiment::config_hash(lab.config())?;
                let n = r.rows.len();
                let mut dir = ResultDir::open(dir, "rhi.Lab.replicate", &hash, n, false)?;
                r.write_into(&mut dir)?;
                if figures {
                    let staging = dir.staging()?;
                    rhi::report::replication::replication_figures(
                        &lab,
                        &staging,
                        &r.comparison,
                        cancel,
                    )
                    .map_err(|e| match e {
                        rhi::report::ReportError::Experiment(e) => e,
                        other => rhi_experiment::ExperimentError::Io {
                            path: staging.clone(),
                            source: std::io::Error::other(other.to_string()),
                        },
                    })?;
                    dir.commit_staged()?;
                }
                dir.finish()?;
            }
            Ok::<_, rhi_experiment::ExperimentError>(r)
        })?;
        Ok((
            rows_dict(py, &replication.rows)?,
            columns::columns(py, &replication.summaries)?,
            columns::columns(py, &replication.comparison)?,
        ))
    }

    /// Pickling: the configuration and g_v's training set (g_v is refitted to it on
    /// unpickling, deterministically, without sampling the world again).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let state = pickle::state(py, &self.inner)?;
        let rebuild = py.import("rhi._rhi")?.getattr("_lab_from_state")?;
        Ok((rebuild, (state,)))
    }

    /// The conditions of `grid` (see `sweep`) as columns, without running them.
    #[pyo3(signature = (grid = None))]
    fn conditions<'py>(
        &self,
        py: Python<'py>,
        grid: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let conditions = self.grid(grid)?.conditions();
        let d = PyDict::new(py);
        let distance: Vec<f64> = conditions.iter().map(|c| c.distance_cm).collect();
        d.set_item("distance_cm", conv::array1(py, &distance))?;
        let names = |name: fn(&Condition) -> String| -> Vec<String> {
            conditions.iter().map(name).collect()
        };
        d.set_item("side", names(|c| conv::enum_name(&c.side)))?;
        d.set_item("modality", names(|c| conv::enum_name(&c.modality)))?;
        d.set_item("synchrony", names(|c| conv::enum_name(&c.synchrony)))?;
        d.set_item("variant", names(|c| conv::enum_name(&c.variant)))?;
        d.set_item(
            "seed",
            numpy::PyArray1::from_vec(py, conditions.iter().map(|c| c.seed).collect()),
        )?;
        set_param_columns(
            &d,
            py,
            &conditions.iter().map(|c| c.params).collect::<Vec<_>>(),
            &[],
        )?;
        Ok(d)
    }

    /// The Rust-only reference of the overhead bench: runs the same trial as `run_trial`
    /// (recording its steps) `repeats` times in Rust without the GIL and returns the mean
    /// seconds per trial.
    #[pyo3(signature = (distance_cm = 15.0, *, side = "medial", modality = "both", synchrony = "synchronous", variant = None, seed = 1, repeats = 3))]
    #[allow(clippy::too_many_arguments)]
    fn time_trial(
        &self,
        py: Python<'_>,
        distance_cm: f64,
        side: &str,
        modality: &str,
        synchrony: &str,
        variant: Option<&str>,
        #[pyo3(from_py_with = conv::seed)] seed: u64,
        #[pyo3(from_py_with = conv::repeats)] repeats: usize,
    ) -> PyResult<f64> {
        let c = self.condition(distance_cm, side, modality, synchrony, variant, seed)?;
        let repeats = repeats.max(1);
        let lab = &self.inner;
        // Ctrl-C raises within a world tick.
        let seconds = errors::interruptible(py, "Lab.time_trial", |cancel| {
            let options = TrialOptions {
                record: true,
                cancel: cancel.clone(),
                ..TrialOptions::default()
            };
            let start = Instant::now();
            for _ in 0..repeats {
                std::hint::black_box(lab.run_trial(&c, &options)?);
            }
            Ok::<_, rhi_experiment::ExperimentError>(start.elapsed().as_secs_f64())
        })?;
        Ok(seconds / repeats as f64)
    }

    /// The lab's cache of simulated world streams (every sweep, condition table and fit
    /// on this lab reuses the streams of the seeds and synchronies it has already
    /// simulated): a dict with `streams`, `bytes` (estimated), `limit_bytes`, `hits`,
    /// `misses`.
    #[getter]
    fn stream_cache<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, &self.inner.stream_cache().stats())
    }

    /// Drops every cached world stream of this lab (they are simulated again when needed).
    fn clear_streams(&self) {
        self.inner.stream_cache().clear();
    }

    /// What building the world warned about (the URDF loader's substitutions: a missing
    /// mesh replaced, unusable limits, invalid masses), one string each.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings().to_vec()
    }

    /// The configuration (validated) as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        conv::to_py(py, self.inner.config())
    }

    /// The learned g_v (a copy), with the report of its σ_f² fit in `fit_report`.
    #[getter]
    fn gp(&self) -> PyGaussianProcess {
        let gv = self.inner.gv();
        PyGaussianProcess::from_fitted(
            rhi_core::gp::GaussianProcess::clone(&gv.gp),
            Some(gv.fit.clone()),
        )
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Lab(preset={:?}, trial duration_s={}, {} conditions in the grid)",
            c.preset,
            c.trial.duration_s,
            c.grid.conditions().len()
        )
    }
}
