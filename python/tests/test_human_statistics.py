"""The statistics reviewers ask for, each against an independent reference: scipy's
t-tests and distributions (full-precision CIs, the noncentral t that defines the CI of
d), pingouin's effect sizes and power (a second implementation), statsmodels' AnovaRM,
sums of squares by hand for partial and generalised η², and scipy's rank tests."""

import warnings

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import rhi.stats as rs


def _paired(seed=0, n=14):
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n):
        off = rng.normal(0, 4)
        for d in (15, 25, 35):
            for s in ("synchronous", "asynchronous"):
                rows.append({"participant": f"P{p:02d}", "distance_cm": d, "synchrony": s,
                             "proprioceptive_drift_mm": off + (6 if s == "synchronous" else 0) + rng.normal(0, 5 + d / 10)})
    return pd.DataFrame(rows)


def test_relative_drift_ci_is_at_full_precision():
    # The example: a CI of about [0.009, 0.034] must not come back as [0.01, 0.03].
    rng = np.random.default_rng(7)
    v = rng.normal(0.0214, 0.03, size=24)
    m = pd.DataFrame({"participant": [f"P{i}" for i in range(24)], "distance_cm": 15, "relative": v})
    row = rs.one_sample_tests(m, ["relative"]).iloc[0]
    lo, hi = stats.t.interval(0.95, 23, loc=v.mean(), scale=stats.sem(v))
    assert (row.ci95_low, row.ci95_high) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    assert round(row.ci95_low, 2) != row.ci95_low  # not rounded


def test_paired_effect_sizes_are_named_and_equal_their_definitions():
    m = _paired()
    out = rs.contrast_tests(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    import pingouin

    for row in out.itertuples():
        cell = m[m.distance_cm == row.distance_cm].pivot(index="participant", columns="synchrony",
                                                          values="proprioceptive_drift_mm")
        a, b = cell["synchronous"].to_numpy(), cell["asynchronous"].to_numpy()
        diff = a - b
        assert row.cohen_d_kind == "d_z" and row.cohen_d == row.d_z
        assert row.d_z == pytest.approx(diff.mean() / diff.std(ddof=1), rel=1e-12)
        assert row.d_av == pytest.approx(diff.mean() / np.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2), rel=1e-12)
        # pingouin's paired Cohen d is d_av (Cumming 2012).
        assert row.d_av == pytest.approx(pingouin.compute_effsize(a, b, paired=True), rel=1e-12)
        ref = stats.ttest_rel(a, b)
        ci = ref.confidence_interval()
        assert (row.ci95_low, row.ci95_high) == (pytest.approx(ci.low, rel=1e-12), pytest.approx(ci.high, rel=1e-12))
        # The CI of d_z: the noncentral t puts the observed t at 97.5 % and 2.5 %.
        n = len(diff)
        assert stats.nct.cdf(ref.statistic, n - 1, row.d_ci95_low * np.sqrt(n)) == pytest.approx(0.975, abs=1e-9)
        assert stats.nct.cdf(ref.statistic, n - 1, row.d_ci95_high * np.sqrt(n)) == pytest.approx(0.025, abs=1e-9)


def test_between_effect_size_d_s_and_its_ci():
    import pingouin

    rng = np.random.default_rng(3)
    a, b = rng.normal(1.0, 2.0, 18), rng.normal(0.0, 2.5, 23)
    m = pd.DataFrame({"participant": [f"A{i}" for i in range(18)] + [f"B{i}" for i in range(23)],
                      "distance_cm": 15, "group": ["a"] * 18 + ["b"] * 23, "y": np.r_[a, b]})
    row = rs.contrast_tests(m, ["y"], factor="group", factors=["distance_cm", "group"]).iloc[0]
    assert row.cohen_d_kind == "d_s" and np.isnan(row.d_z)
    assert row.d_s == pytest.approx(pingouin.compute_effsize(a, b, paired=False), rel=1e-12)
    welch = stats.ttest_ind(a, b, equal_var=False)
    assert row.t == pytest.approx(welch.statistic, rel=1e-12) and row.df == pytest.approx(welch.df, rel=1e-12)
    ci = welch.confidence_interval()
    assert row.ci95_low == pytest.approx(ci.low, rel=1e-12)
    scale = np.sqrt(1 / 18 + 1 / 23)
    t_student = stats.ttest_ind(a, b).statistic
    assert stats.nct.cdf(t_student, 39, row.d_ci95_low / scale) == pytest.approx(0.975, abs=1e-9)
    assert stats.nct.cdf(t_student, 39, row.d_ci95_high / scale) == pytest.approx(0.025, abs=1e-9)


def test_ci_of_d_approaches_the_normal_approximation_for_large_n():
    import pingouin

    rng = np.random.default_rng(5)
    v = rng.normal(0.3, 1.0, 4000)
    m = pd.DataFrame({"participant": np.arange(v.size).astype(str), "distance_cm": 15, "y": v})
    row = rs.one_sample_tests(m, ["y"]).iloc[0]
    # pingouin's CI of a one-sample d (normal approximation of its SE; rounded to 2 decimals).
    lo, hi = pingouin.compute_esci(stat=row.cohen_d, nx=v.size, eftype="cohen", paired=False, ny=1)
    assert row.d_ci95_low == pytest.approx(lo, abs=0.011) and row.d_ci95_high == pytest.approx(hi, abs=0.011)


def test_power_and_n_for_80_percent_power():
    import pingouin

    m = _paired(1, n=12)
    out = rs.one_sample_tests(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"], alpha=0.05)
    for row in out.itertuples():
        n, d = int(row.n), row.cohen_d
        # The closed form: P(|T'| > t_crit) for T' noncentral t with λ = d √n.
        crit = stats.t.ppf(0.975, n - 1)
        lam = abs(d) * np.sqrt(n)
        exact = stats.nct.sf(crit, n - 1, lam) + stats.nct.cdf(-crit, n - 1, lam)
        assert row.achieved_power == pytest.approx(exact, rel=1e-6)
        assert row.achieved_power == pytest.approx(pingouin.power_ttest(d=abs(d), n=n, contrast="one-sample"), rel=1e-6)
        # The smallest N with power ≥ 0.8.
        need = int(row.n_for_80_power)
        power = lambda k: pingouin.power_ttest(d=abs(d), n=k, contrast="one-sample")  # noqa: E731
        assert power(need) >= 0.8 - 1e-9 and (need == 2 or power(need - 1) < 0.8)
    c = rs.contrast_tests(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    for row in c.itertuples():
        assert row.achieved_power == pytest.approx(
            pingouin.power_ttest(d=abs(row.d_z), n=int(row.n_a), contrast="paired"), rel=1e-6)
    assert rs.n_for_power(0.5, kind="one-sample") == 34  # the textbook figure for d = 0.5
    # A large effect, where scipy's noncentral t is NaN in its far lower tail: the power
    # is 1 − P(T' < t_crit), to the last digits.
    crit = stats.t.ppf(0.975, 22)
    assert rs.t_power(1.83, 23) == pytest.approx(stats.nct.sf(crit, 22, 1.83 * np.sqrt(23)), rel=1e-12)


def _ss_oneway_rm(wide):
    """Sums of squares of a participants × levels matrix."""
    grand = wide.mean()
    n, k = wide.shape
    ss_effect = n * ((wide.mean(axis=0) - grand) ** 2).sum()
    ss_subjects = k * ((wide.mean(axis=1) - grand) ** 2).sum()
    ss_total = ((wide - grand) ** 2).sum()
    return ss_effect, ss_subjects, ss_total - ss_effect - ss_subjects


def test_partial_and_generalised_eta_squared():
    from statsmodels.stats.anova import AnovaRM

    m = _paired(2)
    sync = m[m.synchrony == "synchronous"]
    out = rs.rm_anova(sync, ["proprioceptive_drift_mm"], within=["distance_cm"]).iloc[0]
    wide = sync.pivot(index="participant", columns="distance_cm", values="proprioceptive_drift_mm").to_numpy()
    ss_a, ss_s, ss_e = _ss_oneway_rm(wide)
    assert out.eta2_partial == pytest.approx(ss_a / (ss_a + ss_e), rel=1e-10)
    assert out.eta2_generalised == pytest.approx(ss_a / (ss_a + ss_s + ss_e), rel=1e-10)
    # Two within factors: partial η² from statsmodels' F and df (F·df1 / (F·df1 + df2)).
    two = rs.rm_anova(m, ["proprioceptive_drift_mm"], factors=["distance_cm", "synchrony"])
    ref = AnovaRM(m, "proprioceptive_drift_mm", "participant", within=["distance_cm", "synchrony"]).fit().anova_table
    names = {"distance_cm": "distance_cm", "synchrony": "synchrony", "distance_cm * synchrony": "distance_cm:synchrony"}
    for row in two.itertuples():
        r = ref.loc[names[row.source]]
        f, d1, d2 = r["F Value"], r["Num DF"], r["Den DF"]
        assert row.eta2_partial == pytest.approx(f * d1 / (f * d1 + d2), rel=1e-8)
    # Mixed: a between group (first half) × distance within, generalised by hand.
    m2 = sync.assign(group=np.where(sync.participant < "P07", "a", "b"))
    mixed = rs.rm_anova(m2, ["proprioceptive_drift_mm"], within=["distance_cm"], between=["group"])
    y = m2.pivot(index="participant", columns="distance_cm", values="proprioceptive_drift_mm")
    g = m2.groupby("participant")["group"].first().reindex(y.index)
    grand = y.to_numpy().mean()
    k = y.shape[1]
    ss_between_groups = sum(k * (g == lv).sum() * (y[g == lv].to_numpy().mean() - grand) ** 2 for lv in ("a", "b"))
    subj_means = y.mean(axis=1)
    ss_subj_within_groups = sum(k * ((subj_means[g == lv] - subj_means[g == lv].mean()) ** 2).sum() for lv in ("a", "b"))
    cell = {lv: y[g == lv].mean(axis=0) for lv in ("a", "b")}
    ss_resid = sum((((y[g == lv] - y[g == lv].mean(axis=1).to_numpy()[:, None]) - (cell[lv] - y[g == lv].to_numpy().mean())) ** 2).to_numpy().sum()
                   for lv in ("a", "b"))
    row = mixed[mixed.source == "group"].iloc[0]
    assert row.eta2_generalised == pytest.approx(ss_between_groups / (ss_between_groups + ss_subj_within_groups + ss_resid), rel=1e-8)
    assert row.eta2_partial == pytest.approx(ss_between_groups / (ss_between_groups + ss_subj_within_groups), rel=1e-8)


def _likert(seed=0, n=16):
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n):
        for d in (15, 25, 35):
            for s in ("synchronous", "asynchronous"):
                for st in ("S1", "S4"):
                    centre = 5.2 if (st == "S1" and s == "synchronous") else 3.0 + d / 100
                    rows.append({"participant": f"P{p:02d}", "distance_cm": d, "synchrony": s, "statement": st,
                                 "score": float(np.clip(round(centre + rng.normal(0, 1.2)), 1, 7))})
    return pd.DataFrame(rows)


def test_item_tests_equal_scipys_rank_tests():
    q = _likert()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = rs.item_tests(q, score_range=(1, 7))
    mid = 4.0
    vs = out[(out.test == "signed-rank vs midpoint") & (out.statement == "S1")]
    for row in vs.itertuples():
        v = q[(q.statement == "S1") & (q.distance_cm == row.distance_cm) & (q.synchrony == row.synchrony)]["score"].to_numpy()
        # Ties and zeros (a Likert scale): the normal approximation, as SPSS and R report.
        ref = stats.wilcoxon(v - mid, correction=True, method="approx")
        assert row.statistic == ref.statistic and row.p == pytest.approx(ref.pvalue, rel=1e-12)
        d = (v - mid)[v != mid]
        r = stats.rankdata(np.abs(d))
        assert row.effect_size == pytest.approx((r[d > 0].sum() - r[d < 0].sum()) / r.sum(), rel=1e-12)
    paired = out[(out.test == "signed-rank paired") & (out.statement == "S1")]
    assert len(paired) == 3 and set(paired["factor"]) == {"synchrony"}
    for row in paired.itertuples():
        w = q[(q.statement == "S1") & (q.distance_cm == row.distance_cm)].pivot(
            index="participant", columns="synchrony", values="score")
        ref = stats.wilcoxon(w["synchronous"], w["asynchronous"], correction=True, method="approx")
        assert row.p == pytest.approx(ref.pvalue, rel=1e-12)
    fried = out[(out.test == "Friedman") & (out.statement == "S4")]
    assert len(fried) == 2 and set(fried["factor"]) == {"distance_cm"}
    for row in fried.itertuples():
        w = q[(q.statement == "S4") & (q.synchrony == row.synchrony)].pivot(
            index="participant", columns="distance_cm", values="score")
        ref = stats.friedmanchisquare(*[w[c] for c in w.columns])
        assert row.statistic == pytest.approx(ref.statistic, rel=1e-10) and row.p == pytest.approx(ref.pvalue, rel=1e-10)
        n, k = w.shape
        assert row.effect_size == pytest.approx(ref.statistic / (n * (k - 1)), rel=1e-10)  # Kendall's W
    # Holm over every statement and cell of a kind of test.
    np.testing.assert_allclose(
        out.loc[out.test == "Friedman", "p_corrected"], rs.correct_pvalues(out.loc[out.test == "Friedman", "p"], "holm"))
    with pytest.raises(ValueError, match="score_range"):
        rs.item_tests(q)


def test_signed_rank_is_exact_without_ties():
    rng = np.random.default_rng(11)
    v = rng.normal(0.4, 1.0, 12)  # continuous: no ties, no zeros
    q = pd.DataFrame({"participant": [f"P{i}" for i in range(12)], "distance_cm": 15, "statement": "S1",
                      "score": v})
    row = rs.item_tests(q, score_range=(-3, 3)).iloc[0]
    assert row.p == pytest.approx(stats.wilcoxon(v, method="exact").pvalue, rel=1e-12)


def test_mann_whitney_for_a_between_factor():
    q = _likert()
    q = q[(q.synchrony == "synchronous") & (q.distance_cm == 15)].copy()
    q["group"] = np.where(q.participant < "P08", "near", "far")
    out = rs.item_tests(q, factors=["group"], score_range=(1, 7))
    row = out[(out.test == "Mann-Whitney") & (out.statement == "S1")].iloc[0]
    a = q[(q.statement == "S1") & (q.group == "near")]["score"]
    b = q[(q.statement == "S1") & (q.group == "far")]["score"]
    ref = stats.mannwhitneyu(a, b, alternative="two-sided")
    assert row.p == pytest.approx(ref.pvalue, rel=1e-10)


def test_a_likert_scale_does_not_pass_silently_under_the_papers_default(tmp_path):
    q = _likert()
    path = tmp_path / "q.csv"
    q.to_csv(path, index=False)
    with pytest.warns(rs.ScoreRangeWarning, match=r"inferred 1\.\.7"):
        back = rs.read_questionnaire(path)
    assert back.attrs["score_range"] == (1.0, 7.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", rs.ScoreRangeWarning)
        rs.read_questionnaire(path, score_range=(1, 7))  # stated: no warning
    assert rs.infer_score_range([-3, 0, 2]) == (-3.0, 3.0)
    assert rs.infer_score_range([-80, 55.5]) == (-100.0, 100.0)
    with pytest.raises(rs.HumanDataError, match=r"outside the scale 1\.\.5"):
        rs.read_questionnaire(path, score_range=(1, 5))
