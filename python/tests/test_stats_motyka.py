"""Real data: the questionnaire of Motyka & Litwin (2019), against that study's own table.

The files live in <repo>/../shared/external/motyka2019 (or $RHI_SHARED_DIR/external/...)
and are not in the repository. Where they are absent the tests skip, except under CI
(`CI=true`, as GitHub Actions sets it), where a missing file fails them: a CI run must
never pass by silently not checking the real data.
"""

import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import rhi.stats as rs

REPO = Path(__file__).resolve().parents[2]


def _motyka_dir() -> Path:
    env = os.environ.get("RHI_SHARED_DIR")
    shared = Path(env) if env else REPO.parent / "shared"
    return shared / "external" / "motyka2019"


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() == "true"


@pytest.fixture(scope="module")
def files():
    d = _motyka_dir()
    q, p = d / "questionnaire.csv", d / "preprocessed_behavioral.csv"
    missing = [str(f) for f in (q, p) if not f.is_file()]
    if missing:
        message = (
            f"Motyka 2019 data not found: {', '.join(missing)} "
            "(set RHI_SHARED_DIR to the shared folder)"
        )
        if _in_ci():
            pytest.fail(f"{message}; CI=true, so missing third-party data is a failure")
        pytest.skip(message)
    return q, p


@pytest.fixture(scope="module")
def index(files):
    tidy = rs.read_motyka2019_questionnaire(files[0])
    ii = rs.illusion_index(tidy, illusion=rs.MOTYKA2019_ILLUSION, control=rs.MOTYKA2019_CONTROL,
                           conditions=rs.MOTYKA2019_CONDITIONS)
    wide = ii.pivot(index="participant", columns="synchrony", values="illusion_index")
    wide = wide.rename(columns={"synchronous": "sync", "asynchronous": "async"})
    dist = ii.groupby("participant")["distance_cm"].first()
    return wide.join(dist)


def test_tidy_form(files):
    tidy = rs.read_motyka2019_questionnaire(files[0])
    raw = pd.read_csv(files[0])
    assert len(tidy) == len(raw) * 12
    assert list(tidy.columns[:5]) == ["participant", "distance_cm", "synchrony", "statement", "score"]
    one = tidy[(tidy.participant == "4") & (tidy.synchrony == "asynchronous") & (tidy.statement == "Q6")]
    assert one.score.item() == raw.loc[raw.ID == 4, "Q6_asyn"].item()
    assert one.distance_cm.item() == 24  # group F


def test_reproduces_the_studys_illusion_strength(files, index):
    pre = pd.read_csv(files[1])
    pre["participant"] = pre["ID"].astype(str)
    both = pre.merge(index.reset_index(), on="participant", how="inner")
    assert len(both) == len(pre) == 49  # every participant of the study's table
    assert np.allclose(both["sync"], both["str_syn"], rtol=0, atol=1e-12)
    assert np.allclose(both["async"], both["str_asyn"], rtol=0, atol=1e-12)
    assert (both["distance_cm"] == both["Gr"].map({"C": 8, "F": 24})).all()


def test_sync_vs_async_paired_equals_scipy(index):
    r = rs.paired_ttest(index["sync"], index["async"])
    ref = stats.ttest_rel(index["sync"], index["async"])
    assert r.t == pytest.approx(ref.statistic, rel=1e-12)
    assert r.p == pytest.approx(ref.pvalue, rel=1e-12)
    assert r.df == ref.df == 49
    assert r.t > 0  # synchronous stroking gives the stronger illusion


@pytest.mark.parametrize("stroking", ["sync", "async"])
def test_near_vs_far_welch_equals_scipy(index, stroking):
    near = index.loc[index.distance_cm == 8, stroking]
    far = index.loc[index.distance_cm == 24, stroking]
    assert len(near) == len(far) == 25
    r = rs.welch_ttest(near, far)
    ref = stats.ttest_ind(near, far, equal_var=False)
    assert r.t == pytest.approx(ref.statistic, rel=1e-12)
    assert r.p == pytest.approx(ref.pvalue, rel=1e-12)
    assert r.df == pytest.approx(ref.df, rel=1e-12)


def test_bad_file_names_column_and_row(tmp_path, files):
    lines = Path(files[0]).read_text().splitlines()
    cells = lines[3].split(",")
    cells[6] = "5"  # Q3_syn of data row 3 outside −3..3
    lines[3] = ",".join(cells)
    bad = tmp_path / "q.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(rs.HumanDataError) as info:
        rs.read_motyka2019_questionnaire(bad)
    assert (info.value.path, info.value.column, info.value.row) == (str(bad), "Q3_syn", 3)


@pytest.fixture(scope="module")
def strength(files):
    """Illusion strength per participant × synchrony, the study's mixed design."""
    tidy = rs.read_motyka2019_questionnaire(files[0])
    return rs.illusion_index(tidy, illusion=rs.MOTYKA2019_ILLUSION, control=rs.MOTYKA2019_CONTROL,
                             factors=rs.MOTYKA2019_CONDITIONS)


def test_mixed_anova_equals_pingouin_and_t_test_identities(strength):
    import pingouin

    assert rs.design(strength, rs.MOTYKA2019_CONDITIONS) == {"distance_cm": "between", "synchrony": "within"}
    out = rs.rm_anova(strength, ["illusion_index"], factors=rs.MOTYKA2019_CONDITIONS)
    ref = pingouin.mixed_anova(strength, dv="illusion_index", within="synchrony", between="distance_cm",
                               subject="participant")
    assert out["source"].tolist() == ["distance_cm", "synchrony", "synchrony * distance_cm"]
    np.testing.assert_allclose(out["F"], ref["F"], rtol=1e-12)
    np.testing.assert_allclose(out["p"], ref.filter(regex="(?i)p.unc").iloc[:, 0], rtol=1e-12)
    np.testing.assert_allclose(out["df1"], [1, 1, 1])
    np.testing.assert_allclose(out["df2"], [48, 48, 48])
    assert (out["n_participants"] == 50).all()
    # Independent of pingouin, for a 2 (within) × 2 (between) design: the interaction F is
    # the squared Student t of the sync − async differences between the groups, the group
    # F the squared t of the participants' means.
    wide = strength.pivot(index="participant", columns="synchrony", values="illusion_index")
    group = strength.groupby("participant")["distance_cm"].first()
    diff = wide["synchronous"] - wide["asynchronous"]
    mean = (wide["synchronous"] + wide["asynchronous"]) / 2
    t_int = stats.ttest_ind(diff[group == 8], diff[group == 24]).statistic
    t_grp = stats.ttest_ind(mean[group == 8], mean[group == 24]).statistic
    f = dict(zip(out["source"], out["F"]))
    assert f["synchrony * distance_cm"] == pytest.approx(t_int**2, rel=1e-10)
    assert f["distance_cm"] == pytest.approx(t_grp**2, rel=1e-10)
    # The synchrony effect of the paper holds (p < .001); distance does not matter (their title).
    p = dict(zip(out["source"], out["p"]))
    assert p["synchrony"] < 1e-3 and p["distance_cm"] > 0.05


def test_synchrony_contrast_per_group_equals_scipy(strength):
    out = rs.contrast_tests(strength, ["illusion_index"], factors=rs.MOTYKA2019_CONDITIONS, correction="holm")
    assert out["distance_cm"].tolist() == [8, 24]
    for row in out.itertuples():
        w = strength[strength.distance_cm == row.distance_cm].pivot(index="participant", columns="synchrony",
                                                                     values="illusion_index")
        ref = stats.ttest_rel(w["synchronous"], w["asynchronous"])
        assert row.t == pytest.approx(ref.statistic, rel=1e-12)
        assert row.p == pytest.approx(ref.pvalue, rel=1e-12)
    np.testing.assert_allclose(out["p_corrected"], rs.correct_pvalues(out["p"], "holm"))
