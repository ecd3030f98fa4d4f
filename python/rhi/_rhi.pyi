"""Type stub of the native module rhi._rhi (crates/rhi-py), checked against the runtime
by ``python -m mypy.stubtest rhi._rhi --mypy-config-file pyproject.toml``."""

import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal, Optional, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "__version__",
    "DEFAULT_PRESET",
    "_lab_from_state",
    "BodyEstimator",
    "BusyError",
    "ResourceError",
    "CausalInference",
    "ConfigError",
    "GaussianProcess",
    "Lab",
    "LogError",
    "NotFiniteError",
    "NumericalError",
    "RhiError",
    "ShapeError",
    "SimulationError",
    "World",
    "bimodality",
    "compare",
    "experiment_config",
    "intermediate",
    "profile",
    "bootstrap",
    "region",
    "timecourse",
    "model_comparison",
    "design",
    "summary_log_likelihood",
    "load_study",
    "parameters",
    "plan_chunks",
    "preset_config",
    "presets",
    "readouts",
    "run_closed_loop",
    "run_reaching",
    "summarise",
    "table1_csv",
]

__version__: str
#: The preset every configuration starts from unless it names another (Rust's
#: ``rhi_experiment::presets::DEFAULT_PRESET``).
DEFAULT_PRESET: str

_Float = Union[float, np.floating[Any]]
_Array = NDArray[np.float64]
_FloatOrArray = Union[float, NDArray[np.float64]]
_Config = Optional[Mapping[str, Any]]
_Modality = str  # "proprioception", "visuotactile" or "both"
_Readout = str  # "selection", "averaging" or "matching"

class RhiError(Exception):
    """Base class of every error raised by rhi."""

class ConfigError(RhiError, ValueError):
    """A parameter, preset name or configuration key is invalid."""

class ShapeError(RhiError, ValueError):
    """An array argument has the wrong shape."""

class NotFiniteError(RhiError, ValueError):
    """A NaN or an infinity where a finite number is required."""

class NumericalError(RhiError, ArithmeticError):
    """Not positive definite, diverged, failed optimisation."""

class SimulationError(RhiError):
    """The simulated world failed (physics, an internal error)."""

class LogError(RhiError, OSError):
    """A file could not be read or written."""

class BusyError(RhiError, RuntimeError):
    """The object is in use by a call in another thread; wait for it or use another object."""

class ResourceError(RhiError, MemoryError):
    """A request above a limit of rhi (rhi_core::limits), refused before allocating."""

@final
class GaussianProcess:
    """Thread-safe: predictions run in parallel; fit/fit_hyperparameters wait for them."""
    def __new__(
        cls,
        *,
        length_scales: Union[_Float, ArrayLike],
        signal_variance: _Float,
        noise_variance: _Float,
        mean: Literal["data", "zero"] = "data",
    ) -> GaussianProcess: ...
    def fit(self, x: ArrayLike, y: ArrayLike) -> GaussianProcess: ...
    def fit_hyperparameters(
        self, x: ArrayLike, y: ArrayLike, fixed: Optional[Iterable[str]] = None
    ) -> GaussianProcess: ...
    def predict(self, x: ArrayLike) -> _Array: ...
    def predict_var(self, x: ArrayLike) -> _Array: ...
    def jacobian(self, x: ArrayLike) -> _Array: ...
    def predict_var_gradient(self, x: ArrayLike) -> _Array: ...
    def log_marginal_likelihood(self) -> float: ...
    @property
    def length_scales(self) -> _Array: ...
    @property
    def signal_variance(self) -> float: ...
    @property
    def noise_variance(self) -> float: ...
    @property
    def mean(self) -> str: ...
    @property
    def is_fitted(self) -> bool: ...
    @property
    def input_dim(self) -> int: ...
    @property
    def output_dim(self) -> int: ...
    @property
    def n_train(self) -> int: ...
    @property
    def mean_constants(self) -> _Array: ...
    @property
    def jitter(self) -> float: ...
    @property
    def fit_report(self) -> Optional[dict[str, Any]]: ...

@final
class BodyEstimator:
    """One call changes it at a time: step/run/reset/time_run/modality= raise BusyError
    while another thread's call runs; the readers wait."""
    def __new__(
        cls,
        preset: str = ...,
        *,
        model: GaussianProcess,
        initial_belief: Optional[ArrayLike] = None,
        **overrides: Any,
    ) -> BodyEstimator: ...
    def step(
        self,
        joints: ArrayLike,
        *,
        own_hand: Optional[ArrayLike] = None,
        touch: float = 0.0,
        seen_touch: Optional[ArrayLike] = None,
        synchrony_s: Optional[float] = None,
    ) -> dict[str, Any]: ...
    def run(self, sensations: Mapping[str, ArrayLike]) -> dict[str, _Array]: ...
    def reset(self, belief: ArrayLike) -> None: ...
    def time_run(
        self, sensations: Mapping[str, ArrayLike], belief: ArrayLike, *, repeats: int = 100
    ) -> float: ...
    @property
    def state(self) -> dict[str, Any]: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def preset(self) -> str: ...
    @property
    def modality(self) -> str: ...
    @modality.setter
    def modality(self, modality: _Modality) -> None: ...
    @property
    def steps(self) -> int: ...
    @property
    def model(self) -> GaussianProcess: ...

def presets() -> list[str]: ...
def summarise(trials: list[dict[str, Any]]) -> dict[str, Any]: ...
def plan_chunks(seed: Sequence[int], synchrony: Sequence[str], chunk_trials: int) -> list[_Array]: ...
def parameters() -> list[dict[str, Any]]: ...
def table1_csv() -> str: ...
def preset_config(name: str) -> dict[str, Any]: ...
@final
class World:
    """One call changes it at a time: tick/run raise BusyError while another thread's
    call runs; the readers wait."""
    def __new__(cls, config: _Config = None, *, seed: Optional[int] = None) -> World: ...
    def tick(self) -> dict[str, Any]: ...
    def run(self, n: int) -> dict[str, Any]: ...
    def home_x(self) -> _Array: ...
    def drift_cm(self, x_hat: ArrayLike, x_true: ArrayLike) -> float: ...
    def learn_gv(self, config: _Config = None) -> GaussianProcess: ...
    @property
    def time_s(self) -> float: ...
    @property
    def sensor_period_s(self) -> float: ...
    @property
    def config(self) -> dict[str, Any]: ...

@final
class Lab:
    """Immutable: any number of threads may call it at once."""
    def __new__(cls, config: _Config = None, *, preset: str = ...) -> Lab: ...
    def run_trial(
        self,
        distance_cm: float = 15.0,
        *,
        side: str = "medial",
        modality: _Modality = "both",
        synchrony: str = "synchronous",
        variant: Optional[str] = None,
        seed: int = 1,
        record: bool = True,
        mcap: Optional[Union[str, os.PathLike[str]]] = None,
        live: bool = False,
        port: int = 8765,
        speed: float = 1.0,
        image_rate_hz: Optional[float] = None,
    ) -> tuple[dict[str, Any], Optional[dict[str, _Array]]]: ...
    def sweep(self, grid: _Config = None) -> dict[str, Any]: ...
    def conditions(self, grid: _Config = None) -> dict[str, Any]: ...
    def run_conditions(self, conditions: Mapping[str, Any]) -> dict[str, Any]: ...
    def replicate(
        self, *, seeds: Optional[int] = None, out: Optional[str] = None, figures: bool = False
    ) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def stream_cache(self) -> dict[str, int]: ...
    def clear_streams(self) -> None: ...
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]: ...
    def time_trial(
        self,
        distance_cm: float = 15.0,
        *,
        side: str = "medial",
        modality: _Modality = "both",
        synchrony: str = "synchronous",
        variant: Optional[str] = None,
        seed: int = 1,
        repeats: int = 3,
    ) -> float: ...
    @property
    def config(self) -> dict[str, Any]: ...
    @property
    def gp(self) -> GaussianProcess: ...

def experiment_config(config: _Config = None, *, preset: str = ...) -> dict[str, Any]: ...
def load_study(
    path: Union[str, os.PathLike[str]], *, preset: str = ...
) -> dict[str, Any]: ...
def _lab_from_state(state: dict[str, Any]) -> Lab: ...
@final
class CausalInference:
    """Immutable: any number of threads may call it at once."""
    def __new__(cls, config: _Config = None) -> CausalInference: ...
    def posterior_common(
        self, felt_cm: ArrayLike, seen_cm: ArrayLike, touch: Optional[Any] = None
    ) -> _FloatOrArray: ...
    def log_likelihoods(
        self, felt_cm: ArrayLike, seen_cm: ArrayLike, touch: Optional[Any] = None
    ) -> dict[str, _FloatOrArray]: ...
    def estimates(
        self, felt_cm: ArrayLike, seen_cm: ArrayLike, touch: Optional[Any] = None
    ) -> dict[str, _FloatOrArray]: ...
    def readout(
        self,
        readout: _Readout,
        felt_cm: ArrayLike,
        seen_cm: ArrayLike,
        touch: Optional[Any] = None,
        *,
        u: Optional[ArrayLike] = None,
    ) -> dict[str, _FloatOrArray]: ...
    def simulate_trial(
        self,
        readout: _Readout,
        real_hand_cm: float,
        rubber_hand_cm: float,
        strokes: int,
        *,
        touch: Optional[Any] = None,
        seed: int = 0,
    ) -> dict[str, NDArray[Any]]: ...
    @property
    def config(self) -> dict[str, Any]: ...

def readouts() -> tuple[str, ...]: ...
def compare(
    lab: Lab, compare: Optional[Mapping[str, Any]] = None
) -> tuple[dict[str, Any], dict[str, Any]]: ...
def bimodality(values: ArrayLike) -> float: ...
def intermediate(values: ArrayLike) -> float: ...
def profile(
    lab: Lab, options: Optional[dict[str, Any]] = None, *, human: Optional[str] = None
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]: ...
def bootstrap(
    lab: Lab,
    options: Optional[dict[str, Any]] = None,
    *,
    human: Optional[str] = None,
    participants: Optional[str] = None,
) -> tuple[list[dict[str, Any]], dict[str, Any], dict[str, Any]]: ...
def region(
    lab: Lab, options: Optional[dict[str, Any]] = None, *, human: Optional[str] = None
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]: ...
def model_comparison(
    lab: Lab,
    options: Optional[dict[str, Any]] = None,
    *,
    human: Optional[str] = None,
    participants: Optional[str] = None,
    recovery: Optional[dict[str, Any]] = None,
    recovery_participants: Optional[int] = None,
    checks: Optional[int] = None,
) -> dict[str, Any]: ...
def summary_log_likelihood(m: float, s: float, mean: float, sd: float, n: int) -> float: ...
def design(
    lab: Lab, options: Optional[dict[str, Any]] = None, *, human: Optional[str] = None
) -> dict[str, Any]: ...
def timecourse(
    lab: Lab, options: Optional[dict[str, Any]] = None
) -> tuple[dict[str, Any], dict[str, Any]]: ...
def run_closed_loop(
    lab: Lab,
    distance_cm: float = 15.0,
    *,
    side: str = "medial",
    modality: _Modality = "both",
    synchrony: str = "synchronous",
    variant: Optional[str] = None,
    seed: int = 1,
    action: _Config = None,
    record: bool = False,
    mcap: Optional[Union[str, os.PathLike[str]]] = None,
) -> tuple[dict[str, Any], Optional[dict[str, _Array]]]: ...
def run_reaching(
    lab: Lab,
    *,
    action: _Config = None,
    seed: int = 0,
    goal_px: Optional[ArrayLike] = None,
    goal_joint_rad: Optional[ArrayLike] = None,
    goal_offset_m: Optional[ArrayLike] = None,
    duration_s: float = 5.0,
    tolerance_cm: float = 1.0,
    initial_error_rad: Optional[float] = None,
    record: bool = False,
    belief_from_encoders: bool = False,
) -> tuple[dict[str, Any], Optional[dict[str, _Array]]]: ...
