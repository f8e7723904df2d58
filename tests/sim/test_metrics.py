"""Run statistics of an episode frame (magnav.sim.metrics)."""

import math

import numpy as np
import pandas as pd
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.sim.episode import run_episode
from magnav.sim.metrics import (
    TRAJECTORY_KEYS,
    cumulative_path_length,
    det_cov_trend,
    final_dist_goal,
    mean_log_det,
    position_rmse,
    summarize_episode,
    trajectory_metrics,
)

FIELD = gaussian_peak_map()

SMALL = {"n_particles": 100, "n_hypotheses": 10}



def test_summary_of_an_empty_run_is_nan_not_a_crash():
    df = run_episode(FIELD, w_h=0.0, seed=0, max_steps=3, **SMALL).iloc[:0]
    s = summarize_episode(df)
    assert s["steps"] == 0 and np.isnan(s["rmse"])


# ---- the three bugs that the suite let through -------------------------------------------
def test_nees_against_a_hand_computed_value():
    # e = (1, 2), P = [[2, .5], [.5, 1]]: e^T P^-1 e = (1 - 2 + 8) / 1.75 = 4
    df = pd.DataFrame({"t": [0.1], "x": [1.0], "y": [2.0], "x_est": [0.0], "y_est": [0.0],
                       "cov_xx": [2.0], "cov_xy": [0.5], "cov_yy": [1.0], "det_cov": [1.75],
                       "err": [math.sqrt(5.0)]})
    assert trajectory_metrics(df, (0, 0), (5, 0))["nees_mean"] == pytest.approx(4.0)


def test_position_rmse_by_hand_with_errors_that_change_sign_and_size():
    """sqrt(mean(ex^2 + ey^2)), not sqrt(mean(ex)^2 + mean(ey)^2): errors that cancel on
    average still count. ex = (1, -3, 2), ey = (-2, 0, 4): sum of squares 5 + 9 + 20 = 34."""
    df = pd.DataFrame({"x": [1.0, -1.0, 5.0], "x_est": [0.0, 2.0, 3.0],
                       "y": [0.0, 1.0, 4.0], "y_est": [2.0, 1.0, 0.0]})
    assert position_rmse(df) == pytest.approx(math.sqrt(34.0 / 3.0), rel=1e-12)
    # means of the errors: (0, 2/3); the wrong formula gives 0.667, the right one 3.37
    assert position_rmse(df) > 3.0
    assert position_rmse(df.iloc[[1]]) == pytest.approx(3.0)


def _frame():
    df = pd.DataFrame({"t": [0.1, 0.2, 0.3, 0.4], "x": [1.0, 2.0, 2.0, 3.0],
                       "y": [0.0, 0.0, 1.0, 1.0], "x_est": [1.0, 2.0, 2.0, 3.0],
                       "y_est": [0.0, 0.0, 1.0, 1.0], "det_cov": [4.0, 1.0, 0.01, 1e-4],
                       "cov_xx": 1.0, "cov_xy": 0.0, "cov_yy": 1.0, "err": 0.0})
    df.attrs["start"] = [0.0, 0.0]
    return df


def test_path_length_log_det_and_goal_distance_by_hand():
    df = _frame()
    np.testing.assert_allclose(cumulative_path_length(df), [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(cumulative_path_length(df, start=(1.0, 0.0)), [0.0, 1.0, 2.0,
                                                                             3.0])
    assert mean_log_det(df) == pytest.approx((0.60206 + 0.0 - 2.0 - 4.0) / 4, abs=1e-5)
    df.loc[2, "det_cov"] = 0.0  # a collapsed cloud
    assert mean_log_det(df) == -math.inf
    assert final_dist_goal(df, (3.0, 5.0)) == pytest.approx(4.0)
    assert det_cov_trend(df, 0, k=2) == "shrinks" and det_cov_trend(_frame()[::-1].reset_index(
        drop=True), 0, k=2) == "grows"


def test_trajectory_metrics_deviation_sides():
    """Left of start -> goal is positive: a path that bulges left by 1 and right by 0.5."""
    df = _frame()
    df["y"] = [1.0, -0.5, 0.0, 0.0]
    m = trajectory_metrics(df, (0.0, 0.0), (4.0, 0.0))
    assert m["max_dev_left"] == pytest.approx(1.0) and m["max_dev_right"] == pytest.approx(0.5)
    assert m["max_abs_dev"] == pytest.approx(1.0) and m["time_s"] == pytest.approx(0.4)
    assert set(m) == set(TRAJECTORY_KEYS)
