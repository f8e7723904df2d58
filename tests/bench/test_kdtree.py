"""The kd-tree alternative of the truncated predictive sum (bench/kdtree.py) against the exact
N^2 sum: the same truncation bound as magnav's "truncated" method."""

import math

import numpy as np
import pytest

from bench.kdtree import boers_entropy_kdtree, log_predictive_kdtree
from magnav.estimation.entropy import boers_entropy_log
from magnav.estimation.models import MotionModel
from magnav.estimation.predictive import log_predictive_exact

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
def test_kdtree_matches_exact_sum_within_its_bound(n, theta0, with_ll):
    x_new, x_old, lw, ll = cloud(n, theta0)
    ll = ll if with_ll else None
    h = exact(x_new, x_old, lw, ll)
    for r in (6.0, 7.0):
        ht, bound, info = boers_entropy_kdtree(x_new, x_old, lw, ll, **KW, cutoff_sigma=r,
                                               return_bound=True)
        err = ht - h
        # truncation only removes mass: H_trunc >= H_exact, by at most the stated bound
        assert -1e-10 <= err <= bound + 1e-10, (r, err, bound)
        assert abs(err) <= TRUNC_TOL
        assert info["pairs"] > 0
    assert boers_entropy_kdtree(x_new, x_old, lw, ll, **KW) == pytest.approx(h, abs=TRUNC_TOL)


def test_heading_seam_pairs_are_found():
    # a cloud straddling +-pi: the kd-tree must pair particles across the seam
    x_new, x_old, lw, ll = cloud(400, math.pi, spread=(0.02, 0.02, math.radians(0.5)))
    h = exact(x_new, x_old, lw, ll)
    hk, bound, info = boers_entropy_kdtree(x_new, x_old, lw, ll, **KW, return_bound=True)
    assert abs(hk - h) <= max(bound, 1e-10) + 1e-10
    assert info["exact_rows"] < 40


def test_isolated_particle_and_zero_weights():
    x_new, x_old, lw, ll = cloud(300, 0.0)
    x_new[7] += [0.5, 0.0, 0.0]  # 50 sigma from every predecessor: no neighbour
    lw[:20] = -np.inf  # zero-weight predecessors
    lw -= np.log(np.exp(lw).sum())
    h = exact(x_new, x_old, lw, ll)
    hk = boers_entropy_kdtree(x_new, x_old, lw, ll, **KW)
    assert np.isfinite(hk) and hk == pytest.approx(h, abs=TRUNC_TOL)


def test_log_predictive_rows_never_minus_inf():
    x_new, x_old, lw, _ = cloud(200, 0.0)
    x_new[3] += [3.0, 0.0, 0.0]  # 300 sigma away: exp underflows in every term
    ref = log_predictive_exact(x_new, x_old, lw, **KW)
    lp, delta, info = log_predictive_kdtree(x_new, x_old, lw, **KW)
    assert np.all(np.isfinite(lp)) and lp[3] == pytest.approx(ref[3], rel=1e-12)
    assert np.all(delta >= 0) and delta[3] == 0.0 and info["exact_rows"] >= 1
    assert np.all(lp <= ref + 1e-12) and np.all(ref - lp <= delta + 1e-12)


def test_bad_cutoff():
    x_new, x_old, lw, ll = cloud(20)
    with pytest.raises(ValueError, match="cutoff"):
        boers_entropy_kdtree(x_new, x_old, lw, ll, cutoff_sigma=0.0, **KW)
    with pytest.raises(ValueError, match="quarter of the heading period"):
        log_predictive_kdtree(x_new, x_old, lw, cutoff_sigma=700.0, **KW)
