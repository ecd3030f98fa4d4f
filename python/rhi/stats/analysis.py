"""The analysis of a human experiment end to end (SPEC.md §6), for any design.

Per participant and cell of the design (a combination of the factors, e.g. 25 cm ×
synchronous): proprioceptive drift, visual drift, illusion index; then exclusion beyond
k SD of the cell mean (per measure), one-sample tests against zero per cell with the
correction over all cells (the paper: t-tests, Bonferroni over its six distances), the
contrast of synchronous against asynchronous stroking where the design has both, the
repeated-measures (or mixed) ANOVA over the factors, and the correlations between the
three measures: the paper's pooled partial correlations beside the repeated-measures
correlations.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Dict, Optional, Sequence, Tuple

import pandas as pd

from .drift import proprioceptive_drift, visual_drift
from .exclusion import MEASURES, Exclusion, exclude_outliers
from .factors import check_factors
from .hypothesis import (
    IncompleteDataWarning,
    contrast_tests,
    design,
    one_sample_tests,
    rm_anova,
    rm_correlations,
)
from .illusion import DEFAULT_CONTROL, DEFAULT_ILLUSION, illusion_index
from .inference import partial_correlations, ttest_by_condition
from .load import HumanExperiment

__all__ = ["HumanAnalysis", "analyse_experiment", "participant_measures"]


def participant_measures(
    experiment: HumanExperiment,
    *,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
) -> pd.DataFrame:
    """One row per participant and cell: ``participant``, the factors (default the
    experiment's), ``proprioceptive_drift_mm``, ``visual_drift_mm`` and
    ``illusion_index`` (statement groups default to the experiment's, else the paper's).

    A participant-cell pair missing from one table gets NaN for that table's measures.
    """
    factors = tuple(experiment.factors if factors is None else check_factors(factors, ()))
    illusion, control = _groups(experiment, illusion, control)
    pd_ = proprioceptive_drift(experiment.localisations, factors=factors)
    vd = visual_drift(experiment.localisations, factors=factors)
    ii = illusion_index(experiment.questionnaire, illusion=illusion, control=control, factors=factors)
    key = ["participant", *factors]
    out = pd_.merge(vd, on=key, how="outer").merge(
        ii[key + ["illusion_index"]], on=key, how="outer"
    )
    return out.sort_values(key).reset_index(drop=True)[key + list(MEASURES)]


def _groups(
    experiment: HumanExperiment,
    illusion: Optional[Sequence[str]],
    control: Optional[Sequence[str]],
) -> Tuple[Sequence[str], Sequence[str]]:
    ill = illusion if illusion is not None else (experiment.illusion or DEFAULT_ILLUSION)
    ctl = control if control is not None else (experiment.control or DEFAULT_CONTROL)
    return ill, ctl


@dataclass(frozen=True, eq=False)
class HumanAnalysis:
    """Everything :func:`analyse_experiment` computes."""

    #: Per participant and cell, before exclusion (see :func:`participant_measures`).
    measures: pd.DataFrame
    #: The exclusion: ``.data`` has excluded values set to NaN, ``.excluded`` lists them.
    exclusion: Exclusion
    #: Per measure name (the columns of :data:`MEASURES`): the t-tests against zero per
    #: cell with the paper's Table I columns (see :func:`ttest_by_condition`).
    ttests: Dict[str, pd.DataFrame] = field(default_factory=dict)
    #: Partial correlations between the three measures, pooled over cells (the paper's).
    partial_correlations: Optional[pd.DataFrame] = None
    #: True when the analysed data are synthetic.
    synthetic: bool = False
    #: The design's factors.
    factors: Tuple[str, ...] = ("distance_cm",)
    #: One-sample tests of every measure in every cell (:func:`one_sample_tests`).
    tests: Optional[pd.DataFrame] = None
    #: Synchronous − asynchronous per cell of the other factors (:func:`contrast_tests`);
    #: None without a synchrony factor of two levels.
    contrasts: Optional[pd.DataFrame] = None
    #: The (repeated-measures or mixed) ANOVA of every measure (:func:`rm_anova`); None
    #: when the design has a single cell.
    anova: Optional[pd.DataFrame] = None
    #: Repeated-measures correlations between the measures (:func:`rm_correlations`);
    #: None when no participant has two cells.
    rm_correlations: Optional[pd.DataFrame] = None
    #: The multiple-comparison correction used.
    correction: str = "bonferroni"


def analyse_experiment(
    experiment: HumanExperiment,
    *,
    factors: Optional[Sequence[str]] = None,
    k: float = 2.0,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    correction: str = "bonferroni",
    n_comparisons: Optional[int] = None,
    correlations_by: Optional[str] = None,
) -> HumanAnalysis:
    """The analysis of a human experiment (see the module documentation).

    ``factors``: the design (default the experiment's). ``k``: the exclusion criterion
    in SD (default 2, as in the paper), per cell. ``correction``: ``bonferroni`` (the
    paper), ``holm`` or ``fdr_bh``, over all cells of a measure, or over
    ``n_comparisons`` tests. Partial correlations use the data after exclusion, pooled
    over cells unless ``correlations_by`` names a factor.
    """
    factors = tuple(experiment.factors if factors is None else check_factors(factors, ()))
    illusion, control = _groups(experiment, illusion, control)
    measures = participant_measures(experiment, factors=factors, illusion=illusion, control=control)
    exclusion = exclude_outliers(measures, list(MEASURES), factors=factors, k=k)
    data = exclusion.data
    condition = factors[0] if len(factors) == 1 else list(factors)
    ttests = {
        m: ttest_by_condition(data, m, condition=condition, n_comparisons=n_comparisons)
        for m in MEASURES
    }
    tests = one_sample_tests(
        data, list(MEASURES), factors=factors, correction=correction, n_comparisons=n_comparisons
    )
    contrasts = None
    roles = design(data, factors)
    anova = None
    # Exclusion leaves holes: the paired tests and the ANOVA leave those participants out,
    # each with a warning; collected here into one that names them all.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IncompleteDataWarning)
        if "synchrony" in factors and data["synchrony"].nunique() == 2:
            contrasts = contrast_tests(
                data, list(MEASURES), factor="synchrony", factors=factors, correction=correction
            )
        if any(data[f].nunique() > 1 for f in factors):
            anova = rm_anova(
                data,
                list(MEASURES),
                within=[f for f in factors if roles[f] == "within" and data[f].nunique() > 1],
                between=[f for f in factors if roles[f] == "between" and data[f].nunique() > 1],
            )
    for w in caught:
        if not issubclass(w.category, IncompleteDataWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if any(issubclass(w.category, IncompleteDataWarning) for w in caught):
        # One warning, per measure the participants missing a cell (the rm-ANOVA leaves
        # them out; a paired contrast only in the cells they miss).
        gone = []
        for m in MEASURES:
            who = sorted(set(data.loc[data[m].isna(), "participant"]), key=str)
            if who:
                gone.append(f"{m}: {', '.join(map(str, who))}")
        warnings.warn(
            f"analyse_experiment: {len(exclusion.excluded)} value(s) excluded beyond {k:g} SD "
            "of their cell (HumanAnalysis.exclusion.excluded); the within-participant tests "
            "(rm-ANOVA; paired contrasts in the cells concerned) leave out " + "; ".join(gone),
            IncompleteDataWarning,
            stacklevel=2,
        )
    # The paper's order: illusion index first, then proprioceptive and visual drift.
    order = (MEASURES[2], MEASURES[0], MEASURES[1])
    pcs = partial_correlations(data, order, by=correlations_by)
    rmc = None
    if (data.groupby("participant").size() > 2).any():
        rmc = rm_correlations(data, order)
    return HumanAnalysis(
        measures=measures,
        exclusion=exclusion,
        ttests=ttests,
        partial_correlations=pcs,
        synthetic=experiment.synthetic,
        factors=factors,
        tests=tests,
        contrasts=contrasts,
        anova=anova,
        rm_correlations=rmc,
        correction=correction,
    )
