"""The map's edge carries no information: off-map hypotheses are dropped, infeasible actions
are never chosen, and a fallback is flagged when no action is feasible."""

import math

import numpy as np
import pytest

from magnav._numba import eer as compiled_eer
from magnav.estimation.models import MotionModel
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner

X = np.linspace(0.0, 5.0, 51)
Y = np.linspace(0.0, 4.5, 46)
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25_000.0))
# a field that varies only along y: the x edge is flat in x, so leaving it tells nothing
RAMP = GridMap(X, Y, np.tile(25_000.0 + 400.0 * Y[:, None], (1, X.size)))


def belief(mean, std=0.05, n=200, seed=3):
    rng = np.random.default_rng(seed)
    return mean + std * rng.standard_normal((n, 3)), np.full(n, 1.0 / n)


def eer_paths(planner, p, w):
    """EER and feasibility from the three implementations (same draws)."""
    out = [planner.expected_entropy_reduction(p, w, np.random.default_rng(7),
                                              return_feasible=True),
           planner.expected_entropy_reduction_fast(p, w, np.random.default_rng(7),
                                                   return_feasible=True),
           compiled_eer.expected_entropy_reduction(planner, p, w, np.random.default_rng(7),
                                                   return_feasible=True)]
    return out


@pytest.mark.parametrize("update", ["horizon_end", "sequential"])
@pytest.mark.parametrize("gap", [0.5, 0.15, 0.10, 0.05])
def test_flat_map_has_zero_eer_up_to_the_edge(update, gap):
    # before the fix, off-map particles got log-likelihood -inf: 2.8 bits at 0.15 m, 5.85 bits
    # (above log2 M) at 0.10 m on a flat map
    p, w = belief((5.0 - gap, 2.0, 0.0))
    planner = EERPlanner(FLAT, update=update)
    for eer, feasible in eer_paths(planner, p, w):
        assert feasible.any() or gap < 0.1  # at 0.05 m every action may leave (EER 0 then)
        np.testing.assert_allclose(eer, 0.0, atol=1e-9)


def test_edge_adds_no_information_on_a_ramp():
    # moving toward the x edge of a y-ramp: the EER must match a belief far from the edge
    planner = EERPlanner(RAMP)
    far = eer_paths(planner, *belief((2.5, 2.0, 0.0)))[0][0]
    for gap in (0.15, 0.10, 0.06):
        for eer, _ in eer_paths(planner, *belief((5.0 - gap, 2.0, 0.0))):
            assert np.all(eer <= math.log2(planner.m) + 0.05)
            # no action gains more than the far-field spread of EER over the actions
            assert eer.max() <= far.max() + 0.35


def test_the_three_paths_agree_near_the_edge():
    peak = gaussian_peak_map()
    p, w = belief((3.0, 0.12, -1.0), std=0.08)
    planner = EERPlanner(peak)
    (a, fa), (b, fb), (c, fc) = eer_paths(planner, p, w)
    np.testing.assert_allclose(b, a, atol=1e-9)
    np.testing.assert_allclose(c, a, atol=1e-9)
    assert (fa == fb).all() and (fa == fc).all()
    assert np.isfinite(a).all()


def test_infeasible_action_is_never_chosen():
    # driving along the bottom edge: the hard right turn leaves the map, the left turns don't;
    # with w_d = 0 and an uninformative map every cost ties, so argmin would take action 0
    p, w = belief((3.0, 0.03, 0.0), std=0.002)
    quiet = MotionModel(noise_std=(1e-4, 1e-4, 1e-4))
    for backend in ("numpy", "numba"):
        planner = EERPlanner(FLAT, backend=backend, w_d=0.0, motion=quiet)
        res = planner.plan(p, w, (3.0, 0.0), w_h=1.0, rng=np.random.default_rng(0))
        assert not res.feasible[0] and res.feasible[-1]
        assert np.isinf(res.cost[~res.feasible]).all()
        assert res.feasible[res.index] and not res.fallback
        assert np.isfinite(res.eers).all()


def test_fallback_when_every_action_leaves_the_map():
    p, w = belief((4.98, 2.0, 0.0), std=0.005)
    planner = EERPlanner(FLAT)
    res = planner.plan(p, w, (1.0, 2.0), w_h=1.0, rng=np.random.default_rng(0))
    assert res.fallback and not res.feasible.any()
    # the action whose expected position is nearest the map centre (2.5, 2.25): turn left
    d = planner.expected_distance(p, w, (2.5, 2.25))
    assert res.index == int(np.argmin(d)) == planner.omegas.size - 1
    assert res.table["feasible"].sum() == 0
