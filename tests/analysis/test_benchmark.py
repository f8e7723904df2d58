"""The planner benchmark: tidy rows, metrics against a direct computation, bootstrap CIs."""

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.benchmark import (
    METRICS,
    aggregate,
    bootstrap_ci,
    run_benchmark,
    run_metrics,
    scenario,
)


def test_run_benchmark_rows_and_aggregate():
    runs = run_benchmark(["straight", "roadmap"], ["random:1"], [0, 1], n_jobs=1, max_steps=25,
                         n_particles=30, weights={"roadmap": [0.25, 1.0]})
    assert len(runs) == 2 + 4
    assert set(runs.planner) == {"straight", "roadmap"}
    assert runs.weight[runs.planner == "straight"].isna().all()
    assert sorted(runs.weight[runs.planner == "roadmap"].unique()) == [0.25, 1.0]
    assert (runs.completion == 0).all()  # 25 steps cannot reach a goal 5 m away
    for m in METRICS:
        assert m in runs and np.isfinite(runs[m]).all(), m
    agg = aggregate(runs, n_boot=200)
    assert len(agg) == 3 and (agg.n == 2).all()
    assert (agg.rmse_x_lo <= agg.rmse_x + 1e-12).all()
    assert (agg.rmse_x <= agg.rmse_x_hi + 1e-12).all()


def test_run_metrics_by_hand():
    steps = pd.DataFrame({"seed": [0, 0, 1], "x": [1.0, 2.0, 0.0], "x_est": [1.5, 2.0, 0.0],
                          "y": [0.0, 0.0, 1.0], "y_est": [0.0, -1.0, 1.0],
                          "cov_xx": [1.0, 2.0, 3.0], "cov_yy": [1.0, 1.0, 1.0],
                          "det_cov": [1.0, np.e, 1.0]})
    m = run_metrics(steps).set_index("seed")
    assert m.loc[0, "rmse_x"] == pytest.approx(np.sqrt(0.125))
    assert m.loc[0, "mae_y"] == pytest.approx(0.5)
    assert m.loc[0, "mean_trace"] == pytest.approx(2.5)
    assert m.loc[0, "mean_logdet"] == pytest.approx(0.5)
    assert m.loc[1, "rmse_x"] == 0.0


def test_bootstrap_ci():
    rng = np.random.default_rng(0)
    assert bootstrap_ci(np.full(5, 2.0), rng) == (2.0, 2.0, 2.0)
    mean, lo, hi = bootstrap_ci(np.arange(100.0), rng)
    assert mean == 49.5 and lo < 49.5 < hi and hi - lo == pytest.approx(11.3, abs=2.5)
    assert np.isnan(bootstrap_ci(np.array([np.nan]), rng)[0])


def test_scenarios():
    assert scenario("lab")["params"] == {"w_d": 0.1}
    assert scenario("magnavjl")["params"]["v"] == 60.0
    with pytest.raises(ValueError, match="'moon'"):
        scenario("moon")
