"""Fusion against hypothesis selection on the same stimuli (what ``rhi compare`` runs).

The free-energy estimator (prediction-error fusion, both visuo-tactile readings) and the
Bayesian causal-inference observer (:mod:`rhi.bci`; model selection, model averaging,
probability matching) run on the very same simulated trials: for each seed and
synchrony the world is simulated once, and every distance replays it. Rust runs
everything (``rhi_experiment::compare``, whose documentation defines each read-out
and measure); this module only builds the DataFrames.

The configuration's ``compare`` table (see :func:`rhi.experiment_config`) sets the grid
and the observer; keyword arguments override it::

    trials = rhi.compare(distances_cm=[20, 25, 30], seeds=40, stimulation_s=[7, 60])
    trials.attrs["summary"]   # one row per account × distance × synchrony × time
"""

from __future__ import annotations

import os
from typing import Any, Optional, Tuple, Union

import numpy as np
import pandas as pd

from . import _rhi
from ._rhi import DEFAULT_PRESET, Lab
from .experiment import Config, lab_for

__all__ = ["bimodality_coefficient", "compare", "compare_region", "intermediate_fraction"]


def _table(columns: dict) -> pd.DataFrame:
    return pd.DataFrame({k: np.asarray(v) for k, v in columns.items()})


def compare(
    config: Config = None,
    *,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    **compare: Any,
) -> pd.DataFrame:
    """The per-trial drifts of every account (one row per account × distance ×
    synchrony × seed × stimulation time).

    Columns: ``account`` (``fe_likelihood``, ``fe_gated_fusion``, ``bci_selection``,
    ``bci_averaging``, ``bci_matching``), ``distance_cm``, ``synchrony``, ``seed``,
    ``stimulation_s`` (s after the start of the stimulation), ``strokes`` (strokes both
    seen and felt by then), ``drift_cm`` (toward the rubber hand), ``relative_drift``,
    ``posterior_common`` (P(C = 1 | strokes) of the observer; NaN for free energy).

    ``compare`` keywords override the configuration's ``compare`` table:
    ``distances_cm``, ``synchrony``, ``side``, ``seeds``, ``first_seed``,
    ``stimulation_s``, ``fe_window_s``, ``variants``, ``readouts``, ``bci`` (a dict of
    :class:`rhi.bci.CausalInference`'s configuration).

    ``.attrs["summary"]`` holds the summary per account × distance × synchrony × time:
    ``n``, ``drift_mean_cm``, ``drift_sd_cm``, ``bimodality`` (the bimodality
    coefficient: above 5/9 suggests two modes), ``intermediate_fraction`` (the fraction
    of trials inside the middle half between the 5th and 95th percentile: about 0.59 for
    a normal distribution, near 0 for an all-or-none drift) and ``posterior_mean``.
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    trials, summary = _rhi.compare(lab, compare or None)
    df = _table(trials)
    df.attrs["summary"] = _table(summary)
    return df


def compare_region(
    config: Config = None,
    *,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    human: Union[None, str, "os.PathLike[str]"] = None,
    **options: Any,
) -> Tuple[pd.DataFrame, pd.DataFrame]:
    """The verdict over a region of parameters (what ``rhi compare --region`` runs;
    ``rhi_experiment::region`` defines every step).

    Free-energy points are drawn around the calibration's fit and kept within
    ``delta_chi2`` (default 4) of the best χ² against the human table (Table I, or the
    Table-I-shaped CSV ``human``); causal-inference points are drawn over
    ``sigma_felt_cm``, ``sigma_seen_cm`` and ``p_common`` ranges. At each point and
    distance the trial drifts are classed graded, all-or-none, neither or no spread.
    Keyword ``options``: ``samples``, ``max_draws``, ``span``, ``delta_chi2``, ``seeds``,
    ``blocks`` (blocks of ``seeds`` trials each, default 4: the shares' seed-to-seed
    SE), ``first_seed``, ``distances_cm``, ``seed``, ``bci_samples``, ``sigma_felt_cm``,
    ``sigma_seen_cm``, ``p_common``, ``bci``, ``bci_readouts``, ``calibration``.

    Returns ``(points, summary)``: one row per account × point × distance (``shape``,
    ``bimodality``, ``intermediate_fraction``, ``chi2``, ``params``, ``block``, …), and
    per account and distance the fraction of points in each class, the mean over the
    blocks, with ``graded_se`` and ``all_or_none_se`` (SD over blocks / √blocks).
    ``summary.attrs["fit"]`` holds the calibration.
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    points, summary, fit = _rhi.region(lab, options, human=None if human is None else os.fspath(human))
    points_df = _table(points)
    summary_df = _table(summary)
    summary_df.attrs["fit"] = fit
    points_df.attrs["fit"] = fit
    return points_df, summary_df


def bimodality_coefficient(values: Any) -> float:
    """The bimodality coefficient (G₁² + 1) / (G₂ + 3(n−1)²/((n−2)(n−3))) of a 1-D array,
    G₁ and G₂ the bias-corrected sample skewness and excess kurtosis; NaN for fewer than
    4 values, a non-finite value or no spread."""
    return float(_rhi.bimodality(values))


def intermediate_fraction(values: Any) -> float:
    """The fraction of values strictly inside the middle half of the range between their
    5th and 95th percentiles; NaN for no values, a non-finite value or no spread."""
    return float(_rhi.intermediate(values))
