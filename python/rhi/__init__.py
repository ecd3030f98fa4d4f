"""rhi: the rubber-hand illusion on a simulated robot.

The model (Gaussian process, free-energy estimator, simulated world, experiments) lives in
Rust and is reached through the private native module ``rhi._rhi``; this package
re-exports it, builds pandas tables around it (``run_trial``, ``sweep``,
``replicate``) and adds the statistics of human data (``rhi.stats``), figures
(``rhi.plot``), log reading (``rhi.io``), Bayesian causal inference (``rhi.bci``),
its comparison with the free-energy estimator on the same trials (``compare``) and the
report (``python -m rhi report``). Sweeps and per-participant fits scale out on a
Dask cluster (``client=``; ``rhi.distributed``, ``fit_participants``); Dask is
optional (``pip install 'dask[distributed]'``) and imported only when a client is given.

Errors: every domain error is an ``RhiError``; ``ConfigError``,
``ShapeError`` and ``NotFiniteError`` are also ``ValueError`` s,
``NumericalError`` an ``ArithmeticError``, ``LogError`` an ``OSError``,
``BusyError`` a ``RuntimeError``, ``ResourceError`` a ``MemoryError`` (a
request above one of rhi's limits, refused before anything is allocated: a GP on more
than 23 170 points, a result of more than 2 GiB; a study of more than a million trials
is a ``ConfigError`` naming its key). An unknown keyword or configuration key raises ``TypeError``. Arrays of any real dtype
(float, int, bool) and any memory layout are accepted and converted to float64.

Threads: long calls release the GIL, so one object may be used by several threads; no
call ever fails with pyo3's ``PanicException`` or deadlocks. Per class:

- ``GaussianProcess``: ``predict`` and ``predict_var`` run in parallel; ``fit`` and
  ``fit_hyperparameters`` train without blocking them, then wait for the running
  predictions (which use the previous model) before installing the new one.
- ``BodyEstimator`` and ``World``: one call changes the object at a time.
  ``BodyEstimator.step``/``run``/``reset``/``time_run``/setting ``modality`` and
  ``World.tick``/``run`` raise ``BusyError`` while another thread's call on the same
  object runs (the message names the class and both methods); their readers (``state``,
  ``steps``, ``config``, ``World.time_s``, ``home_x``, ``learn_gv``, …) wait for it.
- ``Lab`` and ``rhi.bci.CausalInference`` are immutable: any number of threads
  may call them at once.
"""

from . import bci, io, stats
from ._rhi import (
    DEFAULT_PRESET,
    BodyEstimator,
    BusyError,
    ConfigError,
    GaussianProcess,
    Lab,
    LogError,
    NotFiniteError,
    NumericalError,
    ResourceError,
    RhiError,
    ShapeError,
    SimulationError,
    World,
    __version__,
    experiment_config,
    load_study,
    preset_config,
    presets,
    run_closed_loop,
    run_reaching,
)
from .compare import bimodality_coefficient, compare, compare_region, intermediate_fraction
from .profile import bootstrap, profile
from .models import model_comparison
from .study_design import design
from .experiment import replicate, run_trial, sweep, timecourse, trial_table
from .fit import ParticipantFits, fit_participants

__all__ = [
    "BodyEstimator",
    "BusyError",
    "ConfigError",
    "GaussianProcess",
    "Lab",
    "LogError",
    "NotFiniteError",
    "NumericalError",
    "ResourceError",
    "RhiError",
    "ShapeError",
    "SimulationError",
    "World",
    "__version__",
    "DEFAULT_PRESET",
    "bci",
    "bimodality_coefficient",
    "compare",
    "compare_region",
    "profile",
    "bootstrap",
    "experiment_config",
    "ParticipantFits",
    "fit_participants",
    "intermediate_fraction",
    "io",
    "load_study",
    "model_comparison",
    "design",
    "preset_config",
    "presets",
    "replicate",
    "run_closed_loop",
    "run_reaching",
    "run_trial",
    "stats",
    "sweep",
    "timecourse",
    "trial_table",
]


def _check_arguments() -> None:
    # The functions written in Python check their table, mapping and Lab arguments at the
    # call (a TypeError naming the argument, not an AttributeError from inside).
    import inspect

    from ._checks import typed_arguments

    namespace = globals()
    for name in ("bimodality_coefficient", "compare", "compare_region", "intermediate_fraction",
                 "bootstrap", "design", "fit_participants", "model_comparison", "profile", "replicate",
                 "run_trial", "sweep", "timecourse", "trial_table"):
        if inspect.isfunction(namespace[name]):
            namespace[name] = typed_arguments(namespace[name], extra=(Lab,))


_check_arguments()
