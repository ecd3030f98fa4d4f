"""The reviewers' statistics (rhi.stats.hypothesis) against independent references:
scipy's t-tests and t distribution, statsmodels' AnovaRM, textbook formulas (the
Greenhouse–Geisser ε from the covariance of orthonormal contrasts, the JZS Bayes factor
by numerical integration, Holm and Benjamini–Hochberg by hand, the repeated-measures
correlation as the Pearson correlation of participant-centred values)."""

import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import integrate, stats

import rhi.stats as rs

RTOL = 1e-9


def _two_factor(seed=0, n=12, sync_effect=5.0):
    """Per-participant measures of a distance × synchrony design with a participant
    offset, a synchrony effect and noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n):
        offset = rng.normal(0, 3)
        for d in (15, 25, 35):
            for s in ("synchronous", "asynchronous"):
                y = offset + (sync_effect if s == "synchronous" else 0.0) - 0.1 * d + rng.normal(0, 2 + d / 10)
                x = 0.5 * y + rng.normal(0, 2)
                rows.append((f"P{p:02d}", d, s, y, x, rng.normal(0, 1)))
    return pd.DataFrame(rows, columns=["participant", "distance_cm", "synchrony",
                                       "proprioceptive_drift_mm", "illusion_index", "visual_drift_mm"])


def _jzs_bf10(t, n, r=0.707):
    """Rouder et al. (2009), eq. 1, one-sample: BF10 by numerical integration."""
    nu = n - 1

    def integrand(g):
        a = 1 + n * g * r**2
        return a**-0.5 * (1 + t**2 / (a * nu)) ** (-(nu + 1) / 2) * (2 * np.pi) ** -0.5 * g**-1.5 * np.exp(-1 / (2 * g))

    num, _ = integrate.quad(integrand, 0, np.inf, limit=200)
    return num / (1 + t**2 / nu) ** (-(nu + 1) / 2)


def test_one_sample_tests_equal_scipy_and_textbook():
    m = _two_factor(1)
    out = rs.one_sample_tests(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    assert len(out) == 6 and set(out["synchrony"]) == {"synchronous", "asynchronous"}
    for row in out.itertuples():
        v = m[(m.distance_cm == row.distance_cm) & (m.synchrony == row.synchrony)]["proprioceptive_drift_mm"].to_numpy()
        ref = stats.ttest_1samp(v, 0.0)
        assert row.t == pytest.approx(ref.statistic, rel=RTOL)
        assert row.p == pytest.approx(ref.pvalue, rel=RTOL)
        assert row.df == len(v) - 1 == row.n - 1
        lo, hi = stats.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=stats.sem(v))
        # At full precision (pingouin's CI95 column is rounded to 2 decimals).
        assert row.ci95_low == pytest.approx(lo, rel=1e-12)
        assert row.ci95_high == pytest.approx(hi, rel=1e-12)
        assert row.cohen_d == pytest.approx(v.mean() / v.std(ddof=1), rel=RTOL)
        assert row.bf10 == pytest.approx(_jzs_bf10(ref.statistic, len(v)), rel=1e-4)
        assert row.sem == pytest.approx(stats.sem(v), rel=RTOL)
    # Bonferroni over all six cells of the measure, stated in the table.
    np.testing.assert_allclose(out["p_corrected"], np.minimum(out["p"] * 6, 1.0), rtol=RTOL)
    assert set(out["correction"]) == {"bonferroni over 6 cells of proprioceptive_drift_mm"}
    assert out["method"].str.contains("scipy.stats.ttest_1samp").all()


def test_correct_pvalues_by_hand_and_pingouin():
    import pingouin

    p = np.array([0.01, 0.04, 0.03, 0.005, 0.2, np.nan])
    finite = p[:5]
    m = 5
    order = np.argsort(finite)
    holm = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * finite[i]))
        holm[i] = running
    bh = np.empty(m)
    running = 1.0
    for rank in range(m - 1, -1, -1):
        i = order[rank]
        running = min(running, min(1.0, m * finite[i] / (rank + 1)))
        bh[i] = running
    got_holm = rs.correct_pvalues(p, "holm")
    got_bh = rs.correct_pvalues(p, "fdr_bh")
    np.testing.assert_allclose(got_holm[:5], holm, rtol=1e-12)
    np.testing.assert_allclose(got_bh[:5], bh, rtol=1e-12)
    assert np.isnan(got_holm[5]) and np.isnan(got_bh[5])
    np.testing.assert_allclose(got_holm[:5], pingouin.multicomp(finite, method="holm")[1], rtol=1e-12)
    np.testing.assert_allclose(got_bh[:5], pingouin.multicomp(finite, method="fdr_bh")[1], rtol=1e-12)
    np.testing.assert_allclose(rs.correct_pvalues(finite, "bonferroni", n_comparisons=10),
                               np.minimum(finite * 10, 1), rtol=1e-12)
    # A family tested in parts: the missing tests count as p = 1.
    np.testing.assert_allclose(rs.correct_pvalues(finite[:2], "holm", n_comparisons=5),
                               rs.correct_pvalues(np.r_[finite[:2], 1, 1, 1], "holm")[:2], rtol=1e-12)
    with pytest.raises(ValueError, match="unknown correction"):
        rs.correct_pvalues(finite, "sidak-ish")
    with pytest.raises(ValueError, match="smaller"):
        rs.correct_pvalues(finite, "holm", n_comparisons=2)


def test_paired_contrast_equals_scipy():
    m = _two_factor(2)
    out = rs.contrast_tests(m, ["proprioceptive_drift_mm"], factor="synchrony", factors=["distance_cm", "synchrony"])
    assert len(out) == 3
    for row in out.itertuples():
        cell = m[m.distance_cm == row.distance_cm].set_index("participant")
        a = cell[cell.synchrony == "synchronous"]["proprioceptive_drift_mm"]
        b = cell[cell.synchrony == "asynchronous"]["proprioceptive_drift_mm"].reindex(a.index)
        ref = stats.ttest_rel(a, b)
        assert (row.level_a, row.level_b) == ("synchronous", "asynchronous")
        assert row.t == pytest.approx(ref.statistic, rel=RTOL)
        assert row.p == pytest.approx(ref.pvalue, rel=RTOL)
        assert row.difference == pytest.approx((a - b).mean(), rel=RTOL)
        assert row.cohen_d == pytest.approx((a - b).mean() / (a - b).std(ddof=1), rel=RTOL)
        assert "paired" in row.method
    assert (out["t"] > 0).all()  # the synchronous effect of the generator


def test_between_contrast_is_welch_and_incomplete_pairs_are_named():
    m = _two_factor(3)
    # A between-participant factor: the first half "C", the rest "F".
    m["group"] = np.where(m["participant"] < "P06", "C", "F")
    out = rs.contrast_tests(m, ["illusion_index"], factor="group", factors=["distance_cm", "synchrony", "group"])
    row = out[(out.distance_cm == 25) & (out.synchrony == "synchronous")].iloc[0]
    cell = m[(m.distance_cm == 25) & (m.synchrony == "synchronous")]
    ref = stats.ttest_ind(cell[cell.group == "C"]["illusion_index"], cell[cell.group == "F"]["illusion_index"], equal_var=False)
    assert row.t == pytest.approx(ref.statistic, rel=RTOL)
    assert row.df == pytest.approx(ref.df, rel=RTOL)
    assert row.p == pytest.approx(ref.pvalue, rel=RTOL)
    assert "Welch" in row.method
    # An excluded value leaves that participant out of the pair, with a warning naming it.
    m.loc[(m.participant == "P03") & (m.distance_cm == 15) & (m.synchrony == "asynchronous"), "illusion_index"] = np.nan
    with pytest.warns(rs.IncompleteDataWarning, match="P03"):
        out = rs.contrast_tests(m, ["illusion_index"], factors=["distance_cm", "synchrony"])
    assert out[out.distance_cm == 15]["n_a"].item() == 11


def _gg_epsilon(wide):
    """Greenhouse–Geisser ε of a participants × levels matrix: tr(S)² / ((k−1) tr(S²)),
    S the covariance of orthonormal contrasts."""
    k = wide.shape[1]
    helmert = np.linalg.qr(np.column_stack([np.ones(k), np.eye(k)[:, : k - 1]]))[0][:, 1:]
    s = np.cov(wide @ helmert, rowvar=False)
    s = np.atleast_2d(s)
    return np.trace(s) ** 2 / ((k - 1) * np.trace(s @ s))


def test_two_way_rm_anova_equals_statsmodels_and_textbook_gg():
    from statsmodels.stats.anova import AnovaRM

    m = _two_factor(4)
    out = rs.rm_anova(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    ref = AnovaRM(m, "proprioceptive_drift_mm", "participant", within=["distance_cm", "synchrony"]).fit().anova_table
    names = {"distance_cm": "distance_cm", "synchrony": "synchrony", "distance_cm * synchrony": "distance_cm:synchrony"}
    assert set(out["source"]) == set(names)
    for row in out.itertuples():
        r = ref.loc[names[row.source]]
        assert row.F == pytest.approx(r["F Value"], rel=1e-8)
        assert row.df1 == r["Num DF"] and row.df2 == r["Den DF"]
        assert row.p == pytest.approx(r["Pr > F"], rel=1e-6)
    # Greenhouse–Geisser for the distance effect: ε of the participant × distance means.
    wide = m.groupby(["participant", "distance_cm"])["proprioceptive_drift_mm"].mean().unstack().to_numpy()
    eps = _gg_epsilon(wide)
    row = out[out.source == "distance_cm"].iloc[0]
    assert row.eps == pytest.approx(eps, rel=1e-6)
    assert row.p_gg == pytest.approx(stats.f.sf(row.F, eps * row.df1, eps * row.df2), rel=1e-6)
    # The interaction (synchrony has two levels): ε of the sync − async differences.
    piv = m.pivot_table(index="participant", columns=["synchrony", "distance_cm"], values="proprioceptive_drift_mm")
    diff = (piv["synchronous"] - piv["asynchronous"]).to_numpy()
    row = out[out.source == "distance_cm * synchrony"].iloc[0]
    assert row.eps == pytest.approx(_gg_epsilon(diff), rel=1e-6)
    # One degree of freedom: spherical, p_gg = p.
    row = out[out.source == "synchrony"].iloc[0]
    assert row.p_gg == row.p and row.eps == 1.0
    assert row.p < 0.01 and row.n_participants == 12
    assert out["method"].str.contains("pingouin.rm_anova").all()


def test_rm_anova_leaves_out_incomplete_participants_with_a_warning():
    from statsmodels.stats.anova import AnovaRM

    m = _two_factor(5)
    m.loc[(m.participant == "P07") & (m.distance_cm == 35) & (m.synchrony == "synchronous"), "illusion_index"] = np.nan
    with pytest.warns(rs.IncompleteDataWarning, match="P07"):
        out = rs.rm_anova(m, ["illusion_index"], factors=["distance_cm", "synchrony"])
    assert (out["n_participants"] == 11).all()
    ref = AnovaRM(m[m.participant != "P07"], "illusion_index", "participant", within=["distance_cm", "synchrony"]).fit()
    assert out[out.source == "synchrony"]["F"].item() == pytest.approx(ref.anova_table.loc["synchrony", "F Value"], rel=1e-8)


def test_rm_correlation_is_the_correlation_of_participant_centred_values():
    m = _two_factor(6)
    out = rs.rm_correlation(m, "illusion_index", "proprioceptive_drift_mm")
    centred = m[["illusion_index", "proprioceptive_drift_mm"]] - m.groupby("participant")[["illusion_index", "proprioceptive_drift_mm"]].transform("mean")
    r = np.corrcoef(centred["illusion_index"], centred["proprioceptive_drift_mm"])[0, 1]
    n, k = len(m), m.participant.nunique()
    df = n - k - 1
    t = r * np.sqrt(df / (1 - r * r))
    row = out.iloc[0]
    assert row.r == pytest.approx(r, rel=1e-10)
    assert row.df == df
    assert row.p == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-8)
    assert row.n == n and row.n_participants == k
    # And it differs from the pooled correlation, which ignores the participants.
    pooled = stats.pearsonr(m["illusion_index"], m["proprioceptive_drift_mm"])[0]
    assert abs(pooled - r) > 0.01


def test_infinite_values_are_typed_errors():
    m = _two_factor(7)
    m.loc[4, "visual_drift_mm"] = np.inf
    with pytest.raises(rs.HumanDataError) as info:
        rs.partial_correlations(m)
    assert info.value.column == "visual_drift_mm" and info.value.row == 5
    assert "LinAlgError" not in type(info.value).__name__
    with pytest.raises(rs.HumanDataError, match="visual_drift_mm"):
        rs.one_sample_tests(m)
    with pytest.raises(rs.HumanDataError, match="visual_drift_mm"):
        rs.rm_correlations(m)


def test_synthetic_two_factor_study_is_recovered():
    # Known effects: synchronous drift 30 mm at every distance, asynchronous 0; illusion
    # index 35→20 synchronous, −20 asynchronous.
    exp = rs.synthetic_experiment(11, n_participants=24, distances_cm=(15, 25, 35),
                                  synchrony=("sync", "async"), drift_mean_mm=30.0, drift_sd_mm=20.0)
    assert exp.factors == ("distance_cm", "synchrony")
    assert set(exp.localisations["synchrony"]) == {"synchronous", "asynchronous"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rs.IncompleteDataWarning)
        a = rs.analyse_experiment(exp, correction="holm")
    tests = a.tests[a.tests.measure == "proprioceptive_drift_mm"]
    assert len(tests) == 6 and set(tests["correction"]) == {"holm over 6 cells of proprioceptive_drift_mm"}
    sync = tests[tests.synchrony == "synchronous"]
    assert (sync["mean"] > 0).all() and (sync["p_corrected"] < 0.001).all() and (sync["bf10"] > 100).all()
    asyn = tests[tests.synchrony == "asynchronous"]
    assert (asyn["ci95_low"] < 0).all() and (asyn["ci95_high"] > 0).all()  # 0 inside its CI
    c = a.contrasts[a.contrasts.measure == "proprioceptive_drift_mm"]
    assert (c["difference"] > 0).all() and (c["p_corrected"] < 0.01).all()
    c = a.contrasts[a.contrasts.measure == "illusion_index"]
    assert (c["difference"] > 0).all() and (c["p_corrected"] < 0.001).all()
    aov = a.anova[(a.anova.measure == "illusion_index") & (a.anova.source == "synchrony")].iloc[0]
    assert aov.p_gg < 1e-6
    assert set(a.exclusion.excluded.columns) >= {"participant", "distance_cm", "synchrony", "measure"}
