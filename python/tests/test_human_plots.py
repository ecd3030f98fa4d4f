"""Figures of a lab's own data: each checked for content on its matplotlib artists — the
legend outside the data, axis labels with units, the error-bar words of the tables in
the legend, error bars equal to scipy's 95 % t interval, one mark per participant, and
no robot or Table I unless asked."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from scipy import stats  # noqa: E402

import rhi.stats as rs  # noqa: E402
from rhi import plot  # noqa: E402
from rhi.stats.vocabulary import CI95, INDIVIDUALS, SD  # noqa: E402


@pytest.fixture(scope="module")
def analysis():
    exp = rs.synthetic_experiment(5, n_participants=10, distances_cm=(15, 30), synchrony=("sync", "async"), n_trials=3)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return exp, rs.analyse_experiment(exp)


def _overlaps(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def _inside(inner, outer, tol=1.0):
    return inner.x0 >= outer.x0 - tol and inner.x1 <= outer.x1 + tol and inner.y0 >= outer.y0 - tol and inner.y1 <= outer.y1 + tol


def _legend_checks(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert legend is not None
    box = legend.get_window_extent(renderer)
    assert not _overlaps(box, ax.get_window_extent(renderer))  # outside the data
    assert _inside(box, fig.bbox)  # and inside the saved figure
    return ax, [t.get_text() for t in legend.get_texts()], legend.get_title().get_text()


def test_drift_by_condition(analysis):
    exp, a = analysis
    fig = plot.drift_by_condition(a)
    ax, labels, title = _legend_checks(fig)
    assert "(cm)" in ax.get_ylabel() and "toward the rubber hand" in ax.get_ylabel()
    assert "(cm)" in ax.get_xlabel()
    assert sum(f"mean, {CI95}" in t for t in labels) == 2  # synchronous and asynchronous
    assert sum(INDIVIDUALS in t for t in labels) == 2
    assert CI95 in title and not any("robot" in t or "Table I" in t for t in labels)
    # The bars are scipy's 95 % t interval of the participants' drift (cm).
    data = a.exclusion.data
    sync = ax.containers[0]
    segs = sync.lines[2][0].get_segments()
    for seg, d in zip(segs, (15, 30)):
        v = data[(data.distance_cm == d) & (data.synchrony == "synchronous")]["proprioceptive_drift_mm"].dropna() / 10
        lo, hi = stats.t.interval(0.95, len(v) - 1, loc=v.mean(), scale=stats.sem(v))
        assert (seg[0][1], seg[1][1]) == (pytest.approx(lo, rel=1e-12), pytest.approx(hi, rel=1e-12))
    # One line per participant per synchrony level.
    people = [line for line in ax.get_lines() if line.get_alpha() == 0.25]
    assert len(people) == 2 * data["participant"].nunique()
    plt.close(fig)


def test_drift_with_table1_and_robot_only_when_asked(analysis):
    _, a = analysis
    robot = pd.DataFrame({"distance_cm": [15.0, 15.0, 30.0, 30.0], "modality": "both", "synchrony": "synchronous",
                          "drift_cm": [1.0, 1.2, 0.5, 0.7]})
    fig = plot.drift_by_condition(a, table1=True, robot=robot)
    ax, labels, title = _legend_checks(fig)
    assert any(f"Table I: mean, {CI95}" in t for t in labels)
    assert any(f"robot (synchronous): mean, {SD} over seeds" in t for t in labels)
    assert SD in title
    bars = ax.containers[-1].lines[2][0].get_segments()
    assert bars[0][1][1] - bars[0][0][1] == pytest.approx(2 * np.std([1.0, 1.2], ddof=1), rel=1e-12)
    plt.close(fig)


def test_relative_drift(analysis):
    _, a = analysis
    fig = plot.relative_drift(a)
    ax, labels, _ = _legend_checks(fig)
    assert "relative" in ax.get_ylabel() and "cm/cm" in ax.get_ylabel()
    data = a.exclusion.data
    v = data[(data.distance_cm == 30) & (data.synchrony == "synchronous")]["proprioceptive_drift_mm"].dropna() / 10 / 30
    mean = ax.containers[0].lines[0].get_ydata()[1]
    assert mean == pytest.approx(v.mean(), rel=1e-12)
    assert sum(CI95 in t for t in labels) == 2
    plt.close(fig)


def test_questionnaire_items(analysis):
    exp, _ = analysis
    fig = plot.questionnaire_items(exp.questionnaire, score_range=exp.score_range, illusion=["S1", "S2", "S3"])
    ax, labels, title = _legend_checks(fig)
    assert "-100 to 100 scale" in ax.get_ylabel()
    assert [t.get_text() for t in ax.get_xticklabels()] == [f"S{i}" for i in range(1, 11)]
    assert sum(f"mean, {CI95}" in t for t in labels) == 2 and "scale midpoint (0)" in labels
    bold = [t.get_text() for t in ax.get_xticklabels() if t.get_fontweight() == "bold"]
    assert bold == ["S1", "S2", "S3"]
    # S1, synchronous: the mean over participants of their mean over distances.
    q = exp.questionnaire
    per = q[(q.statement == "S1") & (q.synchrony == "synchronous")].groupby("participant")["score"].mean()
    assert ax.containers[0].lines[0].get_ydata()[0] == pytest.approx(per.mean(), rel=1e-12)
    plt.close(fig)


def test_drift_vs_illusion(analysis):
    _, a = analysis
    fig = plot.drift_vs_illusion(a)
    ax, labels, title = _legend_checks(fig)
    assert "(cm)" in ax.get_ylabel() and "illusion index (score units" in ax.get_xlabel()
    assert labels == ["synchronous", "asynchronous"]
    data = a.exclusion.data.dropna(subset=["proprioceptive_drift_mm", "illusion_index"])
    r = rs.rm_correlation(data, "illusion_index", "proprioceptive_drift_mm").iloc[0]
    assert f"r = {r['r']:.2f}" in title
    n_points = sum(len(c.get_offsets()) for c in ax.collections)
    assert n_points == len(data)
    plt.close(fig)
