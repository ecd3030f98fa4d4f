"""The figures a reviewer checks: short titles inside the figure, error bars that say what
they are and are what they say, legends outside the data, distinct colours, the
stimulation onset labelled, the drift axis scaled to the stimulation, g_t on its own
axis. Drawn from hand-made tables, so every expectation is known."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
from scipy import stats  # noqa: E402

from rhi import plot  # noqa: E402


def _comparison():
    d = np.array([15.0, 25.0, 35.0])
    c = pd.DataFrame({"distance_cm": d})
    c["human_table1_mean_cm"] = [1.5, 1.3, 0.8]
    c["human_table1_sd_cm"] = [2.7, 2.4, 1.8]
    c["human_table1_n"] = [20, 17, 19]
    c["human_table1_ci95_cm"] = stats.t.ppf(0.975, c["human_table1_n"] - 1) * c["human_table1_sd_cm"] / np.sqrt(c["human_table1_n"])
    c["human_data_mean_cm"] = [1.2, 1.0, 0.5]
    c["human_data_ci95_low_cm"] = [0.2, 0.1, -0.3]
    c["human_data_ci95_high_cm"] = [2.4, 1.7, 1.1]
    c["human_data_async_mean_cm"] = [0.1, -0.1, 0.0]
    c["human_data_async_ci95_low_cm"] = [-0.8, -0.9, -0.7]
    c["human_data_async_ci95_high_cm"] = [1.0, 0.6, 0.9]
    c["robot_mean_cm"] = [1.06, 0.9, 0.4]
    c["robot_sd_cm"] = [0.09, 0.05, 0.02]
    c["robot_async_mean_cm"] = [0.05, 0.02, 0.01]
    c["robot_async_sd_cm"] = [0.01, 0.01, 0.01]
    return c


def _inside(inner, outer, tol=1.0):
    return inner.x0 >= outer.x0 - tol and inner.x1 <= outer.x1 + tol and inner.y0 >= outer.y0 - tol and inner.y1 <= outer.y1 + tol


def _overlaps(a, b):
    return not (a.x1 <= b.x0 or b.x1 <= a.x0 or a.y1 <= b.y0 or b.y1 <= a.y0)


def test_drift_vs_distance_title_legend_and_bars():
    c = _comparison()
    fig = plot.drift_vs_distance(c, data_label="SYNTHETIC data set", robot_seeds=4)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle
    assert title is not None and len(title.get_text()) <= 60
    assert _inside(title.get_window_extent(renderer), fig.bbox)  # not cut at either edge
    legend = fig.legends[0]
    box = legend.get_window_extent(renderer)
    assert _inside(box, fig.bbox)
    for ax in fig.axes:
        assert not _overlaps(box, ax.get_window_extent(renderer))  # outside the data
        assert "toward the rubber hand" in ax.get_ylabel()
    labels = [t.get_text() for t in legend.get_texts()]
    assert len(labels) == 5
    assert sum("95 % CI" in t for t in labels) == 3 and sum("SD over seeds" in t for t in labels) == 2
    assert "robot, ±1 SD over 4 seeds" in legend.get_title().get_text()
    # Distinct colours, one per series.
    ax = fig.axes[0]
    colours = [mcolors.to_hex(cont.lines[0].get_color()) for cont in ax.containers]
    assert len(set(colours)) == 5
    # The bars are the table's: Table I's 95 % CI half-width, the robot's SD.
    for cont, lo_hi in ((ax.containers[0], c["human_table1_ci95_cm"]), (ax.containers[3], c["robot_sd_cm"])):
        segs = cont.lines[2][0].get_segments()
        lengths = [s[1][1] - s[0][1] for s in segs]
        np.testing.assert_allclose(lengths, 2 * lo_hi, rtol=1e-12)
    segs = ax.containers[1].lines[2][0].get_segments()
    np.testing.assert_allclose([s[0][1] for s in segs], c["human_data_ci95_low_cm"], rtol=1e-12)
    np.testing.assert_allclose([s[1][1] for s in segs], c["human_data_ci95_high_cm"], rtol=1e-12)
    plt.close(fig)


