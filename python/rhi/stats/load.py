"""Loading and validating a human rubber-hand experiment.

Two tables describe one experiment, each a CSV file or a pandas DataFrame. Both carry
the participant and the design's *factors* (condition columns named by ``factors=``;
default ``distance_cm`` and, where present, ``synchrony``; see ``rhi.stats.factors``).
Either table may be absent: a study that only localised the hands, or only asked the
questionnaire, is analysed as far as its data go.

``localisations``, long format (one row per pointing response)
    ``participant``, the factors (``distance_cm``: distance between the real and the
    rubber index finger), ``phase`` (``pre`` or ``post`` stimulation), ``hand``
    (``real`` or ``rubber``: which finger was localised; without the column every
    response is of the real hand), ``trial`` (repetition number, a non-negative
    integer; without the column the responses are numbered in file order) and
    ``position_mm`` (the pointed position on the horizontal line, in mm). Orient the
    line so that positive values point from the real toward the rubber hand: then a
    positive proprioceptive drift is a drift toward the rubber hand, as in the paper's
    Table I, and a negative visual drift is a drift of the seen rubber hand toward the
    real one.

``localisations``, wide format (one row per participant and condition)
    ``participant``, the factors, and one column per response named
    ``<phase>_<hand>_<trial>`` (``pre_real_1`` … ``post_rubber_10``). The hand may be
    left out (``pre_1``, ``post_3``: the real hand), and so may the trial (``pre_real``
    alone is trial 1). Other headers are renamed with ``columns=``.

``questionnaire``, long format (one row per answer)
    ``participant``, the factors, ``statement`` (``S1`` … ``S10`` in the paper) and
    ``score``.

``questionnaire``, wide format (one row per questionnaire)
    ``participant``, the factors and one column per statement: those named by
    ``illusion=``/``control=``, or else every column named like a statement (letters
    then a number: ``S1``, ``Q10``, ``item_3``).

Names: ``columns={"subject": "participant", "x_mm": "position_mm"}`` renames a lab's
columns to rhi's (the keys are the file's names), in both tables.

The questionnaire's scale (``score_range``) should be given, e.g. ``(1, 7)`` for a
7-point Likert scale or ``(-100, 100)`` for the paper's; without it the scale is
inferred from the scores, with a ``ScoreRangeWarning`` naming the scale chosen.

Missing responses follow one policy, ``missing=`` (see ``rhi.stats.missing``):
``"error"`` (default), ``"drop-response"`` or ``"drop-participant"``.

The loaders find the format themselves and say which in the table's
``attrs["format"]`` (and ``HumanExperiment.formats``); wide tables are turned into
the long form. Extra columns are kept and ignored by the analysis (e.g. ``synthetic``).
Every problem is reported as a ``HumanDataError`` that names the file, the column
and the row.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike

from .._rhi import RhiError
from .factors import DEFAULT_FACTORS, SYNCHRONY_LEVELS, check_factors, normalise_synchrony
from .missing import MISSING_COLUMNS, check_policy, describe_missing, empty_missing, warn_missing

__all__ = [
    "HANDS",
    "LOCALISATION_COLUMNS",
    "PAPER_SCORE_RANGE",
    "PHASES",
    "QUESTIONNAIRE_COLUMNS",
    "SCORE_SCALES",
    "HumanDataError",
    "HumanExperiment",
    "ScoreRangeWarning",
    "infer_score_range",
    "load_experiment",
    "read_localisations",
    "read_questionnaire",
    "validate_localisations",
    "validate_questionnaire",
    "write_experiment",
]

PathLike = Union[str, "os.PathLike[str]"]
#: A table: the path of a CSV file or a DataFrame.
Source = Union[str, "os.PathLike[str]", pd.DataFrame]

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
#: The questionnaire scales ``infer_score_range`` chooses from, narrowest first:
#: Likert scales (−3..3, 1..5, 1..7, 0..10, 1..10), percentages (0..100) and the paper's
#: −100..100.
SCORE_SCALES: Tuple[Tuple[float, float], ...] = (
    (-3.0, 3.0),
    (1.0, 5.0),
    (1.0, 7.0),
    (-5.0, 5.0),
    (1.0, 9.0),
    (0.0, 10.0),
    (1.0, 10.0),
    (0.0, 100.0),
    (-100.0, 100.0),
)

_DATAFRAME_SOURCE = "<DataFrame>"


class HumanDataError(RhiError, ValueError):
    """Invalid human data: names the file (``path``), the ``column`` and the ``row``.

    ``row`` counts data rows from 1, the header excluded, so in a plain CSV file row *r*
    is on line *r* + 1. ``column`` or ``row`` is ``None`` where the problem is not tied
    to one (a missing column, an empty file). A DataFrame is named ``<DataFrame>`` (or
    ``<localisations DataFrame>``/``<questionnaire DataFrame>`` when given to
    ``load_experiment``).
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


class ScoreRangeWarning(UserWarning):
    """The questionnaire's scale was not given and was inferred from its scores; the
    message names the scale chosen and how to state it."""


@dataclass(frozen=True, eq=False)
class HumanExperiment:
    """A validated human experiment: the two long tables and where they came from.

    Attributes
    ----------
    localisations : pandas.DataFrame
        One row per pointing response (columns ``LOCALISATION_COLUMNS`` with the
        design's factors, plus any extra columns); empty when the study has none.
    questionnaire : pandas.DataFrame
        One row per answer (columns ``QUESTIONNAIRE_COLUMNS`` with the factors);
        empty when the study has none.
    score_range : tuple of float
        The questionnaire scale (lowest, highest) the scores were checked against.
    synthetic : bool
        True for data made by ``rhi.stats.synthetic_experiment`` (or read back from
        its CSV files, which carry a ``synthetic`` column).
    description : str
        What the data are and where they came from.
    factors : tuple of str
        The design's condition columns, in both tables.
    illusion, control : tuple of str or None
        The questionnaire's statement groups (None: the paper's S1–S3 and S4–S10).
    formats : dict
        The format found per table: ``long``, ``wide`` or ``absent``.
    missing : pandas.DataFrame
        The missing values found and what was done with them (columns
        ``rhi.stats.missing.MISSING_COLUMNS`` with the factors after
        ``participant``); empty when nothing was missing.
    missing_policy : str
        The policy the tables were loaded with (``error``, ``drop-response``,
        ``drop-participant``); the analysis uses it unless told otherwise.
    notes : tuple of str
        What the loader assumed (a default hand or trial numbering, an inferred scale).
    """

    localisations: pd.DataFrame
    questionnaire: pd.DataFrame
    score_range: Tuple[float, float] = PAPER_SCORE_RANGE
    synthetic: bool = False
    description: str = ""
    factors: Tuple[str, ...] = DEFAULT_FACTORS
    illusion: Optional[Tuple[str, ...]] = None
    control: Optional[Tuple[str, ...]] = None
    formats: Dict[str, str] = field(default_factory=dict)
    missing: pd.DataFrame = field(default_factory=empty_missing)
    missing_policy: str = "error"
    notes: Tuple[str, ...] = ()

    def to_csv(
        self,
        folder: PathLike,
        *,
        localisations_name: str = "localisations.csv",
        questionnaire_name: str = "questionnaire.csv",
    ) -> Tuple[Path, Path]:
        """Write the two long CSV files into ``folder`` (created if needed); see
        ``write_experiment``."""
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
    """Write ``experiment`` as two long CSV files in ``folder``.

    Returns
    -------
    tuple of pathlib.Path
        The paths of the localisations and the questionnaire file;
        ``load_experiment`` reads them back to equal tables.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    loc_path = out / localisations_name
    q_path = out / questionnaire_name
    experiment.localisations.to_csv(loc_path, index=False)
    experiment.questionnaire.to_csv(q_path, index=False)
    return loc_path, q_path


def read_localisations(
    path: PathLike,
    *,
    factors: Optional[Sequence[str]] = None,
    columns: Optional[Mapping[str, str]] = None,
    missing: str = "error",
) -> pd.DataFrame:
    """Read and validate a localisations CSV, long or wide.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (see the module documentation for the two formats).
    factors : sequence of str, optional
        The design's condition columns (default ``distance_cm`` and, if present,
        ``synchrony``).
    columns : mapping, optional
        The file's column names → rhi's, e.g. ``{"subject": "participant"}``.
    missing : {"error", "drop-response", "drop-participant"}
        What to do with blank responses (see ``rhi.stats.missing``).

    Returns
    -------
    pandas.DataFrame
        The long table; ``attrs["format"]`` is the format found and
        ``attrs["missing"]`` the missing values (one dict each).
    """
    raw = _read_csv(path)
    return validate_localisations(
        raw, factors=factors, source=os.fspath(path), columns=columns, missing=missing
    )


def read_questionnaire(
    path: PathLike,
    *,
    score_range: Optional[Tuple[float, float]] = None,
    factors: Optional[Sequence[str]] = None,
    conditions: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    columns: Optional[Mapping[str, str]] = None,
    missing: str = "error",
) -> pd.DataFrame:
    """Read and validate a questionnaire CSV, long or wide.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.
    score_range : (float, float), optional
        The scale, inclusive (e.g. ``(1, 7)``); scores outside it are errors. Without
        it the scale is inferred (``infer_score_range``) with a
        ``ScoreRangeWarning``.
    factors : sequence of str, optional
        The design's condition columns (``conditions`` is their old name).
    illusion, control : sequence of str, optional
        The statement columns of a wide file.
    columns : mapping, optional
        The file's column names → rhi's.
    missing : {"error", "drop-response", "drop-participant"}
        What to do with blank answers.

    Returns
    -------
    pandas.DataFrame
        The long table, with ``attrs["format"]``, ``attrs["missing"]`` and
        ``attrs["score_range"]``.
    """
    return validate_questionnaire(
        _read_csv(path),
        score_range=score_range,
        factors=factors,
        conditions=conditions,
        illusion=illusion,
        control=control,
        source=os.fspath(path),
        columns=columns,
        missing=missing,
    )


def _table(source: Source, name: str) -> Tuple[pd.DataFrame, str]:
    """The raw table and its name in messages: a CSV file read as text, or a copy of a
    DataFrame."""
    if isinstance(source, pd.DataFrame):
        return source.copy(), f"<{name} DataFrame>"
    if isinstance(source, (str, os.PathLike)):
        return _read_csv(source), os.fspath(source)
    raise TypeError(
        f"{name} must be the path of a CSV file or a pandas DataFrame; got {type(source).__name__}"
    )


def _check_column_map(
    columns: Optional[Mapping[str, str]], tables: Sequence[Tuple[pd.DataFrame, str]]
) -> None:
    """Every key of the map names a column of some table (a typo fails here)."""
    if not columns:
        return
    if not isinstance(columns, Mapping):
        raise TypeError("columns must map the file's column names to rhi's, e.g. {'subject': 'participant'}")
    present = {str(c) for df, _ in tables for c in df.columns}
    absent = [k for k in columns if str(k) not in present]
    if absent:
        names = " and ".join(src for _, src in tables)
        raise HumanDataError(
            f"columns= renames {', '.join(map(repr, absent))}, which no table has; the columns "
            f"are {', '.join(map(repr, sorted(present)))}",
            path=names,
            column=str(absent[0]),
        )


def _rename(df: pd.DataFrame, columns: Optional[Mapping[str, str]], source: str) -> pd.DataFrame:
    """The column map applied to ``df`` (keys it lacks are ignored: the map is for both
    tables)."""
    if not columns:
        return df
    renames = {c: str(columns[str(c)]) for c in df.columns if str(c) in columns}
    out_names = [renames.get(c, str(c)) for c in df.columns]
    clash = sorted({n for n in out_names if out_names.count(n) > 1})
    if clash:
        raise HumanDataError(
            f"after columns= the table has two columns named {clash[0]!r}; rename or drop one",
            path=source,
            column=clash[0],
        )
    return df.rename(columns=renames)


def load_experiment(
    localisations: Optional[Source] = None,
    questionnaire: Optional[Source] = None,
    *,
    factors: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    score_range: Optional[Tuple[float, float]] = None,
    columns: Optional[Mapping[str, str]] = None,
    missing: str = "error",
    description: Optional[str] = None,
) -> HumanExperiment:
    """Load a human experiment from its two tables (each a CSV file or a DataFrame,
    long or wide; either may be None).

    Parameters
    ----------
    localisations : str, os.PathLike or pandas.DataFrame, optional
        The pointing responses (see the module documentation). None: the study has
        none (a questionnaire-only study).
    questionnaire : str, os.PathLike or pandas.DataFrame, optional
        The questionnaire answers. None: the study asked none.
    factors : sequence of str, optional
        The design's condition columns, in both tables (default ``distance_cm`` and,
        if the localisations have one, ``synchrony``).
    illusion, control : sequence of str, optional
        The questionnaire's statement groups (default the paper's S1–S3 and S4–S10),
        kept for the analysis and used to find the statement columns of a wide file.
    score_range : (float, float), optional
        The questionnaire's scale, e.g. ``(1, 7)``. Without it the scale is inferred
        from the scores with a ``ScoreRangeWarning``: give it.
    columns : mapping, optional
        The tables' column names → rhi's, e.g. ``{"subject": "participant",
        "x_mm": "position_mm"}``; every key must be a column of some table.
    missing : {"error", "drop-response", "drop-participant"}
        What to do with missing responses (see ``rhi.stats.missing``); what was
        dropped is in ``HumanExperiment.missing``, announced in a
        ``rhi.stats.MissingDataWarning``.
    description : str, optional
        Free text; by default where the tables came from.

    Returns
    -------
    HumanExperiment

    Raises
    ------
    HumanDataError
        Naming the file, the column and the row of the first problem.

    Notes
    -----
    The experiment is marked synthetic when both files carry a ``synthetic`` column
    that is true on every row (as written by ``HumanExperiment.to_csv`` for
    synthetic data).
    """
    check_policy(missing)
    if localisations is None and questionnaire is None:
        raise TypeError("load_experiment needs the localisations, the questionnaire or both")
    loc_raw = q_raw = None
    tables = []
    if localisations is not None:
        loc_raw, loc_src = _table(localisations, "localisations")
        tables.append((loc_raw, loc_src))
    if questionnaire is not None:
        q_raw, q_src = _table(questionnaire, "questionnaire")
        tables.append((q_raw, q_src))
    _check_column_map(columns, tables)
    if factors is None:
        from .factors import default_factors

        first = _rename(tables[0][0], columns, tables[0][1])
        factors = default_factors(first.columns)
    factors = tuple(check_factors(factors, ()))
    notes: List[str] = []
    parts: List[pd.DataFrame] = []
    if loc_raw is not None:
        loc, loc_missing, loc_notes = _localisations(
            loc_raw, factors=factors, source=loc_src, columns=columns, missing=missing
        )
        notes += loc_notes
        parts.append(loc_missing)
    else:
        loc = _empty_localisations(factors)
    if q_raw is not None:
        q, q_missing, q_notes, scale = _questionnaire(
            q_raw,
            score_range=score_range,
            factors=factors,
            illusion=illusion,
            control=control,
            source=q_src,
            columns=columns,
            missing=missing,
            stacklevel=3,
        )
        notes += q_notes
        parts.append(q_missing)
    else:
        q = _empty_questionnaire(factors)
        scale = _scale(score_range) if score_range is not None else PAPER_SCORE_RANGE
    found = pd.concat([p for p in parts if len(p)], ignore_index=True) if any(len(p) for p in parts) else empty_missing(factors)
    if missing == "drop-participant" and len(found):
        # A participant with a missing value in either table leaves both.
        gone = set(found["participant"].astype(str))
        loc = _without(loc, gone)
        q = _without(q, gone)
        found["action"] = "participant left out of both tables"
    warn_missing(found, missing, "load_experiment")
    synthetic = _all_true(loc, "synthetic") and _all_true(q, "synthetic")
    if synthetic:
        # Written by HumanExperiment.to_csv from a bool column: restore the type.
        loc["synthetic"] = True
        q["synthetic"] = True
    formats = {
        "localisations": loc.attrs.get("format", "absent"),
        "questionnaire": q.attrs.get("format", "absent"),
    }
    if description is None:
        where = []
        if loc_raw is not None:
            where.append(f"{loc_src} ({formats['localisations']} format)")
        if q_raw is not None:
            where.append(f"{q_src} ({formats['questionnaire']} format)")
        description = "loaded from " + " and ".join(where)
    return HumanExperiment(
        localisations=loc,
        questionnaire=q,
        score_range=scale,
        synthetic=synthetic,
        description=description,
        factors=tuple(factors),
        illusion=None if illusion is None else tuple(map(str, illusion)),
        control=None if control is None else tuple(map(str, control)),
        formats=formats,
        missing=found.reset_index(drop=True),
        missing_policy=missing,
        notes=tuple(notes),
    )


def _without(df: pd.DataFrame, participants: set) -> pd.DataFrame:
    attrs = dict(df.attrs)
    out = df[~df["participant"].astype(str).isin(participants)].reset_index(drop=True)
    out.attrs.update(attrs)
    return out


def _empty_localisations(factors: Sequence[str]) -> pd.DataFrame:
    out = pd.DataFrame({c: pd.Series(dtype=object) for c in ("participant", *factors, "phase", "hand")})
    out["trial"] = pd.Series(dtype=np.int64)
    out["position_mm"] = pd.Series(dtype=float)
    out.attrs["format"] = "absent"
    return out


def _empty_questionnaire(factors: Sequence[str]) -> pd.DataFrame:
    out = pd.DataFrame({c: pd.Series(dtype=object) for c in ("participant", *factors, "statement")})
    out["score"] = pd.Series(dtype=float)
    out.attrs["format"] = "absent"
    return out


_WIDE_RESPONSE = re.compile(r"^(pre|post)(?:_(real|rubber))?(?:_(\d+))?$", re.IGNORECASE)
_STATEMENT_NAME = re.compile(r"^[A-Za-z]+_?\d+$")


def validate_localisations(
    df: pd.DataFrame,
    *,
    factors: Optional[Sequence[str]] = None,
    source: str = _DATAFRAME_SOURCE,
    columns: Optional[Mapping[str, str]] = None,
    missing: str = "error",
) -> pd.DataFrame:
    """Check a localisations table (long or wide) and return a typed long copy.

    Parameters
    ----------
    df : pandas.DataFrame
        The table as read (text or numbers).
    factors : sequence of str, optional
        The design's condition columns (default ``distance_cm`` and, if present,
        ``synchrony``).
    source : str
        The file's name in error messages.
    columns : mapping, optional
        Column names of ``df`` → rhi's.
    missing : {"error", "drop-response", "drop-participant"}
        What to do with blank responses.

    Returns
    -------
    pandas.DataFrame
        Typed: ``participant`` str, ``distance_cm`` float (int when every value is
        whole), ``synchrony`` ``synchronous``/``asynchronous``, other factors numbers
        where every value is one (else text), ``phase``/``hand`` str, ``trial`` int,
        ``position_mm`` float. ``attrs["format"]`` is the format found,
        ``attrs["missing"]`` the missing values and what was done with them (one dict each,
        the columns of ``rhi.stats.missing.MISSING_COLUMNS``).

    Raises
    ------
    HumanDataError
        A required column absent; a missing participant, factor, phase or hand; a
        number that is not finite; ``distance_cm`` ≤ 0; ``phase`` not pre/post;
        ``hand`` not real/rubber; ``trial`` not a non-negative integer; a repeated
        (participant, factors…, phase, hand, trial), naming a column that tells the two
        rows apart (most likely a factor not named); a cell (participant × factors ×
        hand) with one phase only (unless ``missing`` drops it); a blank response under
        ``missing="error"``.
    """
    out, found, notes = _localisations(df, factors=factors, source=source, columns=columns, missing=missing)
    if missing == "drop-participant" and len(found):
        found = found.assign(action="participant left out")
    warn_missing(found, missing, "validate_localisations")
    out.attrs["missing"] = found.to_dict("records")
    return out


def _localisations(
    df: pd.DataFrame,
    *,
    factors: Optional[Sequence[str]],
    source: str,
    columns: Optional[Mapping[str, str]],
    missing: str,
) -> Tuple[pd.DataFrame, pd.DataFrame, List[str]]:
    """The long table, the missing values (policy applied) and the loader's notes."""
    check_policy(missing)
    df = _rename(df, columns, source)
    factors = check_factors(factors, df.columns)
    notes: List[str] = []
    fmt = "long"
    if not ("phase" in df.columns and "position_mm" in df.columns) and any(
        _WIDE_RESPONSE.match(str(c)) for c in df.columns
    ):
        df = _localisations_from_wide(df, factors, source)
        fmt = "wide"
    else:
        df = df.copy()
        df["_row"] = np.arange(1, len(df) + 1)
        df["_column"] = "position_mm"
    if "hand" not in df.columns and "phase" in df.columns:
        df["hand"] = "real"
        notes.append(f"{source}: no hand column; every response is taken as the real hand")
    required = ("participant", *factors, "phase", "hand", "position_mm")
    _require_columns(
        df,
        required,
        source,
        hint=(
            "expected long format (one row per response: participant, factors, phase, hand, "
            "trial, position_mm) or wide format (one row per participant and condition, "
            "columns <phase>_<hand>_<trial> such as pre_real_1); rename a lab's columns with "
            "columns={'their name': 'participant', ...}"
        ),
    )
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    for f in factors:
        out[f] = _factor(out, f, source)
    out["phase"] = _category(out, "phase", PHASES, source)
    out["hand"] = _category(out, "hand", HANDS, source)
    if "trial" not in out.columns:
        out["trial"] = out.groupby(["participant", *factors, "phase", "hand"], sort=False).cumcount() + 1
        notes.append(f"{source}: no trial column; responses are numbered in file order per cell and phase")
    trial = _number(out, "trial", source)
    whole = (trial >= 0) & (trial == np.floor(trial))
    _check(out, "trial", whole, source, "is not a non-negative integer")
    out["trial"] = trial.astype(np.int64)
    _no_duplicates(out, ["participant", *factors, "phase", "hand", "trial"], source, factors)
    blank = _blank(out["position_mm"])
    out["position_mm"] = _cells_finite(out, "position_mm", ~blank, source)
    items = out["phase"] + "_" + out["hand"] + "_" + out["trial"].astype(str)
    found = _missing_rows(out, blank, "localisations", source, factors, items)
    if blank.any() and missing == "error":
        _raise_missing(out, blank, source, "response")
    out = out[~blank].reset_index(drop=True)
    # A drift needs both phases: a cell with only one is an incomplete experiment.
    cell = ["participant", *factors, "hand"]
    phases = out.groupby(cell, sort=False)["phase"].transform("nunique")
    incomplete = (phases < len(PHASES)).to_numpy()
    if incomplete.any():
        i = int(np.flatnonzero(incomplete)[0])
        r = out.iloc[i]
        lacking = [p for p in PHASES if p != r["phase"]]
        where = ", ".join(f"{f} {r[f]}" for f in factors)
        text = (
            f"participant {r['participant']!r}, {where}, hand {r['hand']!r} has "
            f"{r['phase']!r} localisations but no {lacking[0]!r} ones"
        )
        if missing == "error":
            raise HumanDataError(
                text + " (missing='drop-response' leaves the cell without a drift; "
                "missing='drop-participant' leaves the participant out)",
                path=source,
                column="phase",
                row=int(out["_row"].iloc[i]),
            )
        cells = out.loc[incomplete, cell + ["phase"]].drop_duplicates()
        other = cells["phase"].map(lambda p: "post" if p == "pre" else "pre")
        extra = cells.assign(
            table="localisations",
            source=source,
            item=(other + "_" + cells["hand"] + " (every trial)").to_numpy(),
            column="phase",
            row=None,
            action="cell has no drift (one phase only)",
        )
        found = pd.concat([found, extra[found.columns]], ignore_index=True)
        if missing == "drop-response":
            out = out[~incomplete].reset_index(drop=True)
    if missing == "drop-participant" and len(found):
        out = _without(out, set(found["participant"].astype(str)))
    out = out.drop(columns=["_row", "_column"]).reset_index(drop=True)
    out.attrs["format"] = fmt
    out.attrs["source"] = source
    return out, found, notes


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
        phase = m.group(1).lower()
        hand = (m.group(2) or "real").lower()
        trial = int(m.group(3) or 1)
        part = df[ids].copy()
        part["phase"], part["hand"], part["trial"] = phase, hand, trial
        part["position_mm"] = df[c].to_numpy()
        part["_row"] = np.arange(1, len(df) + 1)
        part["_column"] = str(c)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def _check_ids(df: pd.DataFrame, factors: Sequence[str], source: str) -> None:
    """Participant and factors of a wide file, checked on its own rows."""
    _text(df, "participant", source)
    for f in factors:
        _factor(df, f, source)


def _blank(values: pd.Series) -> np.ndarray:
    """Where a response or score was not given: NaN, None or a blank cell."""
    return values.map(lambda v: v is None or (isinstance(v, float) and np.isnan(v)) or str(v).strip() == "").to_numpy(dtype=bool)


def _cells_finite(out: pd.DataFrame, column: str, given: np.ndarray, source: str) -> pd.Series:
    """The given cells as floats (NaN where blank); a cell that is not a finite number is
    a ``HumanDataError`` naming the file's own column and row."""
    raw = out[column]
    if pd.api.types.is_numeric_dtype(raw) and not pd.api.types.is_bool_dtype(raw):
        values = raw.astype(float).to_numpy()
    else:
        values = pd.to_numeric(raw.map(lambda v: str(v).strip()), errors="coerce").to_numpy(dtype=float)
    bad = given & ~np.isfinite(values)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HumanDataError(
            f"{raw.iloc[i]!r} is not a finite number",
            path=source,
            column=str(out["_column"].iloc[i]),
            row=int(out["_row"].iloc[i]),
        )
    return pd.Series(np.where(given, values, np.nan), index=out.index)


def _missing_rows(
    out: pd.DataFrame,
    blank: np.ndarray,
    table: str,
    source: str,
    factors: Sequence[str],
    items: pd.Series,
) -> pd.DataFrame:
    rows = out.loc[blank]
    found = pd.DataFrame(
        {
            "table": table,
            "source": source,
            "participant": rows["participant"].to_numpy(),
            **{f: rows[f].to_numpy() for f in factors},
            "item": items[blank].to_numpy(),
            "column": rows["_column"].to_numpy(),
            "row": rows["_row"].to_numpy(),
            "action": "left out (missing='drop-response')",
        }
    )
    cols = list(MISSING_COLUMNS)
    cols[3:3] = list(factors)
    return found[cols] if len(found) else empty_missing(factors)


def _raise_missing(out: pd.DataFrame, blank: np.ndarray, source: str, what: str) -> None:
    i = int(np.flatnonzero(blank)[0])
    n = int(blank.sum())
    who = pd.unique(out.loc[blank, "participant"])
    raise HumanDataError(
        f"missing value (a {what} not given); {n} missing in this table, of participant(s) "
        f"{', '.join(map(str, who))}. Choose what to do with them: missing='drop-response' "
        f"(leave each out) or missing='drop-participant' (leave those participants out)",
        path=source,
        column=str(out["_column"].iloc[i]),
        row=int(out["_row"].iloc[i]),
    )


def infer_score_range(scores: ArrayLike) -> Tuple[float, float]:
    """The narrowest scale of ``SCORE_SCALES`` that holds every score.

    Parameters
    ----------
    scores : array_like
        The answers (NaN ignored).

    Returns
    -------
    (float, float)
        The scale; the paper's −100..100 when no scale holds them all (the scores
        outside it are then reported as errors).

    Notes
    -----
    A guess: answers 1–5 on a 7-point scale give 1..5. State the scale with
    ``score_range=`` instead.
    """
    v = np.asarray(scores, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return PAPER_SCORE_RANGE
    lo, hi = float(v.min()), float(v.max())
    for a, b in SCORE_SCALES:
        if a <= lo and hi <= b:
            return (a, b)
    return PAPER_SCORE_RANGE


def _scale(score_range: Tuple[float, float]) -> Tuple[float, float]:
    try:
        lo, hi = float(score_range[0]), float(score_range[1])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"score_range must be (low, high); got {score_range!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"score_range must be two finite numbers, low < high; got {score_range!r}")
    return lo, hi


def validate_questionnaire(
    df: pd.DataFrame,
    *,
    score_range: Optional[Tuple[float, float]] = None,
    factors: Optional[Sequence[str]] = None,
    conditions: Optional[Sequence[str]] = None,
    illusion: Optional[Sequence[str]] = None,
    control: Optional[Sequence[str]] = None,
    source: str = _DATAFRAME_SOURCE,
    columns: Optional[Mapping[str, str]] = None,
    missing: str = "error",
) -> pd.DataFrame:
    """Check a questionnaire table (long or wide) and return a typed long copy.

    Parameters
    ----------
    df : pandas.DataFrame
        The table as read.
    score_range : (float, float), optional
        The scale, inclusive; without it inferred (``infer_score_range``) with a
        ``ScoreRangeWarning``.
    factors : sequence of str, optional
        The design's condition columns (default ``distance_cm`` and, if present,
        ``synchrony``; ``conditions`` is their old name).
    illusion, control : sequence of str, optional
        The statements of a wide table (else every column named like a statement).
    source : str
        The file's name in error messages.
    columns : mapping, optional
        Column names of ``df`` → rhi's.
    missing : {"error", "drop-response", "drop-participant"}
        What to do with blank answers.

    Returns
    -------
    pandas.DataFrame
        Columns ``participant``, the factors, ``statement``, ``score`` (float), with
        ``attrs["format"]``, ``attrs["missing"]`` and ``attrs["score_range"]``.

    Raises
    ------
    HumanDataError
        A required column absent; a score that is not a finite number or lies outside
        the scale; a repeated (participant, factors…, statement); a blank answer under
        ``missing="error"``. Factors are checked as in ``validate_localisations``.
    """
    out, found, _, scale = _questionnaire(
        df,
        score_range=score_range,
        factors=factors,
        conditions=conditions,
        illusion=illusion,
        control=control,
        source=source,
        columns=columns,
        missing=missing,
        stacklevel=3,
    )
    if missing == "drop-participant" and len(found):
        found = found.assign(action="participant left out")
    warn_missing(found, missing, "validate_questionnaire")
    out.attrs["missing"] = found.to_dict("records")
    return out


def _questionnaire(
    df: pd.DataFrame,
    *,
    score_range: Optional[Tuple[float, float]],
    factors: Optional[Sequence[str]],
    illusion: Optional[Sequence[str]],
    control: Optional[Sequence[str]],
    source: str,
    columns: Optional[Mapping[str, str]],
    missing: str,
    conditions: Optional[Sequence[str]] = None,
    stacklevel: int = 3,
) -> Tuple[pd.DataFrame, pd.DataFrame, List[str], Tuple[float, float]]:
    """The long table, the missing values, the notes and the scale."""
    check_policy(missing)
    scale = None if score_range is None else _scale(score_range)
    if conditions is not None:
        if factors is not None and tuple(factors) != tuple(conditions):
            raise TypeError("give factors= or its old name conditions=, not both")
        factors = conditions
    df = _rename(df, columns, source)
    factors = check_factors(factors, df.columns)
    notes: List[str] = []
    fmt = "long"
    if not ("statement" in df.columns and "score" in df.columns):
        df = _questionnaire_from_wide(df, factors, illusion, control, source)
        fmt = "wide"
    else:
        df = df.copy()
        df["_row"] = np.arange(1, len(df) + 1)
        df["_column"] = "score"
    required = ("participant", *factors, "statement", "score")
    _require_columns(df, required, source)
    out = df.copy()
    out["participant"] = _text(out, "participant", source)
    for f in factors:
        out[f] = _factor(out, f, source)
    out["statement"] = _text(out, "statement", source)
    _no_duplicates(out, ["participant", *factors, "statement"], source, factors)
    blank = _blank(out["score"])
    score = _cells_finite(out, "score", ~blank, source)
    if scale is None:
        scale = infer_score_range(score.to_numpy())
        note = (
            f"{source}: score_range not given; inferred {scale[0]:g}..{scale[1]:g} from the "
            f"scores (observed {np.nanmin(score.to_numpy()) if (~blank).any() else float('nan'):g}.."
            f"{np.nanmax(score.to_numpy()) if (~blank).any() else float('nan'):g}); state the scale "
            f"with score_range=(low, high), e.g. (1, 7) for a 7-point Likert scale"
        )
        notes.append(note)
        warnings.warn(note, ScoreRangeWarning, stacklevel=stacklevel + 1)
    lo, hi = scale
    inside = ~(~blank & ((score < lo) | (score > hi)).to_numpy())
    if not inside.all():
        i = int(np.flatnonzero(~inside)[0])
        raise HumanDataError(
            f"{out['score'].iloc[i]!r} is outside the scale {lo:g}..{hi:g}",
            path=source,
            column=str(out["_column"].iloc[i]),
            row=int(out["_row"].iloc[i]),
        )
    out["score"] = score.to_numpy()
    found = _missing_rows(out, blank, "questionnaire", source, factors, out["statement"])
    if blank.any() and missing == "error":
        _raise_missing(out, blank, source, "answer")
    out = out[~blank]
    if missing == "drop-participant" and len(found):
        out = _without(out, set(found["participant"].astype(str)))
    out = out.drop(columns=["_row", "_column"]).reset_index(drop=True)
    out.attrs["format"] = fmt
    out.attrs["source"] = source
    out.attrs["score_range"] = scale
    return out, found, notes, scale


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
    return pd.concat(parts, ignore_index=True)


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
