"""Design factors: the condition columns of a human experiment.

A rubber-hand study crosses conditions (the distance between the hands, synchronous or
asynchronous stroking, a hand position, …). In ``rhi.stats`` they are *factors*:
columns named by the user (``factors=[...]``) that every table carries, from the loaded
files through the per-participant measures, the exclusion, the tests and the report.

Two factors are known by name:

- ``distance_cm``: a positive number of cm (checked as such);
- ``synchrony``: the stroking, with the names and aliases of the rest of rhi (Rust's
  ``Synchrony``: ``synchronous``/``asynchronous``, also ``sync``/``async``; any case).
  Values are normalised to ``synchronous``/``asynchronous``, as in the robot's trial
  table, so human and robot rows join on the same words.

Without ``factors=``, the loaders take ``distance_cm`` and, where the file has one, a
``synchrony`` column.
"""

from __future__ import annotations

from typing import Dict, Iterable, Optional, Sequence, Tuple

__all__ = [
    "DEFAULT_FACTORS",
    "SYNCHRONY_ALIASES",
    "SYNCHRONY_LEVELS",
    "default_factors",
    "normalise_synchrony",
]

#: The paper's one factor.
DEFAULT_FACTORS: Tuple[str, ...] = ("distance_cm",)
#: Levels of the ``synchrony`` factor (the robot's trial table uses the same words).
SYNCHRONY_LEVELS: Tuple[str, ...] = ("synchronous", "asynchronous")
#: Accepted spellings (lower-cased) → level; the aliases of Rust's ``Synchrony``.
SYNCHRONY_ALIASES: Dict[str, str] = {
    "synchronous": "synchronous",
    "sync": "synchronous",
    "asynchronous": "asynchronous",
    "async": "asynchronous",
}


def normalise_synchrony(value: object) -> Optional[str]:
    """``synchronous``/``asynchronous`` for any accepted spelling, None otherwise."""
    return SYNCHRONY_ALIASES.get(str(value).strip().lower())


def default_factors(columns: Iterable[str]) -> Tuple[str, ...]:
    """The factors assumed when none are named: ``distance_cm`` and, if present,
    ``synchrony``."""
    cols = set(map(str, columns))
    out = list(DEFAULT_FACTORS)
    if "synchrony" in cols:
        out.append("synchrony")
    return tuple(out)


def check_factors(factors: Optional[Sequence[str]], columns: Iterable[str]) -> Tuple[str, ...]:
    """``factors`` as a tuple (the default when None), checked: distinct names, not one
    of the columns every table has."""
    if factors is None:
        return default_factors(columns)
    if isinstance(factors, str):
        factors = (factors,)
    out = tuple(str(f) for f in factors)
    if len(set(out)) != len(out):
        raise ValueError(f"factors repeat a name: {', '.join(out)}")
    reserved = {"participant", "phase", "hand", "trial", "position_mm", "statement", "score"}
    clash = [f for f in out if f in reserved]
    if clash:
        raise ValueError(f"{', '.join(clash)} cannot be a factor (a column every table has)")
    return out
