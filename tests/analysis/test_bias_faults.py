"""The offset/drift table: true biases, ratios against the paper filter's fault-free RMSE."""

import pandas as pd
import pytest

from magnav.analysis.bias_faults import bias_table, bias_targets, kld_table, true_bias
from magnav.sim.faults import Bias, Drift


def test_true_bias_of_offsets_and_drift():
    assert true_bias([Bias(1, 10, 100.0)], 5) == 100.0
    assert true_bias([Bias(1, 10, 100.0)], 11) == 0.0
    assert true_bias([Drift(1, 5.0)], 21) == pytest.approx(10.0)


def _runs():
    rows = []
    for seed, (clean, off, fogm) in enumerate([(0.1, 0.3, 0.11), (0.2, 0.5, 0.21)]):
        rows += [
            {"fault": "none", "map": "paper", "filter": "paper", "seed": seed, "rmse": clean,
             "left_map": False, "completed": True, "bias_ok": True},
            {"fault": "offset", "map": "paper", "filter": "paper", "seed": seed, "rmse": off,
             "left_map": seed == 1, "completed": False, "bias_ok": False},
            {"fault": "offset", "map": "paper", "filter": "fogm", "seed": seed, "rmse": fogm,
             "left_map": False, "completed": True, "bias_ok": True}]
    return pd.DataFrame(rows)


def test_ratios_are_over_the_paper_filters_fault_free_rmse():
    t = bias_table(_runs()).set_index(["fault", "filter"])
    assert t.loc[("offset", "paper"), "rmse_ratio"] == pytest.approx(0.8 / 0.3)
    assert t.loc[("offset", "fogm"), "rmse_ratio"] == pytest.approx(0.32 / 0.3)
    assert t.loc[("offset", "paper"), "left_map"] == 0.5
    targets = bias_targets(bias_table(_runs()))
    assert list(targets.met) == [True, True, True]


def test_kld_table_compares_with_the_fixed_count():
    runs = pd.DataFrame({"n_particles": ["(50, 500)", "(50, 500)", "500", "500"],
                         "seed": [0, 1, 0, 1], "rmse": [0.11, 0.13, 0.1, 0.1],
                         "mean_count": [200.0, 300.0, 500.0, 500.0],
                         "completed": [True, False, True, True]})
    t = kld_table(runs).set_index("n_particles")
    assert t.loc["(50, 500)", "rmse_ratio"] == pytest.approx(1.2)
    assert t.loc["(50, 500)", "count_fraction"] == pytest.approx(0.5)
