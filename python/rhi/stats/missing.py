"""Missing values: one policy for the loaders and the analysis, long and wide files alike.

A *missing value* is a pointing response or a questionnaire answer that was not given:
a blank cell of a wide file, a blank ``position_mm``/``score`` of a long file, or NaN in
a DataFrame. What happens to it is the ``missing=`` argument of
``rhi.stats.load_experiment``, the ``read_*``/``validate_*`` functions and
``rhi.stats.analyse_experiment``:

``"error"`` (the default)
    The first missing value is a ``rhi.stats.HumanDataError`` that names the file,
    the column and the row, counts all of them, and says how to choose another policy.
``"drop-response"``
    The missing response alone is left out: a drift is the mean of the pointing
    responses that were given, an illusion index the mean of the answers that were
    given. A cell left without any response of a phase (or a statement group) has no
    value for that measure.
``"drop-participant"``
    Every participant with a missing value is left out of the whole experiment, both
    tables.

Whatever the policy, what was dropped is listed (``rhi.stats.HumanExperiment.missing``,
``rhi.stats.HumanAnalysis.missing``) and announced once in a
``MissingDataWarning`` with the count and the participants affected. Blank
participant, factor, phase or hand cells are always errors: the value cannot be placed.
"""

from __future__ import annotations

import warnings
from typing import Iterable, List, Sequence, Tuple

import pandas as pd

__all__ = [
    "MISSING_COLUMNS",
    "MISSING_POLICIES",
    "MissingDataWarning",
    "check_policy",
    "describe_missing",
    "empty_missing",
]

#: The accepted values of ``missing=``.
MISSING_POLICIES: Tuple[str, ...] = ("error", "drop-response", "drop-participant")

#: Columns of a table of missing values, before the design's factors are inserted after
#: ``participant``: which ``table`` (``localisations`` or ``questionnaire``), the file
#: (``source``), ``participant``, then ``item`` (``pre_real_2``, ``S4``: the response or
#: statement), the file's ``column`` and ``row`` (data rows from 1; None where the value
#: is absent rather than blank), and ``action`` (what the policy did).
MISSING_COLUMNS: Tuple[str, ...] = ("table", "source", "participant", "item", "column", "row", "action")


class MissingDataWarning(UserWarning):
    """Missing values were dropped under ``missing="drop-response"`` or
    ``"drop-participant"``; the message gives the count and the participants."""


def check_policy(missing: str) -> str:
    """``missing`` if it is one of ``MISSING_POLICIES``, else a ``ValueError`` that
    lists them."""
    if missing not in MISSING_POLICIES:
        raise ValueError(
            f"missing={missing!r} is not a missing-value policy; one of "
            f"{', '.join(map(repr, MISSING_POLICIES))}"
        )
    return missing


def empty_missing(factors: Sequence[str] = ()) -> pd.DataFrame:
    """An empty table of missing values with the design's ``factors``."""
    cols = list(MISSING_COLUMNS)
    cols[3:3] = list(factors)
    return pd.DataFrame({c: pd.Series(dtype=object) for c in cols})


def _participants(values: Iterable[object]) -> List[str]:
    seen: List[str] = []
    for v in values:
        s = str(v)
        if s not in seen:
            seen.append(s)
    return seen


def describe_missing(missing: pd.DataFrame, policy: str) -> str:
    """One sentence: how many values were missing, in which table, for whom, and what
    ``policy`` did with them."""
    if missing.empty:
        return "no missing values"
    parts = []
    for table, rows in missing.groupby("table", sort=False):
        who = _participants(rows["participant"])
        parts.append(
            f"{len(rows)} in the {table} ({len(who)} participant(s): {', '.join(who)})"
        )
    what = {
        "drop-response": "each left out on its own; the other responses of the cell are kept",
        "drop-participant": "the participant(s) are left out of both tables",
        "error": "not dropped",
    }[policy]
    return f"{len(missing)} missing value(s): " + "; ".join(parts) + f" — {what} (missing={policy!r})"


def warn_missing(missing: pd.DataFrame, policy: str, where: str, stacklevel: int = 3) -> None:
    """The one ``MissingDataWarning`` of a load or an analysis (nothing when none)."""
    if not missing.empty and policy != "error":
        warnings.warn(f"{where}: {describe_missing(missing, policy)}", MissingDataWarning, stacklevel=stacklevel)
