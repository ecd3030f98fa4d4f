"""The child interpreter of test_hostile_arguments.py: calls every public function of one
group of rhi's API with arguments that hypothesis draws from hostile values, one call at a
time, and prints one JSON line per call that did not return or raise an ordinary error.

Run as ``python hostile_child.py GROUP EXAMPLES``. The address space is capped at 6 GiB
first (``resource.setrlimit``), so that an allocation rhi should have refused fails here
instead of taking the machine's memory. Each call has a time limit: an interval timer
raises ``CallTimedOut`` (from the signal handler, as Ctrl-C raises KeyboardInterrupt) once
the call has run ``LIMIT_S``; a call that takes it within ``GRACE_S`` was interruptible and
counts as returned. A call that ignores it is stopped by ``faulthandler``'s watchdog, which
prints every thread's traceback and exits the child (the parent reports the last call
started). A signal (SIGSEGV, SIGABRT) ends the child the same way.

Before each call the child prints ``CALL <target> <arguments>`` and flushes, so the parent
names the call that killed it.
"""

from __future__ import annotations

import faulthandler
import inspect
import json
import math
import os
import resource
import signal
import sys
import tempfile
import time
import warnings

resource.setrlimit(resource.RLIMIT_AS, (6 << 30, 6 << 30))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import rhi  # noqa: E402

#: A call's time limit, s, and how soon after it the call must have stopped.
LIMIT_S = 1.0
GRACE_S = 1.0
#: faulthandler's watchdog: a call still running this long after it started is a hang.
HANG_S = LIMIT_S + GRACE_S + 10.0

#: What a call may raise: rhi's own errors, and Python's for a wrong type or value, a file
#: that cannot be read, a request above a limit (a MemoryError is rhi.ResourceError's base
#: too), or a lookup of an unknown name. Anything else (AttributeError, OverflowError
#: without a name, SystemError, pyo3's PanicException, …) is reported.
#: Python's RecursionError is allowed for the pure-Python functions of rhi.stats, whose
#: arguments Python itself recurses into (a repr, a comparison) 20 000 levels deep.
ALLOWED = (rhi.RhiError, TypeError, ValueError, LookupError, OSError, MemoryError, RecursionError)


class CallTimedOut(Exception):
    """Raised in the main thread by the interval timer."""


def _alarm(signum, frame):
    raise CallTimedOut


signal.signal(signal.SIGALRM, _alarm)


def _recursive_dict():
    d: dict = {}
    d["grid"] = d
    return d


def _recursive_list():
    items: list = []
    items.append(items)
    return items


def _deep(depth: int):
    d: dict = {}
    node = d
    for _ in range(depth):
        node["a"] = {}
        node = node["a"]
    return d


SHORT = {"trial": {"duration_s": 1.0, "settle_s": 0.5}}

#: Values no public function should crash on.
HOSTILE = [
    None, True, False, 0, 1, 2, -1, 3, 2**31, 2**63, 2**64, 10**12, -(10**12), 10**30,
    0.0, -0.0, 0.5, 15.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf,
    "", "x", "both", "sync", "medial", "calibrated", "b1", "end", "likelihood", "\udcff",
    b"\xff", [], {}, (), [[]], [None], [math.nan], [1.0, 2.0, 3.0], [15.0, 15.0],
    {"": None}, {"seeds": 10**12}, {"grid": {"seeds": 10**12}}, {"seeds": 1},
    {"trial": {"duration_s": 1e9}}, {"learn": {"samples": 10**6}}, {"b1": [1e300]},
    {"distance_cm": [15.0, math.nan]}, {"distance_cm": [15.0] * 3, "seed": [1]},
    {"joints": np.zeros((3, 3)), "seen_touch": np.array([[0.1, math.nan]] * 3)},
    SHORT, object(), np.float64(math.nan), np.int64(-1), np.uint64(2**64 - 1),
    np.zeros(0), np.zeros(3), np.zeros((2, 3)), np.full(3, math.nan), np.zeros((46, 3)),
    np.broadcast_to(0.0, (10**9, 3)), np.broadcast_to(0.0, (10**10,)),
    np.broadcast_to(0.0, (10**8, 3)), np.zeros(3, dtype=complex), np.array(["a"]),
    np.array([None], dtype=object), np.zeros((2, 2, 2)),
    pd.DataFrame(), pd.DataFrame({"a": [1.0, 2.0]}), pd.Series([1.0, math.nan]),
]


def hostile_values():
    return st.one_of(
        st.sampled_from(range(len(HOSTILE))).map(lambda i: HOSTILE[i]),
        st.sampled_from(["recursive dict", "recursive list", "deep"]).map(
            lambda k: {"recursive dict": _recursive_dict, "recursive list": _recursive_list}.get(
                k, lambda: _deep(20_000)
            )()
        ),
        st.integers(),
        st.floats(),
        # No path separators, dots or `~`: a string taken as an output path stays a file
        # or folder of the child's own temporary working folder.
        st.text(alphabet=st.characters(blacklist_characters="/\\.~"), max_size=6),
    )


def _short(value) -> str:
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails is itself hostile
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."


def _parameters(target) -> list[str]:
    try:
        sig = inspect.signature(target)
    except (TypeError, ValueError):
        return []
    return [
        p.name
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"
    ]


def _functions(module, names) -> list[tuple[str, object]]:
    out = []
    for name in names:
        obj = getattr(module, name, None)
        if callable(obj) and not (isinstance(obj, type) and issubclass(obj, BaseException)):
            out.append((f"{module.__name__}.{name}", obj))
    return out


def _methods(label: str, instance) -> list[tuple[str, object]]:
    out = []
    for name in dir(instance):
        if name.startswith("_"):
            continue
        try:
            attr = getattr(instance, name)
        except Exception:  # noqa: BLE001 - a property that needs a fitted model
            continue
        if callable(attr):
            out.append((f"{label}.{name}", attr))
    return out


def targets(group: str) -> list[tuple[str, object]]:
    """The public callables of one group of the API."""
    if group == "rhi":
        return _functions(rhi, rhi.__all__)
    if group == "objects":
        lab = rhi.Lab(SHORT)
        gp = lab.gp
        out = _methods("GaussianProcess", rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=0.01))
        out += _methods("GaussianProcess(fitted)", gp)
        out += _methods("BodyEstimator", rhi.BodyEstimator("calibrated", model=gp))
        out += _methods("World", rhi.World())
        out += _methods("Lab", lab)
        return out
    if group == "bci":
        out = _functions(rhi.bci, getattr(rhi.bci, "__all__", []))
        model = getattr(rhi.bci, "CausalInference", None)
        if model is not None:
            out += _methods("CausalInference", model())
        return out
    if group == "io":
        return _functions(rhi.io, getattr(rhi.io, "__all__", []))
    if group == "stats":
        return _functions(rhi.stats, rhi.stats.__all__)
    raise SystemExit(f"unknown group {group!r}")


def hostile_calls(label: str, target, examples: int, problems: list[dict]):
    """The hypothesis test calling `target` with drawn arguments, recording problems."""
    names = _parameters(target)
    keywords = (
        st.dictionaries(st.sampled_from(names), hostile_values(), max_size=3)
        if names
        else st.just({})
    )

    @settings(
        max_examples=examples,
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
    )
    @given(
        args=st.lists(hostile_values(), max_size=3),
        kwargs=keywords,
    )
    def call(args, kwargs):
        shown = ", ".join([_short(a) for a in args] + [f"{k}={_short(v)}" for k, v in kwargs.items()])
        print(f"CALL {label}({shown})", flush=True)
        faulthandler.dump_traceback_later(HANG_S, exit=True)
        start = time.monotonic()
        signal.setitimer(signal.ITIMER_REAL, LIMIT_S)
        try:
            target(*args, **kwargs)
        except CallTimedOut:
            late = time.monotonic() - start - LIMIT_S
            if late > GRACE_S:
                problems.append({"call": f"{label}({shown})", "problem": f"stopped {late:.2f} s after its time limit"})
        except ALLOWED as e:
            if not str(e).strip():
                problems.append({"call": f"{label}({shown})", "problem": f"{type(e).__name__} without a message"})
        except BaseException as e:  # noqa: BLE001 - the point of the test
            problems.append({"call": f"{label}({shown})", "problem": f"{type(e).__module__}.{type(e).__name__}: {str(e)[:200]}"})
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            faulthandler.cancel_dump_traceback_later()

    return call


def main() -> None:
    group, examples = sys.argv[1], int(sys.argv[2])
    # Whatever a call writes (an `out=` folder, an `mcap=` log) goes to a folder of its own,
    # removed at the end.
    with tempfile.TemporaryDirectory(prefix="rhi-hostile-") as folder:
        os.chdir(folder)
        warnings.simplefilter("ignore")
        problems: list[dict] = []

        for label, target in targets(group):
            hostile_calls(label, target, examples, problems)()

        os.chdir(tempfile.gettempdir())
    print("RESULT " + json.dumps(problems), flush=True)


if __name__ == "__main__":
    main()
