"""Property-based tests of the loaders through the bindings: a study file
(``rhi.load_study``, TOML read by Rust), a URDF (``rhi.World(config={"urdf": path})``)
and the human-data CSV files (``rhi.stats.read_localisations``), on arbitrary and mutated
input. Whatever the input, the call returns or raises a typed :class:`rhi.RhiError`
naming the file; never a ``PanicException``, a bare ``OSError``/``ValueError`` of a
library, or a crash. The Rust side has the same properties with proptest and bolero
(``crates/*/tests/*_fuzz.rs``).
"""

from __future__ import annotations

import atexit
import itertools
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rhi

REPO = Path(__file__).resolve().parents[2]
UR5 = (REPO / "crates" / "rhi-sim" / "assets" / "ur5.urdf").read_text()

_counter = itertools.count()
_DIR = Path(tempfile.mkdtemp(prefix="rhi-hypothesis-"))
# The folder goes when the worker does (the examples' files are removed as they are read).
atexit.register(shutil.rmtree, _DIR, ignore_errors=True)

SETTINGS = settings(
    max_examples=60,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

TOKENS = [
    "-1", "0", "1e308", "nan", "inf", "-inf", "18446744073709551616", "1000000000000",
    "100000", '""', "[]", "{}", "=", "\n", '"', "<", "/>", "</joint>", "é", "\x00",
]


def _file(data: bytes, suffix: str) -> Path:
    path = _DIR / f"input-{next(_counter)}{suffix}"
    path.write_bytes(data)
    return path


@st.composite
def mutated(draw: st.DrawFn, seed: str) -> bytes:
    """``seed`` with a few random edits: replace, insert a token, delete, truncate."""
    doc = seed.encode()
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.integers(0, 3))
        at = draw(st.integers(0, len(doc)))
        if op == 0 and at < len(doc):
            doc = doc[:at] + bytes([draw(st.integers(32, 126))]) + doc[at + 1 :]
        elif op == 1:
            doc = doc[:at] + draw(st.sampled_from(TOKENS)).encode() + doc[at:]
        elif op == 2:
            doc = doc[:at] + doc[at + draw(st.integers(0, 40)) :]
        else:
            doc = doc[:at]
    return doc


_study_entry = st.tuples(
    st.sampled_from(
        ["grid", "world", "world.physics", "world.camera", "learn", "trial", "estimator",
         "compare", "bogus"]
    ),
    st.sampled_from(
        ["seeds", "first_seed", "distances_cm", "dt_s", "sensor_rate_hz", "width_px",
         "samples", "duration_s", "b1", "stimulation_s", "seed", "nonsense"]
    ),
    st.one_of(
        st.integers(min_value=-(2**70), max_value=2**70).map(str),
        st.floats(allow_nan=False, allow_infinity=False).map(repr),
        st.sampled_from(["nan", "inf", "-inf", "true", '"x"', "[]", "[1.0, -2.0]"]),
    ),
)


def _study_text(entries: list) -> bytes:
    return "".join(f"[{s}]\n{k} = {v}\n" for s, k, v in entries).encode()


def _check_study(data: bytes) -> None:
    path = _file(data, ".toml")
    try:
        config = rhi.load_study(path)
    except rhi.RhiError as e:
        # ConfigError for a bad value or key, LogError for a file that is not UTF-8.
        assert isinstance(e, (rhi.ConfigError, rhi.LogError)), repr(e)
        assert str(path) in str(e), str(e)
    else:
        assert isinstance(config, dict)


@SETTINGS
@given(st.binary(max_size=300))
def test_study_loader_on_arbitrary_bytes(data: bytes) -> None:
    _check_study(data)


@SETTINGS
@given(st.lists(_study_entry, max_size=6))
def test_study_loader_on_random_keys_and_values(entries: list) -> None:
    _check_study(_study_text(entries))


def _check_urdf(data: bytes) -> None:
    path = _file(data, ".urdf")
    try:
        rhi.World({"urdf": os.fspath(path)})
    except rhi.RhiError as e:
        message = str(e)
        # The loader names the file; a robot it read but that does not fit the arm's
        # configuration is named by the `arm.` key (and the joint).
        assert str(path) in message or "arm." in message, message


@SETTINGS
@given(st.binary(max_size=200))
def test_urdf_loader_on_arbitrary_bytes(data: bytes) -> None:
    _check_urdf(data)


@settings(SETTINGS, max_examples=40)
@given(mutated(UR5))
def test_urdf_loader_on_the_ur5_with_random_edits(data: bytes) -> None:
    _check_urdf(data)


LOCALISATIONS = (
    "participant,distance_cm,phase,hand,trial,position_mm\n"
    "p1,15,pre,real,1,3.5\np1,15,post,real,1,9.0\np1,15,pre,rubber,1,140\n"
    "p1,15,post,rubber,1,138\n"
)


@SETTINGS
@given(mutated(LOCALISATIONS))
def test_human_csv_loader_on_mutated_text(data: bytes) -> None:
    text = data.decode("utf-8", errors="replace").encode()
    path = _file(text, ".csv")
    try:
        rhi.stats.read_localisations(path)
    except rhi.stats.HumanDataError as e:
        assert str(path) in str(e), str(e)


def teardown_module() -> None:
    for p in _DIR.iterdir():
        p.unlink()
    _DIR.rmdir()


@pytest.mark.parametrize("text", [LOCALISATIONS])
def test_the_seed_documents_load(text: str) -> None:
    assert len(rhi.stats.read_localisations(_file(text.encode(), ".csv"))) == 4
    rhi.World({"urdf": os.fspath(_file(UR5.encode(), ".urdf"))})
    assert isinstance(rhi.load_study(_file(b"[grid]\nseeds = 2\n", ".toml")), dict)
