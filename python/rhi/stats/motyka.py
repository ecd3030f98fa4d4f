"""Reader for the questionnaire of Motyka & Litwin (2019), a published rubber-hand study.

"Proprioceptive accuracy and degree of visuo-proprioceptive discrepancy do not influence
the strength of the rubber hand illusion": 50 participants, between-subject distance of
the hands (group ``C`` = 8 cm, ``F`` = 24 cm), within-subject synchronous and
asynchronous stroking, six statements on a Likert scale −3..3 (Q1–Q3 illusion, Q4–Q6
control). The raw file is wide: one row per participant, columns ``ID``, ``Gr``, ``age``,
``sex``, ``Q1_syn`` … ``Q6_syn``, ``Q1_asyn`` … ``Q6_asyn``.

``read_motyka2019_questionnaire`` turns it into the tidy questionnaire form of
``rhi.stats.load`` with a second factor, ``synchrony``
(``synchronous`` or ``asynchronous``, the words of the rest of rhi), so that
``rhi.stats.illusion_index`` computes the study's illusion strength with
``illusion=MOTYKA2019_ILLUSION, control=MOTYKA2019_CONTROL,
factors=MOTYKA2019_CONDITIONS``; distance varies between participants, synchrony within
(a mixed design: ``rhi.stats.rm_anova`` runs ``pingouin.mixed_anova`` on it).
"""

from __future__ import annotations

import os
from typing import Dict, Tuple

import numpy as np
import pandas as pd

from .load import HumanDataError, PathLike, _read_csv, _require_columns, validate_questionnaire

__all__ = [
    "MOTYKA2019_CONDITIONS",
    "MOTYKA2019_CONTROL",
    "MOTYKA2019_DISTANCE_CM",
    "MOTYKA2019_ILLUSION",
    "MOTYKA2019_SCORE_RANGE",
    "read_motyka2019_questionnaire",
]

#: Illusion statements of Motyka & Litwin (2019).
MOTYKA2019_ILLUSION: Tuple[str, ...] = ("Q1", "Q2", "Q3")
#: Control statements of Motyka & Litwin (2019).
MOTYKA2019_CONTROL: Tuple[str, ...] = ("Q4", "Q5", "Q6")
#: Their Likert scale.
MOTYKA2019_SCORE_RANGE: Tuple[float, float] = (-3.0, 3.0)
#: Distance between the real and the rubber hand of each group, cm.
MOTYKA2019_DISTANCE_CM: Dict[str, int] = {"C": 8, "F": 24}
#: The condition columns of the tidy table (besides ``participant``).
MOTYKA2019_CONDITIONS: Tuple[str, ...] = ("distance_cm", "synchrony")

_STROKING = {"syn": "synchronous", "asyn": "asynchronous"}


def read_motyka2019_questionnaire(path: PathLike) -> pd.DataFrame:
    """Read the wide questionnaire file into the tidy form.

    Returns columns ``participant`` (the ``ID``, as text), ``distance_cm`` (8 or 24),
    ``synchrony`` (``synchronous``/``asynchronous``), ``statement`` (``Q1`` … ``Q6``),
    ``score`` (−3..3) and ``group`` (``C``/``F``), sorted by participant (numerically),
    synchrony (synchronous first) and statement. Errors (``HumanDataError``) name the file, the wide column and the
    row.
    """
    name = os.fspath(path)
    raw = _read_csv(path)
    items = [f"Q{i}_{s}" for s in _STROKING for i in range(1, 7)]
    _require_columns(raw, ("ID", "Gr", *items), name)
    ids = raw["ID"].map(lambda v: str(v).strip())
    for i, v in enumerate(ids):
        if v == "":
            raise HumanDataError("missing value", path=name, column="ID", row=i + 1)
    dup = ids.duplicated().to_numpy()
    if dup.any():
        i = int(np.flatnonzero(dup)[0])
        what = f"participant {ids.iloc[i]!r} occurs twice"
        raise HumanDataError(what, path=name, column="ID", row=i + 1)
    groups = raw["Gr"].map(lambda v: str(v).strip())
    for i, g in enumerate(groups):
        if g not in MOTYKA2019_DISTANCE_CM:
            what = f"{g!r} is not a group ({', '.join(MOTYKA2019_DISTANCE_CM)})"
            raise HumanDataError(what, path=name, column="Gr", row=i + 1)
    lo, hi = MOTYKA2019_SCORE_RANGE
    rows = []
    for item in items:
        text = raw[item].map(lambda v: str(v).strip())
        values = pd.to_numeric(text, errors="coerce").astype(float).to_numpy()
        bad = ~(np.isfinite(values) & (values >= lo) & (values <= hi))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            what = f"{raw[item].iloc[i]!r} is not a score in {lo:g}..{hi:g}"
            raise HumanDataError(what, path=name, column=item, row=i + 1)
        statement, stroking = item.split("_")
        rows.append(
            pd.DataFrame(
                {
                    "participant": ids.to_numpy(),
                    "distance_cm": groups.map(MOTYKA2019_DISTANCE_CM).to_numpy(),
                    "synchrony": _STROKING[stroking],
                    "statement": statement,
                    "score": values,
                    "group": groups.to_numpy(),
                }
            )
        )
    tidy = pd.concat(rows, ignore_index=True)
    order = tidy["participant"].map(lambda v: (0, int(v), "") if v.isdigit() else (1, 0, v))
    sync_first = tidy["synchrony"] != "synchronous"
    tidy = tidy.assign(_order=order, _sync=sync_first).sort_values(
        ["_order", "_sync", "statement"], kind="stable"
    )
    tidy = tidy.drop(columns=["_order", "_sync"]).reset_index(drop=True)
    return validate_questionnaire(
        tidy, score_range=MOTYKA2019_SCORE_RANGE, conditions=MOTYKA2019_CONDITIONS, source=name
    )
