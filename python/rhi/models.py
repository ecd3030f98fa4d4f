"""The fitted rivals on one likelihood of the human data (what ``rhi models`` runs).

Free energy (a population of participants over ln b1 × ln a1, both visuo-tactile
readings), Bayesian causal inference (p_common and the position noises fitted, one fit
per decision rule) and three null curves (constant, linear, A·d·exp(−βd²)) are fitted by
maximum likelihood to Table I's means and SDs, or to per-participant drifts, each with
the same pointing noise; the table gives the maximum log-likelihood, k, AIC, BIC and the
leave-one-distance-out predictive log-likelihood. Rust computes everything
(``rhi_experiment::models``, whose documentation defines each step); this module builds
the DataFrames::

    table = rhi.model_comparison()
    table[["model", "family", "k", "log_lik", "aic", "bic", "cv_log_lik"]]
    table.attrs["verdict"]          # fusion vs selection, with its SE
"""

from __future__ import annotations

import os
from typing import Any, Optional, Sequence, Union

import pandas as pd

from . import _rhi
from ._rhi import DEFAULT_PRESET, Lab
from .compare import _table
from .experiment import Config, lab_for

__all__ = ["model_comparison", "summary_log_likelihood"]


def model_comparison(
    config: Config = None,
    *,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    rivals: Optional[Sequence[str]] = None,
    human: Union[None, str, "os.PathLike[str]"] = None,
    participants: Union[None, str, "os.PathLike[str]"] = None,
    cross_validate: bool = True,
    recovery: Optional[int] = None,
    recovery_participants: Optional[int] = None,
    recovery_seed: int = 0,
    checks: int = 0,
    options: Optional[dict] = None,
) -> pd.DataFrame:
    """The model-comparison table (see the module documentation).

    Parameters
    ----------
    config, preset, lab
        The robot's configuration: ``preset`` defaults to ``rhi.DEFAULT_PRESET``, ``"calibrated-cycle-mean"``
        (its read-out, the mean over the last stroke cycle, does not depend on where in
        the cycle a trial ends), as ``rhi models``.
    rivals
        Names of the rivals (default all eight: ``null_constant``, ``null_linear``,
        ``null_bump``, ``fe_likelihood``, ``fe_gated_fusion``, ``bci_selection``,
        ``bci_averaging``, ``bci_matching``).
    human, participants
        A Table-I-shaped CSV (default: the paper's Table I) or a per-participant CSV
        (long: ``participant, distance_cm, synchrony, drift_cm``; the synchronous rows are
        fitted).
    cross_validate
        Leave-one-distance-out cross-validation (the ``cv_log_lik`` column).
    recovery, recovery_participants, recovery_seed
        A model-recovery study of ``recovery`` data sets per rival, of the data's own
        design or of ``recovery_participants`` participants each at every distance.
    checks
        Simulated cohorts per rival of the predictive checks (0: none).
    options
        Further keys of ``ModelOptions`` (``surface``, ``quadrature_nodes``, ``repeats``,
        ``bci_trials``, ``bci_seed``, ``bci``, ``fit``).

    Returns
    -------
    pandas.DataFrame
        One row per rival: ``model``, ``family``, ``k``, ``n``, ``log_lik``, ``aic``,
        ``bic``, ``cv_log_lik``, ``delta_aic``, ``delta_bic``, ``aic_weight``,
        ``params``, ``leaves_grid``. ``attrs``: ``"verdict"`` (a dict, or None),
        ``"cv"`` (every held-out distance), ``"fits"``, ``"checks"`` (a DataFrame: per
        rival, distance and quantity the data's value and the predictive median and 95 %
        interval) and ``"recovery"`` (None, or a dict with ``"confusion"`` and
        ``"parameters"`` DataFrames and the fusion-vs-selection ``"family_rate"``).
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    opts: dict[str, Any] = dict(options or {})
    if rivals is not None:
        opts["rivals"] = list(rivals)
    opts["cross_validate"] = bool(cross_validate)
    rec: Optional[dict[str, Any]] = None
    if recovery is not None:
        rec = {"datasets": int(recovery), "seed": int(recovery_seed)}
    out = _rhi.model_comparison(
        lab,
        opts,
        human=None if human is None else os.fspath(human),
        participants=None if participants is None else os.fspath(participants),
        recovery=rec,
        recovery_participants=None if recovery_participants is None else int(recovery_participants),
        checks=int(checks),
    )
    table = _table(out["rows"])
    table.attrs["verdict"] = out["verdict"]
    table.attrs["cv"] = _table(out["cv"])
    table.attrs["fits"] = out["fits"]
    table.attrs["checks"] = _table(out["checks"])
    recovered = out["recovery"]
    if recovered is not None:
        recovered = dict(recovered)
        recovered["confusion"] = _table(recovered["confusion"])
        recovered["parameters"] = _table(recovered["parameters"])
    table.attrs["recovery"] = recovered
    return table


def summary_log_likelihood(m: float, s: float, mean: float, sd: float, n: int) -> float:
    """The log-likelihood of a condition's sample ``mean`` and ``sd`` of ``n`` values
    under a normal population N(m, s²): ln N(mean; m, s²/n) + ln χ²ₙ₋₁((n−1)·sd²/s²) +
    ln(2(n−1)·sd/s²) (the density of the SD; only the mean's term for n = 1)."""
    return float(_rhi.summary_log_likelihood(float(m), float(s), float(mean), float(sd), int(n)))
