//! `rhi.BodyEstimator`, `rhi.presets()`, `rhi.preset_config()`: the free-energy body
//! estimator of SPEC.md §1 (rhi_core::fe).

use rhi_experiment::presets::DEFAULT_PRESET;
use std::time::Instant;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use rhi_core::fe::{
    Estimator, EstimatorConfig, Modality, Param, Sensations, State, Trace, VisuoTactile,
};
use rhi_core::gp::GaussianProcess;
use rhi_sim::cancel::Cancel;

use crate::conv;
use crate::errors::{self, Kind, RhiResult};
use crate::gp::PyGaussianProcess;
use crate::sync::Shared;

/// The preset's configuration with `overrides` laid over it: a number for a parameter of
/// the registry (`rhi_core::fe::Param`: a1, b1, …, and the variances, which then take that
/// value on every component) is set through the registry; every other key is laid over by
/// serde (so every default comes from Rust and unknown keys are rejected). A
/// `visuo_tactile` override starts from the preset's fit for that reading.
pub fn estimator_config(
    preset: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> RhiResult<EstimatorConfig> {
    let mut over = match overrides {
        Some(d) => conv::to_json(d.as_any(), "")?,
        None => serde_json::Value::Object(serde_json::Map::new()),
    };
    let reading = match over.get("visuo_tactile") {
        Some(v) => serde_json::from_value::<VisuoTactile>(v.clone()).map_err(|e| {
            errors::error(
                Kind::Config,
                format!("estimator config: visuo_tactile = {v}: {e}"),
            )
        })?,
        None => VisuoTactile::Likelihood,
    };
    let base = rhi_experiment::presets::estimator(preset, reading)?;
    let mut scalars = Vec::new();
    if let Some(map) = over.as_object_mut() {
        let keys: Vec<String> = map.keys().cloned().collect();
        for key in keys {
            if let (Some(param), Some(value)) = (
                Param::from_name(&key),
                map.get(&key).and_then(serde_json::Value::as_f64),
            ) {
                map.remove(&key);
                scalars.push((param, value));
            }
        }
    }
    let mut config: EstimatorConfig =
        conv::deserialize_over(conv::json_of(&base)?, over, "estimator config", "")?;
    for (param, value) in scalars {
        param.set(&mut config, value);
    }
    Ok(config)
}

/// The names of the estimator presets (rhi_experiment's `data/presets.toml`).
#[pyfunction]
pub fn presets() -> RhiResult<Vec<&'static str>> {
    Ok(rhi_experiment::presets::names()?)
}

/// The estimator configuration of a preset as a dict (every field of EstimatorConfig).
#[pyfunction]
pub fn preset_config<'py>(py: Python<'py>, name: &str) -> RhiResult<Bound<'py, PyAny>> {
    let config = rhi_experiment::presets::estimator(name, VisuoTactile::Likelihood)?;
    Ok(conv::to_py(py, &config)?)
}

/// The free-energy body estimator (SPEC.md §1): the belief x̂ about the joint angles
/// descends the free energy of its prediction errors, with the visual forward model g_v
/// a trained `rhi.GaussianProcess` (n joint angles → 2 normalised image coordinates).
///
/// Shared by threads: one call changes it at a time. `step`, `run`, `reset`,
/// `time_run` and setting `modality` raise `rhi.BusyError` while another thread's call on
/// the same estimator is running (`run` and `time_run` release the GIL); the readers
/// (`state`, `steps`, `config`, `modality`, `model`) wait for it.
#[pyclass(module = "rhi._rhi", name = "BodyEstimator", frozen)]
pub struct PyBodyEstimator {
    inner: Shared<Estimator<GaussianProcess>>,
    preset: String,
    /// n, fixed at construction: read without the lock, so that a call that would change
    /// the estimator raises `BusyError` at once instead of waiting to convert its input.
    n_joints: usize,
}

/// One row of sensations from Python arguments.
fn sensations_row(
    n: usize,
    joints: &Bound<'_, PyAny>,
    own_hand: Option<&Bound<'_, PyAny>>,
    touch: f64,
    seen_touch: Option<&Bound<'_, PyAny>>,
    synchrony_s: Option<f64>,
) -> PyResult<Sensations> {
    conv::check_finite("touch", &[1], &[touch])?;
    if let Some(delta) = synchrony_s {
        conv::check_finite("synchrony_s", &[1], &[delta])?;
    }
    Ok(Sensations {
        joints_rad: conv::vector(joints, "joints", Some(n))?,
        own_hand: conv::pair(own_hand, "own_hand")?,
        touch,
        seen_touch: conv::pair(seen_touch, "seen_touch")?,
        synchrony_s,
    })
}

/// The keys `run` reads.
const SENSATION_KEYS: [&str; 5] = ["joints", "touch", "seen_touch", "synchrony_s", "own_hand"];

/// A (T, 2) image-location column, checked: each row finite, or all NaN ("not seen").
fn optional_pairs(
    obj: Option<Bound<'_, PyAny>>,
    name: &str,
    t: usize,
) -> PyResult<Option<Vec<f64>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let m = conv::matrix_allow_nan(&obj, name, Some(t), Some(2))?;
    for k in 0..t {
        let r = m.row(k);
        let unseen = r[0].is_nan() && r[1].is_nan();
        let finite = r[0].is_finite() && r[1].is_finite();
        if !(unseen || finite) {
            return Err(errors::error(
                Kind::NotFinite,
                format!("`{name}`: row {k} is {r:?}; a row is either finite or all NaN (not seen)"),
            ));
        }
    }
    Ok(Some(m.data))
}

/// The sensations of `BodyEstimator.run`, converted and checked once, kept as columns so
/// that a run steps through them without building one `Sensations` (and one joint vector)
/// per row. NaN in the optional columns means "not seen" / "no pair yet".
struct SensationColumns {
    t: usize,
    n: usize,
    joints: Vec<f64>,
    touch: Option<Vec<f64>>,
    seen_touch: Option<Vec<f64>>,
    synchrony_s: Option<Vec<f64>>,
    own_hand: Option<Vec<f64>>,
}

impl SensationColumns {
    /// Reads a dict of arrays with T rows (see `BodyEstimator.run`).
    pub fn from_dict(obj: &Bound<'_, PyAny>, n: usize) -> PyResult<Self> {
        let d = obj.cast::<PyDict>().map_err(|_| {
            errors::type_error(
                "`sensations` must be a dict of arrays (joints, touch, seen_touch, synchrony_s, own_hand)",
            )
        })?;
        for (key, _) in d.iter() {
            let k: String = key.extract()?;
            if !SENSATION_KEYS.contains(&k.as_str()) {
                return Err(errors::type_error(format!(
                    "`sensations`: unknown key {k:?}; known keys: {}",
                    SENSATION_KEYS.join(", ")
                )));
            }
        }
        let joints = d.get_item("joints")?.ok_or_else(|| {
            errors::type_error("`sensations` needs \"joints\", an array of shape (T, n_joints)")
        })?;
        // The trace a run returns is checked on the rows' count before anything is copied.
        if let Some(&rows) = conv::shape_of(&joints, "sensations['joints']")?.first() {
            conv::check_rows("sensations['joints']", rows, trace_row_bytes(n))?;
        }
        let joints = conv::matrix(&joints, "sensations['joints']", None, Some(n))?;
        let t = joints.rows;
        let touch = match d.get_item("touch")?.filter(|o| !o.is_none()) {
            Some(o) => Some(conv::vector(&o, "sensations['touch']", Some(t))?),
            None => None,
        };
        let synchrony_s = match d.get_item("synchrony_s")?.filter(|o| !o.is_none()) {
            Some(o) => {
                let v = conv::vector_allow_nan(&o, "sensations['synchrony_s']", Some(t))?;
                if let Some(k) = v.iter().position(|x| x.is_infinite()) {
                    return Err(errors::error(
                        Kind::NotFinite,
                        format!(
                            "`sensations['synchrony_s']`: non-finite value {} at index [{k}]",
                            v[k]
                        ),
                    ));
                }
                Some(v)
            }
            None => None,
        };
        Ok(Self {
            t,
            n,
            joints: joints.data,
            touch,
            seen_touch: optional_pairs(d.get_item("seen_touch")?, "sensations['seen_touch']", t)?,
            synchrony_s,
            own_hand: optional_pairs(d.get_item("own_hand")?, "sensations['own_hand']", t)?,
        })
    }

    /// Number of rows T.
    pub fn rows(&self) -> usize {
        self.t
    }

    fn pair(column: &Option<Vec<f64>>, k: usize) -> Option<[f64; 2]> {
        column
            .as_ref()
            .map(|c| [c[2 * k], c[2 * k + 1]])
            .filter(|p| !p[0].is_nan())
    }

    /// Writes row `k` into `s` (whose `joints_rad` has n values).
    pub fn fill(&self, k: usize, s: &mut Sensations) {
        s.joints_rad
            .copy_from_slice(&self.joints[k * self.n..(k + 1) * self.n]);
        s.touch = self.touch.as_ref().map_or(0.0, |c| c[k]);
        s.seen_touch = Self::pair(&self.seen_touch, k);
        s.own_hand = Self::pair(&self.own_hand, k);
        s.synchrony_s = self
            .synchrony_s
            .as_ref()
            .map(|c| c[k])
            .filter(|d| !d.is_nan());
    }

    /// Every row as a `Sensations` (what a Rust caller hands to `Estimator::run`).
    pub fn to_series(&self) -> Vec<Sensations> {
        (0..self.t)
            .map(|k| {
                let mut s = Sensations {
                    joints_rad: vec![0.0; self.n],
                    ..Sensations::default()
                };
                self.fill(k, &mut s);
                s
            })
            .collect()
    }
}

/// The trace of a run as a dict of numpy arrays, one row per step.
fn trace_dict<'py>(py: Python<'py>, trace: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let t = trace.len();
    let d = PyDict::new(py);
    for (name, series) in [
        ("belief", trace.belief()),
        ("prior", trace.prior()),
        ("e_x", trace.e_x()),
        ("e_p", trace.e_p()),
        ("e_v", trace.e_v()),
        ("e_vt", trace.e_vt()),
        ("proprioceptive_offset", trace.proprioceptive_offset()),
        ("g_v", trace.g_v()),
    ] {
        d.set_item(
            name,
            conv::array2(py, series.as_slice(), t, series.width())?,
        )?;
    }
    // The rubber hand's latent r̂: NaN rows before the first o_v, and all NaN when off.
    let rubber = trace.rubber_hand();
    let rubber = if rubber.len() == t {
        rubber.as_slice().to_vec()
    } else {
        vec![f64::NAN; 2 * t]
    };
    d.set_item("rubber_hand", conv::array2(py, &rubber, t, 2)?)?;
    d.set_item("g_t", conv::array1(py, trace.g_t()))?;
    d.set_item("free_energy", conv::array1(py, trace.free_energy()))?;
    let time: Vec<f64> = (0..t).map(|k| trace.time_s(k)).collect();
    d.set_item("time_s", conv::array1(py, &time))?;
    Ok(d)
}

/// `Estimator::run` over columns: one step per row, reusing one `Sensations`. On error
/// the state is that before the failing step, as `Estimator::run`.
/// Steps between two polls of the stop flag in [`run_columns`] (a step is microseconds).
const STEPS_PER_POLL: usize = 256;

fn run_columns(
    inner: &mut Estimator<GaussianProcess>,
    cols: &SensationColumns,
    cancel: &Cancel,
) -> Result<Trace, rhi_core::CoreError> {
    let mut s = Sensations {
        joints_rad: vec![0.0; inner.config().n_joints],
        ..Sensations::default()
    };
    // `Estimator::run_filled`'s loop, polling `cancel` (Ctrl-C) between blocks of steps.
    let mut trace = inner.empty_trace(cols.rows());
    for k in 0..cols.rows() {
        if k % STEPS_PER_POLL == 0 && cancel.is_cancelled() {
            return Err(rhi_core::CoreError::Cancelled);
        }
        cols.fill(k, &mut s);
        trace.push(inner.step(&s)?);
    }
    Ok(trace)
}

/// Bytes of one row of a run's trace and its numpy copy (n joints, 2 visuo-tactile error
/// units at most): what [`SensationColumns::from_dict`] checks before converting.
fn trace_row_bytes(n: usize) -> u64 {
    // belief, prior, e_x, e_p, offset (n each); e_v, e_vt, g_v, rubber hand (2 each); g_t,
    // free energy, time: in the trace and again in the returned arrays.
    2 * 8 * (5 * n as u64 + 4 * 2 + 3)
}

/// The state as a dict of numpy arrays and floats.
pub fn state_dict<'py>(py: Python<'py>, s: &State, dt_s: f64) -> PyResult<Bound<'py, PyDict>> {
    let n = s.belief().len();
    let d = PyDict::new(py);
    d.set_item("belief", conv::array1(py, s.belief()))?;
    d.set_item("prior", conv::array1(py, s.prior()))?;
    d.set_item("e_x", conv::array1(py, s.e_x()))?;
    d.set_item("e_p", conv::array1(py, s.e_p()))?;
    d.set_item("e_v", conv::array1(py, s.e_v()))?;
    d.set_item("e_vt", conv::array1(py, s.e_vt()))?;
    d.set_item(
        "proprioceptive_offset",
        conv::array1(py, s.proprioceptive_offset()),
    )?;
    d.set_item("g_v", conv::array1(py, s.g_v()))?;
    d.set_item("g_v_jacobian", conv::array2(py, s.g_v_jacobian(), 2, n)?)?;
    // The rubber hand's latent (SPEC.md §1): NaN while off or before the first o_v.
    let rubber = s.rubber_hand();
    let nan = [f64::NAN; 2];
    d.set_item(
        "rubber_hand",
        conv::array1(py, &rubber.map_or(nan, |r| r.estimate)),
    )?;
    d.set_item(
        "rubber_hand_prior",
        conv::array1(py, &rubber.map_or(nan, |r| r.prior)),
    )?;
    d.set_item("e_r", conv::array1(py, &rubber.map_or(nan, |r| r.e_r)))?;
    d.set_item("e_o", conv::array1(py, &rubber.map_or(nan, |r| r.e_o)))?;
    d.set_item("g_t", s.g_t())?;
    d.set_item("g_t_gradient", conv::array1(py, s.g_t_gradient()))?;
    d.set_item("free_energy", s.free_energy())?;
    d.set_item("steps", s.steps())?;
    d.set_item("time_s", s.steps() as f64 * dt_s)?;
    Ok(d)
}

#[pymethods]
impl PyBodyEstimator {
    /// An estimator of preset `preset` (default `rhi.DEFAULT_PRESET`; see `rhi.presets()`) with
    /// any field of the estimator configuration overridden by keyword (`b1=20.0`,
    /// `modality="both"`, `visuo_tactile="gated_fusion"`, `sigma_p=[2, 2, 2]`, …; see
    /// `rhi.preset_config(preset)`), the forward model g_v `model` (a fitted
    /// `rhi.GaussianProcess` from n joint angles to 2 normalised image coordinates) and the
    /// initial belief x̂₀ = μ_x (n,), rad (default zeros).
    #[new]
    #[pyo3(signature = (preset = DEFAULT_PRESET, *, model, initial_belief = None, **overrides))]
    fn new(
        preset: &str,
        py: Python<'_>,
        model: PyRef<'_, PyGaussianProcess>,
        initial_belief: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> RhiResult<Self> {
        let config = estimator_config(preset, overrides)?;
        let n = config.n_joints;
        let belief = match initial_belief {
            Some(b) if !b.is_none() => conv::vector(b, "initial_belief", Some(n))?,
            _ => vec![0.0; n],
        };
        let gp = model.fitted_clone(py)?;
        let inner = Estimator::new(config, gp, &belief)?;
        Ok(Self {
            inner: Shared::new("BodyEstimator", inner),
            n_joints: n,
            preset: preset.to_owned(),
        })
    }

    /// One Euler step of Δt = `config["dt_s"]` with these sensations: `joints` s_p (n,),
    /// rad; `own_hand` s_v (2,) or None (not seen); `touch` s_t ∈ {0, 1}; `seen_touch`
    /// o_v (2,) or None (no fake arm seen); `synchrony_s` δ, s, or None (no pair of onsets
    /// yet). Image locations in normalised units (pixels / 640). Returns the state (see
    /// `state`). Raises `rhi.BusyError` while another thread's call on this estimator runs.
    #[pyo3(signature = (joints, *, own_hand = None, touch = 0.0, seen_touch = None, synchrony_s = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        joints: &Bound<'py, PyAny>,
        own_hand: Option<&Bound<'py, PyAny>>,
        touch: f64,
        seen_touch: Option<&Bound<'py, PyAny>>,
        synchrony_s: Option<f64>,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let n = self.n_joints;
        let s = sensations_row(n, joints, own_hand, touch, seen_touch, synchrony_s)?;
        // The dict is built after the lock is released: building it may run Python code.
        let (state, dt) = self.inner.try_write("step", |inner| {
            let state = inner.step(&s)?.clone();
            Ok((state, inner.config().dt_s))
        })?;
        Ok(state_dict(py, &state, dt)?)
    }

    /// Runs one step per row of `sensations`, a dict of arrays with T rows: "joints"
    /// (T, n) rad (required); "touch" (T,) (default zeros); "seen_touch" (T, 2), a NaN row
    /// = not seen (default: never seen); "synchrony_s" (T,), NaN = no pair yet (default:
    /// none); "own_hand" (T, 2), NaN row = not seen. Returns the trace: "belief", "prior",
    /// "e_x", "e_p", "proprioceptive_offset" (T, n), "e_v" (T, 2), "e_vt" (T, 1 or 2),
    /// "g_v" (T, 2), "rubber_hand" (T, 2; the rubber hand's latent r̂, NaN while off or
    /// before the first seen touch), "g_t",
    /// "free_energy", "time_s" (T,). Runs without the GIL; raises `rhi.BusyError` while
    /// another thread's call on this estimator runs, and any other thread's call that would
    /// change it during the run raises `rhi.BusyError`.
    fn run<'py>(
        &self,
        py: Python<'py>,
        sensations: &Bound<'py, PyAny>,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let cols = SensationColumns::from_dict(sensations, self.n_joints)?;
        // Ctrl-C raises within a few hundred steps; the estimator is left after the last
        // step run.
        let trace = self.inner.try_write("run", |inner| {
            Ok(errors::interruptible(py, "BodyEstimator.run", |cancel| {
                run_columns(inner, &cols, cancel)
            })?)
        })?;
        Ok(trace_dict(py, &trace)?)
    }

    /// Restarts from belief x̂ = μ_x = `belief` (n,), every error unit at 0, step count 0.
    /// Raises `rhi.BusyError` while another thread's call on this estimator runs.
    fn reset(&self, belief: &Bound<'_, PyAny>) -> RhiResult<()> {
        let belief = conv::vector(belief, "belief", Some(self.n_joints))?;
        self.inner
            .try_write("reset", |inner| Ok(inner.reset(&belief)?))
    }

    /// The Rust-only reference of the overhead bench (benches/python_overhead.py): converts
    /// `sensations` once to the `Vec<Sensations>` a Rust caller would hold, then runs
    /// `reset(belief)` + `Estimator::run` `repeats` times in Rust without the GIL and
    /// returns the mean seconds per reset + run. The state is left as after the last run.
    /// Raises `rhi.BusyError` while another thread's call on this estimator runs.
    #[pyo3(signature = (sensations, belief, *, repeats = 100))]
    fn time_run(
        &self,
        py: Python<'_>,
        sensations: &Bound<'_, PyAny>,
        belief: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = conv::repeats)] repeats: usize,
    ) -> RhiResult<f64> {
        let n = self.n_joints;
        let series = SensationColumns::from_dict(sensations, n)?.to_series();
        let belief = conv::vector(belief, "belief", Some(n))?;
        let repeats = repeats.max(1);
        // Ctrl-C raises within one run of the series.
        let seconds = self.inner.try_write("time_run", |inner| {
            Ok(errors::interruptible(
                py,
                "BodyEstimator.time_run",
                |cancel| {
                    let start = Instant::now();
                    for _ in 0..repeats {
                        if cancel.is_cancelled() {
                            return Err(rhi_core::CoreError::Cancelled);
                        }
                        inner.reset(&belief)?;
                        let trace = inner.run(&series)?;
                        std::hint::black_box(&trace);
                    }
                    Ok::<f64, rhi_core::CoreError>(start.elapsed().as_secs_f64())
                },
            )?)
        })?;
        Ok(seconds / repeats as f64)
    }

    /// The current state: "belief", "prior", "e_x", "e_p", "g_t_gradient",
    /// "proprioceptive_offset" (n,; the slow level's b, 0 without it), "e_v",
    /// "g_v" (2,), "e_vt" (1 or 2,), "g_v_jacobian" (2, n), "rubber_hand",
    /// "rubber_hand_prior", "e_r", "e_o" (2,; the rubber hand's latent r̂, its prior μ_r
    /// and error units, NaN while off or before the first seen touch), floats "g_t", "free_energy",
    /// "time_s" and the int "steps". Waits for a call running in another thread.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyDict>> {
        let (state, dt) = self
            .inner
            .read(py, "state", |e| (e.state().clone(), e.config().dt_s))?;
        Ok(state_dict(py, &state, dt)?)
    }

    /// The configuration (validated) as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyAny>> {
        let config = self.inner.read(py, "config", |e| e.config().clone())?;
        Ok(conv::to_py(py, &config)?)
    }

    /// The preset the configuration started from.
    #[getter]
    fn preset(&self) -> &str {
        &self.preset
    }

    /// The modality in use: "proprioception", "visuotactile" or "both". Settable, e.g. to
    /// switch from the settle phase (proprioception) to the stimulation (SPEC.md §4).
    /// Setting it raises `rhi.BusyError` while another thread's call on this estimator runs.
    #[getter]
    fn modality(&self, py: Python<'_>) -> RhiResult<String> {
        self.inner
            .read(py, "modality", |e| conv::enum_name(&e.modality()))
    }

    #[setter]
    fn set_modality(&self, modality: &str) -> RhiResult<()> {
        let m: Modality = conv::enum_from_name(modality, "modality")?;
        self.inner.try_write("modality", |inner| {
            inner.set_modality(m);
            Ok(())
        })
    }

    /// Steps taken since construction or the last reset.
    #[getter]
    fn steps(&self, py: Python<'_>) -> RhiResult<usize> {
        self.inner.read(py, "steps", |e| e.state().steps())
    }

    /// The forward model g_v (a copy).
    #[getter]
    fn model(&self, py: Python<'_>) -> RhiResult<PyGaussianProcess> {
        let gp = self.inner.read(py, "model", |e| e.model().clone())?;
        Ok(PyGaussianProcess::from_fitted(gp, None))
    }

    /// Does not wait: shows "running in another thread" while a call holds the estimator.
    fn __repr__(&self) -> String {
        self.inner
            .peek(|e| {
                let c = e.config();
                format!(
                    "BodyEstimator(preset={:?}, n_joints={}, modality={:?}, visuo_tactile={:?}, steps={})",
                    self.preset,
                    c.n_joints,
                    conv::enum_name(&e.modality()),
                    conv::enum_name(&c.visuo_tactile),
                    e.state().steps()
                )
            })
            .unwrap_or_else(|| {
                format!(
                    "BodyEstimator(preset={:?}, in use by a call in another thread)",
                    self.preset
                )
            })
    }
}
