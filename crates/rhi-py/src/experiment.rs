//! `rhi.Lab` and `rhi.experiment_config()`: trials and sweeps of SPEC.md §4
//! (rhi_experiment). The Python functions `rhi.run_trial`, `rhi.sweep` and
//! `rhi.replicate` (python/rhi/experiment.py) build pandas DataFrames from the columns
//! returned here.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_core::fe::{Modality, VisuoTactile};
use rhi_experiment::{
    Condition, EstimatorParams, ExperimentConfig, Grid, Lab, SWEEPABLE, StepRecord, TrialOptions,
    TrialRow, sweep,
};
use rhi_sim::experimenter::Synchrony;
use rhi_sim::fake_arm::Side;
use rhi_sim::learn::TrainingSet;
use serde_json::Value;

use crate::conv;
use crate::errors;
use crate::gp::PyGaussianProcess;

/// The experiment configuration: `config` (a dict nested like the TOML file: "preset",
/// "estimator", "world", "learn", "trial", "grid") laid over preset `preset` (the dict's
/// own "preset" wins), validated.
pub fn experiment_config_of(
    config: Option<&Bound<'_, PyAny>>,
    preset: &str,
) -> PyResult<ExperimentConfig> {
    let over = conv::optional_dict(config, "config")?;
    let preset = match over.get("preset") {
        Some(Value::String(p)) => p.clone(),
        _ => preset.to_owned(),
    };
    let base = ExperimentConfig::with_preset(&preset).map_err(errors::sim)?;
    let mut over = over;
    // `grid.params` is a map of any sweepable parameter: it replaces the preset's (empty)
    // one whole instead of being merged key by key.
    let params = match over.get_mut("grid").and_then(Value::as_object_mut) {
        Some(grid) => match grid.remove("params") {
            Some(p) => Some(params_of(p, "grid.params")?),
            None => None,
        },
        None => None,
    };
    let mut config: ExperimentConfig =
        conv::deserialize_over(conv::json_of(&base)?, over, "config", "")?;
    if let Some(p) = params {
        config.grid.params = p;
    }
    config.validate().map_err(errors::sim)?;
    Ok(config)
}

/// A `{name: [values]}` map of swept parameters (a single number is a list of one).
fn params_of(value: Value, at: &str) -> PyResult<BTreeMap<String, Vec<f64>>> {
    let Value::Object(map) = value else {
        return Err(errors::error(
            errors::Kind::Config,
            format!("config `{at}` = {value}: must be a dict of parameter → list of values"),
        ));
    };
    map.into_iter()
        .map(|(key, v)| {
            let values = match v {
                Value::Number(_) => serde_json::from_value::<f64>(v.clone()).map(|x| vec![x]),
                _ => serde_json::from_value::<Vec<f64>>(v.clone()),
            };
            values.map(|values| (key.clone(), values)).map_err(|e| {
                errors::error(
                    errors::Kind::Config,
                    format!("config `{at}.{key}` = {v}: must be a list of numbers ({e})"),
                )
            })
        })
        .collect()
}

/// Whether a top-level key of a Python grid dict names a model parameter (`"b1"`,
/// `"estimator.b1"`) or another section's parameter (`"world.seed"`, rejected later with the
/// reason) rather than a key of the grid itself.
fn is_parameter_key(key: &str) -> bool {
    SWEEPABLE.contains(&key)
        || ["estimator.", "world.", "learn.", "trial."]
            .iter()
            .any(|p| key.starts_with(p))
}

/// Study file (TOML) → the whole configuration, as `rhi sweep --config` reads it.
#[pyfunction]
#[pyo3(signature = (path, *, preset = "calibrated"))]
pub fn load_study<'py>(
    py: Python<'py>,
    path: PathBuf,
    preset: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let config = ExperimentConfig::from_toml_file(&path, preset).map_err(errors::sim)?;
    conv::to_py(py, &config)
}

/// Rebuilds a pickled `Lab` (see `Lab.__reduce__`): the configuration and g_v's training
/// set; g_v is refitted to the same data (deterministic), the world is not sampled again.
#[pyfunction]
#[pyo3(name = "_lab_from_state")]
pub fn lab_from_state(py: Python<'_>, state: &Bound<'_, PyDict>) -> PyResult<PyLab> {
    let item = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        state
            .get_item(key)?
            .ok_or_else(|| errors::type_error(format!("Lab state: missing `{key}`")))
    };
    let config = experiment_config_of(Some(&item("config")?), "calibrated")?;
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
    let inner = errors::guard("Lab unpickling", || {
        py.detach(|| Lab::with_training_set(config, data))
            .map_err(errors::sim)
    })?;
    Ok(PyLab { inner })
}

/// The whole experiment configuration as a dict: `config` over preset `preset`, with
/// every default from Rust.
#[pyfunction]
#[pyo3(signature = (config = None, *, preset = "calibrated"))]
pub fn experiment_config<'py>(
    py: Python<'py>,
    config: Option<&Bound<'py, PyAny>>,
    preset: &str,
) -> PyResult<Bound<'py, PyAny>> {
    conv::to_py(py, &experiment_config_of(config, preset)?)
}

/// The trial table as columns, in the order of TrialRow's fields.
fn rows_dict<'py>(py: Python<'py>, rows: &[TrialRow]) -> PyResult<Bound<'py, PyDict>> {
    rows_dict_with(py, rows, &[])
}

/// [`rows_dict`] with a column for each parameter of `always` even where no row overrides
/// it (all NaN), so that every chunk of the same condition table has the same columns.
fn rows_dict_with<'py>(
    py: Python<'py>,
    rows: &[TrialRow],
    always: &[&str],
) -> PyResult<Bound<'py, PyDict>> {
    let n = rows.len();
    let mut distance = Vec::with_capacity(n);
    let mut side = Vec::with_capacity(n);
    let mut modality = Vec::with_capacity(n);
    let mut synchrony = Vec::with_capacity(n);
    let mut variant = Vec::with_capacity(n);
    let mut seed = Vec::with_capacity(n);
    let mut drift = Vec::with_capacity(n);
    let mut relative = Vec::with_capacity(n);
    let mut settle = Vec::with_capacity(n);
    let mut tactile = Vec::with_capacity(n);
    let mut visual = Vec::with_capacity(n);
    let mut duration = Vec::with_capacity(n);
    for r in rows {
        // Exhaustive on purpose: a new column of TrialRow fails to compile here.
        let TrialRow {
            distance_cm,
            side: s,
            modality: m,
            synchrony: y,
            variant: v,
            seed: sd,
            params: _,
            drift_cm,
            relative_drift,
            settle_error_rad,
            tactile_onsets,
            visual_onsets,
            duration_s,
        } = r;
        distance.push(*distance_cm);
        side.push(conv::enum_name(s));
        modality.push(conv::enum_name(m));
        synchrony.push(conv::enum_name(y));
        variant.push(conv::enum_name(v));
        seed.push(*sd);
        drift.push(*drift_cm);
        relative.push(*relative_drift);
        settle.push(*settle_error_rad);
        tactile.push(i64::from(*tactile_onsets));
        visual.push(i64::from(*visual_onsets));
        duration.push(*duration_s);
    }
    let d = PyDict::new(py);
    d.set_item("distance_cm", conv::array1(py, &distance))?;
    d.set_item("side", side)?;
    d.set_item("modality", modality)?;
    d.set_item("synchrony", synchrony)?;
    d.set_item("variant", variant)?;
    d.set_item("seed", numpy::PyArray1::from_vec(py, seed))?;
    set_param_columns(
        &d,
        py,
        &rows.iter().map(|r| r.params).collect::<Vec<_>>(),
        always,
    )?;
    d.set_item("drift_cm", conv::array1(py, &drift))?;
    d.set_item("relative_drift", conv::array1(py, &relative))?;
    d.set_item("settle_error_rad", conv::array1(py, &settle))?;
    d.set_item("tactile_onsets", numpy::PyArray1::from_vec(py, tactile))?;
    d.set_item("visual_onsets", numpy::PyArray1::from_vec(py, visual))?;
    d.set_item("duration_s", conv::array1(py, &duration))?;
    Ok(d)
}

/// One float column per estimator parameter that any row overrides (NaN where a row does
/// not), in the order of `SWEEPABLE`.
fn set_param_columns<'py>(
    d: &Bound<'py, PyDict>,
    py: Python<'py>,
    params: &[EstimatorParams],
    always: &[&str],
) -> PyResult<()> {
    for name in SWEEPABLE {
        if always.contains(&name) || params.iter().any(|p| p.get(name).is_some()) {
            let column: Vec<f64> = params
                .iter()
                .map(|p| p.get(name).unwrap_or(f64::NAN))
                .collect();
            d.set_item(name, conv::array1(py, &column))?;
        }
    }
    Ok(())
}

/// The recorded steps as columns: 1-D arrays, or (T, k) arrays for vector fields
/// ("seen_touch" has NaN rows where no fake arm was seen).
fn steps_dict<'py>(py: Python<'py>, steps: &[StepRecord]) -> PyResult<Bound<'py, PyDict>> {
    let t = steps.len();
    let width = |f: fn(&StepRecord) -> usize| steps.first().map_or(0, f);
    let (n, n_vt) = (width(|s| s.belief_rad.len()), width(|s| s.e_vt.len()));
    let (mut time, mut x_true, mut belief, mut prior) = (vec![], vec![], vec![], vec![]);
    let (mut e_xs, mut e_ps, mut e_vts, mut g_vs) = (vec![], vec![], vec![], vec![]);
    let (mut g_ts, mut touches, mut seen, mut fe, mut drift) =
        (vec![], vec![], vec![], vec![], vec![]);
    for s in steps {
        // Exhaustive on purpose: a new field of StepRecord fails to compile here.
        let StepRecord {
            time_s,
            x_true_rad,
            belief_rad,
            prior_rad,
            e_x,
            e_p,
            e_vt,
            g_v,
            g_t,
            touch,
            seen_touch,
            free_energy,
            drift_cm,
        } = s;
        time.push(*time_s);
        x_true.extend_from_slice(x_true_rad);
        belief.extend_from_slice(belief_rad);
        prior.extend_from_slice(prior_rad);
        e_xs.extend_from_slice(e_x);
        e_ps.extend_from_slice(e_p);
        e_vts.extend_from_slice(e_vt);
        g_vs.extend_from_slice(g_v);
        g_ts.push(*g_t);
        touches.push(*touch);
        seen.extend_from_slice(&seen_touch.unwrap_or([f64::NAN; 2]));
        fe.push(*free_energy);
        drift.push(*drift_cm);
    }
    let (e_x, e_p, e_vt, g_v, g_t, touch) = (e_xs, e_ps, e_vts, g_vs, g_ts, touches);
    let d = PyDict::new(py);
    d.set_item("time_s", conv::array1(py, &time))?;
    d.set_item("x_true_rad", conv::array2(py, &x_true, t, n)?)?;
    d.set_item("belief_rad", conv::array2(py, &belief, t, n)?)?;
    d.set_item("prior_rad", conv::array2(py, &prior, t, n)?)?;
    d.set_item("e_x", conv::array2(py, &e_x, t, n)?)?;
    d.set_item("e_p", conv::array2(py, &e_p, t, n)?)?;
    d.set_item("e_vt", conv::array2(py, &e_vt, t, n_vt)?)?;
    d.set_item("g_v", conv::array2(py, &g_v, t, 2)?)?;
    d.set_item("g_t", conv::array1(py, &g_t))?;
    d.set_item("touch", conv::array1(py, &touch))?;
    d.set_item("seen_touch", conv::array2(py, &seen, t, 2)?)?;
    d.set_item("free_energy", conv::array1(py, &fe))?;
    d.set_item("drift_cm", conv::array1(py, &drift))?;
    Ok(d)
}

/// The synchrony from its serde name or the CLI's short form ("sync", "async").
fn synchrony_of(name: &str) -> PyResult<Synchrony> {
    let full = match name {
        "sync" => "synchronous",
        "async" => "asynchronous",
        other => other,
    };
    conv::enum_from_name(full, "synchrony")
}

/// An experiment with its learned visual forward model g_v: runs trials of any condition
/// and sweeps of grids (rhi_experiment::Lab).
#[pyclass(module = "rhi._rhi", name = "Lab")]
pub struct PyLab {
    inner: Lab,
}

impl PyLab {
    /// The Rust lab, for the bindings of other areas (e.g. `compare`).
    pub(crate) fn lab(&self) -> &Lab {
        &self.inner
    }

    #[allow(clippy::too_many_arguments)]
    fn condition(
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
            synchrony: synchrony_of(synchrony)?,
            variant,
            seed,
            params: EstimatorParams::default(),
        })
    }

    fn grid(&self, grid: Option<&Bound<'_, PyAny>>) -> PyResult<Grid> {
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
        config.validate().map_err(errors::sim)?;
        Ok(config.grid)
    }

    /// Conditions from columns (a dict of equal-length lists; see `run_conditions`).
    fn conditions_of(
        &self,
        columns: &Bound<'_, PyDict>,
    ) -> PyResult<(Vec<Condition>, Vec<&'static str>)> {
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
                    ));
                }
                _ => n = Some(len),
            }
            lists.insert(key, v);
        }
        let n = n.unwrap_or(0);
        let Some(distance) = lists.remove("distance_cm") else {
            return Err(errors::type_error(
                "conditions need a `distance_cm` column".to_owned(),
            ));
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
        let seed: Option<Vec<u64>> = lists.remove("seed").map(|v| v.extract()).transpose()?;
        // Every other column is a model parameter (NaN = not overridden).
        let mut params: Vec<(String, Vec<f64>)> = Vec::new();
        let mut names: Vec<&'static str> = Vec::new();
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
                    c.params.set(key, values[i]).map_err(errors::sim)?;
                } else if !values[i].is_nan() {
                    return Err(errors::error(
                        errors::Kind::NotFinite,
                        format!("condition column `{key}`[{i}] = {}", values[i]),
                    ));
                }
            }
            self.inner
                .config()
                .estimator_with(c.variant, &c.params)
                .map_err(|e| {
                    errors::error(
                        errors::Kind::Config,
                        format!("condition {i} ({}): {e}", rhi_experiment::describe(&c)),
                    )
                })?;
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
    #[pyo3(signature = (config = None, *, preset = "calibrated"))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyAny>>, preset: &str) -> PyResult<Self> {
        let config = experiment_config_of(config, preset)?;
        let inner = errors::guard("Lab()", || {
            py.detach(|| Lab::new(config)).map_err(errors::sim)
        })?;
        Ok(Self { inner })
    }

    /// Runs one trial (SPEC.md §4) without the GIL; returns (row, steps): the trial's row
    /// (a dict of the trial table's columns) and, when `record`, its steps as columns
    /// (see `rhi.run_trial`), else None. `mcap`: write every time series to this MCAP
    /// file. `synchrony`: "synchronous"/"sync" or "asynchronous"/"async"; `variant`:
    /// the visuo-tactile reading (default: the configuration's).
    #[pyo3(signature = (distance_cm = 15.0, *, side = "medial", modality = "both", synchrony = "synchronous", variant = None, seed = 1, record = true, mcap = None))]
    #[allow(clippy::too_many_arguments)]
    fn run_trial<'py>(
        &self,
        py: Python<'py>,
        distance_cm: f64,
        side: &str,
        modality: &str,
        synchrony: &str,
        variant: Option<&str>,
        seed: u64,
        record: bool,
        mcap: Option<PathBuf>,
    ) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
        let c = self.condition(distance_cm, side, modality, synchrony, variant, seed)?;
        let options = TrialOptions { record, mcap };
        let lab = &self.inner;
        let outcome = errors::guard("Lab.run_trial", || {
            py.detach(|| lab.run_trial(&c, &options))
                .map_err(errors::sim)
        })?;
        let row = rows_dict(py, std::slice::from_ref(&outcome.row))?;
        // One row: the columns' single values.
        let flat = PyDict::new(py);
        for (k, v) in row.iter() {
            let item = v.get_item(0)?;
            // numpy scalars → Python int/float.
            let item = if item.hasattr("item")? {
                item.call_method0("item")?
            } else {
                item
            };
            flat.set_item(k, item)?;
        }
        if let Some(path) = &outcome.log {
            flat.set_item("log", path.clone())?;
        }
        let steps = if record {
            Some(steps_dict(py, &outcome.steps)?)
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
        let rows = errors::guard("Lab.sweep", || {
            py.detach(|| sweep(lab, &conditions, &|| {}))
                .map_err(errors::sim)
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
        let rows = errors::guard("Lab.run_conditions", || {
            py.detach(|| sweep(lab, &conditions, &|| {}))
                .map_err(errors::sim)
        })?;
        rows_dict_with(py, &rows, &names)
    }

    /// Pickling: the configuration and g_v's training set (g_v is refitted to it on
    /// unpickling, deterministically, without sampling the world again).
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let data = &self.inner.gv().data;
        let n = self.inner.config().estimator.n_joints;
        let flat = |rows: &[Vec<f64>]| rows.concat();
        let state = PyDict::new(py);
        state.set_item("config", conv::to_py(py, self.inner.config())?)?;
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
        seed: u64,
        repeats: usize,
    ) -> PyResult<f64> {
        let c = self.condition(distance_cm, side, modality, synchrony, variant, seed)?;
        let options = TrialOptions {
            record: true,
            mcap: None,
        };
        let repeats = repeats.max(1);
        let lab = &self.inner;
        let seconds = errors::guard("Lab.time_trial", || {
            py.detach(|| {
                let start = Instant::now();
                for _ in 0..repeats {
                    std::hint::black_box(lab.run_trial(&c, &options)?);
                }
                Ok(start.elapsed().as_secs_f64())
            })
            .map_err(errors::sim)
        })?;
        Ok(seconds / repeats as f64)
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
        PyGaussianProcess::from_fitted(gv.gp.clone(), Some(gv.fit.clone()))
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
