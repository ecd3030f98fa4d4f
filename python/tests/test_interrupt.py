"""Ctrl-C from Python: a long sweep, a long trial or a comparison stops promptly with
``KeyboardInterrupt`` (not a ``PanicException``, not after the work is done), and the
interpreter goes on working afterwards.

Each case runs a child interpreter that starts the long call and reports when it has
begun; the test sends SIGINT, as Ctrl-C in a terminal does, and reads what the child
says: the exception it caught and the seconds from the signal to the exception. The
bound is loose for a loaded 2-core machine (the old code ran on for 12-26 s).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery is POSIX-only")

#: The child's preamble: a lab built and warmed before the signal can arrive, and a SIGINT
#: handler that records when the signal came before raising KeyboardInterrupt as Python's
#: default handler does.
PREAMBLE = """
import signal, sys, time
import rhi
received = []
def on_sigint(signum, frame):
    received.append(time.perf_counter())
    raise KeyboardInterrupt
signal.signal(signal.SIGINT, on_sigint)
def report(what):
    print(what, f"{time.perf_counter() - received[0]:.3f}" if received else "nan", flush=True)
"""


def interrupt_child(body: str, after_s: float = 1.0, timeout_s: float = 120.0):
    """Runs PREAMBLE + body in a child interpreter; body prints ``started`` when its long
    call is about to begin. Sends SIGINT ``after_s`` later and returns the child's output
    lines and exit code."""
    code = PREAMBLE + textwrap.dedent(body)
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout is not None
        line = child.stdout.readline()
        assert line.strip() == "started", f"child did not start: {line!r} {child.stderr.read() if child.stderr else ''}"
        time.sleep(after_s)
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=timeout_s)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    return out.split("\n"), err, child.returncode


def caught(lines, err):
    """(what, seconds from the signal) of the child's report line."""
    reports = [line.split() for line in lines if line.startswith(("interrupted", "finished", "other"))]
    assert reports, f"no report from the child; stderr:\n{err}"
    what, seconds = reports[0][0], float(reports[0][1])
    return what, seconds


def test_ctrl_c_stops_a_long_sweep_with_keyboard_interrupt() -> None:
    lines, err, code = interrupt_child(
        """
        rhi.sweep({"seeds": 2}, progress=False)  # builds and caches the lab
        print("started", flush=True)
        try:
            rhi.sweep({"seeds": 2000}, progress=False)
            report("finished")
        except KeyboardInterrupt:
            report("interrupted")
        except BaseException as e:
            report("other"); print(type(e).__name__, e, flush=True)
        # The interpreter and the lab still work.
        table = rhi.sweep({"seeds": 1}, progress=False)
        print("after", len(table), flush=True)
        """
    )
    what, seconds = caught(lines, err)
    assert what == "interrupted", (lines, err)
    assert seconds < 2.0, f"KeyboardInterrupt {seconds} s after SIGINT"
    assert any(line.startswith("after ") and int(line.split()[1]) > 0 for line in lines), lines
    assert "PanicException" not in err
    assert code == 0, err


def test_ctrl_c_stops_a_long_trial_in_its_world_simulation() -> None:
    # A 600 s trial with the physics integrated at every step (holding off, SPEC.md §3):
    # its world stream alone takes several seconds to simulate. With holding on the whole
    # trial runs in about 0.5 s, before the SIGINT 1 s after "started".
    lines, err, code = interrupt_child(
        """
        lab = rhi.Lab({"trial": {"duration_s": 600.0}, "world": {"physics": {"holding": False}}})
        print("started", flush=True)
        try:
            lab.run_trial(25.0, record=False)
            report("finished")
        except KeyboardInterrupt:
            report("interrupted")
        # The interrupted stream was not cached: the cache holds nothing.
        print("cached", lab.stream_cache["streams"], flush=True)
        """
    )
    what, seconds = caught(lines, err)
    assert what == "interrupted", (lines, err)
    assert seconds < 2.0, f"KeyboardInterrupt {seconds} s after SIGINT"
    assert "cached 0" in lines, lines
    assert code == 0, err


def test_ctrl_c_stops_a_comparison() -> None:
    lines, err, code = interrupt_child(
        """
        lab = rhi.Lab()
        print("started", flush=True)
        try:
            rhi.compare(lab=lab, seeds=200)
            report("finished")
        except KeyboardInterrupt:
            report("interrupted")
        """
    )
    what, seconds = caught(lines, err)
    assert what == "interrupted", (lines, err)
    assert seconds < 2.0, f"KeyboardInterrupt {seconds} s after SIGINT"
    assert code == 0, err


def test_an_uncaught_ctrl_c_ends_the_script_like_python_does(tmp_path: Path) -> None:
    script = tmp_path / "long.py"
    script.write_text("import rhi\nprint('started', flush=True)\nrhi.sweep({'seeds': 2000}, progress=False)\n")
    # A test runner started in the background by a non-interactive shell (`cmd &`) has
    # SIGINT ignored, and a child inherits that: Python then installs no handler and the
    # signal is lost. The child starts with SIGINT at its default, as from a terminal.
    child = subprocess.Popen(
        [sys.executable, str(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert child.stdout is not None and child.stdout.readline().strip() == "started"
    time.sleep(2.0)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert "KeyboardInterrupt" in err, err
    assert "PanicException" not in err
    # Python exits with 1 after an uncaught KeyboardInterrupt traceback (or -SIGINT / 130
    # where it re-raises the signal); never 0, never a crash signal.
    assert child.returncode in (1, 130, -signal.SIGINT), (child.returncode, err)


#: Every long call that takes a KeyboardInterrupt: the setup (run before "started") and the
#: call. Before, each of these ran to its end (15-20 s and more) before Python saw the
#: signal; a `Lab` with many `learn.samples` and `fit_hyperparameters` spend seconds in one
#: factorisation, which cannot poll, so they raise at once and let it end in the background.
LONG_CALLS = {
    "World.run": ("w = rhi.World()", "w.run(10**6)"),
    "BodyEstimator.run": (
        "import numpy as np\n"
        "gp = rhi.Lab({'trial': {'duration_s': 1.0, 'settle_s': 0.5}}).gp\n"
        "est = rhi.BodyEstimator('calibrated', model=gp)\n"
        # Long enough to outlast the interrupt's 0.5 s on a fast machine: 400 000 steps
        # took 0.68 s and once finished first; 10^6 take 1.3–1.5 s (≈ 400 MB of trace).
        "joints = np.zeros((1_000_000, 3))",
        "est.run({'joints': joints})",
    ),
    "BodyEstimator.time_run": (
        "import numpy as np\n"
        "gp = rhi.Lab({'trial': {'duration_s': 1.0, 'settle_s': 0.5}}).gp\n"
        "est = rhi.BodyEstimator('calibrated', model=gp)",
        "est.time_run({'joints': np.zeros((240, 3))}, np.zeros(3), repeats=10**6)",
    ),
    "GaussianProcess.fit_hyperparameters": (
        "import numpy as np\n"
        "rng = np.random.default_rng(0); X = rng.normal(size=(2500, 3)); Y = rng.normal(size=(2500, 2))\n"
        "gp = rhi.GaussianProcess(length_scales=1.0, signal_variance=1.0, noise_variance=0.1)",
        "gp.fit_hyperparameters(X, Y)",
    ),
    "Lab.time_trial": (
        "lab = rhi.Lab({'trial': {'duration_s': 1.0, 'settle_s': 0.5}})",
        "lab.time_trial(15.0, repeats=10**6)",
    ),
    "Lab() learning g_v": ("pass", "rhi.Lab({'learn': {'samples': 6000}})"),
}


@pytest.mark.parametrize("name", sorted(LONG_CALLS))
def test_ctrl_c_stops_every_long_call_within_a_fraction_of_a_second(name: str) -> None:
    setup, call = LONG_CALLS[name]
    lines, err, code = interrupt_child(
        f"""
{setup}
print("started", flush=True)
try:
    {call}
    report("finished")
except KeyboardInterrupt:
    report("interrupted")
except BaseException as e:
    report("other"); print(type(e).__name__, e, flush=True)
""",
        after_s=0.5,
    )
    what, seconds = caught(lines, err)
    assert what == "interrupted", (name, lines, err)
    # The calls poll every tick, every 256 estimator steps or every loss evaluation, or
    # (the factorisations) do not wait at all: measured 1-60 ms on a loaded 2-core
    # machine; the bound leaves room for the load.
    assert seconds < 0.5, f"{name}: KeyboardInterrupt {seconds} s after SIGINT"
    assert "PanicException" not in err
    assert code == 0, err
