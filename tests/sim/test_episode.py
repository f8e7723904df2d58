"""Closed-loop simulation: reproducibility, schema, behaviour at w_h = 0, sweeps, the shared
loop."""

import numpy as np
import pandas as pd
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_DEFAULTS
from magnav.sim.episode import COLUMNS, run_episode
from magnav.sim.loop import default_max_steps
from magnav.sim.metrics import summarize_episode
from magnav.sim.sweep import run_sweep, split_runs

FIELD = gaussian_peak_map()
SMALL = {"n_particles": 100, "n_hypotheses": 10}


def test_same_seed_identical_frame():
    a = run_episode(FIELD, w_h=1.0, seed=3, max_steps=40, **SMALL)
    b = run_episode(FIELD, w_h=1.0, seed=3, max_steps=40, **SMALL)
    pd.testing.assert_frame_equal(a, b)
    c = run_episode(FIELD, w_h=1.0, seed=4, max_steps=40, **SMALL)
    assert not np.allclose(a.x.to_numpy(), c.x.to_numpy())


def test_schema_and_attrs():
    df = run_episode(FIELD, w_h=0.5, seed=0, max_steps=15, **SMALL)
    assert tuple(df.columns) == (*COLUMNS, "pcrb_det", "pcrb_trace") and len(df) == 15
    assert np.all(np.diff(df.t) > 0)
    for key in PAPER_DEFAULTS:
        assert key in df.attrs
    assert df.attrs["seed"] == 0 and df.attrs["w_h"] == 0.5
    assert df.attrs["termination"] == "max_steps" and df.attrs["reached_goal"] is False
    assert df.attrs["n_particles"] == 100
    assert np.all(np.isfinite(df[["x_est", "det_cov", "entropy", "z"]].to_numpy()))
    assert set(np.round(np.rad2deg(df.omega), 6)) <= {-25, -15, -5, 5, 15, 25}


def test_zero_weight_drives_nearly_straight_to_goal():
    df = run_episode(FIELD, w_h=0.0, seed=1, **SMALL)
    s = summarize_episode(df)
    assert df.attrs["termination"] == "goal"
    assert s["max_abs_dev"] < 0.4
    assert s["path_length"] < 6.0  # 5 m straight; the truth jitters by 1 cm a step


def test_bad_parameters():
    with pytest.raises(TypeError, match="unknown parameter"):
        run_episode(FIELD, w_h=0, seed=0, n_particle=10)
    with pytest.raises(ValueError, match="on the map"):
        run_episode(FIELD, w_h=0, seed=0, start=(-1.0, 0.0, 0.0))


def test_sweep_table(tmp_path):
    runs, steps = run_sweep(FIELD, {"w_h": [0.0, 5.0], "seed": [0, 1]}, n_jobs=1,
                            out_dir=tmp_path, name="t", keep_steps=True, progress=False,
                            max_steps=10, **SMALL)
    assert len(runs) == 4 and set(runs.w_h) == {0.0, 5.0}
    assert (tmp_path / "t_runs.csv").is_file() and (tmp_path / "t_steps.csv.gz").is_file()
    assert len(steps) == 40 and {"w_h", "seed"} <= set(steps.columns)
    again = run_episode(FIELD, w_h=5.0, seed=1, max_steps=10, **SMALL)
    mine = steps[(steps.w_h == 5.0) & (steps.seed == 1)].reset_index(drop=True)
    np.testing.assert_array_equal(mine.x.to_numpy(), again.x.to_numpy())




def test_printed_entropy_recorded_and_stop_on_checked():
    df = run_episode(FIELD, w_h=0.0, seed=0, max_steps=20, **SMALL)
    assert np.all(df.entropy_printed > df.entropy)  # grows like N log N, bits
    with pytest.raises(ValueError, match="stop_on"):
        run_episode(FIELD, w_h=0, seed=0, stop_on="never")
    assert default_max_steps((0, 0), (3, 4), 0.2, 0.1) == 750 + 50


def test_filter_reference_runs_in_closed_loop():
    """reference='filter' (EER = H_now - mean H_post, NOTES item 3) needs H_now at step 1,
    before the filter has propagated once: the exact entropy of the Gaussian initial belief."""
    df = run_episode(FIELD, w_h=5.0, seed=0, max_steps=5, eer_reference="filter", **SMALL)
    assert len(df) == 5 and np.all(np.isfinite(df.eer))




def test_split_runs_gives_one_frame_per_value_with_attrs():
    steps = pd.DataFrame({"w_h": [0.0, 0.0, 5.0], "x": [1.0, 2.0, 3.0]})
    parts = split_runs(steps, "w_h", start=[0.5, 2.25, 0.0], goal=[5.5, 2.25])
    assert sorted(parts) == [0.0, 5.0]
    assert parts[0.0].x.tolist() == [1.0, 2.0] and parts[5.0].index.tolist() == [0]
    assert parts[5.0].attrs == {"start": [0.5, 2.25, 0.0], "goal": [5.5, 2.25]}


def test_episode_same_decisions():
    kw = {"w_h": 2.0, "seed": 3, "max_steps": 40, "n_particles": 150}
    a = run_episode(FIELD, backend="numpy", **kw)
    b = run_episode(FIELD, backend="numba", **kw)
    assert len(a) == len(b) and np.array_equal(a.omega.to_numpy(), b.omega.to_numpy())
    assert np.abs(a.entropy.to_numpy() - b.entropy.to_numpy()).max() < 1e-9
    assert np.array_equal(a.resampled.to_numpy(), b.resampled.to_numpy())


def test_episode_frame_has_the_bound_and_the_ratio():
    df = run_episode(FIELD, w_h=0.0, seed=2, planner="straight", n_particles=40, max_steps=20)
    b = episode_pcrb(FIELD, df)
    assert np.allclose(df.pcrb_det, position_det(b))
    assert np.allclose(df.pcrb_trace, b[:, 0, 0] + b[:, 1, 1])
    assert summarize_episode(df)["mse_pcrb_ratio"] == pytest.approx(mse_bound_ratio(df, b))
    flat = GridMap(FIELD.x, FIELD.y, np.full(FIELD.values.shape, 25000.0))
    df = run_episode(flat, w_h=0.0, seed=2, planner="straight", n_particles=40, max_steps=3)
    assert df.attrs["planner"] == "straight"
