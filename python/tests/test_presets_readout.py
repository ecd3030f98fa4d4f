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


def test_choosing_the_reading_by_its_key_chooses_its_fit():
    # The same trial whether the gated reading comes from the config dict's key or from
    # the trial's variant: both run with the preset's fit for that reading.
    short = {"trial": {"duration_s": 4.0, "settle_s": 0.5}}
    by_key = rhi.Lab({**short, "estimator": {"visuo_tactile": "gated_fusion"}})
    by_trial = rhi.Lab(short)
    cfg = rhi.experiment_config({"estimator": {"visuo_tactile": "gated_fusion"}})
    gated_b1 = cfg["estimator"]["b1"]
    assert gated_b1 != rhi.experiment_config()["estimator"]["b1"]
    for seed, distance in ((3, 20.0), (7, 12.0)):
        a, _ = by_key.run_trial(distance, seed=seed, record=False)
        b, _ = by_trial.run_trial(distance, variant="gated_fusion", seed=seed, record=False)
        assert a["variant"] == b["variant"] == "gated_fusion"
        assert a["drift_cm"] == b["drift_cm"]
        # The row names the values the estimator ran with.
        assert a["estimator_b1"] == b["estimator_b1"] == gated_b1
        assert a["estimator_a1"] == cfg["estimator"]["a1"]
    # A swept b1 is the one the trial ran with; a1 stays the reading's fit.
    rows = by_trial.run_conditions(
        {"distance_cm": [20.0], "seed": [3], "variant": ["gated_fusion"], "b1": [50.0]}
    )
    assert rows["estimator_b1"][0] == 50.0 and rows["b1"][0] == 50.0
    assert rows["estimator_a1"][0] == cfg["estimator"]["a1"]
