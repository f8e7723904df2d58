"""Paths of different lengths in one batch (magnav.planning.gaussian): ``propagate(active=)``
on both backends, and ``straight_legs``, whose batch is each leg alone."""

import math

import numpy as np
import pytest

from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.gaussian import map_gradient, propagate, straight_legs

FIELD = gaussian_peak_map(resolution=0.1)
KW = {"v": 0.2, "dt": 0.1, "motion_std": (0.01, 0.01, math.radians(0.15)), "sigma": 150.0}
P0 = np.diag([0.01, 0.01, math.radians(5.0) ** 2])


def _batch(seed=0, b=11, k=40):
    rng = np.random.default_rng(seed)
    th = rng.uniform(-3.0, 3.0, (b, k))
    g = rng.normal(0.0, 3000.0, (b, k, 2))
    active = rng.random((b, k)) < 0.7
    return th, g, active


def test_masked_propagation_is_the_same_bits_on_both_backends():
    th, g, active = _batch()
    ld_np, P_np = propagate(P0, th, g, backend="numpy", active=active, **KW)
    ld_nb, P_nb = propagate(P0, th, g, backend="numba", active=active, **KW)
    np.testing.assert_array_equal(ld_np, ld_nb)
    np.testing.assert_array_equal(P_np, P_nb)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_an_inactive_step_is_skipped(backend):
    th, g, active = _batch(1)
    _, P = propagate(P0, th, g, backend=backend, active=active, **KW)
    for i in range(th.shape[0]):
        keep = np.flatnonzero(active[i])
        _, P_i = propagate(P0, th[i:i + 1, keep], g[i:i + 1, keep], backend=backend, **KW)
        np.testing.assert_array_equal(P[i], P_i[0])
    # no active step: the start; every step active: the unmasked recursion
    _, P_none = propagate(P0, th, g, backend=backend, active=np.zeros_like(active), **KW)
    np.testing.assert_array_equal(P_none, np.broadcast_to(P0, P_none.shape))
    ld_all, P_all = propagate(P0, th, g, backend=backend, active=np.ones_like(active), **KW)
    ld_ref, P_ref = propagate(P0, th, g, backend=backend, **KW)
    np.testing.assert_array_equal(P_all, P_ref)
    np.testing.assert_array_equal(ld_all, ld_ref)


def _leg_alone(P, a, b, backend):
    """One straight leg a -> b by hand: round(length / (v dt)) steps at its heading, the
    map's gradient at each step's new position."""
    d = np.asarray(b, dtype=float) - a
    k = max(1, int(np.rint(math.hypot(*d) / (KW["v"] * KW["dt"]))))
    frac = np.arange(1, k + 1) / k
    px, py = a[0] + frac * d[0], a[1] + frac * d[1]
    gx, gy = map_gradient(FIELD, px, py)
    th = np.full((1, k), math.atan2(d[1], d[0]))
    return propagate(P, th, np.stack([gx, gy], axis=-1)[None], backend=backend, **KW)[1][0]


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_straight_legs_of_different_lengths_are_each_leg_alone(backend):
    goal = np.array([3.2, 2.4])
    starts = np.array([[0.6, 2.25], [2.9, 2.3], [3.0, 1.3], [3.2, 2.41], [5.5, 4.0],
                       [2.5, 2.5]])  # 2.6 m ... 1 cm (one step) from the goal
    got = straight_legs(FIELD, P0, starts, goal, backend=backend, **{
        k: KW[k] for k in ("v", "dt", "motion_std", "sigma")})
    assert got.shape == (len(starts), 3, 3)
    for i, a in enumerate(starts):
        np.testing.assert_array_equal(got[i], _leg_alone(P0, a, goal, backend))
    # one starting covariance per leg, and a goal per leg
    Ps = np.stack([P0 * (1 + 0.5 * i) for i in range(len(starts))])
    goals = goal + np.arange(len(starts))[:, None] * np.array([0.05, -0.03])
    got = straight_legs(FIELD, Ps, starts, goals, backend=backend, **KW)
    for i, a in enumerate(starts):
        np.testing.assert_array_equal(got[i], _leg_alone(Ps[i], a, goals[i], backend))


def test_straight_legs_are_the_same_bits_on_both_backends_and_positive_definite():
    goal = np.array([4.0, 2.25])
    starts = np.array([[0.5, 2.25], [0.5, 0.5], [2.0, 2.0]])
    a = straight_legs(FIELD, P0, starts, goal, backend="numpy", **KW)
    b = straight_legs(FIELD, P0, starts, goal, backend="numba", **KW)
    np.testing.assert_array_equal(a, b)
    # the covariance is symmetric positive definite
    np.testing.assert_array_equal(a, np.swapaxes(a, 1, 2))
    assert (np.linalg.eigvalsh(a) > 0).all()
