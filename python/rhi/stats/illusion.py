"""Illusion index: mean of the illusion statements minus mean of the control statements.

The paper (after Abdulkarim & Ehrsson 2016): "The illusion index was calculated by
subtracting the average response to control statements S4-S10 from the average response
to illusion statements S1-S3" (SPEC.md §6). The statement groups are parameters, so the
same routine serves other questionnaires (e.g. Motyka & Litwin 2019: Q1–Q3 vs Q4–Q6).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from .factors import check_factors
from .load import HumanDataError, validate_questionnaire

__all__ = ["DEFAULT_CONTROL", "DEFAULT_ILLUSION", "illusion_index"]

#: The paper's illusion statements S1–S3.
DEFAULT_ILLUSION: Tuple[str, ...] = ("S1", "S2", "S3")
#: The paper's control statements S4–S10.
DEFAULT_CONTROL: Tuple[str, ...] = tuple(f"S{i}" for i in range(4, 11))


def illusion_index(
    questionnaire: pd.DataFrame,
    *,
    illusion: Sequence[str] = DEFAULT_ILLUSION,
    control: Sequence[str] = DEFAULT_CONTROL,
    factors: Optional[Sequence[str]] = None,
    conditions: Optional[Sequence[str]] = None,
    require_all: bool = True,
) -> pd.DataFrame:
    """Illusion index per participant and cell of the design.

    ``factors``: the condition columns (default ``distance_cm`` and, if present,
    ``synchrony``; ``conditions`` is their old name). Returns columns ``participant``, the
    factors, ``illusion_mean`` (mean
    score of the ``illusion`` statements), ``control_mean`` (mean of the ``control``
    statements) and ``illusion_index`` = ``illusion_mean`` − ``control_mean``, in score
    units (−200..200 at most on the paper's −100..100 scale). Statements in neither group
    are ignored.

    With ``require_all`` (default) every questionnaire (participant × condition) must
    answer every statement of both groups, else :class:`HumanDataError`; without it the
    means use the answers present (NaN when a group has none). A statement of a group that
    occurs nowhere in the data is always an error (most likely a naming mismatch).
    """
    ill = _group(illusion, "illusion")
    ctl = _group(control, "control")
    overlap = sorted(set(ill) & set(ctl))
    if overlap:
        raise ValueError(f"statements in both groups: {', '.join(overlap)}")
    if conditions is not None:
        if factors is not None and tuple(factors) != tuple(conditions):
            raise TypeError("give factors= or its old name conditions=, not both")
        factors = conditions
    conditions = check_factors(factors, questionnaire.columns)
    q = _validated(questionnaire, conditions)
    present = set(q["statement"])
    absent = [s for s in (*ill, *ctl) if s not in present]
    if absent:
        raise HumanDataError(
            f"statement(s) {', '.join(absent)} occur nowhere in the questionnaire; "
            f"statements present: {', '.join(sorted(present, key=_natural))}; name the groups "
            "with illusion=[...] and control=[...] (--illusion/--control in python -m rhi "
            "report)",
            path=questionnaire.attrs.get("source", "<DataFrame>"),
            column="statement",
        )
    key = ["participant", *conditions]
    wanted = q[q["statement"].isin((*ill, *ctl))]
    if require_all:
        counts = wanted.groupby(key, sort=False)["statement"].nunique()
        all_keys = q[key].drop_duplicates()
        counts = all_keys.merge(counts.rename("n").reset_index(), on=key, how="left")
        counts = counts.fillna({"n": 0})
        short = counts[counts["n"] < len(ill) + len(ctl)]
        if len(short):
            k = short.iloc[0]
            mask = (q[key] == k[key]).all(axis=1).to_numpy()
            row = int(np.flatnonzero(mask)[0]) + 1
            have = set(q.loc[mask, "statement"])
            lacking = [s for s in (*ill, *ctl) if s not in have]
            label = ", ".join(f"{c}={k[c]!r}" for c in key)
            raise HumanDataError(
                f"questionnaire {label} lacks statement(s) {', '.join(lacking)} "
                "(pass require_all=False to average the answers present)",
                path="<DataFrame>",
                column="statement",
                row=row,
            )
    groups = q[key].drop_duplicates().sort_values(key).reset_index(drop=True)
    ill_mean = _mean(q, ill, key, "illusion_mean")
    ctl_mean = _mean(q, ctl, key, "control_mean")
    out = groups.merge(ill_mean, on=key, how="left").merge(ctl_mean, on=key, how="left")
    out["illusion_index"] = out["illusion_mean"] - out["control_mean"]
    return out


def _natural(name: str) -> Tuple[str, int]:
    """S2 before S10."""
    head = name.rstrip("0123456789")
    tail = name[len(head):]
    return head, int(tail) if tail else -1


def _validated(questionnaire: pd.DataFrame, conditions: Tuple[str, ...]) -> pd.DataFrame:
    # The score range was checked when the data were loaded; any finite score will do here.
    anything = (-np.finfo(float).max, np.finfo(float).max)
    return validate_questionnaire(questionnaire, score_range=anything, conditions=conditions)


def _group(statements: Sequence[str], name: str) -> Tuple[str, ...]:
    if isinstance(statements, str):
        raise TypeError(f"{name} must be a sequence of statement names, not one string")
    group = tuple(str(s) for s in statements)
    if not group:
        raise ValueError(f"the {name} group is empty")
    if len(set(group)) != len(group):
        raise ValueError(f"the {name} group repeats a statement: {', '.join(group)}")
    return group


def _mean(q: pd.DataFrame, statements: Tuple[str, ...], key: list, name: str) -> pd.DataFrame:
    sel = q[q["statement"].isin(statements)]
    return sel.groupby(key, sort=True)["score"].mean().rename(name).reset_index()
