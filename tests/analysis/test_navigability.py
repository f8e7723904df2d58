"""Navigability maps (magnav.analysis.navigability): on a flat map the straight approach is the
dead-reckoning prediction; the planned approach is the best candidate of the roadmap's arrival
objective; goals off the map are refused; on the lab map most goals allow a confident
arrival."""

import math

import numpy as np
import pytest

from magnav.analysis.benchmark import scenario
from magnav.analysis.navigability import goal_grid, navigability_map
from magnav.estimation.arrival import disk_probability
from magnav.maps.grid import GridMap
from magnav.params import PAPER_DEFAULTS
from magnav.planning.gaussian import straight_legs

X = np.linspace(0.0, 6.0, 61)
Y = np.linspace(0.0, 4.5, 46)
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25000.0))
START = (0.5, 2.25, 0.0)


def test_goal_grid():
    g = goal_grid(FLAT, (4, 3), margin=0.5)
    assert g.shape == (12, 2)
    assert sorted(set(g[:, 0])) == pytest.approx([0.5, 2.1666666666666665, 3.833333333333333,
                                                  5.5])
    assert sorted(set(g[:, 1])) == pytest.approx([0.5, 2.25, 4.0])


def test_on_a_flat_map_the_straight_approach_is_dead_reckoning():
    goals = np.array([[5.5, 2.25], [3.0, 4.0], [1.0, 2.25], [0.8, 0.6], [4.0, 1.0]])
    nav = navigability_map(FLAT, START, goals)
    assert list(nav.columns) == ["goal_x", "goal_y", "straight_length", "planned_length",
                                 "p_straight", "p_planned"]
    np.testing.assert_array_equal(nav[["goal_x", "goal_y"]].to_numpy(), goals)
    P0 = np.diag(np.square(PAPER_DEFAULTS["init_std"]))
    kw = {k: PAPER_DEFAULTS[k] for k in ("v", "dt", "motion_std", "sigma")}
    for i, g in enumerate(goals):
        end = straight_legs(FLAT, P0, np.array([START[:2]]), g, **kw)
        assert nav.p_straight[i] == pytest.approx(disk_probability(end[0, :2, :2], 0.15),
                                                  abs=1e-12)
        assert nav.straight_length[i] == pytest.approx(math.hypot(g[0] - 0.5, g[1] - 2.25))
    # no information anywhere: further is less probable, and nothing is confident
    order = np.argsort(nav.straight_length.to_numpy())
    assert np.all(np.diff(nav.p_straight.to_numpy()[order]) < 0)
    assert (nav.p_planned < 0.95).all() and (nav.p_straight < 0.95).all()
    # planning cannot beat dead reckoning by much where there is nothing to fix on (lattice
    # edges round to whole steps)
    np.testing.assert_allclose(nav.p_planned, nav.p_straight, atol=0.03)
    assert (nav.planned_length >= nav.straight_length - 0.2).all()


def test_parameters_are_those_of_the_runs():
    goals = np.array([[3.0, 2.25]])
    wide = navigability_map(FLAT, START, goals, params={"goal_tolerance": 0.3})
    narrow = navigability_map(FLAT, START, goals)
    assert wide.p_straight[0] > narrow.p_straight[0]
    sure = navigability_map(FLAT, START, goals, params={"init_std": (0.01, 0.01, 0.01)})
    assert sure.p_straight[0] > narrow.p_straight[0]


@pytest.mark.parametrize("goals", [np.array([[6.5, 2.0]]), np.array([[1.0, 2.0], [3.0, -0.1]])])
def test_goals_off_the_map_are_refused(goals):
    with pytest.raises(ValueError, match="on the map"):
        navigability_map(FLAT, START, goals)


def test_a_start_off_the_map_and_bad_goal_arrays_are_refused():
    with pytest.raises(ValueError, match="on the map"):
        navigability_map(FLAT, (-1.0, 2.0, 0.0), np.array([[1.0, 2.0]]))
    for bad in (np.zeros((0, 2)), np.array([1.0, 2.0]), np.zeros((3, 3))):
        with pytest.raises(ValueError, match="goals"):
            navigability_map(FLAT, START, bad)


def test_the_lab_map_allows_a_confident_arrival_at_most_goals():
    sc = scenario("lab")
    goals = goal_grid(sc["field"], (5, 4))
    nav = navigability_map(sc["field"], sc["start"], goals, chunk=7)  # chunks of goals
    assert len(nav) == 20
    assert (nav.p_planned >= 0.95).mean() >= 0.75
    assert (nav.p_planned.between(0.0, 1.0)).all() and (nav.p_straight.between(0.0, 1.0)).all()
    # the chunking does not change the numbers
    again = navigability_map(sc["field"], sc["start"], goals[:3])
    np.testing.assert_allclose(again.to_numpy(), nav.iloc[:3].to_numpy(), rtol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_on_the_detour_maps_only_a_detour_allows_a_confident_arrival(seed):
    """What the family is for (magnav.maps.detour_maps): the bound does not allow the confidence
    along the straight line (nearly flat ground), it does along the roadmap's plan past the
    anomaly beside the goal."""
    sc = scenario(f"detour:{seed}")
    nav = navigability_map(sc["field"], sc["start"], np.array([sc["goal"]]))
    assert nav.p_straight[0] < 0.9
    assert nav.p_planned[0] >= 0.95
    assert nav.planned_length[0] > nav.straight_length[0]
