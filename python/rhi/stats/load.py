"""Loading and validating a human rubber-hand experiment in the paper's design.

Two tidy CSV files describe one experiment (SPEC.md §6):

``localisations``
    one row per pointing response: ``participant``, ``distance_cm`` (distance between the
    real and the rubber index finger, the condition), ``phase`` (``pre`` or ``post``
    stimulation), ``hand`` (``real`` or ``rubber``: which finger was localised), ``trial``
    (repetition number, a non-negative integer; the paper has ten per phase and hand) and
    ``position_mm`` (the pointed position on the horizontal line, in mm). Orient the line
    so that positive values point from the real toward the rubber hand: then a positive
    proprioceptive drift is a drift toward the rubber hand, as in the paper's Table I.

``questionnaire``
    one row per answer: ``participant``, ``distance_cm``, ``statement`` (``S1`` … ``S10``
    in the paper) and ``score`` (−100 … 100 in the paper; the range is a parameter).

Extra columns are kept and ignored by the analysis (e.g. ``synthetic``). Every problem
is reported once, as a :class:`HumanDataError` that names the file, the column and the
row.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .._rhi import RhiError

__all__ = [
    "HANDS",
    "LOCALISATION_COLUMNS",
    "PAPER_SCORE_RANGE",
    "PHASES",
    "QUESTIONNAIRE_COLUMNS",
    "HumanDataError",
    "HumanExperiment",
    "load_experiment",
    "read_localisations",
    "read_questionnaire",
    "validate_localisations",
    "validate_questionnaire",
    "write_experiment",
]

PathLike = Union[str, "os.PathLike[str]"]

#: Required columns of the localisations table, in order.
LOCALISATION_COLUMNS: Tuple[str, ...] = (
    "participant",
    "distance_cm",
    "phase",
    "hand",
    "trial",
    "position_mm",
)
#: Required columns of the questionnaire table, in order.
QUESTIONNAIRE_COLUMNS: Tuple[str, ...] = ("participant", "distance_cm", "statement", "score")
#: Localisation phases: before and after the visuo-tactile stimulation.
PHASES: Tuple[str, ...] = ("pre", "post")
#: Localised hands: the participant's own (proprioceptive drift) and the rubber hand
#: (visual drift).
HANDS: Tuple[str, ...] = ("real", "rubber")
#: The paper's continuous agreement scale: −100 (strong disagreement) to 100.
PAPER_SCORE_RANGE: Tuple[float, float] = (-100.0, 100.0)

_DATAFRAME_SOURCE = "<DataFrame>"


class HumanDataError(RhiError, ValueError):
    """Invalid human data: names the file (``path``), the ``column`` and the ``row``.

    ``row`` counts data rows from 1, the header excluded, so in a plain CSV file row *r*
    is on line *r* + 1. ``column`` or ``row`` is ``None`` where the problem is not tied
    to one (a missing column, an empty file).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str,
        column: Optional[str] = None,
        row: Optional[int] = None,
    ) -> None:
        self.path = path
        self.column = column
        self.row = row
        self.reason = message
        where = [f"{path}"]
        if column is not None:
            where.append(f"column {column!r}")
        if row is not None:
            where.append(f"row {row} (line {row + 1})")
        super().__init__(f"{', '.join(where)}: {message}")


@dataclass(frozen=True, eq=False)
class HumanExperiment:
    """A validated human experiment: the two tidy tables and where they came from.

    ``synthetic`` is True for data made by :func:`rhi.stats.synthetic_experiment` (or read
    back from its CSV files, which carry a ``synthetic`` column); ``description`` says what
    the data are. ``score_range`` is the questionnaire scale the scores were checked
    against.
    """

    #: Localisations (columns :data:`LOCALISATION_COLUMNS`, plus any extra columns).
    localisations: pd.DataFrame
    #: Questionnaire answers (columns :data:`QUESTIONNAIRE_COLUMNS`, plus any extras).
    questionnaire: pd.DataFrame
    #: Questionnaire scale (lowest, highest); the paper's is −100..100.
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE
    #: True when the data are synthetic, not measured on people.
    synthetic: bool = False
    #: Free text: the origin of the data.
    description: str = ""

    def to_csv(
        self,
        folder: PathLike,
        *,
        localisations_name: str = "localisations.csv",
        questionnaire_name: str = "questionnaire.csv",
    ) -> Tuple[Path, Path]:
        """Write the two tidy CSV files into ``folder`` (created if needed); see
        :func:`write_experiment`."""
        return write_experiment(
            self,
            folder,
            localisations_name=localisations_name,
            questionnaire_name=questionnaire_name,
        )


def write_experiment(
    experiment: HumanExperiment,
    folder: PathLike,
    *,
    localisations_name: str = "localisations.csv",
    questionnaire_name: str = "questionnaire.csv",
) -> Tuple[Path, Path]:
    """Write ``experiment`` as two tidy CSV files in ``folder``; return their paths.

    :func:`load_experiment` reads them back to equal tables.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    loc_path = out / localisations_name
    q_path = out / questionnaire_name
    experiment.localisations.to_csv(loc_path, index=False)
    experiment.questionnaire.to_csv(q_path, index=False)
    return loc_path, q_path


def read_localisations(path: PathLike) -> pd.DataFrame:
    """Read and validate a localisations CSV (see the module documentation)."""
    return validate_localisations(_read_csv(path), source=os.fspath(path))


def read_questionnaire(
    path: PathLike,
    *,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    conditions: Sequence[str] = ("distance_cm",),
) -> pd.DataFrame:
    """Read and validate a questionnaire CSV; scores must lie in ``score_range``
    (inclusive; default the paper's −100..100)."""
    return validate_questionnaire(
        _read_csv(path), score_range=score_range, conditions=conditions, source=os.fspath(path)
    )


def load_experiment(
    localisations: PathLike,
    questionnaire: PathLike,
    *,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    description: Optional[str] = None,
) -> HumanExperiment:
    """Load a human experiment in the paper's design from its two tidy CSV files.

    Raises :class:`HumanDataError` naming the file, column and row of the first problem.
    The experiment is marked synthetic when both files carry a ``synthetic`` column that is
    true on every row (as written by :meth:`HumanExperiment.to_csv` for synthetic data).
    """
    loc = read_localisations(localisations)
    q = read_questionnaire(questionnaire, score_range=score_range)
    synthetic = _all_true(loc, "synthetic") and _all_true(q, "synthetic")
    if synthetic:
        # Written by HumanExperiment.to_csv from a bool column: restore the type.
        loc["synthetic"] = True
        q["synthetic"] = True
    if description is None:
        description = f"loaded from {os.fspath(localisations)} and {os.fspath(questionnaire)}"
    return HumanExperiment(
        localisations=loc,
        questionnaire=q,
        score_range=(float(score_range[0]), float(score_range[1])),
        synthetic=synthetic,
        description=description,
    )


def validate_localisations(df: pd.DataFrame, *, source: str = _DATAFRAME_SOURCE) -> pd.DataFrame:
    """Check a localisations table and return a typed copy.

    Types after validation: ``participant`` str, ``distance_cm`` float (int when every
    value is whole), ``phase``/``hand`` str, ``trial`` int, ``position_mm`` float.
    Checks: required columns, no missing values, finite numbers, ``distance_cm`` > 0,
    ``phase`` ∈ {pre, post}, ``hand`` ∈ {real, rubber}, ``trial`` a non-negative integer,
    no repeated (participant, distance_cm, phase, hand, trial), and both phases present for
    every participant, distance and hand. ``source`` names the file in error messages.
    """
    _require_columns(df, LOCALISATION_COLUMNS, source)
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    out["distance_cm"] = _distance(out, source)
    out["phase"] = _category(out, "phase", PHASES, source)
    out["hand"] = _category(out, "hand", HANDS, source)
    trial = _number(out, "trial", source)
    whole = (trial >= 0) & (trial == np.floor(trial))
    _check(out, "trial", whole, source, "is not a non-negative integer")
    out["trial"] = trial.astype(np.int64)
    out["position_mm"] = _number(out, "position_mm", source)
    _no_duplicates(out, ["participant", "distance_cm", "phase", "hand", "trial"], source)
    # A drift needs both phases: a cell with only one is an incomplete experiment.
    cell = ["participant", "distance_cm", "hand"]
    phases = out.groupby(cell, sort=False)["phase"].transform("nunique")
    incomplete = (phases < len(PHASES)).to_numpy()
    if incomplete.any():
        i = int(np.flatnonzero(incomplete)[0])
        r = out.iloc[i]
        missing = [p for p in PHASES if p != r["phase"]]
        raise HumanDataError(
            f"participant {r['participant']!r}, distance {r['distance_cm']} cm, hand "
            f"{r['hand']!r} has {r['phase']!r} localisations but no {missing[0]!r} ones",
            path=source,
            column="phase",
            row=i + 1,
        )
    return out.reset_index(drop=True)


def validate_questionnaire(
    df: pd.DataFrame,
    *,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    conditions: Sequence[str] = ("distance_cm",),
    source: str = _DATAFRAME_SOURCE,
) -> pd.DataFrame:
    """Check a questionnaire table and return a typed copy.

    Required columns: ``participant``, the ``conditions`` columns (default
    ``distance_cm``), ``statement`` and ``score``. ``score`` must be a finite number in
    ``score_range`` (inclusive); no (participant, conditions…, statement) may repeat.
    ``distance_cm``, where present, is checked as in :func:`validate_localisations`;
    other condition columns are non-empty text.
    """
    lo, hi = float(score_range[0]), float(score_range[1])
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(
            f"score_range must be two finite numbers, low < high; got {score_range!r}"
        )
    conditions = tuple(conditions)
    required = ("participant", *conditions, "statement", "score")
    _require_columns(df, required, source)
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    for c in conditions:
        out[c] = _distance(out, source) if c == "distance_cm" else _text(out, c, source)
    out["statement"] = _text(out, "statement", source)
    score = _number(out, "score", source)
    inside = (score >= lo) & (score <= hi)
    _check(out, "score", inside, source, f"is outside the scale {lo:g}..{hi:g}")
    out["score"] = score
    _no_duplicates(out, ["participant", *conditions, "statement"], source)
    return out.reset_index(drop=True)


# --- helpers ---------------------------------------------------------------------------


def _read_csv(path: PathLike) -> pd.DataFrame:
    """Read every cell as text so that validation, not the parser, judges the values."""
    name = os.fspath(path)
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except pd.errors.EmptyDataError as e:
        raise HumanDataError("the file is empty (no header)", path=name) from e
    except pd.errors.ParserError as e:
        raise HumanDataError(f"not a readable CSV file: {e}", path=name) from e


def _require_columns(df: pd.DataFrame, required: Sequence[str], source: str) -> None:
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise HumanDataError(
            f"missing column(s) {', '.join(map(repr, missing))}; found "
            f"{', '.join(map(repr, map(str, df.columns)))}",
            path=source,
            column=missing[0],
        )


def _check(df: pd.DataFrame, column: str, ok: ArrayLike, source: str, what: str) -> None:
    bad = ~np.asarray(ok, dtype=bool)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HumanDataError(f"{df[column].iloc[i]!r} {what}", path=source, column=column, row=i + 1)


def _stripped(series: pd.Series) -> Tuple[np.ndarray, np.ndarray]:
    """Cells as stripped text (object array) and where they are missing or blank.

    Works on the distinct values only: a column of a large experiment has few of them.
    """
    codes, uniques = pd.factorize(series, use_na_sentinel=True)
    clean = np.array([str(u).strip() for u in uniques] + [""], dtype=object)
    text = clean[codes]  # the sentinel −1 picks the trailing ""
    return text, (codes < 0) | (text == "")


def _first_missing(gone: np.ndarray, column: str, source: str) -> None:
    if gone.any():
        i = int(np.flatnonzero(gone)[0])
        raise HumanDataError("missing value", path=source, column=column, row=i + 1)


def _text(df: pd.DataFrame, column: str, source: str) -> pd.Series:
    text, gone = _stripped(df[column])
    _first_missing(gone, column, source)
    return pd.Series(text, index=df.index, dtype=object)


def _number(df: pd.DataFrame, column: str, source: str) -> pd.Series:
    raw = df[column]
    if pd.api.types.is_bool_dtype(raw):
        values = pd.Series(np.nan, index=raw.index)
    elif pd.api.types.is_numeric_dtype(raw):
        _first_missing(raw.isna().to_numpy(), column, source)
        values = raw.astype(float)
    else:
        text, gone = _stripped(raw)
        _first_missing(gone, column, source)
        values = pd.Series(pd.to_numeric(text, errors="coerce"), index=raw.index).astype(float)
    _check(df, column, np.isfinite(values.to_numpy()), source, "is not a finite number")
    return values


def _distance(df: pd.DataFrame, source: str) -> pd.Series:
    d = _number(df, "distance_cm", source)
    _check(df, "distance_cm", d > 0, source, "is not a positive distance in cm")
    if (d == np.round(d)).all():
        return d.astype(np.int64)
    return d


def _category(df: pd.DataFrame, column: str, allowed: Sequence[str], source: str) -> pd.Series:
    values = _text(df, column, source)
    _check(df, column, values.isin(allowed), source, f"is not one of {', '.join(allowed)}")
    return values


def _no_duplicates(df: pd.DataFrame, key: Sequence[str], source: str) -> None:
    dup = df.duplicated(subset=list(key), keep="first").to_numpy()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        same = (df[list(key)] == df[list(key)].iloc[i]).all(axis=1).to_numpy()
        first = int(np.flatnonzero(same)[0])
        raise HumanDataError(
            f"repeats row {first + 1}: the same ({', '.join(key)}) occurs twice",
            path=source,
            column=key[-1],
            row=i + 1,
        )


def _all_true(df: pd.DataFrame, column: str) -> bool:
    if column not in df.columns or len(df) == 0:
        return False
    values = df[column].map(lambda v: str(v).strip().lower())
    return bool(values.isin(("true", "1", "yes")).all())
