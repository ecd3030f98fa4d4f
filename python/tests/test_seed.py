"""One seed, one meaning: `rhi trial --seed N`, a TOML file's `grid.first_seed = N` and
Python's `rhi.run_trial(seed=N)` run the same trial (the trial's world stream); g_v's
learning has its own seed, `learn.seed`, set the same way from TOML and Python."""

import json
import subprocess

import pytest

import rhi

from conftest import rhi_binary

SHORT = {"trial": {"duration_s": 6.0}}


def _cli_drift(tmp_path, toml, *args):
    study = tmp_path / f"study{abs(hash((toml, args)))}.toml"
    study.write_text(toml, encoding="utf-8")
    done = subprocess.run(
        [str(rhi_binary()), "trial", "--config", str(study), "--distance-cm", "25", "--json",
         "--out", str(tmp_path / "out"), *args],
        capture_output=True, text=True, timeout=600, check=False,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)["drift_cm"]


def test_cli_toml_and_python_seed_the_same_trial(tmp_path):
    base = "[trial]\nduration_s = 6.0\n"
    cli = _cli_drift(tmp_path, base, "--seed", "3")
    toml = _cli_drift(tmp_path, base + "[grid]\nfirst_seed = 3\n")
    row, _ = rhi.run_trial(25.0, seed=3, config=SHORT)
    # serde_json writes floats round-trip exactly: the same trial is the same number.
    assert cli == toml == row["drift_cm"]
    other, _ = rhi.run_trial(25.0, seed=4, config=SHORT)
    assert other["drift_cm"] != cli  # the seed matters


def test_learning_has_its_own_seed_in_toml_and_python(tmp_path):
    toml = "[trial]\nduration_s = 6.0\n[learn]\nseed = 3\n"
    cli = _cli_drift(tmp_path, toml, "--seed", "3")
    row, _ = rhi.run_trial(25.0, seed=3, config={**SHORT, "learn": {"seed": 3}})
    assert cli == row["drift_cm"]
    default, _ = rhi.run_trial(25.0, seed=3, config=SHORT)
    assert default["drift_cm"] != cli  # g_v learned from other samples


def test_sweep_grid_takes_the_synchrony_aliases():
    grid = {"distances_cm": [20.0], "modalities": ["both"], "seeds": 1}
    short = rhi.sweep({**grid, "synchrony": ["sync", "async"]}, config=SHORT)
    full = rhi.sweep({**grid, "synchrony": ["synchronous", "asynchronous"]}, config=SHORT)
    assert short["synchrony"].tolist() == ["synchronous", "asynchronous"]
    assert short["drift_cm"].tolist() == full["drift_cm"].tolist()
    with pytest.raises(rhi.RhiError, match="sometimes"):
        rhi.sweep({**grid, "synchrony": ["sometimes"]}, config=SHORT)
