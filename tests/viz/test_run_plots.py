"""magnav.viz.run_plots: the figures of runs at several weights (Figs. 5-9)."""

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest

from magnav.analysis.lab_runs import LabRuns
from magnav.analysis.outliers import iqr_outlier_table
from magnav.maps.synthetic import gaussian_peak_map
from magnav.sim.episode import run_episode
from magnav.sim.metrics import cumulative_path_length
from magnav.viz import run_plots as rp
from magnav.viz.plotting import wh_colors

matplotlib.use("Agg")
WEIGHTS = (0.0, 5.0)


@pytest.fixture(scope="module")
def field():
    return gaussian_peak_map()


@pytest.fixture(scope="module")
def runs(field):
    return {w: run_episode(field, w_h=w, seed=0, n_particles=60, n_hypotheses=8, horizon=5,
                           max_steps=40) for w in WEIGHTS}


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_runs_on_map_labels_each_weight(field, runs):
    fig, ax = plt.subplots()
    rp.plot_runs_on_map(ax, field, runs, wh_colors(WEIGHTS), estimate=False)
    labels = [ln.get_label() for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert labels == ["$w_h$ = 0", "$w_h$ = 5"]
    colors = [ln.get_color() for ln in ax.get_lines() if ln.get_label() in labels]
    assert colors == [wh_colors(WEIGHTS)[w] for w in WEIGHTS]


def test_det_cov_over_time_or_distance(runs):
    fig, ax = plt.subplots()
    rp.plot_det_cov(ax, runs, wh_colors(WEIGHTS), lw=1.4)
    assert ax.get_yscale() == "log"
    line = ax.get_lines()[1]
    np.testing.assert_array_equal(line.get_xdata(), runs[5.0].t)
    np.testing.assert_array_equal(line.get_ydata(), runs[5.0].det_cov)
    assert line.get_linewidth() == 1.4 and line.get_label() == "$w_h$ = 5"
    fig, ax = plt.subplots()
    rp.plot_det_cov(ax, runs, wh_colors(WEIGHTS), x="distance")
    np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(),
                                  cumulative_path_length(runs[0.0]))
    with pytest.raises(ValueError, match="x must be"):
        rp.plot_det_cov(ax, runs, wh_colors(WEIGHTS), x="steps")


def test_lab_run_title_says_data_weight_and_outcome(field, runs):
    lab = LabRuns(runs=dict(runs), field=field, emulated=True, experiment=None, w_d=0.1)
    fig = rp.plot_lab_run(lab, 5.0, letter="d", color="C0", ellipses_every=10)
    title = fig.axes[0].get_title()
    assert title.startswith("Fig. 8d (emulated): lab run, $w_h$ = 5, ")
    assert f"{len(runs[5.0])} steps, {runs[5.0].attrs['termination']}" in title
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["truth", "estimate"]


def test_entropy_iqr_has_a_panel_per_weight_and_estimator(runs):
    _, marks = iqr_outlier_table(runs)
    fig, names = rp.plot_entropy_iqr(runs, marks, list(WEIGHTS), wh_colors(WEIGHTS),
                                     title="T")
    assert names == ["corrected", "printed"]
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 4
    assert panels[0].get_title().startswith("$w_h$ = 0, corrected Boers estimate: ")
    assert panels[-1].get_title().startswith("$w_h$ = 5, paper's printed estimator: ")
    assert fig.legends[0].get_title().get_text() == "T"
    only = {k: v for k, v in marks.items() if k[0] == "corrected"}
    assert rp.plot_entropy_iqr(runs, only, list(WEIGHTS), wh_colors(WEIGHTS))[1] == ["corrected"]
