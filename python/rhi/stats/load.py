"""Loading and validating a human rubber-hand experiment.

Two CSV files describe one experiment (SPEC.md §6). Both carry the participant and the
design's *factors* (condition columns named by ``factors=``; default ``distance_cm`` and,
where present, ``synchrony``; see :mod:`rhi.stats.factors`).

``localisations``, long format (one row per pointing response)
    ``participant``, the factors (``distance_cm``: distance between the real and the
    rubber index finger), ``phase`` (``pre`` or ``post`` stimulation), ``hand``
    (``real`` or ``rubber``: which finger was localised), ``trial`` (repetition number,
    a non-negative integer; the paper has ten per phase and hand) and ``position_mm``
    (the pointed position on the horizontal line, in mm). Orient the line so that
    positive values point from the real toward the rubber hand: then a positive
    proprioceptive drift is a drift toward the rubber hand, as in the paper's Table I,
    and a negative visual drift is a drift of the seen rubber hand toward the real one.

``localisations``, wide format (one row per participant and condition)
    ``participant``, the factors, and one column per response named
    ``<phase>_<hand>_<trial>`` (``pre_real_1`` … ``post_rubber_10``; ``pre_real`` alone
    is trial 1).

``questionnaire``, long format (one row per answer)
    ``participant``, the factors, ``statement`` (``S1`` … ``S10`` in the paper) and
    ``score`` (−100 … 100 in the paper; the range is a parameter).

``questionnaire``, wide format (one row per questionnaire)
    ``participant``, the factors and one column per statement: those named by
    ``illusion=``/``control=``, or else every column named like a statement (letters
    then a number: ``S1``, ``Q10``, ``item_3``).

The loaders find the format themselves and say which in the table's
``attrs["format"]`` (and :attr:`HumanExperiment.formats`); wide tables are turned into
the long form. Extra columns are kept and ignored by the analysis (e.g. ``synthetic``).
Every problem is reported once, as a :class:`HumanDataError` that names the file, the
column and the row.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .._rhi import RhiError
from .factors import DEFAULT_FACTORS, SYNCHRONY_LEVELS, check_factors, normalise_synchrony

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
    """A validated human experiment: the two long tables and where they came from.

    ``synthetic`` is True for data made by :func:`rhi.stats.synthetic_experiment` (or read
    back from its CSV files, which carry a ``synthetic`` column); ``description`` says what
    the data are. ``score_range`` is the questionnaire scale the scores were checked
    against. ``factors`` are the design's condition columns (in both tables);
    ``illusion``/``control`` the questionnaire's statement groups (None: the paper's
    S1–S3 and S4–S10); ``formats`` says which format each file was in (``long`` or
    ``wide``).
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
    #: The design's factors (condition columns), in both tables.
    factors: Tuple[str, ...] = DEFAULT_FACTORS
    #: Illusion statements (None: the paper's S1–S3).
    illusion: Optional[Tuple[str, ...]] = None
    #: Control statements (None: the paper's S4–S10).
    control: Optional[Tuple[str, ...]] = None
    #: Format found per table: {"localisations": "long"|"wide", "questionnaire": …}.
    formats: Dict[str, str] = field(default_factory=dict)

    def to_csv(
        self,
        folder: PathLike,
        *,
        localisations_name: str = "localisations.csv",
        questionnaire_name: str = "questionnaire.csv",
    ) -> Tuple[Path, Path]:
        """Write the two long CSV files into ``folder`` (created if needed); see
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
    """Write ``experiment`` as two long CSV files in ``folder``; return their paths.

    :func:`load_experiment` reads them back to equal tables.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    loc_path = out / localisations_name
    q_path = out / questionnaire_name
    experiment.localisations.to_csv(loc_path, index=False)
    experiment.questionnaire.to_csv(q_path, index=False)
    return loc_path, q_path


def read_localisations(path: PathLike, *, factors: Optional[Sequence[str]] = None) -> pd.DataFrame:
    """Read and validate a localisations CSV, long or wide (see the module
    documentation); the long table, with ``attrs["format"]`` the format found."""
    raw = _read_csv(path)
    return validate_localisations(raw, factors=factors, source=os.fspath(path))


def read_questionnaire(
    path: PathLike,
    *,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    factors: Optional[Sequence[str]] = None,
    conditions: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
) -> pd.DataFrame:
    """Read and validate a questionnaire CSV, long or wide; scores must lie in
    ``score_range`` (inclusive; default the paper's −100..100). ``illusion``/``control``
    name the statement columns of a wide file. ``conditions`` is the old name of
    ``factors``."""
    return validate_questionnaire(
        _read_csv(path),
        score_range=score_range,
        factors=factors,
        conditions=conditions,
        illusion=illusion,
        control=control,
        source=os.fspath(path),
    )


def load_experiment(
    localisations: PathLike,
    questionnaire: PathLike,
    *,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    description: Optional[str] = None,
) -> HumanExperiment:
    """Load a human experiment from its two CSV files (each long or wide).

    ``factors``: the design's condition columns, in both files (default ``distance_cm``
    and, if the localisations have one, ``synchrony``). ``illusion``/``control``: the
    questionnaire's statement groups (default the paper's S1–S3 and S4–S10), kept for the
    analysis and used to find the statement columns of a wide questionnaire.

    Raises :class:`HumanDataError` naming the file, column and row of the first problem.
    The experiment is marked synthetic when both files carry a ``synthetic`` column that is
    true on every row (as written by :meth:`HumanExperiment.to_csv` for synthetic data).
    """
    loc_raw = _read_csv(localisations)
    if factors is None:
        from .factors import default_factors

        factors = default_factors(loc_raw.columns)
    loc = validate_localisations(loc_raw, factors=factors, source=os.fspath(localisations))
    q = read_questionnaire(
        questionnaire, score_range=score_range, factors=factors, illusion=illusion, control=control
    )
    synthetic = _all_true(loc, "synthetic") and _all_true(q, "synthetic")
    if synthetic:
        # Written by HumanExperiment.to_csv from a bool column: restore the type.
        loc["synthetic"] = True
        q["synthetic"] = True
    formats = {"localisations": loc.attrs["format"], "questionnaire": q.attrs["format"]}
    if description is None:
        description = (
            f"loaded from {os.fspath(localisations)} ({formats['localisations']} format) and "
            f"{os.fspath(questionnaire)} ({formats['questionnaire']} format)"
        )
    return HumanExperiment(
        localisations=loc,
        questionnaire=q,
        score_range=(float(score_range[0]), float(score_range[1])),
        synthetic=synthetic,
        description=description,
        factors=tuple(factors),
        illusion=None if illusion is None else tuple(map(str, illusion)),
        control=None if control is None else tuple(map(str, control)),
        formats=formats,
    )


_WIDE_RESPONSE = re.compile(r"^(pre|post)_(real|rubber)(?:_(\d+))?$", re.IGNORECASE)
_STATEMENT_NAME = re.compile(r"^[A-Za-z]+_?\d+$")


def validate_localisations(
    df: pd.DataFrame,
    *,
    factors: Optional[Sequence[str]] = None,
    source: str = _DATAFRAME_SOURCE,
) -> pd.DataFrame:
    """Check a localisations table (long or wide) and return a typed long copy, with
    ``attrs["format"]`` the format found.

    Types after validation: ``participant`` str, ``distance_cm`` float (int when every
    value is whole), ``synchrony`` ``synchronous``/``asynchronous``, other factors numbers
    where every value is one (else text), ``phase``/``hand`` str, ``trial`` int,
    ``position_mm`` float. Checks: required columns, no missing values, finite numbers,
    ``distance_cm`` > 0, ``phase`` ∈ {pre, post}, ``hand`` ∈ {real, rubber}, ``trial`` a
    non-negative integer, no repeated (participant, factors…, phase, hand, trial) — the
    error names a column that tells the two rows apart, most likely a factor not named —
    and both phases present in every cell (participant × factors × hand). ``source``
    names the file in error messages.
    """
    factors = check_factors(factors, df.columns)
    fmt = "long"
    long_cols = ("phase", "hand", "trial", "position_mm")
    if not all(c in df.columns for c in long_cols) and any(
        _WIDE_RESPONSE.match(str(c)) for c in df.columns
    ):
        df = _localisations_from_wide(df, factors, source)
        fmt = "wide"
    required = ("participant", *factors, *long_cols)
    _require_columns(
        df,
        required,
        source,
        hint=(
            "expected long format (one row per response: participant, factors, phase, hand, "
            "trial, position_mm) or wide format (one row per participant and condition, "
            "columns <phase>_<hand>_<trial> such as pre_real_1)"
        ),
    )
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    for f in factors:
        out[f] = _factor(out, f, source)
    out["phase"] = _category(out, "phase", PHASES, source)
    out["hand"] = _category(out, "hand", HANDS, source)
    trial = _number(out, "trial", source)
    whole = (trial >= 0) & (trial == np.floor(trial))
    _check(out, "trial", whole, source, "is not a non-negative integer")
    out["trial"] = trial.astype(np.int64)
    out["position_mm"] = _number(out, "position_mm", source)
    _no_duplicates(out, ["participant", *factors, "phase", "hand", "trial"], source, factors)
    # A drift needs both phases: a cell with only one is an incomplete experiment.
    cell = ["participant", *factors, "hand"]
    phases = out.groupby(cell, sort=False)["phase"].transform("nunique")
    incomplete = (phases < len(PHASES)).to_numpy()
    if incomplete.any():
        i = int(np.flatnonzero(incomplete)[0])
        r = out.iloc[i]
        missing = [p for p in PHASES if p != r["phase"]]
        where = ", ".join(f"{f} {r[f]}" for f in factors)
        raise HumanDataError(
            f"participant {r['participant']!r}, {where}, hand "
            f"{r['hand']!r} has {r['phase']!r} localisations but no {missing[0]!r} ones",
            path=source,
            column="phase",
            row=i + 1,
        )
    out = out.reset_index(drop=True)
    out.attrs["format"] = fmt
    out.attrs["source"] = source
    return out


def _localisations_from_wide(df: pd.DataFrame, factors: Sequence[str], source: str) -> pd.DataFrame:
    responses = [c for c in df.columns if _WIDE_RESPONSE.match(str(c))]
    ids = [c for c in df.columns if c not in responses]
    _require_columns(
        df,
        ("participant", *factors),
        source,
        hint="a wide localisations file has one row per participant and condition",
    )
    _check_ids(df, factors, source)
    parts = []
    for c in responses:
        m = _WIDE_RESPONSE.match(str(c))
        assert m is not None
        phase, hand, trial = m.group(1).lower(), m.group(2).lower(), int(m.group(3) or 1)
        part = df[ids].copy()
        part["phase"], part["hand"], part["trial"] = phase, hand, trial
        part["position_mm"] = df[c].to_numpy()
        part["_row"] = np.arange(1, len(df) + 1)
        part["_column"] = str(c)
        parts.append(part)
    long = pd.concat(parts, ignore_index=True)
    # A blank cell of a wide file is a response not given; other problems name the cell.
    blank = long["position_mm"].map(lambda v: str(v).strip() == "" or pd.isna(v))
    long = long[~blank.to_numpy()]
    _wide_cells_finite(long, "position_mm", source, "is not a finite number")
    return long.drop(columns=["_row", "_column"]).reset_index(drop=True)


def _check_ids(df: pd.DataFrame, factors: Sequence[str], source: str) -> None:
    """Participant and factors of a wide file, checked on its own rows."""
    _text(df, "participant", source)
    for f in factors:
        _factor(df, f, source)


def _wide_cells_finite(long: pd.DataFrame, column: str, source: str, what: str) -> None:
    values = pd.to_numeric(long[column].map(lambda v: str(v).strip()), errors="coerce")
    bad = ~np.isfinite(values.to_numpy(dtype=float))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HumanDataError(
            f"{long[column].iloc[i]!r} {what}",
            path=source,
            column=str(long["_column"].iloc[i]),
            row=int(long["_row"].iloc[i]),
        )


def validate_questionnaire(
    df: pd.DataFrame,
    *,
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE,
    factors: Optional[Sequence[str]] = None,
    conditions: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    source: str = _DATAFRAME_SOURCE,
) -> pd.DataFrame:
    """Check a questionnaire table (long or wide) and return a typed long copy, with
    ``attrs["format"]`` the format found.

    Required columns: ``participant``, the ``factors`` (default ``distance_cm`` and, if
    present, ``synchrony``; ``conditions`` is the old name), then ``statement`` and
    ``score`` (long) or one column per statement (wide: the ``illusion`` and ``control``
    statements if given, else every column named like a statement). ``score`` must be a
    finite number in ``score_range`` (inclusive); no (participant, factors…, statement)
    may repeat. Factors are checked as in :func:`validate_localisations`.
    """
    lo, hi = float(score_range[0]), float(score_range[1])
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(
            f"score_range must be two finite numbers, low < high; got {score_range!r}"
        )
    if conditions is not None:
        if factors is not None and tuple(factors) != tuple(conditions):
            raise TypeError("give factors= or its old name conditions=, not both")
        factors = conditions
    factors = check_factors(factors, df.columns)
    fmt = "long"
    if not ("statement" in df.columns and "score" in df.columns):
        df = _questionnaire_from_wide(df, factors, illusion, control, source)
        fmt = "wide"
    required = ("participant", *factors, "statement", "score")
    _require_columns(df, required, source)
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    for f in factors:
        out[f] = _factor(out, f, source)
    out["statement"] = _text(out, "statement", source)
    if fmt == "wide":
        _wide_cells_finite(out, "score", source, "is not a finite number")
        score = pd.to_numeric(out["score"].map(lambda v: str(v).strip())).astype(float)
        inside = ((score >= lo) & (score <= hi)).to_numpy()
        if not inside.all():
            i = int(np.flatnonzero(~inside)[0])
            raise HumanDataError(
                f"{out['score'].iloc[i]!r} is outside the scale {lo:g}..{hi:g}",
                path=source,
                column=str(out["_column"].iloc[i]),
                row=int(out["_row"].iloc[i]),
            )
        out = out.drop(columns=["_row", "_column"])
    else:
        score = _number(out, "score", source)
        inside = (score >= lo) & (score <= hi)
        _check(out, "score", inside, source, f"is outside the scale {lo:g}..{hi:g}")
    out["score"] = score.to_numpy()
    _no_duplicates(out, ["participant", *factors, "statement"], source, factors)
    out = out.reset_index(drop=True)
    out.attrs["format"] = fmt
    out.attrs["source"] = source
    return out


def _questionnaire_from_wide(
    df: pd.DataFrame,
    factors: Sequence[str],
    illusion: Optional[Sequence[str]],
    control: Optional[Sequence[str]],
    source: str,
) -> pd.DataFrame:
    long_hint = (
        "expected long format (one row per answer: participant, factors, statement, score) "
        "or wide format (one row per questionnaire: participant, factors and one column per "
        "statement; name them with illusion=[...] and control=[...], or --illusion/--control "
        "in python -m rhi report)"
    )
    keys = {"participant", *factors}
    if illusion is not None or control is not None:
        named = [str(s) for s in (*(illusion or ()), *(control or ()))]
        absent = [s for s in named if s not in df.columns]
        if absent:
            raise HumanDataError(
                f"no column(s) {', '.join(map(repr, absent))} for the statements named by "
                f"illusion=/control=; found {', '.join(map(repr, map(str, df.columns)))}; "
                + long_hint,
                path=source,
                column=absent[0],
            )
        statements = named
    else:
        statements = [
            str(c) for c in df.columns if str(c) not in keys and _STATEMENT_NAME.match(str(c))
        ]
    if not statements:
        _require_columns(df, ("participant", *factors, "statement", "score"), source, hint=long_hint)
    _require_columns(df, ("participant", *factors), source, hint=long_hint)
    _check_ids(df, factors, source)
    ids = [c for c in df.columns if str(c) not in statements]
    parts = []
    for c in statements:
        part = df[ids].copy()
        part["statement"] = c
        part["score"] = df[c].to_numpy()
        part["_row"] = np.arange(1, len(df) + 1)
        part["_column"] = c
        parts.append(part)
    long = pd.concat(parts, ignore_index=True)
    blank = long["score"].map(lambda v: str(v).strip() == "" or pd.isna(v))
    return long[~blank.to_numpy()].reset_index(drop=True)


# --- helpers ---------------------------------------------------------------------------


def _read_csv(path: PathLike) -> pd.DataFrame:
    """Read every cell as text so that validation, not the parser, judges the values."""
    name = os.fspath(path)
    try:
        return pd.read_csv(
            path, dtype=str, keep_default_na=False, skipinitialspace=True, encoding="utf-8"
        )
    except (FileNotFoundError, IsADirectoryError, PermissionError) as e:
        raise HumanDataError(f"cannot read the file: {e.strerror or e}", path=name) from None
    except UnicodeDecodeError as e:
        raise HumanDataError(
            f"not a text CSV file: byte {e.object[e.start:e.start + 1]!r} at offset {e.start} "
            "is not UTF-8 (save the file as CSV, UTF-8)",
            path=name,
        ) from None
    except pd.errors.EmptyDataError as e:
        raise HumanDataError("the file is empty (no header)", path=name) from e
    except pd.errors.ParserError as e:
        raise HumanDataError(f"not a readable CSV file: {e}", path=name) from e


def _require_columns(
    df: pd.DataFrame, required: Sequence[str], source: str, *, hint: Optional[str] = None
) -> None:
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise HumanDataError(
            f"missing column(s) {', '.join(map(repr, missing))}; found "
            f"{', '.join(map(repr, map(str, df.columns)))}" + (f"; {hint}" if hint else ""),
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


def _factor(df: pd.DataFrame, column: str, source: str) -> pd.Series:
    """A factor's values: ``distance_cm`` a positive distance, ``synchrony`` one of its
    levels (aliases accepted), any other factor numbers where all are, else text."""
    if column == "distance_cm":
        return _distance(df, source)
    text = _text(df, column, source)
    if column == "synchrony":
        levels = text.map(normalise_synchrony)
        _check(
            df,
            column,
            levels.notna().to_numpy(),
            source,
            f"is not a synchrony ({', '.join(SYNCHRONY_LEVELS)}; or sync, async)",
        )
        return levels.astype(object)
    numbers = pd.to_numeric(text, errors="coerce")
    if numbers.notna().all() and np.isfinite(numbers.to_numpy(dtype=float)).all():
        values = numbers.astype(float)
        return values.astype(np.int64) if (values == np.round(values)).all() else values
    return text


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


def _no_duplicates(
    df: pd.DataFrame, key: Sequence[str], source: str, factors: Sequence[str] = ()
) -> None:
    dup = df.duplicated(subset=list(key), keep="first").to_numpy()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        same = (df[list(key)] == df[list(key)].iloc[i]).all(axis=1).to_numpy()
        first = int(np.flatnonzero(same)[0])
        # The columns outside the key that tell the two rows apart: most likely a factor
        # of the design that was not named.
        others = [c for c in df.columns if c not in key and not str(c).startswith("_")]
        differ = [c for c in others if str(df[c].iloc[i]).strip() != str(df[c].iloc[first]).strip()]
        message = f"repeats row {first + 1}: the same ({', '.join(key)}) occurs twice"
        if differ:
            message += (
                f"; the rows differ in column(s) {', '.join(map(repr, map(str, differ)))}: if "
                f"that is a condition of the design, name it, e.g. factors="
                f"{[*factors, str(differ[0])]!r}"
            )
            if all(normalise_synchrony(v) for v in pd.unique(df[differ[0]])):
                message += (
                    f" (its values are synchrony levels: rename it 'synchrony' and rhi "
                    "compares synchronous with asynchronous stroking)"
                )
        raise HumanDataError(message, path=source, column=key[-1], row=i + 1)


def _all_true(df: pd.DataFrame, column: str) -> bool:
    if column not in df.columns or len(df) == 0:
        return False
    values = df[column].map(lambda v: str(v).strip().lower())
    return bool(values.isin(("true", "1", "yes")).all())
