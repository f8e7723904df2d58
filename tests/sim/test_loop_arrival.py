"""The closed loop's arrival columns (magnav.sim.loop): ``p_goal`` and ``credible_level`` of the
belief before resampling, ``approach`` (the terminal approach, and a planner's veto of it), the
``arrival_probability`` attribute; the summary's arrival counts (magnav.sim.metrics)."""

import math
import warnings

import numpy as np
import pytest

from magnav.analysis.benchmark import scenario
from magnav.estimation.arrival import credible_level, goal_probability
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.straight import StraightPlanner
from magnav.sim.episode import StepCapWarning, run_episode
from magnav.sim.loop import (
    COLUMNS,
    READY_EVERY_S,
    build_filter_and_planner,
    closed_loop,
    episode_rngs,
    prepare_episode,
)
from magnav.sim.metrics import arrival_outcome, summarize_episode
from tests.helpers import estimate_within, flat_map, flat_run

FIELD = gaussian_peak_map()
#: On the flank of the peak map's peak (informative readings: the filter resamples), a goal
#: 0.4 m ahead (the belief has weight inside its disk).
START, GOAL = (2.4, 2.25, 0.0), (2.8, 2.25)


def test_the_new_columns_come_last():
    assert COLUMNS[-6:-3] == ("p_goal", "credible_level", "approach")
    assert COLUMNS[-3:] == ("bias_est", "bias_std", "n_particles")


def _loop(planner=None, seed=3, max_steps=40, **params):
    cfg, start, goal, cap = prepare_episode(FIELD, START, GOAL,
                                            {"n_particles": 150, "stop_on": "confident",
                                             "planner": "straight", **params},
                                            max_steps=max_steps)
    rng_truth, rng_sensor, rng_filter, rng_plan = episode_rngs(seed)
    pf, default = build_filter_and_planner(FIELD, cfg, rng_filter)
    pf.initialize_gaussian(start, cfg["init_std"])
    before = []  # the belief the loop hands to resampling, every step
    resample = pf.resample_if_needed

    def spy():
        before.append((pf.particles.copy(), pf.weights.copy()))
        return resample()

    pf.resample_if_needed = spy

    def measure(truth, v, omega, rng):
        return float(pf.measurement.sample(FIELD, truth[0], truth[1], rng)), {}

    loop = closed_loop(FIELD, pf, planner or default, start=start, goal=goal, w_h=0.0,
                       max_steps=cap, cfg=cfg, rng_truth=rng_truth, rng_sensor=rng_sensor,
                       rng_plan=rng_plan, measure=measure)
    return loop, before


def test_p_goal_and_credible_level_are_those_of_the_belief_before_resampling():
    loop, before = _loop()
    df = loop.frame(COLUMNS)
    assert len(before) == len(df) and df.resampled.any()  # resampling changes the set
    assert (df.p_goal > 0).any()
    for (_, r), (p, w) in zip(df.iterrows(), before, strict=True):
        assert r.p_goal == goal_probability(p, w, GOAL, 0.15)
        assert r.credible_level == credible_level(p, w, (r.x_est, r.y_est), (r.x, r.y))
        assert 0.0 <= r.credible_level <= 1.0 + 1e-12


def test_approach_is_the_terminal_approach_near_the_goal():
    loop, _ = _loop()
    df = loop.frame(COLUMNS)
    d = np.hypot(df.x_est - GOAL[0], df.y_est - GOAL[1]).to_numpy()
    radius = 2.0 * 0.2 / math.radians(25.0)
    # the action of step k is chosen from the estimate after step k - 1 (the start's: 0.4 m)
    prev = np.concatenate([[math.hypot(START[0] - GOAL[0], START[1] - GOAL[1])], d[:-1]])
    np.testing.assert_array_equal(df.approach.to_numpy(), prev < radius)
    assert df.approach.all()  # the whole run is within the radius here


def test_a_planner_may_decline_the_approach():
    class Declining(StraightPlanner):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.asked = 0

        def approach_ready(self, mean, cov, goal):
            self.asked += 1
            assert mean.shape == (3,) and cov.shape == (3, 3)
            return False

    planner = Declining(FIELD)
    loop, _ = _loop(planner=planner)
    # engaged at every one of the 40 steps (it drives through the goal and on, staying within
    # the radius): asked once per READY_EVERY_S of approach, its answer held in between
    every = round(READY_EVERY_S / 0.1)
    assert planner.asked == math.ceil(len(loop.records) / every)
    assert not any(r["approach"] for r in loop.records)
    # the terminal approach would have slowed down: declining keeps the planner's cruise speed
    assert {r["v"] for r in loop.records} == {0.2}


def test_without_the_confident_stop_there_is_no_terminal_approach():
    df = run_episode(FIELD, start=START, goal=GOAL, seed=3, w_h=0.0, planner="straight",
                     n_particles=150, max_steps=40)
    assert not df.approach.any() and df.attrs["termination"] == "goal"
    assert np.isfinite(df.p_goal).all() and np.isfinite(df.credible_level).all()


def test_arrival_probability_attribute_and_summary_of_a_confident_arrival():
    sc = scenario("lab")
    with warnings.catch_warnings():
        warnings.simplefilter("error", StepCapWarning)
        df = run_episode(sc["field"], start=sc["start"], goal=sc["goal"], seed=0, w_h=0.0,
                         planner="straight", n_particles=100, stop_on="confident",
                         **sc["params"])
    assert df.attrs["termination"] == "goal"
    assert df.attrs["arrival_probability"] == df.p_goal.iloc[-1]
    s = summarize_episode(df)
    assert s["arrival_probability"] == df.attrs["arrival_probability"]
    assert (s["arrived"], s["false_arrival"], s["not_confident"]) == (
        (1, 0, 0) if df.attrs["reached_goal"] else (0, 1, 0))
    assert s["time_s"] == pytest.approx(len(df) * 0.1)


def test_summary_of_runs_that_end_at_the_cap_or_leave_the_map():
    long = flat_run(0.3, 200)
    cap = int(np.argmax(estimate_within(long))) + 1  # the first step at the goal by estimate
    df = flat_run(0.3, cap)
    s = summarize_episode(df)
    assert s["termination"] == "not_confident"
    assert (s["arrived"], s["false_arrival"], s["not_confident"]) == (0, 0, 1)
    assert s["arrival_probability"] == df.p_goal.iloc[-1] < 0.95
    # the robot leaves the map at its first step: no record, no probability
    df = run_episode(flat_map(), start=(2.995, 1.0, 0.0), goal=(1.3, 1.0), max_steps=14,
                     seed=0, w_h=0.0, planner="straight", n_particles=60, stop_on="confident")
    assert len(df) == 0 and df.attrs["termination"] == "left_map"
    assert math.isnan(df.attrs["arrival_probability"])
    s = summarize_episode(df)
    assert (s["arrived"], s["false_arrival"], s["not_confident"]) == (0, 0, 0)
    assert math.isnan(s["arrival_probability"])


@pytest.mark.parametrize(("termination", "reached", "want"), [
    ("goal", True, (1, 0, 0)), ("goal", False, (0, 1, 0)),
    ("not_confident", True, (0, 0, 1)), ("not_confident", False, (0, 0, 1)),
    ("max_steps", True, (0, 0, 0)), ("max_steps", False, (0, 0, 0)),
    ("left_map", False, (0, 0, 0))])
def test_arrival_outcome_by_hand(termination, reached, want):
    got = arrival_outcome(termination, reached)
    assert set(got) == {"arrived", "false_arrival", "not_confident"}
    assert (got["arrived"], got["false_arrival"], got["not_confident"]) == want
    assert all(type(v) is int for v in got.values())


def test_summary_of_an_old_frame_without_the_attribute():
    """A frame written before arrival_probability existed (a stored log) still summarises."""
    df = run_episode(FIELD, w_h=0.0, seed=0, max_steps=3, n_particles=30)
    del df.attrs["arrival_probability"]
    assert math.isnan(summarize_episode(df)["arrival_probability"])
