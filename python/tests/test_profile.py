"""rhi.profile: the tables agree with their own definitions (Δχ² from the χ² column,
intervals bracketing the minimum, the grid log-spaced around the fit), and bad options
are typed errors. The recovery of a known parameter is tested in Rust
(crates/rhi-experiment/tests/all/profile.rs)."""

from __future__ import annotations

import numpy as np
import pytest

import rhi


@pytest.fixture(scope="module")
def small_profile():
    return rhi.profile(
        params=["b1"],
        points=5,
        span=4.0,
        max_iterations=5,
        calibration={"params": ["b1"], "seeds": 1, "b1_scan": [20.0, 60.0, 200.0], "max_iterations": 8},
    )


def test_profile_tables_follow_their_definitions(small_profile) -> None:
    points, intervals = small_profile
    assert list(points["parameter"]) == ["b1"] * 5
    fit = intervals.attrs["fit"]
    fitted = dict(fit["params"])["b1"]
    # Log-spaced over ÷4 … ×4 around the fit.
    np.testing.assert_allclose(points["value"], fitted * 4.0 ** np.linspace(-1, 1, 5), rtol=1e-12)
    chi2_min = min(points["chi2"].min(), fit["chi2"])
    np.testing.assert_allclose(points["delta_chi2"], points["chi2"] - chi2_min, atol=1e-12)
    row = intervals.iloc[0]
    assert row["parameter"] == "b1"
    assert row["best"] == points["value"][points["delta_chi2"].idxmin()]
    for lo, hi in (("lo_1", "hi_1"), ("lo_4", "hi_4")):
        if np.isfinite(row[lo]):
            assert row[lo] <= row["best"]
        if np.isfinite(row[hi]):
            assert row[hi] >= row["best"]
    inside = points[points["delta_chi2"] <= 4.0]
    assert row["drift_10cm_lo_4"] == inside["drift_10cm"].min()
    assert row["drift_10cm_hi_4"] == inside["drift_10cm"].max()


@pytest.mark.parametrize(
    "options, key",
    [({"points": 1}, "profile.points"), ({"span": 0.5}, "profile.span"), ({"params": []}, "profile.params")],
)
def test_bad_profile_options_are_config_errors(options, key) -> None:
    with pytest.raises(rhi.ConfigError, match=key):
        rhi.profile(**options)


def test_bootstrap_intervals_are_numpy_percentiles_of_its_replicates(tmp_path) -> None:
    # A per-participant CSV: the fit is to its per-distance mean, SD (n − 1) and n.
    rng = np.random.default_rng(4)
    rows = ["participant,distance_cm,drift_mm"]
    for d, m in ((15, 15.0), (25, 12.0), (40, 5.0)):
        rows += [f"p{k},{d},{v:.3f}" for k, v in enumerate(rng.normal(m, 8.0, 12))]
    csv = tmp_path / "participants.csv"
    csv.write_text("\n".join(rows) + "\n")
    replicates, intervals = rhi.bootstrap(
        replicates=12,
        seed=2,
        max_iterations=6,
        participants=csv,
        calibration={"params": ["b1"], "seeds": 1, "b1_scan": [20.0, 60.0, 200.0], "max_iterations": 8},
    )
    assert list(replicates["replicate"]) == list(range(12))
    assert set(intervals["quantity"]) == {"b1", "drift_5cm", "drift_10cm"}
    fit = intervals.attrs["fit"]
    fitted_points = {p["distance_cm"]: p for p in fit["points"]}
    values = np.loadtxt(csv, delimiter=",", skiprows=1, usecols=(1, 2))
    for d in (15.0, 25.0, 40.0):
        x = values[values[:, 0] == d, 1]
        assert fitted_points[d]["human_mean_cm"] == pytest.approx(x.mean() / 10.0, rel=1e-12)
        assert fitted_points[d]["human_sem_cm"] == pytest.approx(x.std(ddof=1) / np.sqrt(x.size) / 10.0, rel=1e-12)
    for q, column in (("b1", "b1"), ("drift_10cm", "drift_10cm")):
        row = intervals[intervals["quantity"] == q].iloc[0]
        v = replicates[column].to_numpy()
        np.testing.assert_allclose(
            [row["lo_95"], row["lo_68"], row["median"], row["hi_68"], row["hi_95"]],
            np.quantile(v, [0.025, 0.16, 0.5, 0.84, 0.975]),
            rtol=1e-12,
        )
    assert intervals[intervals["quantity"] == "b1"].iloc[0]["estimate"] == dict(fit["params"])["b1"]


@pytest.mark.parametrize(
    "options, key",
    [({"replicates": 1}, "bootstrap.replicates"), ({"max_iterations": 0}, "bootstrap.max_iterations")],
)
def test_bad_bootstrap_options_are_config_errors(options, key) -> None:
    with pytest.raises(rhi.ConfigError, match=key):
        rhi.bootstrap(**options)


def test_compare_region_tables_follow_their_definitions() -> None:
    points, summary = rhi.compare_region(
        samples=3,
        seeds=5,
        blocks=2,
        distances_cm=[15.0, 25.0],
        bci_samples=2,
        bci_readouts=["selection"],
        calibration={"params": ["b1"], "seeds": 1, "b1_scan": [20.0, 60.0, 200.0], "max_iterations": 8},
    )
    fe = points[points["account"] == "fe_likelihood"]
    assert len(fe) == 3 * 2 * 2 and set(fe["n"]) == {5} and set(fe["block"]) == {0, 1}
    assert (fe["chi2"] <= fe["chi2"].min() + 4.0 + 1e-9).all()
    assert set(points["account"]) == {"fe_likelihood", "bci_selection"}
    # The class of each row from its two measures, as documented.
    for _, r in points.iterrows():
        bc, f = r["bimodality"], r["intermediate_fraction"]
        if not (np.isfinite(bc) and np.isfinite(f)):
            want = "no_spread"
        elif f >= 0.3 and bc < 5 / 9:
            want = "graded"
        elif f < 0.3 and bc >= 5 / 9:
            want = "all_or_none"
        else:
            want = "neither"
        assert r["shape"] == want
    for (account, d), group in points.groupby(["account", "distance_cm"]):
        row = summary[(summary["account"] == account) & (summary["distance_cm"] == d)].iloc[0]
        # The mean over the blocks of each block's share, and its SE by hand: for two
        # blocks SD/√2 = |share₀ − share₁| / 2.
        for shape in ("graded", "all_or_none"):
            per_block = group.groupby("block")["shape"].apply(lambda s: (s == shape).mean())
            assert row[shape] == pytest.approx(per_block.mean())
            assert row[f"{shape}_se"] == pytest.approx(abs(per_block[0] - per_block[1]) / 2, abs=1e-12)
        assert row["blocks"] == 2


def test_timecourse_summary_is_the_mean_of_its_trials() -> None:
    trials = rhi.timecourse(stimulation_s=[3.0, 6.0], readouts=["end", "cycle_mean"], synchrony=["synchronous"], seeds=2)
    assert len(trials) == 2 * 2 * 2
    assert set(trials["readout"]) == {"end", "cycle_mean"}
    summary = trials.attrs["summary"]
    for _, row in summary.iterrows():
        cell = trials[(trials["readout"] == row["readout"]) & (trials["stimulation_s"] == row["stimulation_s"])]
        assert row["drift_mean_cm"] == pytest.approx(cell["drift_cm"].mean(), rel=1e-12)
        assert row["drift_sd_cm"] == pytest.approx(cell["drift_cm"].std(ddof=1), rel=1e-12)
    # One trial of the grid, run on its own with the same protocol, gives the same drift.
    one = trials[(trials["readout"] == "end") & (trials["stimulation_s"] == 6.0)].iloc[0]
    config = {"trial": {"duration_s": 5.0 + 6.0, "readout": "end"}}
    row, _ = rhi.run_trial(15.0, config=config, seed=int(one["seed"]))
    assert row["drift_cm"] == pytest.approx(one["drift_cm"], rel=0, abs=0)


def test_timecourse_rejects_a_bad_grid() -> None:
    with pytest.raises(rhi.ConfigError, match="timecourse.stimulation_s"):
        rhi.timecourse(stimulation_s=[-1.0])


def test_robot_illusion_correlations_are_the_peer_libraries() -> None:
    from scipy import stats as sps

    trials = rhi.sweep(
        {"distances_cm": [15.0, 25.0, 40.0], "modalities": ["both"],
         "synchrony": ["synchronous", "asynchronous"], "seeds": 3},
        config={"trial": {"duration_s": 9.0}},
        progress=False,
    )
    assert np.isfinite(trials["illusion_index"]).all()
    assert ((trials["illusion_index"] >= 0) & (trials["illusion_index"] <= 1)).all()
    pcs = rhi.stats.robot_partial_correlations(trials)
    # No visual drift in the paper's model: one pair, a plain Pearson correlation.
    assert len(pcs) == 1 and pcs.iloc[0]["covar"] == ""
    r, p = sps.pearsonr(trials["illusion_index"], trials["drift_cm"] * 10.0)
    assert pcs.iloc[0]["r"] == pytest.approx(r, rel=1e-9)
    assert pcs.iloc[0]["p-value"] == pytest.approx(p, rel=1e-6)
    # With a visual drift column the three partial correlations are pingouin's.
    import pingouin as pg

    rng = np.random.default_rng(1)
    with_visual = trials.assign(visual_drift_cm=rng.normal(0.5, 0.2, len(trials)))
    pcs3 = rhi.stats.robot_partial_correlations(with_visual)
    m = rhi.stats.robot_measures(with_visual)
    want = pg.partial_corr(m, x="illusion_index", y="proprioceptive_drift_mm", covar="visual_drift_mm")
    got = pcs3[(pcs3["x"] == "illusion_index") & (pcs3["y"] == "proprioceptive_drift_mm")].iloc[0]
    assert got["r"] == pytest.approx(float(want["r"].iloc[0]), rel=1e-9)
