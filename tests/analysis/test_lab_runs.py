"""The lab runs of Figs. 8-9 (magnav.analysis.lab_runs): emulated or real logs, read back through
the log schema, and their outcome table."""

import shutil

import numpy as np
import pandas as pd
import pytest

from magnav.analysis.lab_runs import LabRuns, lab_figure_runs
from magnav.analysis.report import RUN_TABLE_COLUMNS
from magnav.io.log_schema import FIGURE_LOG_COLUMNS
from magnav.params import LAB_GOAL, LAB_START, PAPER_W_D

SMALL = {"n_particles": 40, "n_hypotheses": 6, "max_steps": 10, "laps": 1}


@pytest.fixture(scope="module")
def emulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("lab")
    return out, lab_figure_runs(out, w_h_values=(0.0, 5.0), seed=0, w_d=0.1, **SMALL)


def test_emulated_runs_are_read_back_from_the_written_logs(emulated):
    out, lr = emulated
    assert isinstance(lr, LabRuns) and lr.emulated and lr.tag == "emulated"
    assert sorted(lr.runs) == [0.0, 5.0] and lr.experiment is not None
    for w, df in lr.runs.items():
        label = "0" if w == 0.0 else "5"
        assert (out / "logs" / f"lab_emulated_wh{label}.csv").is_file()
        assert set(FIGURE_LOG_COLUMNS) <= set(df.columns)
        assert list(df.attrs["start"])[:2] == list(LAB_START)[:2]
        assert list(df.attrs["goal"]) == list(LAB_GOAL)
        # the file holds what the closed loop recorded
        np.testing.assert_allclose(df.x_est.to_numpy(), lr.experiment.runs[w].x_est.to_numpy(),
                                   rtol=1e-9)
    assert lr.w_d == 0.1 and lr.w_d_of(lr.runs[0.0]) == 0.1
    assert lr.params["seed"] == 0 and lr.params["max_steps"] == 10


def test_outcome_table_reruns_with_the_papers_w_d(emulated):
    _, lr = emulated
    table = lr.outcome_table()
    assert list(table.columns) == list(RUN_TABLE_COLUMNS)
    assert table.w_d.tolist() == [0.1, 0.1, PAPER_W_D, PAPER_W_D]  # the lab default first
    assert table.w_h.tolist() == [0.0, 5.0, 0.0, 5.0]
    assert table.steps.max() <= 10
    assert "0.1" in lr.w_d_title(tex=False) or "1/10" in lr.w_d_title(tex=False)


def test_real_logs_are_read_with_their_own_w_d(emulated, tmp_path):
    out, lr = emulated
    for label in ("0", "5"):
        shutil.copy(out / "logs" / f"lab_emulated_wh{label}.csv", tmp_path / f"lab_wh{label}.csv")
    real = lab_figure_runs(tmp_path, log_dir=tmp_path, w_h_values=(0.0, 5.0))
    assert not real.emulated and real.tag == "real" and real.experiment is None
    pd.testing.assert_frame_equal(real.runs[5.0], lr.runs[5.0])
    # a real run's w_d is what its log records (NaN when it does not say); no rerun
    assert real.w_d_of(real.runs[0.0]) == real.runs[0.0].attrs["w_d"] == 0.1
    bare = real.runs[0.0].copy()
    bare.attrs = {k: v for k, v in bare.attrs.items() if k != "w_d"}
    assert np.isnan(real.w_d_of(bare))
    assert len(real.outcome_table()) == 2


def test_a_real_log_without_the_filter_outputs_is_refused(emulated, tmp_path):
    out, _ = emulated
    df = pd.read_csv(out / "logs" / "lab_emulated_wh0.csv", comment="#")
    df.drop(columns=["x_est"]).to_csv(tmp_path / "lab_wh0.csv", index=False)
    with pytest.raises(ValueError, match="x_est"):
        lab_figure_runs(tmp_path, log_dir=tmp_path, w_h_values=(0.0,))
