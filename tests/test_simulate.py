"""Closed-loop simulation: reproducibility, schema, behaviour at w_h = 0, sweeps, the shared
loop."""

import numpy as np
import pandas as pd
import pytest

from magnav.maps import PAPER_GOAL, PAPER_START, gaussian_peak_map
from magnav.simulate import (
    COLUMNS,
    LOOP_KEYS,
    PAPER_DEFAULTS,
    LoopResult,
    build_filter_and_planner,
    closed_loop,
    default_max_steps,
    episode_rngs,
    prepare_episode,
    run_episode,
    run_sweep,
    summarize_episode,
)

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
    assert tuple(df.columns) == COLUMNS and len(df) == 15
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


def test_closed_loop_is_the_loop_of_run_episode():
    """closed_loop with the Gaussian sensor as `measure` reproduces run_episode; extras are
    recorded; the sensor stream is the one handed to `measure`."""
    cfg, start, goal, max_steps = prepare_episode(FIELD, (*PAPER_START, 0.0), PAPER_GOAL,
                                                  SMALL, max_steps=12)
    rng_truth, rng_sensor, rng_filter, rng_plan = episode_rngs(7)
    pf, planner = build_filter_and_planner(FIELD, cfg, rng_filter)
    pf.initialize_gaussian(start, cfg["init_std"])
    seen = []

    def measure(truth, v, omega, rng):
        assert rng is rng_sensor
        seen.append((v, omega))
        z = float(pf.measurement.sample(FIELD, truth[0], truth[1], rng))
        return z, {"m_true": float(FIELD(truth[0], truth[1]))}

    loop = closed_loop(FIELD, pf, planner, start=start, goal=goal, w_h=1.0,
                       max_steps=max_steps, cfg=cfg, rng_truth=rng_truth,
                       rng_sensor=rng_sensor, rng_plan=rng_plan, measure=measure)
    assert isinstance(loop, LoopResult) and loop.termination == "max_steps"
    assert len(loop.records) == len(seen) == 12 and len(loop.cycle_s) == 12
    assert set(loop.records[0]) == {*LOOP_KEYS, "m_true"}
    ref = run_episode(FIELD, w_h=1.0, seed=7, max_steps=12, **SMALL)
    pd.testing.assert_frame_equal(loop.frame(COLUMNS), ref)
    np.testing.assert_allclose(loop.final_xy, ref[["x", "y"]].to_numpy()[-1])
    got = loop.frame(("step", "z_alias", "m_true"), aliases={"z_alias": "z"})
    np.testing.assert_array_equal(got.z_alias.to_numpy(), ref.z.to_numpy())
    assert np.std(got.z_alias - got.m_true) > 10.0  # the noise of the sensor stream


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


def test_summary_of_an_empty_run_is_nan_not_a_crash():
    df = run_episode(FIELD, w_h=0.0, seed=0, max_steps=3, **SMALL).iloc[:0]
    s = summarize_episode(df)
    assert s["steps"] == 0 and np.isnan(s["rmse"])
