"""Shared helpers of the Python tests."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _build(what: list, label: str) -> Path:
    """Builds `what` (cargo arguments after `build -q`) in the workspace, once per
    session (one cargo call: after `cargo test --workspace` this reuses its artifacts, with
    the same unified features, instead of rebuilding dependencies per package as
    `cargo run -p` would), and returns the dev profile's folder, respecting
    CARGO_TARGET_DIR."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail(f"cargo not found: {label} cannot be built")
    build = subprocess.run(
        [cargo, "build", "-q", *what], cwd=REPO, capture_output=True, text=True, timeout=1800
    )
    if build.returncode != 0:
        pytest.fail(f"cargo build {' '.join(what)} failed:\n{build.stderr}")
    meta = subprocess.run(
        [cargo, "metadata", "-q", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "debug"


@lru_cache(maxsize=1)
def _examples_dir() -> Path:
    """Every example of the workspace, built; their folder."""
    return _build(["--workspace", "--examples"], "the Rust example binaries") / "examples"


def cargo_example(name: str) -> Path:
    """The path of the workspace's example binary `name`, built if needed."""
    path = _examples_dir() / name
    if not path.is_file():
        pytest.fail(f"example binary {path} was not built")
    return path


@lru_cache(maxsize=1)
def rhi_binary() -> Path:
    """The workspace's `rhi` command (dev profile, as `cargo test --workspace` builds it),
    built if needed."""
    path = _build(["--workspace", "--bins"], "the `rhi` command") / "rhi"
    if not path.is_file():
        pytest.fail(f"the rhi binary {path} was not built")
    return path


def _ci() -> bool:
    return os.environ.get("CI", "").lower() in {"1", "true", "yes"}


def _skip_reason(report) -> str:
    return report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under CI=true a skipped test fails: the data or the package it needs is missing, and
    a missing check must not pass silently (`scripts/test.sh` lists skips with `-rs`
    otherwise). Skips decided by a platform condition (`skipif` marks) stay skips."""
    outcome = yield
    report = outcome.get_result()
    if not (_ci() and report.skipped) or hasattr(report, "wasxfail"):
        return
    if any(mark.name == "skipif" for mark in item.iter_markers()):
        return
    report.outcome = "failed"
    report.longrepr = f"skipped under CI=true, which fails instead: {_skip_reason(report)}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """A whole module skipped at import (`pytest.importorskip` of a test requirement) fails
    under CI=true as well."""
    outcome = yield
    report = outcome.get_result()
    if _ci() and report.skipped:
        report.outcome = "failed"
        report.longrepr = f"skipped under CI=true, which fails instead: {_skip_reason(report)}"
