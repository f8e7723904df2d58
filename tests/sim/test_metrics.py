"""Run statistics of an episode frame (magnav.sim.metrics)."""

import numpy as np

from magnav.maps.synthetic import gaussian_peak_map
from magnav.sim.episode import run_episode
from magnav.sim.metrics import summarize_episode

FIELD = gaussian_peak_map()

SMALL = {"n_particles": 100, "n_hypotheses": 10}



def test_summary_of_an_empty_run_is_nan_not_a_crash():
    df = run_episode(FIELD, w_h=0.0, seed=0, max_steps=3, **SMALL).iloc[:0]
    s = summarize_episode(df)
    assert s["steps"] == 0 and np.isnan(s["rmse"])
