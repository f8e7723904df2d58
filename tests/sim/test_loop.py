"""The closed loop shared by simulation and lab (magnav.sim.loop)."""

import numpy as np
import pandas as pd

from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_GOAL, PAPER_START
from magnav.sim.episode import run_episode
from magnav.sim.loop import (
    COLUMNS,
    LOOP_KEYS,
    LoopResult,
    build_filter_and_planner,
    closed_loop,
    episode_rngs,
    prepare_episode,
)

FIELD = gaussian_peak_map()

SMALL = {"n_particles": 100, "n_hypotheses": 10}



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
    pd.testing.assert_frame_equal(loop.frame(COLUMNS), ref[list(COLUMNS)])
    np.testing.assert_allclose(loop.final_xy, ref[["x", "y"]].to_numpy()[-1])
    got = loop.frame(("step", "z_alias", "m_true"), aliases={"z_alias": "z"})
    np.testing.assert_array_equal(got.z_alias.to_numpy(), ref.z.to_numpy())
    assert np.std(got.z_alias - got.m_true) > 10.0  # the noise of the sensor stream
