"""The panels of Fig. 13 (magnav.viz.arrival_plots) drawn from small tables: their bars, curves,
contours and labels."""

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.contour import QuadContourSet

from magnav.maps.grid import GridMap
from magnav.viz import arrival_plots as ap

matplotlib.use("Agg")
MAPS = ["lab", "detour:0"]
PLANNERS = ["straight", "roadmap"]


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def _table():
    rows = []
    for i, m in enumerate(MAPS):
        for j, pl in enumerate(PLANNERS):
            a, f = 0.5 + 0.2 * i + 0.1 * j, 0.05 * (i + j)
            rows.append({"map": m, "planner": pl, "stop_on": "confident", "arrived": a,
                         "arrived_lo": a - 0.1, "arrived_hi": a + 0.05, "false_arrival": f,
                         "false_arrival_lo": 0.0, "false_arrival_hi": f + 0.02,
                         "left_map": 0.25 if (m, pl) == ("lab", "roadmap") else 0.0})
    rows.append({**rows[0], "stop_on": "estimate", "arrived": 0.3})  # another rule: left out
    return pd.DataFrame(rows)


def test_arrival_rates_draw_a_bar_up_and_one_down_per_planner_and_map():
    fig, ax = plt.subplots()
    ap.plot_arrival_rates(ax, _table(), MAPS, PLANNERS)
    bars = ax.patches
    assert len(bars) == 2 * len(MAPS) * len(PLANNERS)
    heights = sorted(round(b.get_height(), 6) for b in bars)
    t = _table()[lambda d: d.stop_on == "confident"]
    want = sorted([round(v, 6) for v in t.arrived] + [round(-v, 6) for v in t.false_arrival])
    assert heights == want  # true arrival up, false arrival down; the estimate row left out
    assert [tx.get_text() for tx in ax.get_xticklabels()] == MAPS
    assert ax.get_ylabel() == "true arrival (up) / false arrival (down)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == PLANNERS
    # room below for the largest false arrival's interval (0.17 here: the least, 0.55)
    assert ax.get_ylim() == (-0.55, 1.2)
    # the share of runs that left the map, above the one bar that has some
    notes = [tx for tx in ax.texts]
    assert [tx.get_text() for tx in notes] == ["25%\nleft"]
    assert notes[0].get_position()[1] == pytest.approx(0.6 + 0.05 + 0.02)
    # the colours are the planners'
    assert {tuple(b.get_facecolor()[:3]) for b in bars} == {
        matplotlib.colors.to_rgb(ap.PLANNER_COLORS[p]) for p in PLANNERS}


def test_arrival_rates_of_a_map_without_rows_draw_nothing_there():
    fig, ax = plt.subplots()
    ap.plot_arrival_rates(ax, _table(), [*MAPS, "synthetic"], PLANNERS)
    assert sum(np.isfinite(b.get_height()) for b in ax.patches) == 8


def test_arrival_rates_make_room_for_a_large_false_arrival():
    t = _table().assign(false_arrival_hi=0.7, left_map=0.0)
    fig, ax = plt.subplots()
    ap.plot_arrival_rates(ax, t, MAPS, PLANNERS)
    assert ax.get_ylim()[0] == pytest.approx(-0.8)
    assert len(ax.texts) == 0  # no run left the map
    # without the column (an older table) nothing is written above the bars
    fig, ax = plt.subplots()
    ap.plot_arrival_rates(ax, _table().drop(columns="left_map"), MAPS, PLANNERS)
    assert len(ax.texts) == 0


def _nav(field):
    xs, ys = np.linspace(0.5, 2.5, 5), np.linspace(0.5, 1.5, 3)
    gx, gy = np.meshgrid(xs, ys)
    p = np.clip(1.2 - 0.3 * gx.ravel(), 0, 1)
    return pd.DataFrame({"goal_x": gx.ravel(), "goal_y": gy.ravel(), "p_straight": p * 0.8,
                         "p_planned": p})


def test_navigability_panel():
    x, y = np.linspace(0, 3, 7), np.linspace(0, 2, 5)
    field = GridMap(x, y, 25000.0 + np.add.outer(y, x))
    nav = _nav(field)
    fig, ax = plt.subplots()
    ap.plot_navigability(ax, field, nav, "p_planned", start=(0.2, 1.0), title="planned")
    meshes = [c for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 2  # the map, then the probabilities over it
    assert meshes[1].get_array().size == 15
    np.testing.assert_allclose(np.sort(meshes[1].get_array().ravel()), np.sort(nav.p_planned))
    assert any(isinstance(c, QuadContourSet) for c in ax.collections)  # 0.95 is crossed
    assert ax.get_title() == "planned"
    assert len(fig.axes) == 2 and fig.axes[1].get_ylabel() == "P(|truth - goal| < tolerance)"
    # below the confidence everywhere: no contour
    fig, ax = plt.subplots()
    ap.plot_navigability(ax, field, nav, "p_straight", start=(0.2, 1.0))
    assert not any(isinstance(c, QuadContourSet) for c in ax.collections)
    assert ax.get_title() == "p_straight"


def _reliability(claimed, observed):
    return pd.DataFrame({"bin_lo": 0.0, "bin_hi": 1.0, "n": [3] * len(claimed),
                         "claimed": claimed, "observed": observed,
                         "observed_lo": np.subtract(observed, 0.1),
                         "observed_hi": np.minimum(np.add(observed, 0.1), 1.0)})


def test_reliability_panel():
    fig, ax = plt.subplots()
    ap.plot_reliability(ax, {"confident": _reliability([0.5, 0.97], [0.4, 0.95]),
                             "estimate": _reliability([0.3, 0.6, 0.9], [0.5, 0.5, 0.6])})
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["calibrated", "stop_on='confident'", "stop_on='estimate'"]
    assert ax.get_xlabel() == "belief's probability of the goal at the stop"
    assert ax.get_ylabel() == "observed: truth within the tolerance"
    assert len(ax.texts) == 5  # the number of runs beside every point
    diag = ax.get_lines()[0]
    np.testing.assert_array_equal(diag.get_xdata(), [0, 1])


def test_coverage_panel():
    cov = pd.DataFrame({"planner": ["straight", "roadmap", "all"], "map": ["lab", "lab", "all"],
                        "n_steps": [10, 20, 30], "cov50": [0.4, 0.5, 0.47],
                        "cov90": [0.8, 0.9, 0.87], "cov95": [0.9, 0.96, 0.94]})
    fig, ax = plt.subplots()
    ap.plot_coverage(ax, cov)
    points = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert len(points) == 3 and all(len(p.get_xdata()) == 2 for p in points)  # "all" left out
    np.testing.assert_allclose(points[2].get_ydata(), [0.9, 0.96])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["straight / lab", "roadmap / lab"]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["50% disk", "90% disk",
                                                                   "95% disk"]
    assert ax.get_ylabel() == "fraction of steps with the truth inside"
