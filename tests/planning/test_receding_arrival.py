"""The receding planner's arrival objective (magnav.planning.receding, objective="arrival"):
the cost's arrival term against the straight legs computed here, a turn towards information
when it raises the arrival probability, one plan per segment, when it lets the terminal
approach take over."""

import math

import numpy as np
import pytest

from magnav.estimation.arrival import disk_probability
from magnav.maps.grid import GridMap
from magnav.params import PAPER_DEFAULTS
from magnav.planning.gaussian import map_gradient, straight_legs
from magnav.planning.receding import OFF_MAP_PENALTY, RECEDING_OBJECTIVES, RecedingPlanner

X = np.linspace(0.0, 6.0, 121)
Y = np.linspace(0.0, 4.5, 91)
XX, YY = np.meshgrid(X, Y)
FLAT = GridMap(X, Y, np.full(XX.shape, 25000.0))
#: A compact anomaly (3000 nT, 0.15 m wide) 0.6 m to the left of the robot's way to the goal.
ANOMALY = np.array([3.6, 2.85])
FIX = GridMap(X, Y, 25000.0 + 3000.0 * np.exp(-((XX - ANOMALY[0]) ** 2 + (YY - ANOMALY[1]) ** 2)
                                              / (2 * 0.15 ** 2)))
MEAN = np.array([3.0, 2.25, 0.0])
GOAL = np.array([4.2, 2.25])
COV = np.diag([0.01, 0.01, math.radians(3.0) ** 2])


def _independent_probabilities(rp, mean, cov, goal):
    """Arrival probability of every sequence: its rollout's covariance, then a straight leg
    from its end to the goal (computed here from the module's building blocks)."""
    th, px, py = rp.rollout(mean)
    gx, gy = map_gradient(rp.field, px, py)
    _, P = rp.propagate(cov, th, np.stack([gx, gy], axis=-1))
    legs = straight_legs(rp.field, P, np.column_stack([px[:, -1], py[:, -1]]), goal, v=rp.v,
                         dt=rp.dt, motion_std=rp.motion_std, sigma=rp.sigma)
    return disk_probability(legs[:, :2, :2], rp.goal_tolerance), px, py


def test_the_cost_is_the_length_plus_the_price_of_a_failed_arrival():
    rp0 = RecedingPlanner(FIX, objective="arrival", arrival_weight=0.0)
    rp = RecedingPlanner(FIX, objective="arrival", arrival_weight=3.0)
    j0 = rp0.sequence_costs(MEAN, COV, GOAL)
    j = rp.sequence_costs(MEAN, COV, GOAL)
    prob, px, py = _independent_probabilities(rp, MEAN, COV, GOAL)
    assert 0.0 < prob.min() < prob.max() < 1.0
    np.testing.assert_allclose(j - j0, 3.0 * (1.0 - prob), rtol=1e-9, atol=1e-12)
    # the length part: steps driven until the goal circle (or all of them) plus the rest
    keep = j0 < OFF_MAP_PENALTY
    assert keep.sum() > 100
    dist = np.hypot(px - GOAL[0], py - GOAL[1])
    step = rp.v * rp.dt
    arrived = dist < rp.goal_tolerance
    k = np.where(arrived.any(axis=1), np.argmax(arrived, axis=1), dist.shape[1] - 1)
    rest = np.where(arrived.any(axis=1), 0.0, dist[np.arange(len(k)), k])
    np.testing.assert_allclose(j0[keep], (step * (k + 1) + rest)[keep], rtol=1e-12)
    # the default price is 100 steps of v dt
    assert RecedingPlanner(FIX, objective="arrival").arrival_weight == pytest.approx(2.0)


def test_it_turns_towards_information_when_that_raises_the_arrival():
    integral = RecedingPlanner(FIX, lam=0.0)
    arrival = RecedingPlanner(FIX, objective="arrival")
    best_int = int(np.argmin(integral.sequence_costs(MEAN, COV, GOAL)))
    best_arr = int(np.argmin(arrival.sequence_costs(MEAN, COV, GOAL)))
    prob, px, py = _independent_probabilities(arrival, MEAN, COV, GOAL)
    assert prob[best_arr] > prob[best_int] + 0.1
    # its path passes the anomaly; the length-only one drives at the goal
    d_arr = np.hypot(px[best_arr] - ANOMALY[0], py[best_arr] - ANOMALY[1]).min()
    d_int = np.hypot(px[best_int] - ANOMALY[0], py[best_int] - ANOMALY[1]).min()
    assert d_arr < 0.35 and d_int > 0.55
    # on a flat map there is nothing to gain: it drives at the goal as the length-only cost
    flat = RecedingPlanner(FLAT, objective="arrival")
    j = flat.sequence_costs(MEAN, COV, GOAL)
    j_len = RecedingPlanner(FLAT, lam=0.0).sequence_costs(MEAN, COV, GOAL)
    assert flat.sequences[int(np.argmin(j))][0] == RecedingPlanner(FLAT).sequences[
        int(np.argmin(j_len))][0]


def _cloud(mean, n=100, seed=0):
    rng = np.random.default_rng(seed)
    p = np.column_stack([mean[0] + 0.05 * rng.standard_normal(n),
                         mean[1] + 0.05 * rng.standard_normal(n),
                         mean[2] + 0.01 * rng.standard_normal(n)])
    return p, np.full(n, 1.0 / n)


@pytest.mark.parametrize(("objective", "plans"), [("arrival", 3), ("integral", 25)])
def test_the_arrival_objective_plans_once_per_segment(objective, plans):
    rp = RecedingPlanner(FIX, objective=objective)
    calls = []
    real = rp.sequence_costs

    def counted(*a):
        calls.append(1)
        return real(*a)

    rp.sequence_costs = counted
    p, w = _cloud(MEAN)
    chosen = [rp.plan(p, w, GOAL).omega for _ in range(25)]
    assert len(calls) == plans  # steps 1, 11, 21 (segment_steps = 10)
    if objective == "arrival":  # the held plan's first action, for the whole segment
        assert len(set(chosen[:10])) == 1
    rp.reset()
    rp.plan(p, w, GOAL)
    assert len(calls) == plans + 1  # a new episode plans afresh


def test_approach_ready():
    near = np.array([4.0, 2.25, 0.0])
    tiny = np.diag([1e-6, 1e-6, 1e-6])
    # the integral objective never declines
    assert RecedingPlanner(FIX).approach_ready(near, COV, GOAL)
    rp = RecedingPlanner(FIX, objective="arrival")
    # driving straight in already meets the confidence
    assert rp.approach_ready(near, tiny, GOAL)
    # a wide belief beside an anomaly that a short detour reaches: decline, go and get the fix
    beside = np.array([3.3, 2.25, 0.3])
    prob, *_ = _independent_probabilities(rp, beside, COV, np.array([3.8, 2.25]))
    direct = rp.arrival_probabilities(COV[None], beside[None, :2], np.array([3.8, 2.25]))[0]
    assert prob.max() > direct + 0.05
    assert not rp.approach_ready(beside, COV, np.array([3.8, 2.25]))
    # on a flat map no sequence helps: the approach may take over however wide the belief
    assert RecedingPlanner(FLAT, objective="arrival").approach_ready(near, COV, GOAL)


def test_configuration_and_params():
    cfg = {**PAPER_DEFAULTS, "stop_on": "confident", "arrival_confidence": 0.9}
    rp = RecedingPlanner.from_config(FLAT, cfg)
    assert rp.objective == "arrival" and rp.arrival_confidence == 0.9
    assert rp.params()["objective"] == "arrival"
    assert rp.params()["arrival_weight"] == pytest.approx(2.0)
    paper = RecedingPlanner.from_config(FLAT, PAPER_DEFAULTS)
    assert paper.objective == "integral"
    assert "objective" not in paper.params()  # the paper-era runs keep their recorded params
    assert RECEDING_OBJECTIVES == ("integral", "arrival")
    for kw, match in (({"objective": "goal"}, "objective"),
                      ({"objective": "arrival", "arrival_weight": -1.0}, "arrival_weight"),
                      ({"objective": "arrival", "arrival_confidence": 0.0},
                       "arrival_confidence")):
        with pytest.raises(ValueError, match=match):
            RecedingPlanner(FLAT, **kw)
