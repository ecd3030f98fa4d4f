//! Every mapping of a Rust error to a Python exception (polars' `error.rs` habit): the one
//! hierarchy under `rhi.RhiError`, built once at import, and [`RhiErr`], the one error
//! type of the bindings: it converts from [`CoreError`], [`SimError`], [`ViewError`],
//! [`ExperimentError`] and [`PyErr`], so
//! binding code uses `?` on any of them and returns [`RhiResult`].
//!
//! ```text
//! RhiError(Exception)
//! ├── ConfigError(RhiError, ValueError)      a parameter, preset or config key is wrong
//! ├── ShapeError(RhiError, ValueError)       an array has the wrong shape
//! ├── NotFiniteError(RhiError, ValueError)   a NaN or an infinity in an input
//! ├── NumericalError(RhiError, ArithmeticError)  not positive definite, diverged, optimiser
//! ├── SimulationError(RhiError)              the simulated world failed (physics, a Rust panic)
//! ├── LogError(RhiError, OSError)            a file (MCAP log, URDF, …) could not be read or written
//! ├── BusyError(RhiError, RuntimeError)      the object is in use by a call in another thread
//! └── ResourceError(RhiError, MemoryError)   a request above a limit of rhi_core::limits
//! ```
//!
//! The classes need two bases each (`ConfigError` is both an `RhiError` and a
//! `ValueError`), which pyo3's `create_exception!` cannot express, so they are created with
//! Python's `type(name, bases, namespace)` when the module is imported.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::{
    PyArithmeticError, PyException, PyMemoryError, PyOSError, PyRuntimeError, PyTypeError,
    PyValueError,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
use rhi_core::CoreError;
use rhi_experiment::ExperimentError;
use rhi_sim::SimError;
use rhi_sim::cancel::Cancel;
use rhi_view::ViewError;

/// The exception classes, created once per interpreter.
struct Classes {
    rhi: Py<PyType>,
    config: Py<PyType>,
    shape: Py<PyType>,
    not_finite: Py<PyType>,
    numerical: Py<PyType>,
    simulation: Py<PyType>,
    log: Py<PyType>,
    busy: Py<PyType>,
    resource: Py<PyType>,
}

static CLASSES: PyOnceLock<Classes> = PyOnceLock::new();

/// Which class an error belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `rhi.RhiError` itself (a domain error that fits no subclass).
    Rhi,
    /// `rhi.ConfigError`.
    Config,
    /// `rhi.ShapeError`.
    Shape,
    /// `rhi.NotFiniteError`.
    NotFinite,
    /// `rhi.NumericalError`.
    Numerical,
    /// `rhi.SimulationError`.
    Simulation,
    /// `rhi.LogError`.
    Log,
    /// `rhi.BusyError`.
    Busy,
    /// `rhi.ResourceError`.
    Resource,
}

fn new_class<'py>(
    py: Python<'py>,
    name: &str,
    bases: Vec<Bound<'py, PyType>>,
    doc: &str,
) -> PyResult<Py<PyType>> {
    let namespace = PyDict::new(py);
    namespace.set_item("__module__", "rhi")?;
    namespace.set_item("__doc__", doc)?;
    let bases = PyTuple::new(py, bases)?;
    let class = py
        .import("builtins")?
        .getattr("type")?
        .call1((name, bases, namespace))?;
    Ok(class.cast_into::<PyType>()?.unbind())
}

fn classes(py: Python<'_>) -> PyResult<&Classes> {
    CLASSES.get_or_try_init(py, || {
        let rhi = new_class(
            py,
            "RhiError",
            vec![py.get_type::<PyException>()],
            "Base class of every error raised by rhi.",
        )?;
        let sub = |name: &str, std: Bound<'_, PyType>, doc: &str| {
            new_class(py, name, vec![rhi.bind(py).clone(), std], doc)
        };
        Ok::<_, PyErr>(Classes {
            config: sub(
                "ConfigError",
                py.get_type::<PyValueError>(),
                "A parameter, preset name or configuration key is invalid (a ValueError).",
            )?,
            shape: sub(
                "ShapeError",
                py.get_type::<PyValueError>(),
                "An array argument has the wrong shape (a ValueError); the message names the \
                 argument and both shapes.",
            )?,
            not_finite: sub(
                "NotFiniteError",
                py.get_type::<PyValueError>(),
                "An input holds a NaN or an infinity where a finite number is required \
                 (a ValueError).",
            )?,
            numerical: sub(
                "NumericalError",
                py.get_type::<PyArithmeticError>(),
                "A computation failed numerically: a covariance matrix not positive definite, \
                 a diverging estimator, a failed optimisation (an ArithmeticError).",
            )?,
            simulation: new_class(
                py,
                "SimulationError",
                vec![rhi.bind(py).clone()],
                "The simulated world failed (physics, an internal error).",
            )?,
            log: sub(
                "LogError",
                py.get_type::<PyOSError>(),
                "A file (the MCAP log, a URDF, a table) could not be read or written \
                 (an OSError).",
            )?,
            busy: sub(
                "BusyError",
                py.get_type::<PyRuntimeError>(),
                "The object is in use by a call in another thread (one that released the GIL, \
                 such as BodyEstimator.run or World.run) and this call would change it under \
                 that call (a RuntimeError); the message names the class and both methods. \
                 Wait for the other call to return, or give each thread its own object.",
            )?,
            resource: sub(
                "ResourceError",
                py.get_type::<PyMemoryError>(),
                "A request is larger than a limit of rhi (rhi_core::limits: a GP's training \
                 set, a result held in memory) and was refused before anything was allocated \
                 (a MemoryError); the message states the size and the limit.",
            )?,
            rhi,
        })
    })
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let c = classes(py)?;
    for (name, class) in [
        ("RhiError", &c.rhi),
        ("ConfigError", &c.config),
        ("ShapeError", &c.shape),
        ("NotFiniteError", &c.not_finite),
        ("NumericalError", &c.numerical),
        ("SimulationError", &c.simulation),
        ("LogError", &c.log),
        ("BusyError", &c.busy),
        ("ResourceError", &c.resource),
    ] {
        m.add(name, class.bind(py))?;
    }
    Ok(())
}

/// An exception of class `kind` with `message`.
pub fn error(kind: Kind, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| match classes(py) {
        Ok(c) => {
            let class = match kind {
                Kind::Rhi => &c.rhi,
                Kind::Config => &c.config,
                Kind::Shape => &c.shape,
                Kind::NotFinite => &c.not_finite,
                Kind::Numerical => &c.numerical,
                Kind::Simulation => &c.simulation,
                Kind::Log => &c.log,
                Kind::Busy => &c.busy,
                Kind::Resource => &c.resource,
            };
            PyErr::from_type(class.bind(py).clone(), message)
        }
        Err(e) => e,
    })
}

/// `TypeError` (a Python convention, not a domain error): an unknown keyword or key, or an
/// argument of the wrong type.
pub fn type_error(message: impl Into<String>) -> PyErr {
    PyTypeError::new_err(message.into())
}

/// The class of a [`CoreError`].
fn core_kind(e: &CoreError) -> Kind {
    match e {
        CoreError::ShapeMismatch { .. } | CoreError::InsufficientData { .. } => Kind::Shape,
        CoreError::NonFinite { .. } => Kind::NotFinite,
        CoreError::InvalidParameter { .. }
        | CoreError::UnstableStep { .. }
        | CoreError::Inconsistent { .. } => Kind::Config,
        CoreError::NotPositiveDefinite { .. }
        | CoreError::Optimisation { .. }
        | CoreError::Diverged { .. } => Kind::Numerical,
        CoreError::TooLarge { .. } => Kind::Resource,
        // CoreError is #[non_exhaustive]: a variant added later is still an RhiError.
        _ => Kind::Rhi,
    }
}

/// The class of a [`SimError`].
fn sim_kind(e: &SimError) -> Kind {
    match e {
        SimError::Io { .. } => Kind::Log,
        SimError::Urdf { .. } | SimError::Config { .. } | SimError::UnknownFrame { .. } => {
            Kind::Config
        }
        SimError::Core(core) => core_kind(core),
        SimError::JointCount { .. } => Kind::Shape,
        SimError::Physics { .. } => Kind::Simulation,
        _ => Kind::Simulation,
    }
}

/// The class of a [`ViewError`].
fn view_kind(e: &ViewError) -> Kind {
    match e {
        ViewError::Config { .. } => Kind::Config,
        ViewError::Sim(e) => sim_kind(e),
        // Io, Log, Locked, Commit, Unfinished, and any variant added later: a file.
        _ => Kind::Log,
    }
}

/// The class of an [`ExperimentError`].
fn experiment_kind(e: &ExperimentError) -> Kind {
    match e {
        ExperimentError::Config { .. } => Kind::Config,
        ExperimentError::Io { .. } => Kind::Log,
        // A failing trial of a sweep keeps the class of its cause; the message names the
        // condition.
        ExperimentError::Trial { source, .. } => experiment_kind(source),
        ExperimentError::Sim(e) => sim_kind(e),
        ExperimentError::View(e) => view_kind(e),
        ExperimentError::Core(e) => core_kind(e),
        _ => Kind::Simulation,
    }
}

/// The one error type of the bindings (polars' `PyPolarsErr`): a Rust error of any crate
/// of rhi, or a Python exception, turned into the `rhi.RhiError` hierarchy when it
/// reaches Python.
#[derive(Debug)]
pub enum RhiErr {
    /// An error of rhi-core (the GP, the estimator, causal inference).
    Core(CoreError),
    /// An error of rhi-sim (the world).
    Sim(SimError),
    /// An error of rhi-view (a log, a result file, the renderer).
    View(ViewError),
    /// An error of rhi-experiment (the protocol, a study file, a trial).
    Experiment(ExperimentError),
    /// A Python exception (a conversion, a type error).
    Py(PyErr),
    /// A Rust panic caught on a worker thread (its message), raised as
    /// `rhi.SimulationError`.
    Panic(String),
}

/// The result of a binding.
pub type RhiResult<T> = Result<T, RhiErr>;

impl From<CoreError> for RhiErr {
    fn from(e: CoreError) -> Self {
        Self::Core(e)
    }
}

impl From<SimError> for RhiErr {
    fn from(e: SimError) -> Self {
        Self::Sim(e)
    }
}

impl From<ViewError> for RhiErr {
    fn from(e: ViewError) -> Self {
        Self::View(e)
    }
}

impl From<ExperimentError> for RhiErr {
    fn from(e: ExperimentError) -> Self {
        Self::Experiment(e)
    }
}

impl From<PyErr> for RhiErr {
    fn from(e: PyErr) -> Self {
        Self::Py(e)
    }
}

impl From<RhiErr> for PyErr {
    fn from(e: RhiErr) -> Self {
        match e {
            RhiErr::Core(e) => core(e),
            RhiErr::Sim(e) => sim(e),
            RhiErr::View(e) => error(view_kind(&e), e.to_string()),
            RhiErr::Experiment(e) => experiment(e),
            RhiErr::Py(e) => e,
            RhiErr::Panic(detail) => error(
                Kind::Simulation,
                format!("internal error (a Rust panic: {detail}); please report it"),
            ),
        }
    }
}

/// A [`CoreError`] as a Python exception.
pub fn core(e: CoreError) -> PyErr {
    error(core_kind(&e), e.to_string())
}

/// A [`SimError`] as a Python exception.
pub fn sim(e: SimError) -> PyErr {
    error(sim_kind(&e), e.to_string())
}

/// An [`ExperimentError`] as a Python exception.
pub fn experiment(e: ExperimentError) -> PyErr {
    error(experiment_kind(&e), e.to_string())
}

/// Runs `f`, turning a Rust panic into `rhi.SimulationError` so that no panic reaches
/// Python as pyo3's `PanicException` (a `BaseException` that `except Exception` misses).
/// Library code does not panic on user data; this is the last line of defence around
/// third-party code (rapier, faer, rayon workers).
pub fn guard<T, E>(what: &str, f: impl FnOnce() -> Result<T, E>) -> PyResult<T>
where
    RhiErr: From<E>,
{
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(|e| PyErr::from(RhiErr::from(e))),
        Err(payload) => {
            let detail = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(error(
                Kind::Simulation,
                format!("internal error in {what} (a Rust panic: {detail}); please report it"),
            ))
        }
    }
}

/// How often a waiting call lets Python run its signal handlers (Ctrl-C), at most.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// Runs `f` on a worker thread, without the GIL, while this thread waits in slices of at
/// most [`SIGNAL_POLL`] and lets Python run its signal handlers between them. When a
/// handler raises (Ctrl-C's `KeyboardInterrupt`), the [`Cancel`] given to `f` is set, the
/// worker (which polls it every world tick and estimator step) is joined, and the
/// handler's exception is raised: a long sweep stops well within 0.5 s of Ctrl-C. A panic
/// of `f` becomes `rhi.SimulationError` ([`guard`]); `f` never touches Python.
pub fn interruptible<T, E>(
    py: Python<'_>,
    what: &str,
    f: impl FnOnce(&Cancel) -> Result<T, E> + Send,
) -> PyResult<T>
where
    T: Send,
    E: Send,
    RhiErr: From<E>,
{
    let cancel = Cancel::new();
    // Set by the worker when it is done; the waiting thread sleeps on the condition.
    let done = (std::sync::Mutex::new(false), std::sync::Condvar::new());
    let wait = || {
        let (flag, condition) = &done;
        let guard = flag
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (guard, _) = condition
            .wait_timeout_while(guard, SIGNAL_POLL, |finished| !*finished)
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        *guard
    };
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            let out = guard(what, || f(&cancel));
            let (flag, condition) = &done;
            *flag
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner) = true;
            condition.notify_all();
            out
        });
        let joined = |worker: std::thread::ScopedJoinHandle<'_, PyResult<T>>| {
            worker.join().unwrap_or_else(|_| {
                Err(error(
                    Kind::Simulation,
                    format!(
                        "internal error in {what} (its worker thread panicked); please report it"
                    ),
                ))
            })
        };
        loop {
            if py.detach(wait) {
                return py.detach(|| joined(worker));
            }
            if let Err(interrupt) = py.check_signals() {
                cancel.cancel();
                // The worker ends within a tick; its result (Cancelled) is dropped.
                let _ = py.detach(|| joined(worker));
                return Err(interrupt);
            }
        }
    })
}

/// [`interruptible`] for work that owns its data (`'static`), answering Ctrl-C at once
/// even in the middle of one long step that polls nothing (a factorisation of a large
/// covariance matrix). `f` runs on its own thread; on a `KeyboardInterrupt` the
/// [`Cancel`] is set and the handler's exception is raised *without waiting* for the
/// thread, which ends at its next poll of the flag (its result is dropped). Use it where
/// nothing the caller sees is changed until the result is returned (building a `Lab`,
/// fitting a `GaussianProcess`).
pub fn interruptible_owned<T, E>(
    py: Python<'_>,
    what: &str,
    f: impl FnOnce(&Cancel) -> Result<T, E> + Send + 'static,
) -> PyResult<T>
where
    T: Send + 'static,
    E: Send + 'static,
    RhiErr: From<E>,
{
    let cancel = Cancel::new();
    let worker_cancel = cancel.clone();
    // The worker's result, and the condition the waiting thread sleeps on.
    type Slot<T> = (
        std::sync::Mutex<Option<Result<T, RhiErr>>>,
        std::sync::Condvar,
    );
    let slot: std::sync::Arc<Slot<T>> = std::sync::Arc::default();
    let worker_slot = std::sync::Arc::clone(&slot);
    let name = what.to_owned();
    std::thread::Builder::new()
        .name(format!("rhi: {what}"))
        .spawn(move || {
            let out = match catch_unwind(AssertUnwindSafe(|| f(&worker_cancel))) {
                Ok(result) => result.map_err(RhiErr::from),
                Err(payload) => Err(RhiErr::Panic(panic_detail(&*payload))),
            };
            // After an interrupt nobody waits: the result is dropped with the slot.
            let (result, condition) = &*worker_slot;
            *result
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(out);
            condition.notify_all();
        })
        .map_err(|e| {
            error(
                Kind::Simulation,
                format!("{name}: cannot start its worker thread: {e}"),
            )
        })?;
    let wait = || {
        let (result, condition) = &*slot;
        let guard = result
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (mut guard, _) = condition
            .wait_timeout_while(guard, SIGNAL_POLL, |r| r.is_none())
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        guard.take()
    };
    loop {
        if let Some(out) = py.detach(wait) {
            return out.map_err(|e| match e {
                RhiErr::Panic(detail) => error(
                    Kind::Simulation,
                    format!("internal error in {what} (a Rust panic: {detail}); please report it"),
                ),
                e => PyErr::from(e),
            });
        }
        if let Err(interrupt) = py.check_signals() {
            cancel.cancel();
            return Err(interrupt);
        }
    }
}

/// The message of a panic's payload.
fn panic_detail(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned())
}
