"""Labels of weights, run tables and outlier sentences (magnav.analysis.report)."""

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.outliers import iqr_outlier_table
from magnav.analysis.report import (
    RUN_TABLE_COLUMNS,
    outlier_text,
    run_summary,
    run_table,
    run_table_text,
    w_d_text,
)
from magnav.params import LAB_GOAL, LAB_PLANNER_DEFAULTS, LAB_START, PAPER_W_D


# ---------------------------------------------------------------- w_d labels and run table
def _fake_run(xy, *, w_h, termination, reached, est_off=0.0, det=1e-6):
    xy = np.asarray(xy, dtype=float)
    df = pd.DataFrame({"x": xy[:, 0], "y": xy[:, 1], "x_est": xy[:, 0] + est_off,
                       "y_est": xy[:, 1], "det_cov": np.full(len(xy), det)})
    df.attrs.update({"w_h": w_h, "w_d": 0.1, "goal": list(LAB_GOAL), "goal_tolerance": 0.15,
                     "termination": termination, "reached_goal": reached,
                     "start": list(LAB_START)})
    return df


def test_w_d_text_says_where_the_weight_comes_from():
    assert PAPER_W_D == pytest.approx(1 / 500)
    assert LAB_PLANNER_DEFAULTS["w_d"] == 0.1
    assert w_d_text(0.1) == "w_d = 0.1/mm (inferred; paper 1/500)"
    assert w_d_text(1 / 500) == "w_d = 1/500 per mm (paper)"
    assert w_d_text(0.05, tex=True) == "$w_d$ = 0.05/mm (paper 1/500)"
    assert w_d_text(float("nan")) == "w_d not logged"


def test_run_table_rows_and_text():
    gx, gy = LAB_GOAL
    arrived = _fake_run([[0.0, 0.0], [gx - 0.1, gy]], w_h=0.0, termination="goal",
                        reached=True, est_off=0.03, det=1e-6)
    lost = _fake_run([[0.0, 0.0], [gx - 3.0, gy - 4.0]], w_h=0.5, termination="left_map",
                     reached=False, det=1e-4)
    empty = _fake_run(np.zeros((0, 2)), w_h=1.0, termination="left_map", reached=False)
    row = run_summary(arrived)
    assert row["w_d"] == 0.1 and row["w_d_source"] == "inferred" and row["steps"] == 2
    assert row["final_dist_goal_m"] == pytest.approx(0.1)
    assert row["rmse_m"] == pytest.approx(0.03) and row["mean_log10_det_cov"] == pytest.approx(-6)
    assert row["reached_goal"] is True
    del arrived.attrs["reached_goal"]  # falls back to distance < goal_tolerance
    assert run_summary(arrived)["reached_goal"] is True
    e = run_summary(empty)
    assert e["steps"] == 0 and np.isnan(e["rmse_m"])
    assert e["final_dist_goal_m"] == pytest.approx(np.hypot(gx - LAB_START[0], gy - LAB_START[1]))

    table = run_table({(PAPER_W_D, 0.5): lost, (0.1, 0.0): arrived, (0.1, 0.5): lost,
                       (PAPER_W_D, 1.0): empty})
    assert tuple(table.columns) == RUN_TABLE_COLUMNS
    assert list(zip(table.w_d, table.w_h, strict=True)) == [(0.1, 0.0), (0.1, 0.5),
                                                            (PAPER_W_D, 0.5), (PAPER_W_D, 1.0)]
    assert table.w_d_source.tolist() == ["inferred", "inferred", "paper", "paper"]
    assert table.termination.tolist() == ["goal", "left_map", "left_map", "left_map"]
    assert table.final_dist_goal_m[1] == pytest.approx(5.0)
    text = run_table_text(table).splitlines()
    assert len(text) == 2
    assert text[0].startswith("w_d = 0.1/mm (inferred; paper 1/500): w_h = 0 goal after 2 steps")
    assert "Of the 1 runs with w_h > 0, 0 reached the goal and 1 left the map." in text[0]
    assert text[1].startswith("w_d = 1/500 per mm (paper)")
    assert "0 reached the goal and 2 left the map" in text[1]


def test_outlier_text_is_built_from_the_table():
    e = np.array([1.0, 2.0, 3.0, 2.0, 30.0, 2.0, 1.0, 3.0, 2.0, -30.0, 2.0, np.inf, np.nan])
    res = np.zeros(e.size, dtype=int)
    res[[4, 8]] = 1
    df = pd.DataFrame({"entropy": np.ones(e.size), "entropy_printed": e, "resampled": res})
    table, _ = iqr_outlier_table({0.0: df, 5.0: df})
    lines = outlier_text(table).splitlines()
    assert lines[0] == "corrected estimator: 0 outliers in 2 runs."
    assert lines[1].startswith("printed estimator: 6 outliers in 2 runs (4 above the upper "
                               "fence): 2 at resampling steps, 2 after one, 2 elsewhere")
