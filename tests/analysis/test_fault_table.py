"""The fault table's per-run numbers on hand-made frames."""

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.fault_table import TARGETS, fault_metrics, fault_table, target_checks
from magnav.sim.faults import Bias, Kidnap


def frame(err, status=None, n=250):
    k = np.arange(1, n + 1)
    err = np.asarray(err, dtype=float)
    df = pd.DataFrame({"step": k, "x": err, "y": 0.0, "x_est": 0.0, "y_est": 0.0,
                       "cov_xx": 0.01, "cov_xy": 0.0, "cov_yy": 0.04, "err": err,
                       "ess": 100.0, "filter_status": status if status is not None else "ok"})
    df.attrs["reached_goal"] = True
    return df


def test_kidnap_metrics_by_hand():
    clean = frame(np.full(250, 0.05))
    err = np.full(250, 0.05)
    err[99:130] = 1.0  # jump at step 100, back under 2 x 0.05 at step 131
    status = np.array(["ok"] * 250, dtype=object)
    status[104] = "recovering"  # step 105
    df = frame(err, status)
    m = fault_metrics(df, clean, [Kidnap(100, 1.0, 0.0)], 250)
    assert m["recover_steps"] == 31 and m["flag_steps"] == 5
    assert m["err_after"] == 1.0 and m["err_after_delta"] == pytest.approx(0.95)
    # NEES of e = (1, 0) with var_x = 0.01: 100
    assert m["nees_after"] == pytest.approx(100.0)
    assert m["ess_frac"] == pytest.approx(0.4)


def test_bias_window_counts_from_its_end():
    clean = frame(np.full(250, 0.05))
    err = np.full(250, 0.05)
    err[99:160] = 0.5  # bias steps 100..149, error 0.5 until step 160, back at step 161
    m = fault_metrics(frame(err), clean, [Bias(100, 50, 500.0)], 250)
    assert m["recover_steps"] == 12  # from the last biased step (149) to step 161
    assert m["err_after"] == 0.05  # 20 steps after the bias ends (step 169)
    assert m["err_before"] == 0.05

def test_table_and_targets():
    rows = []
    for seed in range(4):
        rows.append({"fault": "outlier +20000 nT", "map": "paper", "filter": "robust",
                     "seed": seed, "ess_frac": 0.05 if seed == 0 else 0.8, "err_after_delta": 0.0,
                     "flag_steps": 0.0, "recover_steps": 0.0, "completed": True,
                     "raised": False, "clean_completed": True})
    table = fault_table(pd.DataFrame(rows))
    assert table.ess_ok.iloc[0] == pytest.approx(0.75)
    checks = target_checks(table, pd.DataFrame(rows))
    first = checks.iloc[0]
    assert not first.met and first.miss == pytest.approx(0.25)
    assert len(checks) == len(TARGETS)
