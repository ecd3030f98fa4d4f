//! `rhi.World`: the simulated UR5 world and its sensation stream (rhi_sim::world).

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rhi_core::fe::Sensations;
use rhi_sim::learn::{LearnConfig, learn_gv};
use rhi_sim::stream::LiveWorld;
use rhi_sim::world::{Tick, WorldConfig};

use crate::conv;
use crate::errors::{self, RhiErr, RhiResult};
use crate::gp::PyGaussianProcess;
use crate::sync::Shared;

/// The world configuration: `config` laid over `WorldConfig::default()` by serde.
pub fn world_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<WorldConfig> {
    let over = conv::optional_dict(config, "config")?;
    conv::deserialize_over(
        conv::json_of(&WorldConfig::default())?,
        over,
        "world config",
        "",
    )
}

fn optional_pair<'py>(py: Python<'py>, v: Option<[f64; 2]>) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Some(p) => conv::array1(py, &p).into_any(),
        None => py.None().into_bound(py),
    })
}

/// One tick's sensations as `BodyEstimator.step` keywords.
fn sensations_dict<'py>(py: Python<'py>, s: &Sensations) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("joints", conv::array1(py, &s.joints_rad))?;
    d.set_item("own_hand", optional_pair(py, s.own_hand)?)?;
    d.set_item("touch", s.touch)?;
    d.set_item("seen_touch", optional_pair(py, s.seen_touch)?)?;
    d.set_item("synchrony_s", s.synchrony_s)?;
    Ok(d)
}

fn tick_dict<'py>(py: Python<'py>, t: &Tick) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("index", t.index)?;
    d.set_item("time_s", t.time_s)?;
    d.set_item("sensations", sensations_dict(py, &t.sensations)?)?;
    let g = &t.truth;
    let truth = PyDict::new(py);
    truth.set_item("joints_rad", conv::array1(py, &g.joints_rad))?;
    truth.set_item(
        "estimated_joints_rad",
        conv::array1(py, &g.estimated_joints_rad),
    )?;
    truth.set_item("end_effector_m", conv::array1(py, &g.end_effector_m))?;
    truth.set_item("end_effector_px", optional_pair(py, g.end_effector_px)?)?;
    truth.set_item(
        "fake_end_effector_m",
        match g.fake_end_effector_m {
            Some(p) => conv::array1(py, &p).into_any(),
            None => py.None().into_bound(py),
        },
    )?;
    truth.set_item(
        "fake_end_effector_px",
        optional_pair(py, g.fake_end_effector_px)?,
    )?;
    truth.set_item("proximity", conv::array1(py, &g.proximity))?;
    let events = PyList::empty(py);
    for e in &g.touch_events {
        let ev = PyDict::new(py);
        ev.set_item("sense", conv::enum_name(&e.sense))?;
        ev.set_item("edge", conv::enum_name(&e.edge))?;
        ev.set_item("time_s", e.time_s)?;
        ev.set_item("stroke", e.stroke)?;
        events.append(ev)?;
    }
    truth.set_item("touch_events", events)?;
    truth.set_item("visual_onset_s", g.visual_onset_s)?;
    truth.set_item("tactile_onset_s", g.tactile_onset_s)?;
    d.set_item("truth", truth)?;
    Ok(d)
}

/// Ticks as columns: "sensations" in the format `BodyEstimator.run` reads (NaN = not
/// seen / no pair yet) and the ground truth.
fn ticks_dict<'py>(py: Python<'py>, ticks: &[Tick], n_est: usize) -> PyResult<Bound<'py, PyDict>> {
    let t = ticks.len();
    let nan2 = [f64::NAN; 2];
    let mut joints = Vec::with_capacity(t * n_est);
    let mut own = Vec::with_capacity(t * 2);
    let mut seen = Vec::with_capacity(t * 2);
    let mut touch = Vec::with_capacity(t);
    let mut delta = Vec::with_capacity(t);
    let mut x_true = Vec::with_capacity(t * n_est);
    let mut ee = Vec::with_capacity(t * 3);
    let mut time = Vec::with_capacity(t);
    for k in ticks {
        let s = &k.sensations;
        joints.extend_from_slice(&s.joints_rad);
        own.extend_from_slice(&s.own_hand.unwrap_or(nan2));
        seen.extend_from_slice(&s.seen_touch.unwrap_or(nan2));
        touch.push(s.touch);
        delta.push(s.synchrony_s.unwrap_or(f64::NAN));
        x_true.extend_from_slice(&k.truth.estimated_joints_rad);
        ee.extend_from_slice(&k.truth.end_effector_m);
        time.push(k.time_s);
    }
    let sensations = PyDict::new(py);
    sensations.set_item("joints", conv::array2(py, &joints, t, n_est)?)?;
    sensations.set_item("touch", conv::array1(py, &touch))?;
    sensations.set_item("seen_touch", conv::array2(py, &seen, t, 2)?)?;
    sensations.set_item("synchrony_s", conv::array1(py, &delta))?;
    sensations.set_item("own_hand", conv::array2(py, &own, t, 2)?)?;
    let d = PyDict::new(py);
    d.set_item("time_s", conv::array1(py, &time))?;
    d.set_item("sensations", sensations)?;
    d.set_item("estimated_joints_rad", conv::array2(py, &x_true, t, n_est)?)?;
    d.set_item("end_effector_m", conv::array2(py, &ee, t, 3)?)?;
    Ok(d)
}

/// The simulated world (SPEC.md §3): the UR5 in rapier, the head camera, the skin, the
/// experimenter's brushes and the fake arm. `tick()` advances one sensor period.
///
/// Shared by threads: `tick` and `run` raise `rhi.BusyError` while another
/// thread's call on the same world is running (`tick`, `run` and `learn_gv` release the
/// GIL); the readers (`home_x`, `drift_cm`, `learn_gv`, `time_s`, `sensor_period_s`,
/// `config`) wait for it.
#[pyclass(module = "rhi._rhi", name = "World", frozen)]
pub struct PyWorld {
    inner: Shared<LiveWorld>,
}

#[pymethods]
impl PyWorld {
    /// A world with `config` (a dict, nested like the `world` table of the TOML config)
    /// laid over the defaults of rhi_sim::world::WorldConfig; `seed` overrides its seed.
    #[new]
    #[pyo3(signature = (config = None, *, seed = None))]
    fn new(
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = conv::optional_seed)] seed: Option<u64>,
    ) -> PyResult<Self> {
        let mut config = world_config(config)?;
        if let Some(s) = seed {
            config.seed = s;
        }
        let inner = errors::guard("World()", || py.detach(|| LiveWorld::new(config)))?;
        Ok(Self {
            inner: Shared::new("World", inner),
        })
    }

    /// Advances one sensor period: {"index", "time_s", "sensations" (the keywords of
    /// `BodyEstimator.step`), "truth" (joint angles, hands, proximity, touch events,
    /// onsets)}. Raises `rhi.BusyError` while another thread's call on this world runs.
    fn tick<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyDict>> {
        let t = self.inner.try_write("tick", |inner| {
            Ok(errors::guard("World.tick", || py.detach(|| inner.tick()))?)
        })?;
        Ok(tick_dict(py, &t)?)
    }

    /// Advances `n` sensor periods without the GIL: {"time_s" (n,), "sensations" (the dict
    /// `BodyEstimator.run` reads), "estimated_joints_rad" (n, n_joints), "end_effector_m"
    /// (n, 3)}. Raises `rhi.BusyError` while another thread's call on this world runs.
    /// Ctrl-C raises `KeyboardInterrupt` within a tick (the ticks run until then stay in
    /// the world's state).
    fn run<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = conv::count_n)] n: usize,
    ) -> RhiResult<Bound<'py, PyDict>> {
        let (ticks, n_est) = self.inner.try_write("run", |inner| {
            let ticks = errors::interruptible(py, "World.run", |cancel| inner.run_with(n, cancel))?;
            Ok((ticks, inner.world().home_x().len()))
        })?;
        Ok(ticks_dict(py, &ticks, n_est)?)
    }

    /// The true angles of the estimated joints in the held pose, rad.
    fn home_x<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, numpy::PyArray1<f64>>> {
        let x = self.inner.read(py, "home_x", |w| w.world().home_x())?;
        Ok(conv::array1(py, &x))
    }

    /// Drift of an estimate `x_hat` from `x_true` (estimated joints, rad): the horizontal
    /// displacement of the end-effector toward the fake arm, cm (SPEC.md §4).
    fn drift_cm(
        &self,
        py: Python<'_>,
        x_hat: &Bound<'_, PyAny>,
        x_true: &Bound<'_, PyAny>,
    ) -> RhiResult<f64> {
        let n = self
            .inner
            .read(py, "drift_cm", |w| w.world().home_x().len())?;
        let a = conv::vector(x_hat, "x_hat", Some(n))?;
        let b = conv::vector(x_true, "x_true", Some(n))?;
        Ok(self.inner.read(py, "drift_cm", |w| w.drift_cm(&a, &b))??)
    }

    /// Learns g_v in this world (46 noisy samples along a random horizontal trajectory,
    /// the paper's GP; `config` over rhi_sim::learn::LearnConfig's defaults). Runs without
    /// the GIL; waits for a call running in another thread.
    #[pyo3(signature = (config = None))]
    fn learn_gv(
        &self,
        py: Python<'_>,
        config: Option<&Bound<'_, PyAny>>,
    ) -> RhiResult<PyGaussianProcess> {
        let lc: LearnConfig = conv::dict_over(
            config,
            "config",
            &LearnConfig::default(),
            "learn config",
            "",
        )?;
        let learned = errors::guard("World.learn_gv", || {
            let learned = self.inner.read_detached(py, "learn_gv", |world| {
                learn_gv(world.world().arm(), world.world().camera(), &lc)
            })??;
            Ok::<_, RhiErr>(learned)
        })?;
        Ok(PyGaussianProcess::from_fitted(
            std::sync::Arc::unwrap_or_clone(learned.gp),
            Some(learned.fit),
        ))
    }

    /// World time, s.
    #[getter]
    fn time_s(&self, py: Python<'_>) -> RhiResult<f64> {
        self.inner.read(py, "time_s", |w| w.world().time_s())
    }

    /// Sensor period Δt, s.
    #[getter]
    fn sensor_period_s(&self, py: Python<'_>) -> RhiResult<f64> {
        self.inner
            .read(py, "sensor_period_s", |w| w.world().sensor_period_s())
    }

    /// The configuration as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> RhiResult<Bound<'py, PyAny>> {
        let config = self
            .inner
            .read(py, "config", |w| w.world().config().clone())?;
        Ok(conv::to_py(py, &config)?)
    }

    /// Does not wait: shows "in use" while a call in another thread holds the world.
    fn __repr__(&self) -> String {
        self.inner
            .peek(|w| {
                format!(
                    "World(time_s={}, seed={}, fake_arm distance_cm={})",
                    w.world().time_s(),
                    w.world().config().seed,
                    w.view().arm().config().distance_cm
                )
            })
            .unwrap_or_else(|| "World(in use by a call in another thread)".to_owned())
    }
}
