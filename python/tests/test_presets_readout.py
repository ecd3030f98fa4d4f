"""The presets fitted per read-out (docs/guide/readouts.md, "Calibration per read-out"):
each holds b1, a1 for both readings, and brings its read-out as the trial's default, which
a config dict still overrides."""

from __future__ import annotations

import rhi


def test_presets_per_readout_bring_their_readout():
    names = rhi.presets()
    assert {"calibrated", "calibrated-cycle-mean", "calibrated-localisation"} <= set(names)
    expected = {"calibrated": "end", "calibrated-cycle-mean": "cycle_mean", "calibrated-localisation": "localisation"}
    for preset, readout in expected.items():
        assert rhi.experiment_config(preset=preset)["trial"]["readout"] == readout
    over = rhi.experiment_config({"trial": {"readout": "end"}}, preset="calibrated-localisation")
    assert over["trial"]["readout"] == "end"
    # Same model as `calibrated` except b1 and a1: every other estimator value equal.
    base = rhi.preset_config("calibrated")
    for preset in ("calibrated-cycle-mean", "calibrated-localisation"):
        cfg = rhi.preset_config(preset)
        assert {k: v for k, v in cfg.items() if k not in ("b1", "a1")} == {
            k: v for k, v in base.items() if k not in ("b1", "a1")
        }
        assert (cfg["b1"], cfg["a1"]) != (base["b1"], base["a1"])
