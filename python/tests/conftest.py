"""Shared helpers of the Python tests."""

from __future__ import annotations

import json
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@lru_cache(maxsize=1)
def _examples_dir() -> Path:
    """Builds every example of the workspace (one cargo call: after `cargo test
    --workspace` this reuses its artifacts, with the same unified features, instead of
    rebuilding dependencies per package as `cargo run -p` would) and returns their
    folder, respecting CARGO_TARGET_DIR."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo not found: the Rust example binaries cannot be built")
    build = subprocess.run(
        [cargo, "build", "-q", "--workspace", "--examples"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    if build.returncode != 0:
        pytest.fail(f"cargo build --workspace --examples failed:\n{build.stderr}")
    meta = subprocess.run(
        [cargo, "metadata", "-q", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "debug" / "examples"


def cargo_example(name: str) -> Path:
    """The path of the workspace's example binary `name`, built if needed."""
    path = _examples_dir() / name
    if not path.is_file():
        pytest.fail(f"example binary {path} was not built")
    return path


@lru_cache(maxsize=1)
def rhi_binary() -> Path:
    """The workspace's `rhi` command (dev profile, as `cargo test --workspace` builds it),
    built if needed, respecting CARGO_TARGET_DIR."""
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.fail("cargo not found: the `rhi` command cannot be built")
    build = subprocess.run(
        [cargo, "build", "-q", "--workspace", "--bins"], cwd=REPO, capture_output=True, text=True, timeout=1800
    )
    if build.returncode != 0:
        pytest.fail(f"cargo build --bin rhi failed:\n{build.stderr}")
    meta = subprocess.run(
        [cargo, "metadata", "-q", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    return Path(json.loads(meta.stdout)["target_directory"]) / "debug" / "rhi"
