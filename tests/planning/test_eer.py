"""The EER planner (magnav.planning.eer): the cost and its choice, the same choice on both
backends, the map's edge (infeasible actions, the fallback), its interface, bad input."""

import numpy as np
import pandas as pd
import pytest

from magnav.estimation.models import MotionModel
from magnav.maps.grid import GridMap
from magnav.maps.synthetic import gaussian_peak_map
from magnav.params import PAPER_DEFAULTS
from magnav.planning.eer import EERPlanner

GOAL = (5.5, 2.25)
X = np.linspace(0.0, 5.0, 51)
Y = np.linspace(0.0, 4.5, 46)
FLAT = GridMap(X, Y, np.full((Y.size, X.size), 25_000.0))
FIELD = gaussian_peak_map(resolution=0.1)


STD0 = (0.1, 0.1, np.deg2rad(5))


def belief(center, n=250, seed=0, std=STD0):
    rng = np.random.default_rng(seed)
    return np.asarray(center) + rng.normal(size=(n, 3)) * std, np.full(n, 1.0 / n)


def edge_belief(mean, std=0.05, n=200, seed=3):
    rng = np.random.default_rng(seed)
    return mean + std * rng.standard_normal((n, 3)), np.full(n, 1.0 / n)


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


def test_infeasible_action_is_never_chosen():
    # driving along the bottom edge: the hard right turn leaves the map, the left turns don't;
    # with w_d = 0 and an uninformative map every cost ties, so argmin would take action 0
    p, w = edge_belief((3.0, 0.03, 0.0), std=0.002)
    quiet = MotionModel(noise_std=(1e-4, 1e-4, 1e-4))
    for backend in ("numpy", "numba"):
        planner = EERPlanner(FLAT, backend=backend, w_d=0.0, motion=quiet)
        res = planner.plan(p, w, (3.0, 0.0), w_h=1.0, rng=np.random.default_rng(0))
        assert not res.feasible[0] and res.feasible[-1]
        assert np.isinf(res.cost[~res.feasible]).all()
        assert res.feasible[res.index] and not res.fallback
        assert np.isfinite(res.eers).all()


def test_fallback_when_every_action_leaves_the_map():
    p, w = edge_belief((4.98, 2.0, 0.0), std=0.005)
    planner = EERPlanner(FLAT)
    res = planner.plan(p, w, (1.0, 2.0), w_h=1.0, rng=np.random.default_rng(0))
    assert res.fallback and not res.feasible.any()
    # the action whose expected position is nearest the map centre (2.5, 2.25): turn left
    d = planner.expected_distance(p, w, (2.5, 2.25))
    assert res.index == int(np.argmin(d)) == planner.omegas.size - 1
    assert res.table["feasible"].sum() == 0


def test_expected_distance_uses_the_weighted_mean():
    planner = EERPlanner(FIELD, omegas_deg=[0.0], distance_unit="m")
    p = np.array([[1.0, 1.0, 0.0], [3.0, 1.0, 0.0]])
    w = np.array([0.75, 0.25])  # weighted mean x = 1.5 (unweighted: 2.0)
    d = planner.expected_distance(p, w, (4.0, 1.0))
    assert d[0] == pytest.approx(4.0 - (1.5 + 0.2 * 0.1))


@pytest.mark.parametrize("opts", [{}, {"weighting": "paper"}, {"reference": "filter"},
                                  {"hypothesis_noise": True}, {"update": "sequential"},
                                  {"horizon": 1}])
@pytest.mark.parametrize("where", [((2.5, 1.5), 0.3), ((0.05, 0.1), 3.1), ((3.0, 0.7), -3.1)])
def test_numba_backend_plans_as_the_numpy_backend(opts, where):
    """The same options and draws on both backends: the same choice and table, EER within 1e-9
    bits; the options the kernel lacks (sequential update, noisy hypotheses) run the numpy
    reference on the numba backend too, bit for bit. Beliefs inside the map, in its corner
    with headings at +-pi (hypotheses leave the map), and near its bottom edge."""
    field = gaussian_peak_map()
    ref, fast = (EERPlanner(field, backend=b, **opts) for b in ("numpy", "numba"))
    assert (ref.backend, fast.backend) == ("numpy", "numba")
    rng = np.random.default_rng(5)
    p = np.array([*where[0], where[1]]) + rng.standard_normal((250, 3)) * (0.1, 0.1, 0.05)
    w = rng.random(250)
    w /= w.sum()
    kw = {"filter_entropy": -5.0, "return_feasible": True}
    e_ref, f_ref = ref.expected_entropy_reduction(p, w, np.random.default_rng(1), **kw)
    e_fast, f_fast = fast.expected_entropy_reduction(p, w, np.random.default_rng(1), **kw)
    np.testing.assert_array_equal(f_fast, f_ref)
    bitwise = opts.get("update") == "sequential" or opts.get("hypothesis_noise", False)
    if bitwise:
        np.testing.assert_array_equal(e_fast, e_ref)
    else:
        np.testing.assert_allclose(e_fast, e_ref, rtol=0, atol=1e-9)
    goal = (5.5, 2.25)
    a = ref.plan(p, w, goal, w_h=1.0, rng=np.random.default_rng(2), filter_entropy=-5.0)
    b = fast.plan(p, w, goal, w_h=1.0, rng=np.random.default_rng(2), filter_entropy=-5.0)
    assert b.index == a.index and b.omega == a.omega and b.fallback == a.fallback
    assert b.eer == pytest.approx(a.eer, rel=0, abs=1e-9)
    assert list(b.table.columns) == list(a.table.columns)
    np.testing.assert_array_equal(b.feasible, a.feasible)
    np.testing.assert_allclose(b.table["J"], a.table["J"], rtol=1e-10)
    if bitwise:
        pd.testing.assert_frame_equal(b.table, a.table)


def test_name_params_and_from_config():
    cfg = {**PAPER_DEFAULTS, "alpha": 0.8, "n_hypotheses": 12, "horizon": 4, "w_d": 0.01,
           "backend": "numba", "eer_update": "sequential"}
    planner = EERPlanner.from_config(FIELD, cfg)
    assert planner.name == "eer" and planner.backend == "numba"
    assert planner.params() == {"alpha": 0.8, "w_d": 0.01, "n_hypotheses": 12, "horizon": 4}
    assert planner.spec.update == "sequential" and planner.spec.horizon == 4
    planner.reset()  # nothing to forget
    assert EERPlanner(FIELD, backend="auto").backend == "numba"


def test_plan_fast_keyword_is_deprecated_and_ignored():
    planner = EERPlanner(FIELD)
    p, w = belief((2.0, 2.0, 0.0))
    ref = planner.plan(p, w, GOAL, w_h=1.0, rng=np.random.default_rng(0))
    with pytest.warns(DeprecationWarning, match="fast"):
        old = planner.plan(p, w, GOAL, w_h=1.0, rng=np.random.default_rng(0), fast=False)
    np.testing.assert_array_equal(old.eers, ref.eers)
    assert old.index == ref.index
