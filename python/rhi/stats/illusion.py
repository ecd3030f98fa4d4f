"""Illusion index: mean of the illusion statements minus mean of the control statements.

The paper (after Abdulkarim & Ehrsson 2016): "The illusion index was calculated by
subtracting the average response to control statements S4-S10 from the average response
to illusion statements S1-S3". The statement groups are parameters, so the
same routine serves other questionnaires (e.g. Motyka & Litwin 2019: Q1–Q3 vs Q4–Q6).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np
import pandas as pd

from .factors import check_factors
from .load import HumanDataError, _questionnaire
from .missing import check_policy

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
    missing: Optional[str] = None,
) -> pd.DataFrame:
    """Illusion index per participant and cell of the design.

    Parameters
    ----------
    questionnaire : pandas.DataFrame
        Long or wide questionnaire (validated here).
    illusion, control : sequence of str
        The statement groups (default the paper's S1–S3 and S4–S10). Statements in
        neither group are ignored.
    factors : sequence of str, optional
        The condition columns (default ``distance_cm`` and, if present, ``synchrony``;
        ``conditions`` is their old name).
    require_all : bool
        The old spelling of ``missing``: True is ``"error"``, False
        ``"drop-response"``.
    missing : {"error", "drop-response", "drop-participant"}, optional
        A questionnaire (participant × cell) that lacks a statement of either group:
        an error naming it, the means of the answers present (NaN when a group has
        none), or the participant left out. Default from ``require_all``.

    Returns
    -------
    pandas.DataFrame
        Columns ``participant``, the factors, ``illusion_mean`` (mean score of the
        illusion statements), ``control_mean`` (of the control statements) and
        ``illusion_index`` = ``illusion_mean`` − ``control_mean``, in score units
        (−200..200 at most on the paper's −100..100 scale). ``attrs["missing"]``
        lists the lacking answers (one dict each).

    Raises
    ------
    HumanDataError
        A statement of a group occurs nowhere in the data (most likely a naming
        mismatch: always an error), or a questionnaire lacks one under
        ``missing="error"``.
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
    if missing is None:
        missing = "error" if require_all else "drop-response"
    check_policy(missing)
    lacking_rows = _lacking(q, key, (*ill, *ctl))
    if len(lacking_rows) and missing == "error":
        k = lacking_rows.iloc[0]
        mask = (q[key] == k[key]).all(axis=1).to_numpy()
        row = int(np.flatnonzero(mask)[0]) + 1
        label = ", ".join(f"{c}={k[c]!r}" for c in key)
        lacking = list(lacking_rows.loc[(lacking_rows[key] == k[key]).all(axis=1), "statement"])
        who = pd.unique(lacking_rows["participant"])
        raise HumanDataError(
            f"questionnaire {label} lacks statement(s) {', '.join(lacking)}; "
            f"{len(lacking_rows)} answer(s) lacking in all, of participant(s) "
            f"{', '.join(map(str, who))}. Choose what to do: missing='drop-response' (average "
            "the answers present) or missing='drop-participant' (leave those participants out)",
            path=questionnaire.attrs.get("source", "<DataFrame>"),
            column="statement",
            row=row,
        )
    if len(lacking_rows) and missing == "drop-participant":
        q = q[~q["participant"].isin(set(lacking_rows["participant"]))]
    groups = q[key].drop_duplicates().sort_values(key).reset_index(drop=True)
    ill_mean = _mean(q, ill, key, "illusion_mean")
    ctl_mean = _mean(q, ctl, key, "control_mean")
    out = groups.merge(ill_mean, on=key, how="left").merge(ctl_mean, on=key, how="left")
    out["illusion_index"] = out["illusion_mean"] - out["control_mean"]
    out.attrs["missing"] = lacking_rows.assign(
        action="the group means use the answers present"
        if missing == "drop-response"
        else "participant left out"
    ).to_dict("records")
    return out


def _lacking(q: pd.DataFrame, key: list, statements: Tuple[str, ...]) -> pd.DataFrame:
    """One row per (questionnaire, statement) of ``statements`` with no answer: the key
    columns and ``statement``."""
    cells = q[key].drop_duplicates()
    want = cells.merge(pd.DataFrame({"statement": list(statements)}), how="cross")
    have = q[key + ["statement"]].drop_duplicates().assign(_have=True)
    both = want.merge(have, on=key + ["statement"], how="left")
    return both[both["_have"].isna()].drop(columns="_have").reset_index(drop=True)


def _natural(name: str) -> Tuple[str, int]:
    """S2 before S10."""
    head = name.rstrip("0123456789")
    tail = name[len(head):]
    return head, int(tail) if tail else -1


def _validated(questionnaire: pd.DataFrame, conditions: Tuple[str, ...]) -> pd.DataFrame:
    # The score range was checked when the data were loaded; any finite score will do here.
    anything = (-np.finfo(float).max, np.finfo(float).max)
    q, _, _, _ = _questionnaire(
        questionnaire,
        score_range=anything,
        factors=conditions,
        illusion=None,
        control=None,
        source=questionnaire.attrs.get("source", "<DataFrame>"),
        columns=None,
        missing="drop-response",
    )
    return q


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
