"""The fault figures draw one panel per case and a line per filter that ran."""

import matplotlib

matplotlib.use("Agg")

import pandas as pd  # noqa: E402

from magnav.sim.faults import Bias, Kidnap  # noqa: E402
from magnav.viz.fault_plots import bias_kld_figure, fault_traces_figure  # noqa: E402


def _frame(n=5):
    return pd.DataFrame({"step": range(1, n + 1), "err": [0.1] * n,
                         "filter_status": ["ok"] * n, "n_particles": [50, 60, 500, 80, 50]})


def test_traces_skip_a_run_that_raised():
    cases = {"a": ("paper", [Bias(2, 2, 100.0)]), "b": ("lab", [Kidnap(3, 0.0, 1.0)])}
    fig = fault_traces_figure(cases, ["paper", "fogm"],
                              lambda sc, f, filt: None if filt == "paper" else _frame(), 2)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["paper: raised", "fogm"] and len(fig.axes) == 2


def test_bias_kld_figure_has_both_panels():
    table = pd.DataFrame({"fault": ["none", "x", "x"], "map": "paper",
                          "filter": ["paper", "paper", "fogm"], "rmse_ratio": [1, 3.0, 1.1]})
    fig = bias_kld_figure(table, _frame(), 3, "t")
    assert len(fig.axes) == 3 and len(fig.axes[0].patches) == 2
