"""EER planner: against a loop transcription, known limits, the cost, bad input."""

import numpy as np
import pytest

from magnav.estimation.entropy import LN2, boers_entropy
from magnav.estimation.resampling import systematic_indexes
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner

GOAL = (5.5, 2.25)


STD0 = (0.1, 0.1, np.deg2rad(5))


def belief(center, n=250, seed=0, std=STD0):
    rng = np.random.default_rng(seed)
    return np.asarray(center) + rng.normal(size=(n, 3)) * std, np.full(n, 1.0 / n)


def loop_eer(planner, particles, weights, rng):
    """Direct transcription with Python loops, using the same random numbers."""
    m, hzn = planner.m, planner.horizon
    x0 = particles[systematic_indexes(weights, m, rng)]
    noise = rng.standard_normal((hzn, m, 3)) * planner.motion.std
    out = []
    for omega in planner.omegas:
        x = x0.copy()
        for t in range(hzn):
            x_prev = x
            x = planner.motion.mean(x, planner.v, omega) + noise[t]
            x[:, 2] = (x[:, 2] + np.pi) % (2 * np.pi) - np.pi
        lt = planner.motion.log_transition(x, x_prev, planner.v, omega)
        vals = planner.field(x[:, 0], x[:, 1])
        u = np.full(m, 1.0 / m)
        h_ref = boers_entropy(u, lt)
        posts = []
        for h in range(m):
            ll = np.array([planner.measurement.log_likelihood_of_values(vals[h], vals[i])
                           for i in range(m)])
            posts.append(boers_entropy(u, lt, ll))
        out.append((h_ref - np.mean(posts)) / LN2)
    return np.array(out)


def test_vectorised_eer_equals_loop_transcription():
    field = gaussian_peak_map()
    planner = EERPlanner(field)
    p, w = belief((2.3, 1.4, -0.3))
    fast = planner.expected_entropy_reduction(p, w, np.random.default_rng(5))
    slow = loop_eer(planner, p, w, np.random.default_rng(5))
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-10)


def test_flat_map_gives_zero_eer():
    x = np.linspace(0, 6, 13)
    y = np.linspace(0, 4.5, 10)
    flat = GridMap(x, y, np.full((10, 13), 25000.0))
    for update in ("horizon_end", "sequential"):
        eer = EERPlanner(flat, update=update).expected_entropy_reduction(
            *belief((3.0, 2.0, 0.0)), np.random.default_rng(0))
        np.testing.assert_allclose(eer, 0.0, atol=1e-10)


def test_informative_region_beats_flat_region():
    field = gaussian_peak_map()
    planner = EERPlanner(field, update="sequential")
    near = [planner.expected_entropy_reduction(*belief((2.2, 0.75, 0.0), seed=s),
                                               np.random.default_rng(s)).mean() for s in range(5)]
    far = [planner.expected_entropy_reduction(*belief((0.5, 4.0, 0.0), seed=s),
                                              np.random.default_rng(s)).mean() for s in range(5)]
    assert np.mean(near) > 5 * max(np.mean(far), 1e-3)
    assert np.max(near) < np.log2(planner.m) + 0.5


def test_same_rng_same_eer_and_shared_draws():
    planner = EERPlanner(gaussian_peak_map())
    p, w = belief((2.5, 1.5, 0.0))
    a = planner.expected_entropy_reduction(p, w, np.random.default_rng(3))
    b = planner.expected_entropy_reduction(p, w, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)


def test_paper_weighting_is_a_scaled_average():
    field = gaussian_peak_map()
    p, w = belief((2.3, 1.4, 0.0))
    cor = EERPlanner(field, reference="filter")
    pap = EERPlanner(field, reference="filter", weighting="paper")
    h_now = 1.0
    e_cor = cor.expected_entropy_reduction(p, w, np.random.default_rng(1), h_now)
    e_pap = pap.expected_entropy_reduction(p, w, np.random.default_rng(1), h_now)
    scale = cor.m / (np.sqrt(2 * np.pi) * cor.measurement.sigma)  # sum of M equal densities
    mean_post = h_now / LN2 - e_cor
    np.testing.assert_allclose(e_pap, h_now / LN2 - scale * mean_post, rtol=1e-9)


def test_zero_weight_goes_to_goal_and_table_explains():
    planner = EERPlanner(gaussian_peak_map())
    p, w = belief((1.0, 1.0, 0.0))  # goal is up-right: turn left (positive omega)
    res = planner.plan(p, w, GOAL, w_h=0.0, rng=np.random.default_rng(0))
    assert res.omega == pytest.approx(np.deg2rad(25.0))
    assert list(res.table.columns) == ["omega", "omega_deg", "eer", "d", "J", "feasible",
                                         "chosen"]
    assert res.table["chosen"].sum() == 1 and res.table["J"].idxmin() == res.index
    np.testing.assert_allclose(res.table["J"], planner.w_d * res.table["d"])


def test_expected_position_uses_v_dt_and_units():
    p = np.array([[1.0, 2.0, 0.0]] * 4)
    w = np.full(4, 0.25)
    mm = EERPlanner(gaussian_peak_map(), omegas_deg=[0.0]).expected_distance(p, w, (1.0, 2.0))
    m = EERPlanner(gaussian_peak_map(), omegas_deg=[0.0], distance_unit="m").expected_distance(
        p, w, (1.0, 2.0))
    assert m[0] == pytest.approx(0.2 * 0.1)
    assert mm[0] == pytest.approx(1000 * m[0])


def test_bad_input():
    field = gaussian_peak_map()
    with pytest.raises(ValueError, match="distance_unit"):
        EERPlanner(field, distance_unit="furlong")
    with pytest.raises(ValueError, match="update"):
        EERPlanner(field, update="tree")
    with pytest.raises(ValueError, match="alpha"):
        EERPlanner(field, alpha=1.5)
    planner = EERPlanner(field)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        planner.expected_entropy_reduction(np.zeros((5, 2)), np.full(5, 0.2),
                                           np.random.default_rng(0))
    with pytest.raises(ValueError, match="w_h"):
        planner.plan(*belief((1, 1, 0)), GOAL, w_h=-1.0, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="filter"):
        EERPlanner(field, reference="filter").expected_entropy_reduction(
            *belief((1, 1, 0)), np.random.default_rng(0))
