"""Simulated power of the next human study (what ``rhi design`` runs).

The rivals of the model comparison are fitted to Table I (their parameter uncertainty a
parametric bootstrap); candidate human studies (sets of distances, stimulation lengths,
visuo-tactile delays, synchrony within or between participants, localisations per
phase, numbers of participants) are simulated from the best fusion and the best
selection rival, both refitted to each, and compared by Vuong's likelihood-ratio test at
α = 0.05. Rust computes everything (``rhi_experiment::design``, whose documentation
defines each step); this module builds the DataFrames::

    table = rhi.design(options={"studies": 50})
    table[["rank", "power", "power_se", "participants", "participant_hours"]]
    table.attrs["recommended"]      # the cheapest design reaching 80 %, or None
    table.attrs["check"]            # its self-check
"""

from __future__ import annotations

import os
from typing import Any, Optional, Union

import pandas as pd

from . import _rhi
from ._rhi import DEFAULT_PRESET, Lab
from .compare import _table
from .experiment import Config, lab_for

__all__ = ["design"]


def design(
    config: Config = None,
    *,
    preset: str = DEFAULT_PRESET,
    lab: Optional[Lab] = None,
    human: Union[None, str, "os.PathLike[str]"] = None,
    options: Optional[dict] = None,
) -> pd.DataFrame:
    """The ranked table of candidate designs (see the module documentation).

    Parameters
    ----------
    config, preset, lab
        The robot's configuration (``preset`` defaults to ``rhi.DEFAULT_PRESET``, as
        ``rhi design``).
    human
        A Table-I-shaped CSV the rivals are fitted to (default: the paper's Table I).
    options
        Keys of ``DesignOptions`` (``distance_sets_cm``, ``stimulation_s``,
        ``delays_s``, ``synchrony``, ``repeats``, ``participants``, ``studies``,
        ``check_studies``, ``seed``, ``alpha``, ``target_power``, ``bootstrap``,
        ``rivals``, ``surface``, ``bci_trials``, ``fit``, ``cost``); the rest default as
        ``rhi design --print-design`` shows.

    Returns
    -------
    pandas.DataFrame
        One row per design, ranked by power per participant-hour: ``rank``, ``design``,
        ``distances_cm``, ``stimulation_s``, ``delays_s``, ``synchrony``, ``repeats``,
        ``participants``, ``participant_conditions``, ``participant_hours``, ``power``,
        ``power_se``, ``power_fusion``, ``power_selection``, ``wrong``,
        ``aic_recovery``, ``mean_llr_fusion``, ``mean_llr_selection``,
        ``power_per_hour``, ``studies``. ``attrs``: ``"recommended"`` and ``"chosen"``
        (design indices or None), ``"check"`` (a dict or None), ``"predictions"`` (a
        DataFrame: every rival's predicted drift over the chosen design),
        ``"fusion_model"``, ``"selection_model"``.
    """
    lab = lab if lab is not None else lab_for(config, preset=preset)
    out = _rhi.design(
        lab,
        dict(options or {}),
        human=None if human is None else os.fspath(human),
    )
    table = _table(out["rows"])
    for key in ("recommended", "chosen", "check", "fusion_model", "selection_model"):
        table.attrs[key] = out[key]
    table.attrs["predictions"] = _table(out["predictions"])
    return table
