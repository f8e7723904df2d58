"""The benchmark with the confident stop (magnav.analysis.benchmark): the stop_on column, the
credible-disk counts of each run, their pooling per cell, the arrival metrics, the resumable
store of each cell."""

import logging

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.benchmark import (
    COVERAGE_LEVELS,
    METRICS,
    aggregate,
    run_benchmark,
    run_metrics,
)


def _steps(levels_by_seed):
    rows = []
    for seed, levels in levels_by_seed.items():
        for lv in levels:
            rows.append({"seed": seed, "x": 1.0, "x_est": 1.1, "y": 0.0, "y_est": 0.0,
                         "cov_xx": 0.01, "cov_yy": 0.01, "det_cov": 1e-4,
                         "credible_level": lv})
    return pd.DataFrame(rows)


def test_run_metrics_counts_the_steps_inside_each_credible_disk():
    m = run_metrics(_steps({3: [0.1, 0.5, 0.51, 0.9, 0.95, 0.96], 7: [0.99, 0.2]}))
    m = m.set_index("seed")
    assert COVERAGE_LEVELS == (0.5, 0.9, 0.95)
    # a level equal to the disk's is inside it (the smallest disk that holds the truth)
    assert m.loc[3, ["n_in50", "n_in90", "n_in95"]].tolist() == [2, 4, 5]
    assert m.loc[7, ["n_in50", "n_in90", "n_in95"]].tolist() == [1, 1, 1]
    assert m.n_in95.dtype.kind == "i"
    # a table without the column (an old log): no counts
    old = run_metrics(_steps({0: [0.3]}).drop(columns="credible_level"))
    assert not any(c.startswith("n_in") for c in old.columns)


def _runs(rows):
    base = {m: 0.5 for m in METRICS}
    return pd.DataFrame([{"map": "lab", "planner": "straight", "weight": np.nan,
                          **base, **r} for r in rows])


def test_aggregate_pools_the_coverage_over_steps_per_stopping_rule():
    runs = _runs([
        {"stop_on": "confident", "seed": 0, "steps": 10, "n_in50": 10, "n_in90": 10,
         "n_in95": 10},
        {"stop_on": "confident", "seed": 1, "steps": 30, "n_in50": 5, "n_in90": 20,
         "n_in95": 27},
        {"stop_on": "estimate", "seed": 0, "steps": 20, "n_in50": 4, "n_in90": 8, "n_in95": 9}])
    agg = aggregate(runs)
    assert agg.stop_on.tolist() == ["confident", "estimate"]
    conf = agg.iloc[0]
    assert conf.n == 2 and conf.n_steps == 40
    assert conf.cov50 == pytest.approx(15 / 40)   # pooled, not (1 + 1/6) / 2
    assert conf.cov90 == pytest.approx(30 / 40)
    assert conf.cov95 == pytest.approx(37 / 40)
    est = agg.iloc[1]
    assert est.n == 1 and est.cov95 == pytest.approx(9 / 20)
    for m in ("arrived", "false_arrival", "not_confident"):
        assert m in METRICS and m in agg and f"{m}_lo" in agg


def test_aggregate_of_the_arrival_counts():
    outcomes = [(1, 0, 0, 0), (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)]
    runs = _runs([{"stop_on": "confident", "seed": s, "steps": 5 if gone == 0 else 0,
                   "arrived": a, "false_arrival": f, "not_confident": n, "left_map": gone,
                   **({"rmse_x": float("nan")} if gone else {})}
                  for s, (a, f, n, gone) in enumerate(outcomes)])
    row = aggregate(runs).iloc[0]
    # rates over every run, the one that left the map at once included; per-step metrics
    # over the runs with steps
    assert row.n == 5 and row.n_no_steps == 1
    assert (row.arrived, row.false_arrival, row.not_confident, row.left_map) == (
        0.4, 0.2, 0.2, 0.2)
    assert row.arrived_lo <= 0.4 <= row.arrived_hi
    assert row.rmse_x == 0.5
    assert "cov95" not in aggregate(runs)  # no counts, no coverage


@pytest.fixture(scope="module")
def confident(tmp_path_factory):
    store = tmp_path_factory.mktemp("bench")
    kw = dict(n_jobs=1, max_steps=20, n_particles=30, stop_on="confident", store=store)
    return store, kw, run_benchmark(["straight"], ["random:1"], [0, 1], **kw)


def test_confident_rows_and_their_counts(confident):
    _, _, runs = confident
    assert len(runs) == 2 and (runs.stop_on == "confident").all()
    assert list(runs.columns[:5]) == ["map", "planner", "weight", "stop_on", "seed"]
    # 20 steps cannot reach a goal 5 m away: every run ends at the cap, not at the goal
    assert (runs.termination == "max_steps").all()
    assert (runs.completion == 0).all() and (runs.arrived == 0).all()
    assert (runs.false_arrival == 0).all() and (runs.not_confident == 0).all()
    assert (runs.left_map == runs.termination.eq("left_map")).all()
    for c in ("n_in50", "n_in90", "n_in95"):
        assert ((runs[c] >= 0) & (runs[c] <= runs.steps)).all()
    assert (runs.n_in50 <= runs.n_in90).all() and (runs.n_in90 <= runs.n_in95).all()
    agg = aggregate(runs)
    assert len(agg) == 1 and agg.n_steps.iloc[0] == 40
    assert agg.cov95.iloc[0] == pytest.approx(runs.n_in95.sum() / 40)


def test_each_cell_runs_into_its_own_resumable_store(confident, caplog):
    store, kw, runs = confident
    assert [p.name for p in sorted(store.iterdir())] == ["random_1-straight-confident"]
    with caplog.at_level(logging.INFO, logger="magnav"):
        again = run_benchmark(["straight"], ["random:1"], [0, 1], **kw)
    assert "0 to run, 2 already stored" in caplog.text
    pd.testing.assert_frame_equal(again, runs)
    # the paper's rule is another cell, beside it
    run_benchmark(["straight"], ["random:1"], [0], **{**kw, "stop_on": "estimate"})
    assert sorted(p.name for p in store.iterdir()) == ["random_1-straight-confident",
                                                        "random_1-straight-estimate"]


def test_without_a_store_the_rule_is_the_paper_one():
    runs = run_benchmark(["straight"], ["random:1"], [0], n_jobs=1, max_steps=5,
                         n_particles=20)
    assert (runs.stop_on == "estimate").all()
    assert "status" not in runs
