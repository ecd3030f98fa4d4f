"""Every public function and method of rhi, called with hostile arguments: None, NaN, ±inf,
negative and huge counts, wrong types, broadcast views of 10⁹ rows, dicts and lists
nested 20 000 deep or containing themselves, junk configuration keys, empty DataFrames.

Each group of the API runs in a child interpreter (hostile_child.py) whose address space
is capped at 6 GiB, with a time limit on each call: every call must return, raise one of
rhi's errors or Python's TypeError / ValueError / LookupError / OSError / MemoryError with a
message, or stop within a second of its time limit (it is interruptible); never die of a
signal (SIGSEGV on a recursive dict, SIGABRT on a 24 GB copy), raise pyo3's
PanicException, or hang. Before, 145 such calls failed (the measurements are in the
child's docstring).

Hypothesis draws the arguments (derandomized: the same calls every run). The test command
runs a bounded number of examples per function; ``RHI_HOSTILE_EXAMPLES=200`` runs more.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.name != "posix", reason="resource limits and SIGALRM are POSIX-only")

CHILD = Path(__file__).with_name("hostile_child.py")
EXAMPLES = int(os.environ.get("RHI_HOSTILE_EXAMPLES", "5"))


@pytest.mark.parametrize("group", ["rhi", "objects", "bci", "io", "stats"])
def test_hostile_arguments_give_a_typed_error_or_a_result(group: str, tmp_path: Path) -> None:
    try:
        run = subprocess.run(
            [sys.executable, str(CHILD), group, str(EXAMPLES)],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=tmp_path,
            env={**os.environ, "TMPDIR": str(tmp_path)},
        )
        out, err, code = run.stdout, run.stderr, run.returncode
    except subprocess.TimeoutExpired as e:
        out = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        err, code = "timed out", None
    calls = [line[5:] for line in out.splitlines() if line.startswith("CALL ")]
    results = [line[7:] for line in out.splitlines() if line.startswith("RESULT ")]
    if not results:
        last = calls[-1] if calls else "(before the first call)"
        pytest.fail(f"the child died (exit {code}) in {last}\nstderr:\n{err[-4000:]}")
    problems = json.loads(results[-1])
    assert calls, "no call was made"
    assert not problems, "\n".join(f"{p['call']}: {p['problem']}" for p in problems)
