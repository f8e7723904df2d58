"""Fast Boers-entropy kernels against the exact N^2 sum, and the planner's fast path."""

import math

import numpy as np
import pytest

from magnav.estimation import predictive as kernels
from magnav.estimation.entropy import boers_entropy_log
from magnav.estimation.models import MeasurementModel, MotionModel
from magnav.estimation.particle_filter import ParticleFilter
from magnav.maps.synthetic import gaussian_peak_map
from magnav.planning.eer import EERPlanner

MOTION = MotionModel()
KW = {"motion": MOTION, "v": 0.2, "omega": math.radians(15.0)}
TRUNC_TOL = 1e-6  # nats, at the default cutoff of 7 sigma (and at 6 sigma)


def cloud(n, theta0=0.0, seed=0, spread=(0.1, 0.1, 0.0873), uneven=True):
    rng = np.random.default_rng(seed)
    x_old = np.array([2.0, 2.0, theta0]) + rng.standard_normal((n, 3)) * spread
    x_old[:, 2] = np.pi - np.mod(np.pi - x_old[:, 2], 2 * np.pi)
    x_new = MOTION.sample(x_old, KW["v"], KW["omega"], rng)
    lw = 0.7 * rng.standard_normal(n) if uneven else np.zeros(n)
    lw -= np.log(np.exp(lw).sum())
    ll = -0.5 * (3.0 * rng.standard_normal(n)) ** 2
    return x_new, x_old, lw, ll


def exact(x_new, x_old, lw, ll):
    lt = MOTION.log_transition(x_new, x_old, KW["v"], KW["omega"])
    return float(boers_entropy_log(lw, lt, ll))


@pytest.mark.parametrize("n", [250, 1000])
@pytest.mark.parametrize("theta0", [0.0, math.pi])
@pytest.mark.parametrize("with_ll", [False, True])
def test_kernels_match_exact_sum(n, theta0, with_ll):
    x_new, x_old, lw, ll = cloud(n, theta0)
    ll = ll if with_ll else None
    h = exact(x_new, x_old, lw, ll)
    assert kernels.boers_entropy_dense(x_new, x_old, lw, ll, **KW) == pytest.approx(h, abs=1e-10)
    assert kernels.boers_entropy_fast(x_new, x_old, lw, ll, method="exact", **KW) == \
        pytest.approx(h, abs=1e-12)
    for fn in (kernels.boers_entropy_sweep, kernels.boers_entropy_kdtree):
        for r in (6.0, 7.0):
            ht, bound, info = fn(x_new, x_old, lw, ll, **KW, cutoff_sigma=r, return_bound=True)
            err = ht - h
            # truncation only removes mass: H_trunc >= H_exact, by at most the stated bound
            assert -1e-10 <= err <= bound + 1e-10, (fn.__name__, r, err, bound)
            assert abs(err) <= TRUNC_TOL
            assert info["pairs"] > 0


def test_heading_seam_pairs_are_found():
    # a cloud straddling +-pi: the kd-tree must pair particles across the seam
    x_new, x_old, lw, ll = cloud(400, math.pi, spread=(0.02, 0.02, math.radians(0.5)))
    h = exact(x_new, x_old, lw, ll)
    hk, bound, info = kernels.boers_entropy_kdtree(x_new, x_old, lw, ll, **KW, return_bound=True)
    assert abs(hk - h) <= max(bound, 1e-10) + 1e-10
    assert info["exact_rows"] < 40


def test_isolated_particle_and_zero_weights():
    x_new, x_old, lw, ll = cloud(300, 0.0)
    x_new[7] += [0.5, 0.0, 0.0]  # 50 sigma from every predecessor: no neighbour
    lw[:20] = -np.inf  # zero-weight predecessors
    lw -= np.log(np.exp(lw).sum())
    h = exact(x_new, x_old, lw, ll)
    assert np.isfinite(h)
    for meth in ("dense", "sweep", "kdtree", "auto"):
        hm = kernels.boers_entropy_fast(x_new, x_old, lw, ll, method=meth, **KW)
        assert np.isfinite(hm) and hm == pytest.approx(h, abs=TRUNC_TOL), meth


def test_log_predictive_rows_never_minus_inf():
    x_new, x_old, lw, _ = cloud(200, 0.0)
    x_new[3] += [3.0, 0.0, 0.0]  # 300 sigma away: exp underflows in every term
    ref = kernels.log_predictive_exact(x_new, x_old, lw, **KW)
    for fn in (kernels.log_predictive_dense,):
        np.testing.assert_allclose(fn(x_new, x_old, lw, **KW), ref, rtol=0, atol=1e-9)
    lp, delta, _ = kernels.log_predictive_kdtree(x_new, x_old, lw, **KW)
    assert np.all(np.isfinite(lp)) and lp[3] == pytest.approx(ref[3], rel=1e-12)
    assert np.all(delta >= 0)


def test_bad_method_and_cutoff():
    x_new, x_old, lw, ll = cloud(20)
    with pytest.raises(ValueError, match="method"):
        kernels.boers_entropy_fast(x_new, x_old, lw, ll, method="fft", **KW)
    with pytest.raises(ValueError, match="cutoff"):
        kernels.boers_entropy_kdtree(x_new, x_old, lw, ll, cutoff_sigma=0.0, **KW)


@pytest.mark.parametrize("method", ["dense", "sweep", "kdtree", "auto"])
def test_filter_entropy_method(method):
    field = gaussian_peak_map()
    out = []
    for m in ("exact", method):
        pf = ParticleFilter(field, rng=np.random.default_rng(4), entropy_method=m,
                            measurement=MeasurementModel())
        pf.initialize_gaussian((2.0, 1.5, 0.3), (0.1, 0.1, 0.1))
        hs = []
        for z in (25300.0, 25400.0, 25350.0):
            pf.predict(0.2, 0.1)
            hs.append(pf.update(z))
            pf.resample_if_needed()
        pf.predict(0.2, 0.1)
        hs.append(pf.no_measurement_entropy())
        out.append(hs)
    np.testing.assert_allclose(out[1], out[0], rtol=0, atol=TRUNC_TOL)
    with pytest.raises(ValueError, match="entropy_method"):
        ParticleFilter(field, rng=np.random.default_rng(0), entropy_method="bogus")


@pytest.mark.parametrize("opts", [{}, {"weighting": "paper"}, {"reference": "filter"},
                                  {"hypothesis_noise": True}, {"update": "sequential"},
                                  {"horizon": 1}])
@pytest.mark.parametrize("where", [((2.5, 1.5), 0.3), ((0.05, 0.1), 3.1), ((3.0, 0.7), -3.1)])
def test_planner_fast_path_matches_reference(opts, where):
    field = gaussian_peak_map()
    pl = EERPlanner(field, **opts)
    rng = np.random.default_rng(5)
    p = np.array([*where[0], where[1]]) + rng.standard_normal((250, 3)) * (0.1, 0.1, 0.05)
    w = rng.random(250)
    w /= w.sum()
    e_ref = pl.expected_entropy_reduction(p, w, np.random.default_rng(1), filter_entropy=-5.0)
    e_fast = pl.expected_entropy_reduction_fast(p, w, np.random.default_rng(1),
                                                filter_entropy=-5.0)
    np.testing.assert_allclose(e_fast, e_ref, rtol=1e-10, atol=1e-11)
    goal = (5.5, 2.25)
    ref = pl.plan(p, w, goal, w_h=1.0, rng=np.random.default_rng(2), filter_entropy=-5.0,
                  fast=False)
    fast = pl.plan(p, w, goal, w_h=1.0, rng=np.random.default_rng(2), filter_entropy=-5.0)
    assert fast.index == ref.index and fast.omega == ref.omega
    assert fast.eer == pytest.approx(ref.eer, rel=1e-10, abs=1e-11)
    assert list(fast.table.columns) == list(ref.table.columns)
    np.testing.assert_allclose(fast.table["J"], ref.table["J"], rtol=1e-10)
