"""Argument checks shared by the Python layer: an argument of the wrong kind raises
``TypeError`` naming the argument and what it must be, before any work (instead of an
``AttributeError`` from deep inside pandas or Dask)."""

from __future__ import annotations

import functools
import inspect
import typing
from typing import Any, Callable, Dict, Tuple, TypeVar

import pandas as pd

F = TypeVar("F", bound=Callable[..., Any])

#: The classes whose arguments are checked (an annotation of exactly one of them, or
#: Optional of it); a union with other kinds (a path or a frame) is left to the function.
CHECKED: Tuple[type, ...] = (pd.DataFrame, pd.Series)


def _checked_class(hint: Any, extra: Tuple[type, ...]) -> Any:
    classes = CHECKED + extra
    if isinstance(hint, type) and issubclass(hint, classes):
        return hint
    if typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1 and isinstance(args[0], type) and issubclass(args[0], classes):
            return args[0]
    return None


def typed_arguments(func: F, extra: Tuple[type, ...] = ()) -> F:
    """``func`` checking, at each call, that every argument annotated with a DataFrame,
    a Series (or a class of ``extra``) is one (``None`` passes where the annotation is
    Optional); a wrong kind raises ``TypeError`` naming the argument."""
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
            if not isinstance(value, cls):
                raise TypeError(
                    f"{func.__name__}(): `{name}` must be a {cls.__module__.split('.')[0]}."
                    f"{cls.__name__}, got {type(value).__name__}"
                )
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
