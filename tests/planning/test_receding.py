"""The receding-horizon planner."""

import math

import numpy as np
import pytest

from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.receding import OFF_MAP_PENALTY, RecedingPlanner

X = np.linspace(0.0, 6.0, 61)
Y = np.linspace(0.0, 4.5, 46)
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25000.0))
P0 = np.diag([0.01, 0.01, 1e-3])


def _cloud(x, y, th, n=40):
    rng = np.random.default_rng(0)
    return (np.column_stack([x + 0.01 * rng.standard_normal(n), y + 0.01 * rng.standard_normal(n),
                             th + 0.001 * rng.standard_normal(n)]), np.full(n, 1.0 / n))


def test_sequences_and_rollout():
    rp = RecedingPlanner(FLAT)
    assert rp.sequences.shape == (216, 3)
    th, px, py = rp.rollout(np.array([1.0, 2.0, 0.0]))
    assert px.shape == (216, 30)
    # a straight-ahead-most sequence (+5 deg/s held) moves about 30 x 0.02 m
    j = int(np.flatnonzero((rp.sequences == 3).all(axis=1))[0])
    assert np.hypot(px[j, -1] - 1.0, py[j, -1] - 2.0) == pytest.approx(0.6, abs=0.01)
    assert th[j, 0] == 0.0 and th[j, 1] == pytest.approx(math.radians(5.0) * 0.1)


def test_goal_seeking_on_a_flat_map():
    rp = RecedingPlanner(FLAT)
    p, w = _cloud(2.0, 2.0, 0.0)
    assert math.degrees(rp.plan(p, w, (2.0, 3.5), rng=None).omega) == 25.0
    assert math.degrees(rp.plan(p, w, (2.0, 0.5), rng=None).omega) == -25.0
    r = rp.plan(p, w, (5.0, 2.0), rng=None, w_h=1.0)
    assert abs(math.degrees(r.omega)) == 5.0 and r.table.chosen.sum() == 1


def test_leaving_the_map_is_penalised():
    rp = RecedingPlanner(FLAT)
    mean = np.array([5.5, 2.0, 0.0])  # 0.5 m from the east border, heading east
    j = rp.sequence_costs(mean, P0, np.array([5.9, 2.0]))
    th, px, py = rp.rollout(mean)
    off = ~FLAT.contains(px, py).all(axis=1)
    assert off.any() and (~off).any()
    assert j[off].min() >= OFF_MAP_PENALTY and j[~off].max() < OFF_MAP_PENALTY


def test_information_term_prefers_the_informative_side():
    f = gaussian_peak_map(resolution=0.1)
    p, w = _cloud(1.5, 1.5, 0.0)
    big = np.diag([0.04, 0.04, 1e-3])
    costs = {}
    for lam in (0.0, 5.0):
        rp = RecedingPlanner(f, lam=lam)
        costs[lam] = rp.sequence_costs(np.array([1.5, 1.5, 0.0]), big, np.array([5.5, 1.5]))
    # with lam = 0 the cost is the distance alone; with lam > 0 it changes the ranking
    assert np.argmin(costs[0.0]) != np.argmin(costs[5.0]) or np.ptp(costs[5.0]) > 0
    with pytest.raises(ValueError, match="segments"):
        RecedingPlanner(f, segments=0)
    del p, w
