"""The analysis of a human experiment end to end, for any design.

Per participant and cell of the design (a combination of the factors, e.g. 25 cm ×
synchronous): proprioceptive drift, visual drift, illusion index; then exclusion beyond
k SD of the cell mean (per measure), one-sample tests against zero per cell with the
correction over all cells (the paper: t-tests, Bonferroni over its six distances), the
contrast of synchronous against asynchronous stroking where the design has both, the
repeated-measures (or mixed) ANOVA over the factors, the correlations between the
measures (the paper's pooled partial correlations beside the repeated-measures
correlations) and rank tests of every questionnaire statement.

Every test the data allow is run; the others are listed in
``HumanAnalysis.skipped`` with the reason (a study that localised only the real
hand has no visual drift; a design without a synchrony factor has no synchrony
contrast; …).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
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
from .items import item_tests
from .load import HumanDataError, HumanExperiment
from .missing import MISSING_COLUMNS, check_policy, empty_missing, warn_missing

__all__ = ["SKIPPED_COLUMNS", "HumanAnalysis", "analyse_experiment", "participant_measures"]

#: Columns of ``HumanAnalysis.skipped``: the ``analysis`` (``tests``,
#: ``contrasts``, ``anova``, ``rm_correlations``, ``partial_correlations``,
#: ``item_tests``), the ``measure`` it concerns (empty for all) and the ``reason``.
SKIPPED_COLUMNS: Tuple[str, ...] = ("analysis", "measure", "reason")

#: Why a measure can be absent from a whole study.
_ABSENT = {
    "proprioceptive_drift_mm": "no localisations of the real hand (pre and post)",
    "visual_drift_mm": "no localisations of the rubber hand (pre and post)",
    "illusion_index": "no questionnaire with both statement groups",
}


def participant_measures(
    experiment: HumanExperiment,
    *,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    missing: Optional[str] = None,
) -> pd.DataFrame:
    """The three measures per participant and cell.

    Parameters
    ----------
    experiment : HumanExperiment
        The loaded experiment.
    factors : sequence of str, optional
        The design (default the experiment's).
    illusion, control : sequence of str, optional
        The statement groups (default the experiment's, else the paper's S1–S3 and
        S4–S10).
    missing : {"error", "drop-response", "drop-participant"}, optional
        What to do with a questionnaire lacking a statement (default the experiment's
        policy).

    Returns
    -------
    pandas.DataFrame
        One row per participant and cell: ``participant``, the factors,
        ``proprioceptive_drift_mm``, ``visual_drift_mm`` and ``illusion_index``; NaN
        where a table has no value for that participant and cell (a measure of a hand
        not localised, or of a study without a questionnaire, is NaN throughout).
        ``attrs["missing"]`` lists the questionnaire answers lacking (one dict each).
    """
    factors = tuple(experiment.factors if factors is None else check_factors(factors, ()))
    policy = check_policy(experiment.missing_policy if missing is None else missing)
    ill, ctl = _groups(experiment, illusion, control)
    key = ["participant", *factors]
    parts = []
    loc = experiment.localisations
    if len(loc):
        pd_ = proprioceptive_drift(loc, factors=factors, missing=policy)
        vd = visual_drift(loc, factors=factors, missing=policy)
        parts += [pd_, vd]
    lacking = empty_missing(factors)
    q = experiment.questionnaire
    if len(q):
        ii = illusion_index(q, illusion=ill, control=ctl, factors=factors, missing=policy)
        parts.append(ii[key + ["illusion_index"]])
        lacking = _lacking_answers(pd.DataFrame(ii.attrs.get("missing", [])), factors, q)
    parts = [p for p in parts if len(p)]
    if not parts:
        out = pd.DataFrame({c: pd.Series(dtype=object) for c in key})
    else:
        out = parts[0]
        for p in parts[1:]:
            out = out.merge(p, on=key, how="outer")
    for m in MEASURES:
        if m not in out.columns:
            out[m] = np.nan
        out[m] = out[m].astype(float)
    out = out.sort_values(key).reset_index(drop=True)[key + list(MEASURES)]
    out.attrs["missing"] = lacking.to_dict("records")
    return out


def _lacking_answers(lacking: Optional[pd.DataFrame], factors: Sequence[str], q: pd.DataFrame) -> pd.DataFrame:
    if lacking is None or lacking.empty:
        return empty_missing(factors)
    out = lacking.assign(
        table="questionnaire",
        source=q.attrs.get("source", "<questionnaire>"),
        item=lacking["statement"],
        column="statement",
        row=None,
    )
    cols = list(MISSING_COLUMNS)
    cols[3:3] = list(factors)
    return out[cols]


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
    """Everything ``analyse_experiment`` computes.

    Attributes
    ----------
    measures : pandas.DataFrame
        Per participant and cell, before exclusion (see ``participant_measures``).
    exclusion : Exclusion
        ``.data`` has excluded values set to NaN, ``.excluded`` lists them.
    ttests : dict
        Per measure present: the t-tests against zero per cell in the paper's Table I
        columns (see ``rhi.stats.ttest_by_condition``).
    partial_correlations : pandas.DataFrame or None
        Partial correlations between the measures present, pooled over cells (the
        paper's); None when fewer than two measures are present.
    synthetic : bool
        True when the analysed data are synthetic.
    factors : tuple of str
        The design's factors.
    tests : pandas.DataFrame or None
        One-sample tests of every measure present in every cell
        (``rhi.stats.one_sample_tests``).
    contrasts : pandas.DataFrame or None
        Synchronous − asynchronous per cell of the other factors
        (``rhi.stats.contrast_tests``); None without a synchrony factor of two
        levels.
    anova : pandas.DataFrame or None
        The repeated-measures or mixed ANOVA of every measure present
        (``rhi.stats.rm_anova``); None when the design has a single cell.
    rm_correlations : pandas.DataFrame or None
        Repeated-measures correlations between the measures
        (``rhi.stats.rm_correlations``); None when no participant has three cells.
    correction : str
        The multiple-comparison correction used.
    item_tests : pandas.DataFrame or None
        Rank tests of every questionnaire statement (``rhi.stats.item_tests``);
        None without a questionnaire.
    skipped : pandas.DataFrame
        What was not run and why (columns ``SKIPPED_COLUMNS``).
    missing : pandas.DataFrame
        Every missing value, from loading and from the analysis, and what was done.
    missing_policy : str
        The policy used.
    roles : dict
        Each factor's role: ``within`` or ``between`` participants.
    """

    measures: pd.DataFrame
    exclusion: Exclusion
    ttests: Dict[str, pd.DataFrame] = field(default_factory=dict)
    partial_correlations: Optional[pd.DataFrame] = None
    synthetic: bool = False
    factors: Tuple[str, ...] = ("distance_cm",)
    tests: Optional[pd.DataFrame] = None
    contrasts: Optional[pd.DataFrame] = None
    anova: Optional[pd.DataFrame] = None
    rm_correlations: Optional[pd.DataFrame] = None
    correction: str = "bonferroni"
    item_tests: Optional[pd.DataFrame] = None
    skipped: pd.DataFrame = field(default_factory=lambda: pd.DataFrame(columns=list(SKIPPED_COLUMNS)))
    missing: pd.DataFrame = field(default_factory=empty_missing)
    missing_policy: str = "error"
    roles: Dict[str, str] = field(default_factory=dict)

    @property
    def measures_present(self) -> Tuple[str, ...]:
        """The measures with at least one value (the others were skipped)."""
        return tuple(m for m in MEASURES if self.measures[m].notna().any())

    def summary(self) -> str:
        """What ran, what was skipped and why, and what was missing: a few lines of
        text."""
        roles = ", ".join(f"{f} ({r})" for f, r in self.roles.items()) or "one cell"
        lines = [
            f"{self.measures['participant'].nunique()} participants; factors: {roles}; "
            f"measures: {', '.join(self.measures_present) or 'none'}",
        ]
        ran = [name for name in ("tests", "contrasts", "anova", "rm_correlations",
                                 "partial_correlations", "item_tests")
               if getattr(self, name) is not None]
        lines.append(f"ran: {', '.join(ran) or 'nothing'} (correction: {self.correction})")
        for r in self.skipped.itertuples():
            what = f"{r.analysis}" + (f" of {r.measure}" if r.measure else "")
            lines.append(f"skipped {what}: {r.reason}")
        lines.append(
            f"excluded: {len(self.exclusion.excluded)} value(s) beyond {self.exclusion.k:g} SD of their cell"
        )
        if len(self.missing):
            from .missing import describe_missing

            lines.append(describe_missing(self.missing, self.missing_policy))
        return "\n".join(lines)


def _expected_cells(measures: pd.DataFrame, factors: Sequence[str], roles: Dict[str, str]) -> pd.DataFrame:
    """Every (participant, cell) the design expects: the participant's own levels of the
    between factors × every combination of the within factors seen in the data."""
    key = ["participant", *factors]
    within = [f for f in factors if roles.get(f) == "within"]
    between = [f for f in factors if roles.get(f) != "within"]
    people = measures[["participant", *between]].drop_duplicates()
    if within:
        combos = measures[within].drop_duplicates()
        grid = people.merge(combos, how="cross")
    else:
        grid = people
    return grid[key]


def _lacking_cells(
    measures: pd.DataFrame, present: Sequence[str], factors: Sequence[str], roles: Dict[str, str]
) -> pd.DataFrame:
    """(participant, cell, measure) the design expects but the data lack, where other
    participants have that measure in that cell."""
    key = ["participant", *factors]
    grid = _expected_cells(measures, factors, roles).merge(measures, on=key, how="left")
    rows = []
    for m in present:
        seen = measures.dropna(subset=[m])[list(factors)].drop_duplicates() if factors else None
        gap = grid[grid[m].isna()]
        if factors and seen is not None:
            gap = gap.merge(seen, on=list(factors), how="inner")
        for r in gap[key].itertuples(index=False):
            rows.append({**dict(zip(key, r)), "measure": m})
    return pd.DataFrame(rows, columns=key + ["measure"])


def _skip(skipped: List[Dict[str, str]], analysis: str, measure: str, reason: str) -> None:
    skipped.append({"analysis": analysis, "measure": measure, "reason": reason})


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
    missing: Optional[str] = None,
    alpha: float = 0.05,
    item_correction: str = "holm",
) -> HumanAnalysis:
    """The analysis of a human experiment (see the module documentation).

    Parameters
    ----------
    experiment : HumanExperiment
        From ``rhi.stats.load_experiment`` or ``rhi.stats.synthetic_experiment``.
    factors : sequence of str, optional
        The design (default the experiment's).
    k : float
        The exclusion criterion in SD of the cell (default 2, as in the paper).
    illusion, control : sequence of str, optional
        The questionnaire's statement groups (default the experiment's).
    correction : {"bonferroni", "holm", "fdr_bh", "none"}
        The correction of the t-tests over all cells of a measure (the paper:
        Bonferroni), or over ``n_comparisons`` tests.
    n_comparisons : int, optional
        The size of the family.
    correlations_by : str, optional
        A factor: the partial correlations within each of its levels (default pooled
        over cells, as the paper).
    missing : {"error", "drop-response", "drop-participant"}, optional
        What to do with a participant lacking a value the design expects (a cell not
        localised, a statement not answered): an error naming it, the tests on the
        values present (listwise per test), or the participant left out of all
        (default the experiment's policy, ``HumanExperiment.missing_policy``).
    alpha : float
        The level of the power columns.
    item_correction : {"holm", "bonferroni", "fdr_bh", "none"}
        The correction of the questionnaire's rank tests.

    Returns
    -------
    HumanAnalysis
        Every table, with ``HumanAnalysis.skipped`` (what the data did not allow,
        and why) and ``HumanAnalysis.missing``; ``HumanAnalysis.summary`` says
        it in words.

    Raises
    ------
    HumanDataError
        Under ``missing="error"``, naming the first participant and cell lacking a
        value.
    """
    factors = tuple(experiment.factors if factors is None else check_factors(factors, ()))
    policy = check_policy(experiment.missing_policy if missing is None else missing)
    illusion, control = _groups(experiment, illusion, control)
    skipped: List[Dict[str, str]] = []
    measures = participant_measures(
        experiment, factors=factors, illusion=illusion, control=control, missing=policy
    )
    lacking = pd.DataFrame(measures.attrs.get("missing", []), columns=list(empty_missing(factors).columns))
    if len(lacking) and len(experiment.missing):
        # An answer left blank in the file was reported when it was loaded.
        key = ["participant", *factors, "item"]
        known = experiment.missing[key].astype(str).drop_duplicates()
        lacking = lacking[
            ~lacking[key].astype(str).apply(tuple, axis=1).isin(set(known[key].apply(tuple, axis=1)))
        ]
    found = [experiment.missing, lacking]
    present = [m for m in MEASURES if measures[m].notna().any()]
    for m in MEASURES:
        if m not in present:
            _skip(skipped, "all", m, _ABSENT[m])
    roles = design(measures, factors) if len(measures) else {f: "within" for f in factors}
    gaps = _lacking_cells(measures, present, factors, roles) if len(measures) else pd.DataFrame()
    if len(gaps) and policy == "drop-participant" and len(lacking):
        # Those participants are left out already; their empty cells are that, not more.
        gaps = gaps[~gaps["participant"].isin(set(lacking["participant"]))]
    if len(gaps):
        first = gaps.iloc[0]
        where = ", ".join(f"{f}={first[f]}" for f in factors)
        if policy == "error":
            raise HumanDataError(
                f"participant {first['participant']!r} has no {first['measure']} at {where}, "
                f"which the design expects; {len(gaps)} such value(s) in all, of participant(s) "
                f"{', '.join(map(str, pd.unique(gaps['participant'])))}. Choose what to do: "
                "missing='drop-response' (test the values present) or "
                "missing='drop-participant' (leave those participants out)",
                path="<analysis>",
                column=str(first["measure"]),
            )
        cells = gaps.assign(
            table="measures",
            source="<analysis>",
            item=gaps["measure"],
            column=gaps["measure"],
            row=None,
            action="tests use the values present"
            if policy == "drop-response"
            else "participant left out of the analysis",
        )
        cols = list(MISSING_COLUMNS)
        cols[3:3] = list(factors)
        found.append(cells[cols])
    analysis_missing = pd.concat([f for f in found[1:] if len(f)], ignore_index=True) if any(
        len(f) for f in found[1:]) else empty_missing(factors)
    if policy == "drop-participant" and len(analysis_missing):
        gone = set(analysis_missing["participant"].astype(str))
        measures = measures[~measures["participant"].astype(str).isin(gone)].reset_index(drop=True)
        analysis_missing = analysis_missing.assign(action="participant left out of the analysis")
    warn_missing(analysis_missing, policy, "analyse_experiment")
    all_missing = pd.concat([f for f in (experiment.missing, analysis_missing) if len(f)], ignore_index=True) if (
        len(experiment.missing) or len(analysis_missing)) else empty_missing(factors)

    exclusion = exclude_outliers(measures, list(MEASURES), factors=factors, k=k)
    data = exclusion.data
    condition = factors[0] if len(factors) == 1 else list(factors)
    ttests = {
        m: ttest_by_condition(data, m, condition=condition, n_comparisons=n_comparisons)
        for m in present
    }
    tests = None
    if present:
        tests = one_sample_tests(
            data, present, factors=factors, correction=correction, n_comparisons=n_comparisons,
            alpha=alpha,
        )
        thin = tests.groupby("measure")["p"].apply(lambda p: p.isna().all())
        for m in thin[thin].index:
            _skip(skipped, "tests", m, "fewer than two values in every cell")
    else:
        _skip(skipped, "tests", "", "no measure has a value")
    contrasts = None
    anova = None
    varying = [f for f in factors if data[f].nunique() > 1] if len(data) else []
    # Exclusion leaves holes: the paired tests and the ANOVA leave those participants out,
    # each with a warning; collected here into one that names them all.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IncompleteDataWarning)
        if "synchrony" in factors and len(data) and data["synchrony"].nunique() == 2 and present:
            contrasts = contrast_tests(
                data, present, factor="synchrony", factors=factors, correction=correction,
                alpha=alpha,
            )
        else:
            _skip(skipped, "contrasts", "", "the design has no synchrony factor with two levels "
                  "(synchronous and asynchronous)")
        if not varying:
            _skip(skipped, "anova", "", "the design has a single cell (no factor varies)")
        elif present:
            anova = _anova(data, present, varying, roles, skipped)
    for w in caught:
        if not issubclass(w.category, IncompleteDataWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if any(issubclass(w.category, IncompleteDataWarning) for w in caught):
        # One warning, per measure the participants missing a cell (the rm-ANOVA leaves
        # them out; a paired contrast only in the cells they miss).
        gone_by = []
        for m in present:
            who = sorted(set(data.loc[data[m].isna(), "participant"]), key=str)
            if who:
                gone_by.append(f"{m}: {', '.join(map(str, who))}")
        warnings.warn(
            f"analyse_experiment: {len(exclusion.excluded)} value(s) excluded beyond {k:g} SD "
            "of their cell (HumanAnalysis.exclusion.excluded); the within-participant tests "
            "(rm-ANOVA; paired contrasts in the cells concerned) leave out " + "; ".join(gone_by),
            IncompleteDataWarning,
            stacklevel=2,
        )
    # The paper's order: illusion index first, then proprioceptive and visual drift.
    order = [m for m in (MEASURES[2], MEASURES[0], MEASURES[1]) if m in present]
    pcs = None
    if len(order) >= 2:
        complete = data.dropna(subset=order)
        if len(complete) > len(order) + 1:
            pcs = partial_correlations(data, order, by=correlations_by)
        else:
            _skip(skipped, "partial_correlations", "", f"{len(complete)} rows with every measure; "
                  f"{len(order) + 2} needed")
    else:
        _skip(skipped, "partial_correlations", "", "fewer than two measures present")
    rmc = None
    if len(order) >= 2 and len(data) and (data.groupby("participant").size() > 2).any():
        rmc = rm_correlations(data, order)
    else:
        _skip(skipped, "rm_correlations", "", "needs two measures and participants with three or "
              "more cells" if len(order) >= 2 else "fewer than two measures present")
    items = None
    q = experiment.questionnaire
    if len(q):
        qq = q
        if policy == "drop-participant" and len(analysis_missing):
            qq = q[q["participant"].isin(set(measures["participant"]))]
        items = item_tests(qq, factors=factors, score_range=experiment.score_range, correction=item_correction)
    else:
        _skip(skipped, "item_tests", "", "no questionnaire")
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
        item_tests=items,
        skipped=pd.DataFrame(skipped, columns=list(SKIPPED_COLUMNS)),
        missing=all_missing,
        missing_policy=policy,
        roles=dict(roles),
    )


def _anova(
    data: pd.DataFrame,
    present: Sequence[str],
    varying: Sequence[str],
    roles: Dict[str, str],
    skipped: List[Dict[str, str]],
) -> Optional[pd.DataFrame]:
    within = [f for f in varying if roles[f] == "within"]
    between = [f for f in varying if roles[f] == "between"]
    supported = (len(within) in (1, 2) and not between) or (len(within) == 1 and len(between) == 1) or (
        not within and between)
    if not supported:
        _skip(skipped, "anova", "", f"pingouin has no ANOVA for {len(within)} within and "
              f"{len(between)} between factors ({', '.join(varying)}); test sub-designs with "
              "rhi.stats.rm_anova(within=..., between=...)")
        return None
    tables = []
    for m in present:
        complete = data.dropna(subset=[m])
        if complete["participant"].nunique() < 3:
            _skip(skipped, "anova", m, "fewer than three participants with values")
            continue
        try:
            tables.append(rm_anova(data, [m], within=within, between=between))
        except (ValueError, ZeroDivisionError, np.linalg.LinAlgError) as e:
            _skip(skipped, "anova", m, f"the library could not compute it: {e}")
    return pd.concat(tables, ignore_index=True) if tables else None
