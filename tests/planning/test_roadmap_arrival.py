"""The roadmap's chance-constrained arrival objective (magnav.planning.roadmap, objective=
"arrival"): the shortest plan whose predicted arrival meets the confidence, by a compact anomaly
beside the goal; the most probable on a flat map; the terminal approach only on the last leg."""

import math

import numpy as np
import pytest

from magnav.estimation.arrival import disk_probability
from magnav.maps.grid import GridMap
from magnav.params import PAPER_DEFAULTS
from magnav.planning.gaussian import straight_legs
from magnav.planning.roadmap import ROADMAP_OBJECTIVES, RoadmapPlanner

X = np.linspace(0.0, 6.0, 121)
Y = np.linspace(0.0, 4.5, 91)
XX, YY = np.meshgrid(X, Y)
P0 = np.diag([0.01, 0.01, math.radians(5.0) ** 2])
START, GOAL = np.array([0.5, 2.25]), np.array([5.5, 2.25])
#: One strong compact anomaly (3000 nT, 0.15 m wide) 0.55 m beside the goal.
ANOMALY = np.array([5.5, 2.8])
FIX = GridMap(X, Y, 25000.0 + 3000.0 * np.exp(-((XX - ANOMALY[0]) ** 2 + (YY - ANOMALY[1]) ** 2)
                                              / (2 * 0.15 ** 2)))
FLAT = GridMap(X, Y, np.full(XX.shape, 25000.0))


def _seg_distance(path, p):
    a, b = path[:-1], path[1:]
    d = b - a
    ll = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / ll, 0.0, 1.0)
    q = a + t[:, None] * d
    return float(np.hypot(q[:, 0] - p[0], q[:, 1] - p[1]).min())


def _length(path):
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


def _candidates(rp, start, P, goal):
    """Every candidate of the objective, independently: (probability, length) per node."""
    lat = rp.lattice
    _, cov, _, dist = lat.labels(start, P, rp.lam)
    nodes = np.flatnonzero(np.isfinite(dist))
    legs = straight_legs(rp.field, cov[nodes], lat.xy[nodes], goal, v=rp.v, dt=rp.dt,
                         motion_std=rp.motion_std, sigma=rp.sigma)
    prob = disk_probability(legs[:, :2, :2], rp.goal_tolerance)
    return prob, dist[nodes] + np.hypot(*(lat.xy[nodes] - goal).T)


@pytest.fixture(scope="module")
def fix_plan():
    rp = RoadmapPlanner(FIX, objective="arrival")
    rp.path = rp.make_path(START, P0, GOAL)  # as the planner's plan() keeps it
    return rp, rp.path


def test_the_plan_meets_the_confidence_by_passing_the_anomaly(fix_plan):
    rp, path = fix_plan
    assert np.allclose(path[0], START) and np.allclose(path[-1], GOAL)
    assert rp.plan_arrival >= 0.95
    assert _seg_distance(path, ANOMALY) < 0.3   # it passes the anomaly (0.15 m wide)
    assert _seg_distance(np.vstack([START, GOAL]), ANOMALY) > 0.5  # the straight line does not
    # the plan is the shortest candidate that meets the confidence
    prob, length = _candidates(rp, START, P0, GOAL)
    ok = prob >= 0.95
    assert ok.any()
    assert _length(path) == pytest.approx(length[ok].min(), abs=1e-9)
    assert prob.max() > rp.plan_arrival - 1e-12  # not simply the most probable
    # the straight line would not do
    straight = straight_legs(FIX, P0, START[None], GOAL, v=0.2, dt=0.1, motion_std=rp.motion_std,
                             sigma=150.0)
    assert disk_probability(straight[:, :2, :2], 0.15)[0] < 0.5


def test_on_a_flat_map_the_plan_is_the_most_probable_below_the_confidence():
    rp = RoadmapPlanner(FLAT, objective="arrival")
    path = rp.make_path(START, P0, GOAL)
    prob, length = _candidates(rp, START, P0, GOAL)
    assert prob.max() < 0.95
    assert rp.plan_arrival == pytest.approx(prob.max(), abs=1e-12)
    assert rp.plan_arrival < 0.95
    # dead reckoning all the way: the most probable is the shortest way in, about the straight
    # line's probability (1 cm of noise a step over 250 steps)
    assert _length(path) == pytest.approx(5.0, abs=0.05)
    straight = straight_legs(FLAT, P0, START[None], GOAL, v=0.2, dt=0.1,
                             motion_std=rp.motion_std, sigma=150.0)
    assert rp.plan_arrival == pytest.approx(disk_probability(straight[:, :2, :2], 0.15)[0],
                                            abs=0.02)


def test_approach_ready_only_on_the_last_leg(fix_plan):
    rp, path = fix_plan
    assert 0.0 < rp.last_leg_s < _length(path)
    assert rp.last_leg_s == pytest.approx(_length(path[:-1]))
    cov = np.diag([1e-3, 1e-3, 1e-4])
    assert not rp.approach_ready(np.array([*START, 0.0]), cov, GOAL)
    before = path[-2] + 0.3 * (path[-3] - path[-2]) / np.hypot(*(path[-3] - path[-2]))
    assert not rp.approach_ready(np.array([*before, 0.0]), cov, GOAL)  # on the leg before
    on = 0.5 * (path[-2] + path[-1])
    assert rp.approach_ready(np.array([*on, 0.0]), cov, GOAL)
    assert rp.approach_ready(np.array([*GOAL, 0.0]), cov, GOAL)
    # before any plan, and with the other objectives: always
    assert RoadmapPlanner(FIX, objective="arrival").approach_ready(np.array([*START, 0.0]), cov,
                                                                   GOAL)
    other = RoadmapPlanner(FIX)
    other.path = other.make_path(START, P0, GOAL)
    assert other.approach_ready(np.array([*START, 0.0]), cov, GOAL)


def test_the_confident_stop_chooses_the_arrival_objective():
    cfg = {**PAPER_DEFAULTS, "stop_on": "confident", "arrival_confidence": 0.9,
           "goal_tolerance": 0.2}
    rp = RoadmapPlanner.from_config(FLAT, cfg)
    assert (rp.objective, rp.arrival_confidence, rp.goal_tolerance) == ("arrival", 0.9, 0.2)
    assert RoadmapPlanner.from_config(FLAT, PAPER_DEFAULTS).objective == "integral"
    assert RoadmapPlanner.from_config(FLAT, cfg, objective="goal").objective == "goal"
    assert "arrival" in ROADMAP_OBJECTIVES
    with pytest.raises(ValueError, match="arrival_confidence"):
        RoadmapPlanner(FLAT, objective="arrival", arrival_confidence=1.0)
    with pytest.raises(ValueError, match="objective"):
        RoadmapPlanner(FLAT, objective="arrive")


def test_a_higher_confidence_asks_for_a_closer_fix(fix_plan):
    rp, path = fix_plan
    low = RoadmapPlanner(FIX, objective="arrival", arrival_confidence=0.5)
    p_low = low.make_path(START, P0, GOAL)
    assert low.plan_arrival >= 0.5
    assert _length(p_low) <= _length(path) + 1e-9
    assert low.plan_arrival <= rp.plan_arrival + 1e-12


def test_plan_keeps_the_path_that_approach_ready_reads():
    rp = RoadmapPlanner(FIX, objective="arrival")
    rng = np.random.default_rng(0)
    cloud = np.column_stack([START + 0.05 * rng.standard_normal((200, 2)),
                             0.02 * rng.standard_normal(200)])
    w = np.full(200, 1 / 200)
    rp.plan(cloud, w, GOAL)
    assert rp.path is not None and len(rp.plan_ms) == 1 and rp.plan_arrival >= 0.95
    assert not rp.approach_ready(np.array([*START, 0.0]), P0, GOAL)
    assert rp.approach_ready(np.array([*(0.5 * (rp.path[-2] + GOAL)), 0.0]), P0, GOAL)
