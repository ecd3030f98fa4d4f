"""Argument checks shared by the Python layer: an argument of the wrong kind raises
``TypeError`` naming the argument and what it must be, before any work (instead of an
``AttributeError`` from deep inside pandas or Dask)."""

from __future__ import annotations

import collections.abc
import functools
import inspect
import math
import typing
from typing import Any, Callable, Dict, Tuple, TypeVar

import pandas as pd

F = TypeVar("F", bound=Callable[..., Any])

#: The classes whose arguments are checked (an annotation of exactly one of them, or
#: Optional of it); a union with other kinds (a path or a frame) is left to the function.
CHECKED: Tuple[type, ...] = (pd.DataFrame, pd.Series)


def _checked_class(hint: Any, extra: Tuple[type, ...]) -> Any:
    """The class an argument annotated `hint` must be an instance of (a DataFrame, a
    Series, a class of `extra`, a Mapping, or `int` for which only a non-finite float is
    refused), or None for an annotation that is not checked."""
    classes = CHECKED + extra
    if typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) != 1:
            return None
        hint = args[0]
    if typing.get_origin(hint) is collections.abc.Mapping:
        return collections.abc.Mapping
    if hint is int:
        return int
    if isinstance(hint, type) and issubclass(hint, classes):
        return hint
    return None


def _refusal(func: Callable[..., Any], name: str, cls: Any, value: Any) -> Exception | None:
    if cls is int:
        # Only what int() cannot take: an integer-valued float or a numpy integer works.
        if isinstance(value, float) and not math.isfinite(value):
            return ValueError(f"{func.__name__}(): `{name}` must be an integer, got {value}")
        return None
    if cls is collections.abc.Mapping:
        # Anything with items() reads as a mapping (a dict, a DataFrame's columns).
        if callable(getattr(value, "items", None)):
            return None
    elif isinstance(value, cls):
        return None
    what = "a mapping (a dict)" if cls is collections.abc.Mapping else (
        f"a {cls.__module__.split('.')[0]}.{cls.__name__}"
    )
    return TypeError(f"{func.__name__}(): `{name}` must be {what}, got {type(value).__name__}")


def typed_arguments(func: F, extra: Tuple[type, ...] = ()) -> F:
    """``func`` checking, at each call, that every argument annotated with a DataFrame,
    a Series, a Mapping (or a class of ``extra``) is one (``None`` passes where the
    annotation is Optional), and that one annotated ``int`` is not a NaN or an infinity; a
    wrong kind raises ``TypeError``, a non-finite count ``ValueError``, naming the
    argument."""
    try:
        hints = typing.get_type_hints(func)
    except Exception:  # noqa: BLE001 - an annotation that cannot be resolved is not checked
        return func
    signature = inspect.signature(func)
    checked: Dict[str, Any] = {}
    for name in signature.parameters:
        cls = _checked_class(hints.get(name), extra)
        if cls is not None:
            checked[name] = (cls, typing.get_origin(hints[name]) is typing.Union)
    if not checked:
        return func

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            bound = signature.bind_partial(*args, **kwargs)
        except TypeError as e:
            raise TypeError(f"{func.__name__}(): {e}") from None
        for name, (cls, optional) in checked.items():
            if name not in bound.arguments:
                continue
            value = bound.arguments[name]
            if value is None and optional:
                continue
            refusal = _refusal(func, name, cls, value)
            if refusal is not None:
                raise refusal
        return func(*args, **kwargs)

    return typing.cast(F, wrapper)


def check_client(client: Any, name: str = "client") -> None:
    """``TypeError`` unless ``client`` is None or looks like a ``dask.distributed.Client``
    (it has ``submit`` and ``scatter``)."""
    if client is None:
        return
    if not (callable(getattr(client, "submit", None)) and callable(getattr(client, "scatter", None))):
        raise TypeError(
            f"`{name}` must be a dask.distributed.Client (or None to run here), "
            f"got {type(client).__name__}"
        )
